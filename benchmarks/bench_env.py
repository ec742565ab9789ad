"""Environment speed of a0_tabletop: env steps per second with and without rendering, per robot.

    MUJOCO_GL=egl python benchmarks/bench_env.py [--steps 100] [--tasks place_object,wipe_board]

Each env step is 1/fps s of simulated time (50 physics substeps of 2 ms at the default 10 Hz).
"state" = physics only; "rgb" = + one 224x224 colour render per step; "rgbd" = + depth read from
the same draw (the default observation). The arm sweeps its joints around the home pose so the
physics is not idle. Numbers depend on the machine and its load; run it alone.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from lerobot_a0.sim.env import A0TabletopEnv


def bench(task: str, robot: str, obs_mode: str, steps: int, size: int) -> tuple[float, float]:
    env = A0TabletopEnv(
        task=task, robot=robot, obs_mode=obs_mode, observation_height=size, observation_width=size
    )
    env.reset(seed=0)  # the first reset also creates the GL context; time a warm one
    start = time.perf_counter()
    env.reset(seed=2)
    reset_s = time.perf_counter() - start
    home = env.robot_spec.home
    start = time.perf_counter()
    for k in range(steps):
        q = home + 0.15 * np.sin(0.2 * k + np.arange(7))
        env.step(np.append(q, 0.5 + 0.5 * np.sin(0.3 * k)))
    elapsed = time.perf_counter() - start
    env.close()
    return steps / elapsed, reset_s


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--steps", type=int, default=100)
    parser.add_argument("--size", type=int, default=224)
    parser.add_argument("--robots", default="panda,kinova_gen3")
    parser.add_argument("--tasks", default="place_object,open_drawer,press_button,wipe_board")
    args = parser.parse_args()
    header = ["state steps/s", "rgb steps/s", "rgbd steps/s", "reset s"]
    print(f"{'robot':12s} {'task':13s} " + " ".join(f"{h:>14s}" for h in header))
    for robot in args.robots.split(","):
        for task in args.tasks.split(","):
            rates = {
                mode: bench(task, robot, mode, args.steps, args.size) for mode in ("state", "rgb", "rgbd")
            }
            values = [rates["state"][0], rates["rgb"][0], rates["rgbd"][0]]
            cells = " ".join(f"{v:14.1f}" for v in values) + f" {rates['rgbd'][1]:14.3f}"
            print(f"{robot:12s} {task:13s} {cells}", flush=True)


if __name__ == "__main__":
    main()
