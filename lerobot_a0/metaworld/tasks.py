"""Meta-World's task names, groups and instructions, as LeRobot ships them.

Read from LeRobot's own ``lerobot/envs/metaworld_config.json`` (``TASK_DESCRIPTIONS``,
``DIFFICULTY_TO_TASKS``) without importing metaworld, so configs validate and fail clearly on a
machine without the ``metaworld`` extra.
"""

from __future__ import annotations

import json
from functools import cache
from importlib import resources

GROUPS = ("easy", "medium", "hard", "very_hard")
MT50 = "mt50"  # every group: the 50 tasks of Meta-World's MT50


@cache
def _lerobot_config() -> dict:
    return json.loads((resources.files("lerobot.envs") / "metaworld_config.json").read_text())


def task_groups() -> dict[str, list[str]]:
    """Difficulty group -> its tasks (easy 28, medium 11, hard 6, very_hard 5)."""
    groups = _lerobot_config()["DIFFICULTY_TO_TASKS"]
    return {group: list(groups[group]) for group in GROUPS}


def all_tasks() -> list[str]:
    return [task for tasks in task_groups().values() for task in tasks]


def group_of(task: str) -> str:
    for group, tasks in task_groups().items():
        if task in tasks:
            return group
    raise KeyError(f"{task!r} is not a Meta-World MT50 task.")


def instruction(task: str) -> str:
    """LeRobot's one-sentence description of ``task`` (what its env passes as the task string)."""
    return _lerobot_config()["TASK_DESCRIPTIONS"][task]


def resolve_tasks(spec: str) -> list[tuple[str, str]]:
    """``--env.task`` -> [(group, task)]: a task (``push-v3``, ``metaworld-push-v3``), a group
    (``easy``), ``mt50``, or a comma-separated list of those, in the order given."""
    groups = task_groups()
    known = set(all_tasks())
    resolved: list[tuple[str, str]] = []
    for item in (part.strip() for part in spec.split(",")):
        if not item:
            continue
        if item == MT50:
            resolved += [(group, task) for group in GROUPS for task in groups[group]]
        elif item in groups:
            resolved += [(item, task) for task in groups[item]]
        else:
            task = item.removeprefix("metaworld-")
            if task not in known:
                hint = " (Meta-World 3 names end in -v3)" if task.endswith("-v2") else ""
                raise ValueError(
                    f"Unknown Meta-World task {item!r}{hint}; give a task such as 'push-v3', a group "
                    f"{list(GROUPS)}, '{MT50}', or a comma-separated list of those (--env.task)."
                )
            resolved.append((group_of(task), task))
    if not resolved:
        raise ValueError("--env.task names no Meta-World task; give e.g. 'push-v3', 'easy' or 'mt50'.")
    return resolved


def tasks_by_group(spec: str) -> dict[str, list[str]]:
    """`resolve_tasks` by difficulty group, in order: lerobot-eval numbers each group's tasks 0, 1, ..."""
    groups: dict[str, list[str]] = {}
    for group, task in resolve_tasks(spec):
        groups.setdefault(group, []).append(task)
    return groups
