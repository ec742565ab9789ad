"""The arm randomisation of the pointing scenes (issue 21): seeded, recorded per scene, the labels
untouched, the contact point never hidden."""

import numpy as np
import pytest

from lerobot_a0.benchmarks.tabletop.pointing import ARM_STREAM, write_pointing_dataset
from lerobot_a0.camera import transform_points
from lerobot_a0.data.contract import ENV_DEPTH, ENV_PIXELS
from lerobot_a0.data.writer import load_bookkeeping, load_metadata
from lerobot_a0.sim.arm_appearance import MIN_CLEARANCE, OCCLUSION_TOLERANCE, apply_arm_appearance
from lerobot_a0.sim.env import A0TabletopEnv
from lerobot_a0.sim.experts import ground_truth_waypoints


@pytest.fixture(scope="module")
def env():
    env = A0TabletopEnv(task="place_object", observation_height=96, observation_width=96)
    yield env
    env.close()


def _apply(env, seed, arm_seed):
    env.reset(seed=seed)
    return apply_arm_appearance(env, np.random.default_rng(arm_seed))


def test_the_draw_is_seeded(env):
    first, again, other = _apply(env, 5, 1).record(), _apply(env, 5, 1).record(), _apply(env, 5, 2).record()
    assert first == again
    assert first != other


def test_the_arm_changes_and_the_labels_do_not(env):
    observation, _ = env.reset(seed=3)
    plain_frame, plain_waypoints = observation[ENV_PIXELS]["front"], ground_truth_waypoints(env, 5)
    plain_q = env.joint_positions()
    appearance = apply_arm_appearance(env, np.random.default_rng(0))
    frame = env.observe()[ENV_PIXELS]["front"]
    assert np.abs(frame.astype(int) - plain_frame.astype(int)).sum() > 0
    np.testing.assert_allclose(ground_truth_waypoints(env, 5), plain_waypoints, atol=1e-9)
    np.testing.assert_allclose(env.joint_positions() - plain_q, appearance.joint_offsets, atol=1e-9)
    assert 0.75 <= appearance.radius_scale <= 1.35


def test_the_pose_keeps_the_hand_up_and_the_contact_point_in_sight(env):
    spec = env.robot_spec
    posed = 0
    for seed in range(12):
        appearance = _apply(env, seed, seed)
        posed += any(abs(v) > 0 for v in appearance.joint_offsets)
        model, data = env.model, env.data
        assert data.site_xpos[model.site(spec.tcp_site).id][2] >= MIN_CLEARANCE
        lower, upper = spec.joint_limits[:, 0], spec.joint_limits[:, 1]
        assert np.all((env.joint_positions() >= lower) & (env.joint_positions() <= upper))
        contact = np.asarray(env.task_oracle().contact_point)
        u, v = np.round(env.project_points(contact[None])[0]).astype(int)
        depth = env.observe()[ENV_DEPTH][v, u]
        expected = transform_points(np.linalg.inv(env.camera_extrinsics), contact[None])[0, 2]
        assert depth >= expected - OCCLUSION_TOLERANCE
    assert posed >= 10  # most draws move the arm (a rejected pose falls back to home)


def test_rgb_only_env_is_refused():
    env = A0TabletopEnv(obs_mode="rgb", observation_height=32, observation_width=32)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="checks occlusion with depth: use obs_mode 'rgbd'"):
        apply_arm_appearance(env, np.random.default_rng(0))
    env.close()


def test_the_pointing_set_records_each_scene_draw(tmp_path, env):
    output = tmp_path / "pointing"
    write_pointing_dataset(
        output,
        ["place_object", "press_button"],
        scenes=2,
        labels="waypoints",
        image_size=(96, 96),
        arm_pose_std=0.25,
        progress=False,
    )
    metadata = load_metadata(output)
    assert set(metadata) == set(load_bookkeeping(output)["source_ids"])
    record = metadata["place_object-panda-waypoints-seed0100000"]["arm"]
    env.reset(seed=100000)
    task_index = 0  # place_object's place in the task list
    redrawn = apply_arm_appearance(env, np.random.default_rng([100000, ARM_STREAM, task_index])).record()
    assert record == redrawn
    press = metadata["press_button-panda-waypoints-seed0100000"]["arm"]
    assert press != record  # each task draws its own arm for the same seed
