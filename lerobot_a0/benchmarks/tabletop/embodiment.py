"""`lerobot-a0-embodiment`: A0's Panda recipe over several training runs, on arms and words it never saw.

Is A0 embodiment-agnostic in fact? Each training run of the Panda recipe is evaluated on the Panda,
on arms no training scene shows, and with held-out wordings.

One pointing set of Panda scenes (the closed loop's recipe, with the arm's looks and pose
randomised per scene unless ``--no-randomize-arm``) trains A0 once per ``--seeds`` entry. Each run
is evaluated through ``lerobot-eval`` on every ``--robots`` arm on the same held-out seeds, and its
first-frame grounding is measured with the training wordings on every arm's frames and with the
held-out wordings (`lerobot_a0.sim.wordings`) on the Panda's. The oracle is evaluated on every arm
that is not the Panda, as the ceiling of its cells. The results file has one entry per run, and the
mean and min over runs per (arm, task) cell.

    lerobot-a0-embodiment --work-dir outputs/embodiment --results benchmarks/results/embodiment.json
"""

from __future__ import annotations

import argparse
import logging
import sys
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np

from lerobot_a0.benchmarks.report import percent, write_results
from lerobot_a0.benchmarks.stages import Stage, StageState, run_stages
from lerobot_a0.benchmarks.tabletop import columns
from lerobot_a0.benchmarks.tabletop.datasets import write_pointing
from lerobot_a0.benchmarks.tabletop.evaluation import evaluate_cell, measure_grounding
from lerobot_a0.benchmarks.tabletop.failures import write_gif
from lerobot_a0.benchmarks.tabletop.settings import Settings
from lerobot_a0.robots import available_robots
from lerobot_a0.sim.arm_appearance import DEFAULT_POSE_STD
from lerobot_a0.sim.config import TASK_NAMES

DEFAULT_SEEDS = (1000, 2000, 3000)
DEFAULT_ROBOTS = ("panda", "kinova_gen3", "ur5e")
TRAIN_ROBOT = "panda"
FRAMED_TEXT_CACHE_SIZE = 16384


@dataclass
class EmbodimentSettings(Settings):
    """The closed loop's settings (A0's recipe, evaluation seeds) plus the training runs' seeds, the
    arm randomisation of the pointing scenes (rad per joint; None: the arm as it is) and the share of
    training instructions framed as requests (`A0Config.augment_instruction_framing_prob`)."""

    seeds: tuple[int, ...] = DEFAULT_SEEDS
    arm_pose_std: float | None = DEFAULT_POSE_STD
    robots: tuple[str, ...] = DEFAULT_ROBOTS
    episodes: int = 20
    oracle_episodes: int = 50  # the oracle is cheap: its ceiling is measured on more seeds
    columns: tuple[str, ...] = ("a0",)
    instruction_framing_prob: float = 0.0

    def __post_init__(self):
        super().__post_init__()
        if not 0.0 <= self.instruction_framing_prob <= 1.0:
            raise ValueError(
                f"instruction_framing_prob must be in [0, 1], got {self.instruction_framing_prob}."
            )
        if self.oracle_episodes < 1:
            raise ValueError(f"oracle_episodes must be >= 1, got {self.oracle_episodes}.")
        if not self.seeds or len(set(self.seeds)) != len(self.seeds):
            raise ValueError(f"seeds must be distinct and at least one, got {list(self.seeds)}.")
        if self.robots[0] != TRAIN_ROBOT:
            raise ValueError(
                f"robots must start with {TRAIN_ROBOT!r}, the arm A0 trains on; got {self.robots}."
            )
        unknown = [r for r in self.robots if r not in available_robots()]
        if unknown:
            raise ValueError(f"Unknown robot(s) {unknown}; choose from {available_robots()}.")

    def episodes_of(self, column: str) -> int:
        return self.oracle_episodes if column == "oracle" else self.episodes

    @property
    def other_robots(self) -> tuple[str, ...]:
        return self.robots[1:]


def run_name(seed: int) -> str:
    return f"a0_seed{seed}"


def _checkpoint(seed: int, results) -> str:
    return results[f"train/{run_name(seed)}"]["checkpoint"]


def _train(settings: EmbodimentSettings, seed: int, pointing: Path, results) -> dict:
    arguments = [*columns.a0_arguments(), f"--seed={seed}"]
    if settings.instruction_framing_prob:
        arguments.append(f"--policy.augment_instruction_framing_prob={settings.instruction_framing_prob}")
        # Framings multiply the distinct instructions by up to 7: keep them all encoded (exact, ~0.4 GB).
        arguments.append(f"--policy.text_cache_size={FRAMED_TEXT_CACHE_SIZE}")
    return columns.train_run(settings, run_name(seed), pointing, arguments, settings.pointing_steps)


def _evaluate(settings, seed: int, robot: str, task: str, results) -> dict:
    return evaluate_cell(settings, "a0", robot, task, _checkpoint(seed, results), name=run_name(seed))


