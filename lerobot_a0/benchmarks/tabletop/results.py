"""The closed loop's results: ``closed_loop.json`` from the finished stages, merged into an existing
results file where only some columns were re-measured, and its markdown table."""

from __future__ import annotations

from collections import Counter
from dataclasses import asdict
from pathlib import Path

import numpy as np

from lerobot_a0.benchmarks.report import merge_columns, percent, require_comparable
from lerobot_a0.benchmarks.stages import SECONDS, StageState
from lerobot_a0.benchmarks.tabletop.settings import COLUMNS, Settings


def results_json(settings: Settings, state: StageState, train_budget_s: float) -> dict:
    """The results of every finished stage: success rates per column, robot and task (a robot's
    row only once all its tasks are evaluated), grounding, failure reasons, training and timing."""
    results: dict[str, object] = {
        "episodes_per_cell": settings.episodes,
        "train_budget_s": round(train_budget_s, 1),
    }
    results["episodes_per_column"] = {}
    for column in settings.columns:
        cells = [state.results[k] for k in state.results if k.startswith(f"eval/{column}/")]
        if cells:
            results["episodes_per_column"][column] = sorted({len(c["successes"]) for c in cells})
        results[column] = {
            robot: {
                task: state.results[f"eval/{column}/{robot}/{task}"]["success_rate"]
                for task in settings.tasks
            }
            for robot in settings.robots_of(column)
            if all(state.done(f"eval/{column}/{robot}/{task}") for task in settings.tasks)
        }
    if state.done("grounding"):
        results["grounding"] = {task: row["hit_rate"] for task, row in state.results["grounding"].items()}
        results["grounding_detail"] = state.results["grounding"]
    results["failures"] = {
        f"{robot}/{task}": dict(Counter(_reason_kind(r) for r in state.results[key].values()))
        for key in state.results
        if key.startswith("failures/a0/")
        for robot, task in [key.split("/")[2:4]]
    }
    results["failures_per_episode"] = {
        key[len("failures/") :]: value for key, value in state.results.items() if key.startswith("failures/")
    }
    results["training"] = {k[len("train/") :]: v for k, v in state.results.items() if k.startswith("train/")}
    results["stage_seconds"] = state.results.get(SECONDS, {})
    results["settings"] = {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(settings).items()}
    return results


def merge_results(previous: dict, new: dict) -> dict:
    """``previous`` with ``new``'s columns in place of its own: re-measure some columns without
    running the others again. Per-stage times and training logs are merged (``new`` wins where both
    ran a stage); ``runs`` names the settings each column was measured with."""
    require_comparable(
        [
            ("episodes per cell", previous["episodes_per_cell"], new["episodes_per_cell"], "--episodes"),
            (
                "first evaluation seed",
                previous["settings"]["eval_seed"],
                new["settings"]["eval_seed"],
                "--eval-seed",
            ),
        ]
    )
    merged = merge_columns(
        previous, new, COLUMNS, ("training", "stage_seconds", "failures", "failures_per_episode")
    )
    if "a0" in new["settings"]["columns"]:  # grounding and the training budget are the A0 column's
        for key in ("train_budget_s", "grounding", "grounding_detail"):
            if key in new:
                merged[key] = new[key]
    return merged


def _reason_kind(reason: str) -> str:
    return reason.split(" (")[0].split(":")[0]


def markdown_table(results: dict, tasks: tuple[str, ...]) -> str:
    """Success rates per task (rows) and column and robot (columns), the grounding, and the
    reasons A0 episodes failed."""
    columns = [(c, r) for c in COLUMNS if c in results for r in results[c]]
    header = "| task | " + " | ".join(f"{c} ({r})" for c, r in columns) + " | first-frame grounding |"
    lines = [header, "|" + "---|" * (len(columns) + 2)]
    for task in tasks:
        cells = [percent(results[c][r][task]) for c, r in columns]
        grounding = results.get("grounding", {}).get(task)
        lines.append(f"| {task} | " + " | ".join(cells) + f" | {percent(grounding)} |")
    means = [f"**{percent(np.mean([results[c][r][t] for t in tasks]))}**" for c, r in columns]
    lines.append("| mean | " + " | ".join(means) + " | |")
    budget = (
        f"; A0's training time {results['train_budget_s'] / 60:.1f} min" if results["train_budget_s"] else ""
    )
    seeds = f"seeds {results['settings']['eval_seed']}+"
    lines.append(f"\n{results['episodes_per_cell']} episodes per cell ({seeds}){budget}.")
    other = {
        c: n for c, n in results.get("episodes_per_column", {}).items() if n != [results["episodes_per_cell"]]
    }
    for column, counts in other.items():
        lines.append(f"{column}: {'/'.join(map(str, counts))} episodes per cell.")
    if results.get("failures"):
        lines.append("\nWhy A0 episodes failed:\n")
        for cell, counts in results["failures"].items():
            if counts:
                lines.append(f"- {cell}: " + ", ".join(f"{n} {kind}" for kind, n in counts.items()))
    return "\n".join(lines) + "\n"
