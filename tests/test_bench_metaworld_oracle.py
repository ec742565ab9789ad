"""benchmarks/bench_metaworld_oracle.py: the oracle's episodes on the physics alone, and its lifting
ablations (the expert's contact or whole path in 3-D instead of lifted with depth)."""

import numpy as np
import pytest
from bench_scripts import load_bench

pytest.importorskip("metaworld", reason="Meta-World is not installed (pip install -e '.[metaworld]')")


def test_each_lift_plans_from_its_own_targets_and_an_easy_episode_succeeds():
    from lerobot_a0.data.contract import ENV_ORACLE_WAYPOINTS
    from lerobot_a0.metaworld.env import A0MetaworldEnv
    from lerobot_a0.metaworld.labels import ExpertWaypoints
    from lerobot_a0.metaworld.tasks import instruction
    from lerobot_a0.planner import make_planner

    bench, planner = load_bench("bench_metaworld_oracle"), make_planner("mocap_gripper")
    env = ExpertWaypoints(A0MetaworldEnv("button-press-topdown-v3"))
    try:
        observation, _ = env.reset(seed=200_000)
        track, waypoints = env.last_track, observation[ENV_ORACLE_WAYPOINTS]
        world = track.world_waypoints(len(waypoints))
        task = instruction("button-press-topdown-v3")
        plans = {
            lift: bench.plan_attempt(planner, lift, waypoints, track, observation, task)
            for lift in bench.LIFTS
        }
    finally:
        env.close()
    np.testing.assert_allclose(plans["true-path"].contact, world[0])
    np.testing.assert_allclose(plans["true-path"].path, world[1:])
    np.testing.assert_allclose(plans["true-contact"].contact, world[0])
    assert not np.allclose(plans["depth"].contact, world[0])  # lifted: close, not the same
    assert np.linalg.norm(plans["depth"].contact - world[0]) < 0.03
    episode = bench.oracle_episode("button-press-topdown-v3", 200_000, planner, lift="depth")
    assert episode["success"] and episode["reason"] == "success" and episode["attempts"] == 1
    assert 0 < episode["steps"] < 500


def test_waypoint_noise_is_seeded_per_episode_and_large_noise_misses_the_button():
    from lerobot_a0.planner import make_planner

    bench, planner = load_bench("bench_metaworld_oracle"), make_planner("mocap_gripper")
    noisy = [
        bench.oracle_episode("button-press-topdown-v3", 200_000, planner, noise_px=2.0) for _ in range(2)
    ]
    assert noisy[0] == noisy[1]  # the same noise for the same task and seed
    missed = bench.oracle_episode("button-press-topdown-v3", 200_000, planner, noise_px=40.0)
    assert not missed["success"]
