"""A benchmark's results file and its markdown table, shared by every benchmark.

A results file is a JSON object with one entry per column (a policy or a recipe, measured in
cells), ``settings`` (what the run used, ``columns`` among them), ``episodes_per_column`` and, once
merged, ``runs`` (the settings each column was measured with). `merge_columns` re-measures some
columns into an existing file without running the others again; `write_results` writes the JSON and
its ``.md`` table atomically."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

from lerobot_a0.files import write_atomically, write_json_atomically


def percent(rate: float | None) -> str:
    """A rate in [0, 1] as a whole percentage (``""`` where there is none)."""
    return "" if rate is None else f"{rate:.0%}"


def require_comparable(checks: Iterable[tuple[str, object, object, str]]) -> None:
    """Raise unless every ``(name, before, now, flag)`` has ``before == now``: a column measured
    with other episodes or seeds would not compare with the others in the same table."""
    for name, before, now, flag in checks:
        if before != now:
            raise ValueError(
                f"Cannot merge results with {now} {name} into a file with {before}: "
                f"run with {flag} {before} or write a new --results file."
            )


def merge_columns(
    previous: dict, new: dict, known_columns: Sequence[str], merged_keys: Sequence[str]
) -> dict:
    """``previous`` with ``new``'s columns in place of its own. ``merged_keys`` (per-cell or per-stage
    dictionaries such as training logs) are merged, ``new`` winning where both have an entry."""
    columns = new["settings"]["columns"]
    old_columns = [column for column in known_columns if column in previous]
    merged = {**previous, **{column: new[column] for column in columns}}
    merged["episodes_per_column"] = {**previous["episodes_per_column"], **new["episodes_per_column"]}
    for key in merged_keys:
        merged[key] = {**previous.get(key, {}), **new.get(key, {})}
    merged["runs"] = {
        **previous.get("runs", dict.fromkeys(old_columns, previous["settings"])),
        **dict.fromkeys(columns, new["settings"]),
    }
    merged["settings"] = new["settings"]
    return merged


def write_results(results: dict, path: Path, table: str) -> Path:
    """``results`` as ``path`` (JSON) and ``table`` beside it (``.md``), each written atomically."""
    path.parent.mkdir(parents=True, exist_ok=True)
    write_json_atomically(path, results)
    write_atomically(path.with_suffix(".md"), table)
    return path


LOSS_FRACTIONS = (0.0, 0.25, 0.5, 0.75, 1.0)


def loss_at(curve: Sequence[Sequence[float]], fraction: float) -> float:
    """The logged loss of ``curve`` ([step, loss] by step) nearest ``fraction`` of its last step."""
    target = fraction * curve[-1][0]
    return min(curve, key=lambda point: abs(point[0] - target))[1]


def loss_table(curves: dict[str, Sequence[Sequence[float]]]) -> str:
    """A markdown table of each training's loss at `LOSS_FRACTIONS` of its steps and the change over
    its last quarter: whether it had converged, at a glance ("" where nothing was logged)."""
    head = " | ".join(f"{fraction:.0%}" for fraction in LOSS_FRACTIONS)
    lines = [
        f"| training | logged to step | {head} | last quarter |",
        "|---|---|" + "---|" * (len(LOSS_FRACTIONS) + 1),
    ]
    for name, curve in curves.items():
        if not curve:
            continue
        losses = [loss_at(curve, fraction) for fraction in LOSS_FRACTIONS]
        change = losses[-1] / losses[-2] - 1.0 if losses[-2] else 0.0
        cells = " | ".join(f"{loss:.4g}" for loss in losses)
        lines.append(f"| {name} | {int(curve[-1][0])} | {cells} | {change:+.0%} |")
    return "\n".join(lines) + "\n"
