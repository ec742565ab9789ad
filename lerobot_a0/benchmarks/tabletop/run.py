"""The closed loop's recipe as a declared list of stages (`closed_loop_stages`), and `run`: the
stages through `run_stages`, then the results files."""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from functools import partial
from pathlib import Path

from lerobot_a0.benchmarks.report import write_results
from lerobot_a0.benchmarks.stages import Stage, StageState, run_stages
from lerobot_a0.benchmarks.tabletop import columns
from lerobot_a0.benchmarks.tabletop.datasets import (
    baseline_dataset,
    merge_demos,
    pointing_both_robots,
    record_demos,
    write_pointing,
)
from lerobot_a0.benchmarks.tabletop.evaluation import evaluate_cell, measure_grounding
from lerobot_a0.benchmarks.tabletop.failures import explain_failures, write_gif
from lerobot_a0.benchmarks.tabletop.results import markdown_table, merge_results, results_json
from lerobot_a0.benchmarks.tabletop.settings import A0_COLUMNS, BASELINES, Settings

Results = Mapping[str, object]  # the results of the stages run before, by stage name


def _call(function, *args) -> Callable[[Results], object]:
    """A stage that needs nothing from the stages before it."""
    return lambda results: function(*args)


def checkpoint_stage(settings: Settings, column: str, task: str) -> str | None:
    """The stage whose result holds a column's checkpoint for ``task`` (None: the oracle has none)."""
    if column in A0_COLUMNS:
        return f"train/{column}" if settings.finetune_steps else f"train/{column}_pointing"
    if column in BASELINES:
        return f"train/{column}_{task}"
    return None


def _checkpoint(settings: Settings, column: str, task: str, results: Results) -> str | None:
    stage = checkpoint_stage(settings, column, task)
    return None if stage is None else results[stage]["checkpoint"]


def _finetune(settings: Settings, name: str, demos: Path, results: Results) -> dict:
    arguments = columns.finetune_arguments(results[f"train/{name}_pointing"]["checkpoint"])
    return columns.train_run(settings, name, demos, arguments, settings.finetune_steps)


def a0_stages(settings: Settings, name: str, pointing: Path, demos: Path) -> list[Stage]:
    """A0's recipe for column ``name``: pointing pretraining (``train/<name>_pointing``), then, with
    ``finetune_steps``, fine-tuning on the demonstrations (``train/<name>``)."""
    arguments = columns.a0_arguments()
    steps = settings.pointing_steps
    stages = [
        Stage(
            f"train/{name}_pointing",
            _call(columns.train_run, settings, f"{name}_pointing", pointing, arguments, steps),
        )
    ]
    if settings.finetune_steps:
        stages.append(Stage(f"train/{name}", partial(_finetune, settings, name, demos)))
    return stages


def _grounding(settings: Settings, results: Results) -> dict:
    return measure_grounding(settings, _checkpoint(settings, "a0", settings.tasks[0], results))


def data_and_a0_stages(settings: Settings) -> list[Stage]:
    """The demonstrations, the pointing sets, the A0 columns' training and A0's grounding."""
    data = settings.work_dir / "data"
    needs_a0 = any(c in settings.columns for c in A0_COLUMNS)
    stages = []
    if needs_a0 or any(c in settings.columns for c in BASELINES):
        stages.append(Stage("record/panda", _call(record_demos, settings, "panda", data / "demos_panda")))
    if not needs_a0:
        return stages
    stages.append(Stage("pointing", _call(write_pointing, settings, data / "pointing")))
    if "a0" in settings.columns:  # a column not asked for is not trained
        stages += a0_stages(settings, "a0", data / "pointing", data / "demos_panda")
    if "a0_both_robots" in settings.columns:
        # The same recipe on both robots' data: still scenes rendered with each arm, then (if
        # fine-tuning is on) both robots' demonstrations.
        both_pointing, both_demos = data / "pointing_both", data / "demos_both_robots"
        stages.append(
            Stage(
                "pointing/both_robots",
                _call(pointing_both_robots, settings, data / "pointing", both_pointing),
            )
        )
        if settings.finetune_steps:
            stages.append(
                Stage("record/both_robots", _call(merge_demos, settings, settings.robots, both_demos))
            )
        stages += a0_stages(settings, "a0_both_robots", both_pointing, both_demos)
    if "a0" in settings.columns:
        stages.append(Stage("grounding", partial(_grounding, settings)))
    return stages


