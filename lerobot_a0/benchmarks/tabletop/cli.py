"""`lerobot-a0-closed-loop`: A0 against LeRobot's diffusion and ACT on a0_tabletop, from nothing.

One command records the demonstrations, writes the pointing set, trains A0 in two stages
(pointing pretraining, then fine-tuning on the Panda demonstrations), trains the baselines
through ``lerobot-train`` with the same wall-clock budget, evaluates every column through
``lerobot-eval`` on held-out seeds, measures first-frame grounding, explains every failed A0
episode and writes ``closed_loop.json``, ``closed_loop.md`` and one GIF per task and robot.

Every stage leaves its result in ``<work-dir>/state.json``; a rerun skips what is done and
resumes what was interrupted (recording and training resume from their own checkpoints).

    lerobot-a0-closed-loop --work-dir outputs/closed_loop
    lerobot-a0-closed-loop --work-dir outputs/closed_loop --episodes 10 --columns a0 oracle   # smaller
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from lerobot_a0.benchmarks.tabletop.results import markdown_table
from lerobot_a0.benchmarks.tabletop.run import run
from lerobot_a0.benchmarks.tabletop.settings import COLUMNS, DEFAULT_COLUMNS, Settings
from lerobot_a0.robots import BENCHMARK_ROBOTS
from lerobot_a0.sim.config import ROBOT_NAMES, TASK_NAMES

COUNTS = (
    "demo_seeds",
    "pointing_scenes",
    "replan_scenes",
    "pointing_steps",
    "finetune_steps",
    "episodes",
    "eval_seed",
    "grounding_scenes",
    "episode_length",
    "save_freq",
    "batch_size",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="lerobot-a0-closed-loop", description=__doc__.splitlines()[0])
    parser.add_argument(
        "--work-dir", required=True, type=Path, help="everything is written here; rerun to resume"
    )
    parser.add_argument(
        "--results",
        type=Path,
        default=None,
        help="also write the JSON (and a .md table) here, e.g. benchmarks/results/closed_loop.json",
    )
    parser.add_argument(
        "--update-results",
        action="store_true",
        help="replace only this run's columns in the existing --results file and keep the others",
    )
    parser.add_argument("--columns", nargs="+", default=list(DEFAULT_COLUMNS), choices=COLUMNS)
    parser.add_argument("--tasks", nargs="+", default=list(TASK_NAMES), choices=TASK_NAMES)
    parser.add_argument("--robots", nargs="+", default=list(BENCHMARK_ROBOTS), choices=ROBOT_NAMES)
    defaults = Settings(work_dir=Path("."))
    for name in COUNTS:
        parser.add_argument(f"--{name.replace('_', '-')}", type=int, default=getattr(defaults, name))
    parser.add_argument(
        "--baseline-episodes",
        type=int,
        default=None,
        help="evaluation episodes per diffusion / ACT cell (default: --episodes)",
    )
    parser.add_argument(
        "--baseline-budget-s",
        type=float,
        default=None,
        help="training seconds per baseline type, all tasks together (default: A0's training time)",
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.INFO, format="%(message)s", force=True
    )  # LeRobot's import set a handler
    settings = Settings(
        **{
            k: (tuple(v) if isinstance(v, list) else v)
            for k, v in vars(args).items()
            if k not in ("results", "update_results")
        }
    )
    if settings.robots[0] != "panda":
        parser.error(
            "--robots must start with panda: A0 and the baselines are trained on Panda demonstrations."
        )
    if args.update_results and args.results is None:
        parser.error("--update-results needs --results: the file whose other columns are kept.")
    results = run(settings, args.results, args.update_results)
    print(markdown_table(results, settings.tasks))
    return 0


if __name__ == "__main__":
    sys.exit(main())
