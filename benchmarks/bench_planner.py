"""Time per plan of the action-execution planner, for both robots and every task.

Each sample resets the a0_tabletop env to a seed, takes the ground-truth waypoints of its first
frame and times `ActionExecutionPlanner.plan_episode` on that RGB-D observation: lifting the
waypoints, grasp sampling, height choice, trajectory sampling and IK to joint targets. The IK
share is timed separately on the same plans.

    python benchmarks/bench_planner.py --seeds 10
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")


def main() -> None:
    from lerobot_a0.robots import available_robots
    from lerobot_a0.sim.env import A0TabletopEnv
    from lerobot_a0.sim.experts import ScriptedExpert
    from lerobot_a0.sim.tasks import available_tasks

    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--robots", nargs="+", default=available_robots())
    parser.add_argument("--tasks", nargs="+", default=available_tasks())
    args = parser.parse_args()

    print(
        "| robot | task | plans | ms per plan (median) | ms per plan (max) | actions per plan | IK ms per "
        "action |"
    )
    print("|---|---|---|---|---|---|---|")
    for robot in args.robots:
        for task in args.tasks:
            env = A0TabletopEnv(task=task, robot=robot)
            expert = ScriptedExpert(env)
            kinematics = expert.planner.robot.kinematics
            plan_ms, steps, ik_ms = [], [], []
            for seed in range(args.seeds):
                observation, _ = env.reset(seed=seed)
                start = time.perf_counter()
                plan = expert.execution_plan(observation)
                plan_ms.append(1e3 * (time.perf_counter() - start))
                steps.append(len(plan.actions))
                poses = np.stack([kinematics.forward(q) for q in plan.actions[:, :7].astype(np.float64)])
                start = time.perf_counter()
                kinematics.follow(observation["agent_pos"][:7].astype(np.float64), poses, 1.0 / env.fps)
                ik_ms.append(1e3 * (time.perf_counter() - start) / len(poses))
            env.close()
            print(
                f"| {robot} | {task} | {len(plan_ms)} | {np.median(plan_ms):.0f} | {np.max(plan_ms):.0f} | "
                f"{np.mean(steps):.0f} | {np.mean(ik_ms):.2f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