def _baseline_steps(settings: Settings, kind: str, demos: Path, results: Results) -> int:
    # Measured once A0 has trained: by default the baselines get A0's training time.
    budget = settings.baseline_budget_s
    if budget is None:
        budget = columns.a0_training_seconds(settings)
    return columns.baseline_steps(settings, kind, demos, settings.tasks[0], budget / len(settings.tasks))


def _train_baseline(settings: Settings, kind: str, task: str, demos: Path, results: Results) -> dict:
    steps = results[f"steps/{kind}"]
    arguments = columns.baseline_arguments(kind, steps, demos, task)
    return columns.train_run(settings, f"{kind}_{task}", demos, arguments, steps)


def baseline_stages(settings: Settings) -> list[Stage]:
    """The baselines' dataset, then per policy type one timed probe (every task's share of the
    budget in steps) and one training run per task."""
    kinds = [kind for kind in BASELINES if kind in settings.columns]
    if not kinds:
        return []
    data = settings.work_dir / "data"
    demos = data / "demos_panda_baselines"
    stages = [Stage("record/baselines", _call(baseline_dataset, data / "demos_panda", demos))]
    for kind in kinds:
        stages.append(Stage(f"steps/{kind}", partial(_baseline_steps, settings, kind, demos)))
        stages += [
            Stage(f"train/{kind}_{task}", partial(_train_baseline, settings, kind, task, demos))
            for task in settings.tasks
        ]
    return stages


def _evaluate(settings: Settings, column: str, robot: str, task: str, results: Results) -> dict:
    return evaluate_cell(settings, column, robot, task, _checkpoint(settings, column, task, results))


def _explain(settings: Settings, robot: str, task: str, results: Results) -> dict:
    successes = results[f"eval/a0/{robot}/{task}"]["successes"]
    return explain_failures(settings, robot, task, _checkpoint(settings, "a0", task, results), successes)


def _gif(settings: Settings, robot: str, task: str, results: Results) -> str:
    return write_gif(settings, _checkpoint(settings, "a0", task, results), robot, task)


def evaluation_stages(settings: Settings) -> list[Stage]:
    """``lerobot-eval`` of every cell; for the A0 column also each failure's reason and a GIF."""
    stages = []
    for column in settings.columns:
        for robot in settings.robots_of(column):
            for task in settings.tasks:
                stages.append(
                    Stage(f"eval/{column}/{robot}/{task}", partial(_evaluate, settings, column, robot, task))
                )
                if column == "a0":
                    stages.append(
                        Stage(f"failures/a0/{robot}/{task}", partial(_explain, settings, robot, task))
                    )
                    stages.append(Stage(f"gif/{robot}/{task}", partial(_gif, settings, robot, task)))
    return stages


def closed_loop_stages(settings: Settings) -> list[Stage]:
    """Every stage the settings ask for, in the order they run."""
    return [*data_and_a0_stages(settings), *baseline_stages(settings), *evaluation_stages(settings)]


def run(settings: Settings, results_path: Path | None = None, update_results: bool = False) -> dict:
    """Run (or resume) the closed loop; writes ``closed_loop.json`` / ``.md`` in the work dir and,
    with ``results_path``, there too (merged into it with ``update_results``)."""
    work = settings.work_dir
    work.mkdir(parents=True, exist_ok=True)
    state = StageState(work / "state.json", label="closed-loop")
    run_stages(closed_loop_stages(settings), state, "closed loop")
    results = results_json(settings, state, columns.a0_training_seconds(settings))
    write_results(results, work / "closed_loop.json", markdown_table(results, settings.tasks))
    if results_path is not None:
        if update_results and results_path.exists():
            results = merge_results(json.loads(results_path.read_text()), results)
        write_results(results, results_path, markdown_table(results, settings.tasks))
    return results