def _grounding(settings, seed: int, robot: str, wordings: str, results) -> dict:
    return measure_grounding(settings, _checkpoint(seed, results), robot=robot, wordings=wordings)


def _gif(settings, seed: int, robot: str, task: str, results) -> str:
    return write_gif(settings, _checkpoint(seed, results), robot, task)


def _oracle(settings, robot: str, task: str, results) -> dict:
    return evaluate_cell(settings, "oracle", robot, task, None)


def embodiment_stages(settings: EmbodimentSettings) -> list[Stage]:
    """The pointing set, the oracle on the arms that are not the Panda (it needs no training), then
    per run its training, its grounding and its cells on every arm, so that each run is complete
    before the next starts; last, one GIF per arm and task of the first run (``<work-dir>/gifs``)."""
    pointing = settings.work_dir / "data" / "pointing"
    stages = [
        Stage(
            "pointing", lambda results: write_pointing(settings, pointing, TRAIN_ROBOT, settings.arm_pose_std)
        )
    ]
    for robot in settings.other_robots:
        stages += [
            Stage(f"eval/oracle/{robot}/{task}", partial(_oracle, settings, robot, task))
            for task in settings.tasks
        ]
    for seed in settings.seeds:
        name = run_name(seed)
        stages.append(Stage(f"train/{name}", partial(_train, settings, seed, pointing)))
        stages.append(
            Stage(f"grounding/{name}/heldout", partial(_grounding, settings, seed, TRAIN_ROBOT, "heldout"))
        )
        for robot in settings.robots:
            stages.append(
                Stage(f"grounding/{name}/{robot}", partial(_grounding, settings, seed, robot, "train"))
            )
        for robot in settings.robots:
            stages += [
                Stage(f"eval/{name}/{robot}/{task}", partial(_evaluate, settings, seed, robot, task))
                for task in settings.tasks
            ]
    # One GIF per arm and task of the first run: its first held-out episode, waypoints drawn.
    for robot in settings.robots:
        stages += [
            Stage(f"gif/{robot}/{task}", partial(_gif, settings, settings.seeds[0], robot, task))
            for task in settings.tasks
        ]
    return stages


def _cells(state: dict, prefix: str, robots, tasks) -> dict:
    """{robot: {task: success rate}} of the stages under ``prefix`` that have run."""
    cells = {}
    for robot in robots:
        row = {
            t: state[f"{prefix}/{robot}/{t}"]["success_rate"]
            for t in tasks
            if f"{prefix}/{robot}/{t}" in state
        }
        if row:
            cells[robot] = row
    return cells


def _hit_rates(report: dict) -> dict:
    return {task: entry["hit_rate"] for task, entry in report.items()}


def _over_runs(runs: list[dict], robots, tasks, reduce) -> dict:
    """``reduce`` (np.mean / np.min) over the runs of each (robot, task) cell every run has measured."""
    out = {}
    for robot in robots:
        row = {}
        for task in tasks:
            values = [run[robot][task] for run in runs if task in run.get(robot, {})]
            if values and len(values) == len(runs):
                row[task] = float(reduce(values))
        if row:
            out[robot] = row
    return out


def results_json(settings: EmbodimentSettings, state: dict) -> dict:
    """``embodiment.json``: per run its cells and grounding; mean and min over the runs; held-out
    wording grounding (mean over runs, per task) and the oracle on the arms the Panda is not."""
    runs = []
    for seed in settings.seeds:
        name = run_name(seed)
        if f"train/{name}" not in state:
            continue
        run = {"seed": seed, **_cells(state, f"eval/{name}", settings.robots, settings.tasks)}
        run["grounding"] = {
            robot: _hit_rates(state[f"grounding/{name}/{robot}"])
            for robot in settings.robots
            if f"grounding/{name}/{robot}" in state
        }
        run["grounding_detail"] = {
            key: state[f"grounding/{name}/{key}"]
            for key in (*settings.robots, "heldout")
            if f"grounding/{name}/{key}" in state
        }
        if f"grounding/{name}/heldout" in state:
            run["heldout_wordings"] = _hit_rates(state[f"grounding/{name}/heldout"])
        train = state[f"train/{name}"]
        run["training"] = {
            k: train[k] for k in ("steps", "seconds", "samples_per_s", "loss_curve") if k in train
        }
        run["failures"] = {
            f"{robot}/{task}": [
                s for s, ok in state[f"eval/{name}/{robot}/{task}"]["successes"].items() if not ok
            ]
            for robot in settings.robots
            for task in settings.tasks
            if f"eval/{name}/{robot}/{task}" in state
        }
        runs.append(run)
    heldout = [run["heldout_wordings"] for run in runs if "heldout_wordings" in run]
    return {
        "runs": runs,
        "mean": _over_runs(runs, settings.robots, settings.tasks, np.mean),
        "min": _over_runs(runs, settings.robots, settings.tasks, np.min),
        "heldout_wordings": {
            task: float(np.mean([h[task] for h in heldout])) for task in settings.tasks if heldout
        },
        "oracle": _cells(state, "eval/oracle", settings.other_robots, settings.tasks),
        # counted from each cell's episodes: a cell kept from an earlier run may have had more
        "oracle_episodes": {
            robot: {
                task: len(state[f"eval/oracle/{robot}/{task}"]["successes"])
                for task in settings.tasks
                if f"eval/oracle/{robot}/{task}" in state
            }
            for robot in settings.other_robots
        },
        "episodes_per_cell": settings.episodes,
        "eval_seeds": [settings.eval_seed, settings.eval_seed + settings.episodes - 1],
        "grounding_seeds": [settings.eval_seed, settings.eval_seed + settings.grounding_scenes - 1],
        "settings": {
            "seeds": list(settings.seeds),
            "robots": list(settings.robots),
            "tasks": list(settings.tasks),
            "arm_pose_std": settings.arm_pose_std,
            "pointing_scenes": settings.pointing_scenes,
            "replan_scenes": settings.replan_scenes,
            "pointing_steps": settings.pointing_steps,
            "batch_size": settings.batch_size,
            "frame_size": settings.frame_size,
            "instruction_framing_prob": settings.instruction_framing_prob,
        },
    }


