"""Meta-World: the oracle column in minutes, for developing the planner.

The same episodes as ``lerobot-eval --env.type=a0_metaworld_oracle --policy.type=a0_oracle
--policy.planner=mocap_gripper`` (reset, parked hand, the expert's waypoints, plan, replan at the park
pose with the expert's waypoints of that frame), but only the planning frames are rendered: a
failing episode costs ~1 s instead of ~20 s. Use seeds that no reported table uses (the default
200000+), so that tuning the planner here does not tune it on the evaluation's seeds.

    python benchmarks/bench_metaworld_oracle.py --tasks mt50 --seeds 200000 200001 200002
    python benchmarks/bench_metaworld_oracle.py --lift true-path   # the planner from the expert's 3-D path
    python benchmarks/bench_metaworld_oracle.py --noise-px 2       # the waypoints 2 px off, as a model's

Writes benchmarks/results/metaworld_oracle_sweep.json (or --output).
"""

from __future__ import annotations

import argparse
import json
import logging
import time
import zlib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


LIFTS = ("depth", "true-contact", "true-path")


def oracle_episode(task: str, seed: int, planner, lift: str = "depth", noise_px: float = 0.0) -> dict:
    """One episode; its success, the steps it took and its planning attempts.

    ``lift``: how the expert's waypoints become 3-D targets. "depth" is what the oracle column does
    (and A0 must do): lift with depth and choose heights. "true-contact" takes the contact from the
    expert's 3-D track, "true-path" every point: ablations that say how much each lifting step costs
    and what is left to the motion itself. ``noise_px``: Gaussian noise (standard deviation, pixels
    of the observation) added to each waypoint before lifting: how the planner copes with a model's
    pointing error rather than the expert's exact waypoints."""
    from lerobot_a0.data.contract import ENV_DEPTH, ENV_ORACLE_WAYPOINTS
    from lerobot_a0.metaworld.env import A0MetaworldEnv
    from lerobot_a0.metaworld.labels import ExpertWaypoints, expert_waypoints
    from lerobot_a0.metaworld.tasks import instruction
    from lerobot_a0.planner.geometry import DepthLookupError

    env = ExpertWaypoints(A0MetaworldEnv(task))
    try:
        observation, _ = env.reset(seed=seed)
        base = env.unwrapped
        sawyer, waypoints, track = base.sawyer, observation[ENV_ORACLE_WAYPOINTS], env.last_track
        start = np.array(sawyer._get_pos_objects()[:3])
        noise = np.random.default_rng([seed, zlib.crc32(task.encode())])
        size = observation[ENV_DEPTH].shape[1]
        attempts, success, failure = 0, False, None
        while sawyer.curr_path_length < sawyer.max_path_length and not success:
            try:
                noisy = waypoints + noise.normal(0.0, noise_px / size, np.shape(waypoints))
                plan = plan_attempt(planner, lift, noisy, track, observation, instruction(task))
            except DepthLookupError as err:
                failure = str(err)
                break
            attempts += 1
            for action in plan.actions:  # the physics alone: no frame is rendered while it moves
                _, _, _, truncated, info = sawyer.step(np.clip(action, -1.0, 1.0))
                success = bool(info.get("success"))
                if success or truncated:
                    break
            if not success and sawyer.curr_path_length < sawyer.max_path_length:
                observation = base._format_raw_obs(sawyer._get_obs())
                waypoints, track = expert_waypoints(base, from_start=False)
        moved = float(np.linalg.norm(np.array(sawyer._get_pos_objects()[:3]) - start))
        return {
            "success": success,
            "steps": int(sawyer.curr_path_length),
            "attempts": attempts,
            "reason": "success" if success else failure_reason(failure, moved),
        }
    finally:
        env.close()


def plan_attempt(planner, lift: str, waypoints, track, observation: dict, instruction: str):
    """The planner's attempt from the expert's waypoints, lifted as ``lift`` says."""
    from lerobot_a0.data.contract import ENV_CAMERA_EXTRINSICS, ENV_CAMERA_INTRINSICS, ENV_DEPTH, ENV_STATE

    hand = observation[ENV_STATE][:3]
    world = track.world_waypoints(len(waypoints))
    if lift == "true-path":
        return planner.plan_points(world[0], world[1:], hand, planner.interaction_for(instruction))
    camera = (observation[ENV_DEPTH], observation[ENV_CAMERA_INTRINSICS], observation[ENV_CAMERA_EXTRINSICS])
    contact = world[0] if lift == "true-contact" else None
    interaction, contact, path, levels = planner.lift(waypoints, *camera, instruction, contact=contact)
    return planner.plan_points(contact, path, hand, interaction, levels)


def failure_reason(planner_failure: str | None, moved: float) -> str:
    """A failed oracle episode in words: no plan, the task's object left in place, or how far it moved."""
    if planner_failure is not None:
        return f"no plan: {planner_failure[:80]}"
    return "object not moved" if moved < 0.005 else f"object moved {moved * 100:.0f} cm, goal not reached"


def main() -> None:
    from tqdm.auto import tqdm

    from lerobot_a0.metaworld.tasks import resolve_tasks
    from lerobot_a0.planner import make_planner

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tasks", default="mt50", help="a task, a group, mt50, or a comma-separated list")
    parser.add_argument("--seeds", type=int, nargs="+", default=[200_000, 200_001, 200_002])
    parser.add_argument(
        "--motion", default="{}", help="MocapMotion fields as JSON, e.g. '{\"standoff\": 0.03}'"
    )
    parser.add_argument("--lift", choices=LIFTS, default="depth", help="ablations: see oracle_episode")
    parser.add_argument(
        "--noise-px",
        type=float,
        default=0.0,
        help="waypoint noise (pixels, std) before lifting: see oracle_episode",
    )
    parser.add_argument(
        "--output", type=Path, default=ROOT / "benchmarks/results/metaworld_oracle_sweep.json"
    )
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    planner = make_planner("mocap_gripper", motion=json.loads(args.motion))
    tasks = resolve_tasks(args.tasks)
    start, episodes = time.perf_counter(), {}
    for _, task in tqdm(tasks, desc="oracle sweep", unit="task"):
        episodes[task] = {
            str(seed): oracle_episode(task, seed, planner, args.lift, args.noise_px) for seed in args.seeds
        }
        rate = np.mean([e["success"] for e in episodes[task].values()])
        reasons = sorted({e["reason"] for e in episodes[task].values()} - {"success"})
        print(f"{task:28s} {rate:4.0%}  {'; '.join(reasons)}", flush=True)
    rates = {task: float(np.mean([e["success"] for e in runs.values()])) for task, runs in episodes.items()}
    groups = {}
    for group, task in tasks:
        groups.setdefault(group, []).append(rates[task])
    report = {
        "seeds": args.seeds,
        "motion": json.loads(args.motion),
        "lift": args.lift,
        "noise_px": args.noise_px,
        "seconds": round(time.perf_counter() - start, 1),
        "groups": {group: float(np.mean(values)) for group, values in groups.items()},
        "mean": float(np.mean(list(rates.values()))),
        "rates": rates,
        "episodes": episodes,
    }
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(report, indent=1) + "\n")
    episodes_run = f"{len(rates)} tasks x {len(args.seeds)} seeds"
    print(f"mean {report['mean']:.1%} over {episodes_run} in {report['seconds']} s")


if __name__ == "__main__":
    main()
