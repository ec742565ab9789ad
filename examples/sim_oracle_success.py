"""Oracle success of the scripted experts: ground-truth waypoints through the A0 planner.

For every task and robot, reset the a0_tabletop env to seeds 0..N-1, project the task oracle's
contact point and object path into the camera (T = 5 waypoints), plan with the
`ActionExecutionPlanner` from the first RGB-D frame and play the plan out. Prints a Markdown
table (success rate, mean episode steps, wall time) and the seeds that failed with why.

    python examples/sim_oracle_success.py --seeds 50
    python examples/sim_oracle_success.py --tasks press_button --robots kinova_gen3 --seeds 5
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")


def main() -> None:
    from lerobot_a0.robots import available_robots
    from lerobot_a0.sim.env import A0TabletopEnv
    from lerobot_a0.sim.experts import ScriptedExpert
    from lerobot_a0.sim.tasks import available_tasks

    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--tasks", nargs="+", default=available_tasks(), choices=available_tasks())
    parser.add_argument("--robots", nargs="+", default=available_robots(), choices=available_robots())
    parser.add_argument("--seeds", type=int, default=50, help="seeds 0..N-1 per task and robot")
    parser.add_argument("--fps", type=int, default=10)
    parser.add_argument("--json", help="also write the results here")
    args = parser.parse_args()

    rows, failures = [], []
    for robot in args.robots:
        for task in args.tasks:
            env = A0TabletopEnv(task=task, robot=robot, fps=args.fps)
            expert = ScriptedExpert(env)
            start, successes, steps = time.perf_counter(), 0, []
            for seed in range(args.seeds):
                rollout = expert.rollout(seed)
                successes += rollout.success
                steps.append(rollout.steps)
                if not rollout.success:
                    reason = rollout.failure or ", ".join(
                        f"{k}={v:.3g}" for k, v in rollout.info.items() if k != "is_success"
                    )
                    failures.append(f"{task} / {robot} / seed {seed}: {reason}")
            env.close()
            rows.append(
                {
                    "task": task,
                    "robot": robot,
                    "episodes": args.seeds,
                    "successes": successes,
                    "success_rate": successes / args.seeds,
                    "mean_steps": sum(steps) / len(steps),
                    "seconds": time.perf_counter() - start,
                }
            )
            print(f"{task:13s} {robot:12s} {successes}/{args.seeds}", flush=True)

    print("\n| task | robot | success | mean steps | wall time (s) |\n|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['task']} | {r['robot']} | {r['successes']}/{r['episodes']} "
            f"({100 * r['success_rate']:.0f}%) | {r['mean_steps']:.0f} | {r['seconds']:.0f} |"
        )
    if failures:
        print("\nFailed episodes:")
        print("\n".join(f"- {f}" for f in failures))
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"rows": rows, "failures": failures}, f, indent=1)


if __name__ == "__main__":
    main()