def markdown_table(results: dict) -> str:
    """Per (arm, task): each run, then the mean and min over the runs; then held-out wordings."""
    runs, settings = results["runs"], results["settings"]
    header = ["arm", "task", *(f"seed {run['seed']}" for run in runs), "mean", "min", "oracle"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for robot in settings["robots"]:
        for task in settings["tasks"]:
            cells = [percent(run.get(robot, {}).get(task)) for run in runs]
            summary = [percent(results[k].get(robot, {}).get(task)) for k in ("mean", "min", "oracle")]
            lines.append("| " + " | ".join([robot, task, *cells, *summary]) + " |")
    lines += [
        "",
        "| held-out wordings (first-frame grounding, Panda) | " + " | ".join(settings["tasks"]) + " |",
    ]
    lines.append("|---|" + "---|" * len(settings["tasks"]))
    for run in runs:
        if "heldout_wordings" in run:
            rates = [percent(run["heldout_wordings"][t]) for t in settings["tasks"]]
            lines.append(f"| seed {run['seed']} | " + " | ".join(rates) + " |")
    return "\n".join(lines) + "\n"


def run(settings: EmbodimentSettings, results_path: Path | None = None) -> dict:
    """Run (or resume) the benchmark; writes ``embodiment.json`` / ``.md`` in the work dir (and at
    ``results_path``)."""
    settings.work_dir.mkdir(parents=True, exist_ok=True)
    state = StageState(settings.work_dir / "state.json", label="embodiment")
    done = run_stages(embodiment_stages(settings), state, "embodiment")
    results = results_json(settings, done)
    for path in filter(None, (settings.work_dir / "embodiment.json", results_path)):
        write_results(results, path, markdown_table(results))
    return results


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="lerobot-a0-embodiment", description=__doc__.splitlines()[0])
    parser.add_argument(
        "--work-dir", required=True, type=Path, help="everything is written here; rerun to resume"
    )
    parser.add_argument("--results", type=Path, default=None, help="also write the JSON (and .md) here")
    parser.add_argument(
        "--seeds", type=int, nargs="+", default=list(DEFAULT_SEEDS), help="one A0 training run each"
    )
    parser.add_argument("--robots", nargs="+", default=list(DEFAULT_ROBOTS), choices=available_robots())
    parser.add_argument("--tasks", nargs="+", default=list(TASK_NAMES), choices=TASK_NAMES)
    parser.add_argument(
        "--arm-pose-std", type=float, default=DEFAULT_POSE_STD, help="rad per joint around home"
    )
    parser.add_argument("--no-randomize-arm", action="store_true", help="the pointing scenes' arm as it is")
    parser.add_argument(
        "--instruction-framing-prob",
        type=float,
        default=0.0,
        help="share of training instructions framed as requests ('please ...', 'can you ...?')",
    )
    defaults = EmbodimentSettings(work_dir=Path("."), robots=(TRAIN_ROBOT,))
    for name in (
        "pointing_scenes",
        "replan_scenes",
        "pointing_steps",
        "episodes",
        "oracle_episodes",
        "eval_seed",
        "grounding_scenes",
        "batch_size",
        "save_freq",
        "episode_length",
    ):
        parser.add_argument(f"--{name.replace('_', '-')}", type=int, default=getattr(defaults, name))
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s", force=True)
    options = {k: v for k, v in vars(args).items() if k not in ("results", "no_randomize_arm")}
    options["arm_pose_std"] = None if args.no_randomize_arm else args.arm_pose_std
    try:
        settings = EmbodimentSettings(
            **{k: tuple(v) if isinstance(v, list) else v for k, v in options.items()}
        )
    except ValueError as err:
        parser.error(str(err))
    print(markdown_table(run(settings, args.results)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
