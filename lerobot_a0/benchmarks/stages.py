"""Resumable stages: a benchmark declares its stages as a list, `run_stages` runs them in order with
one progress bar, and `StageState` keeps each finished stage's result in ``state.json`` so that a
rerun skips what is done."""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lerobot_a0.files import write_json_atomically

logger = logging.getLogger(__name__)

SECONDS = "_seconds"  # state.json's entry with each stage's duration


class StageState:
    """``state.json``: the result of every finished stage, written atomically after each one.
    ``label`` prefixes the log lines (``[label] stage ...``)."""

    def __init__(self, path: Path, label: str = "stages"):
        self.path = Path(path)
        self.label = label
        self.results: dict[str, Any] = self._on_disk()

    def _on_disk(self) -> dict[str, Any]:
        return json.loads(self.path.read_text()) if self.path.exists() else {}

    def done(self, name: str) -> bool:
        return name in self.results

    def run(self, name: str, function: Callable, *args, **kwargs):
        """``function(*args, **kwargs)`` once: its result is stored under ``name``, and a later call
        (in this process or the next) returns the stored result instead of running it again."""
        self.results = {**self._on_disk(), **self.results}  # another process may have finished stages
        if name in self.results:
            logger.info("[%s] %s: done before, skipped", self.label, name)
            return self.results[name]
        logger.info("[%s] %s ...", self.label, name)
        start = time.perf_counter()
        result = function(*args, **kwargs)
        # Merge with what is on disk: another process may work on other stages of the same benchmark
        # (e.g. the baselines beside the A0 evaluations).
        on_disk = self._on_disk()
        seconds = {**on_disk.get(SECONDS, {}), **self.results.get(SECONDS, {})}
        self.results = {**on_disk, **self.results, name: result}
        self.results[SECONDS] = {**seconds, name: round(time.perf_counter() - start, 1)}
        write_json_atomically(self.path, self.results)
        return result

    def seconds(self, name: str) -> float:
        return float(self.results.get(SECONDS, {}).get(name, 0.0))


@dataclass(frozen=True)
class Stage:
    """One resumable step of a benchmark: ``compute(results)`` returns what is stored under ``name``;
    ``results`` holds the results of the stages before it (e.g. a training stage's checkpoint)."""

    name: str
    compute: Callable[[Mapping[str, Any]], Any]


def run_stages(stages: Sequence[Stage], state: StageState, description: str) -> dict[str, Any]:
    """Every stage in order, through ``state`` (finished ones are skipped), with one progress bar
    sized by the list; returns each stage's result by name."""
    from tqdm.auto import tqdm

    names = [stage.name for stage in stages]
    repeated = sorted({name for name in names if names.count(name) > 1})
    if repeated:
        raise ValueError(f"Stage names must be unique; repeated: {repeated}.")
    results: dict[str, Any] = {}
    with tqdm(total=len(stages), desc=description, unit="stage") as bar:
        for stage in stages:
            bar.set_postfix_str(stage.name)
            results[stage.name] = state.run(stage.name, stage.compute, results)
            bar.update(1)
    return results
