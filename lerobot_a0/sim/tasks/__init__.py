"""The paper's four tabletop tasks."""

from __future__ import annotations

import numpy as np

from lerobot_a0.robots import RobotSpec
from lerobot_a0.sim.config import TASK_NAMES

from .base import LayoutError, TabletopTask, TaskOracle
from .open_drawer import OpenDrawer
from .place_object import PlaceObject
from .press_button import PressButton
from .wipe_board import WipeBoard

# The names live in the light `sim.config` (read without importing MuJoCo); each has its class here.
TASKS: dict[str, type[TabletopTask]] = dict(
    zip(TASK_NAMES, (PlaceObject, OpenDrawer, PressButton, WipeBoard), strict=True)
)

# About 1 draw in 700 of open_drawer leaves no room for its distractors (the others: none in 5000
# seeds), so 50 draws in a row never all fail in practice; a config that can never fit still ends.
MAX_SCENE_DRAWS = 50


def available_tasks() -> list[str]:
    return list(TASKS)


def resolve_tasks(names: list[str]) -> list[str]:
    """Task names from a command line: ``["all"]`` or known names (a ValueError names the others)."""
    tasks = available_tasks() if list(names) == ["all"] else list(names)
    unknown = [t for t in tasks if t not in TASKS]
    if unknown:
        raise ValueError(f"unknown task(s) {unknown}; choose from {available_tasks()} or 'all'.")
    return tasks


def make_task(name: str, rng: np.random.Generator, robot: RobotSpec, **options) -> TabletopTask:
    """A new randomised episode of task ``name`` drawn from ``rng`` (``options``: the task's keyword
    arguments, e.g. ``num_distractors``)."""
    if name not in TASKS:
        raise ValueError(f"Unknown a0_tabletop task {name!r}; choose one of {available_tasks()}.")
    # Redraw the whole scene from the same generator: deterministic per seed, and a seed whose first
    # draw fits keeps exactly that scene.
    for _ in range(MAX_SCENE_DRAWS):
        try:
            return TASKS[name](rng, robot, **options)
        except LayoutError as err:
            last = err
    raise LayoutError(
        f"No {name} scene fits: {MAX_SCENE_DRAWS} fresh draws all left too little room. Last: {last} "
        "Use fewer or smaller objects."
    ) from last


__all__ = [
    "MAX_SCENE_DRAWS",
    "TASKS",
    "LayoutError",
    "TabletopTask",
    "TaskOracle",
    "available_tasks",
    "make_task",
    "resolve_tasks",
]
