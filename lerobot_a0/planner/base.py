"""The seam between A0's high level (2-D waypoints) and whatever turns them into actions.

`A0Policy.select_action` predicts waypoints and hands them to a `Planner`, which returns a chunk
of actions that the policy then plays out step by step. The default `WaypointOutputPlanner`
returns the flattened waypoints themselves (affordance-only use: point prediction, offline
evaluation, a downstream controller of your own). The simulator's action-execution planner
returns joint actions through the same interface. Planners are chosen by name from the config
(``A0Config.planner`` / ``planner_kwargs``) so a checkpoint says how it is meant to act.
"""

from __future__ import annotations

import importlib
from abc import ABC, abstractmethod
from collections.abc import Callable

import numpy as np
import torch

from lerobot_a0.data.contract import TASK

_PLANNERS: dict[str, type[Planner]] = {}
# Planners whose module needs heavy imports (MuJoCo, mink): imported on first use only.
_LAZY_PLANNERS = {
    "action_execution": "lerobot_a0.planner.execution",
    "mocap_gripper": "lerobot_a0.planner.mocap",
}


class Planner(ABC):
    """Turns predicted waypoints into an action chunk."""

    @abstractmethod
    def plan(self, waypoints: torch.Tensor, observation: dict[str, torch.Tensor]) -> torch.Tensor:
        """Map waypoints (B, T, 2), normalised (u, v) of the original image, and the observation
        batch they were predicted from, to actions (B, n_steps, action_dim)."""

    def reset(self) -> None:  # noqa: B027  (an optional hook: planners without state keep the no-op)
        """Forget per-episode state (called by `A0Policy.reset`)."""

    def action_dim(self, num_waypoints: int) -> int | None:
        """Size of one action this planner emits, if known without observations."""
        return None


def as_float64(value) -> np.ndarray:
    """A tensor or array-like as a float64 numpy array (what the planners compute in)."""
    if isinstance(value, torch.Tensor):
        return value.detach().cpu().to(torch.float64).numpy()
    return np.asarray(value, dtype=np.float64)


def stack_chunks(chunks: list[np.ndarray], like, hold_row: Callable | None = None) -> torch.Tensor:
    """Per-element action chunks (n_b, A) as one float32 batch (B, max n_b, A) on ``like``'s device
    (cpu for an array). A shorter chunk is padded with ``hold_row(chunk)`` (1, A), the action that
    keeps its end pose; by default its last row (absolute joint targets)."""
    length = max(len(chunk) for chunk in chunks)
    hold_row = hold_row or (lambda chunk: chunk[-1:])
    padded = [np.concatenate([c, np.repeat(hold_row(c), length - len(c), axis=0)]) for c in chunks]
    device = like.device if isinstance(like, torch.Tensor) else "cpu"
    return torch.as_tensor(np.stack(padded), dtype=torch.float32, device=device)


def batch_instructions(observation: dict, batch_size: int) -> list[str]:
    """One instruction per batch element from LeRobot's ``task`` (a string for all, or one each);
    "" where there is none."""
    tasks = observation.get(TASK)
    tasks = [tasks] * batch_size if isinstance(tasks, str) else list(tasks or [])
    return [*tasks, *[""] * (batch_size - len(tasks))][:batch_size]


def register_planner(name: str) -> Callable[[type[Planner]], type[Planner]]:
    def decorator(cls: type[Planner]) -> type[Planner]:
        if name in _PLANNERS and _PLANNERS[name] is not cls:
            raise ValueError(f"A planner named {name!r} is already registered ({_PLANNERS[name].__name__}).")
        _PLANNERS[name] = cls
        return cls

    return decorator


def available_planners() -> list[str]:
    return sorted(set(_PLANNERS) | set(_LAZY_PLANNERS))


def make_planner(name: str, **kwargs) -> Planner:
    if name not in _PLANNERS and name in _LAZY_PLANNERS:
        importlib.import_module(_LAZY_PLANNERS[name])
    if name not in _PLANNERS:
        raise ValueError(f"Unknown planner {name!r}; available: {available_planners()}.")
    return _PLANNERS[name](**kwargs)


@register_planner("waypoints")
class WaypointOutputPlanner(Planner):
    """Affordance-only output: one action per prediction, the waypoints flattened to (B, 1, 2T)."""

    def plan(self, waypoints: torch.Tensor, observation: dict[str, torch.Tensor]) -> torch.Tensor:
        return waypoints.flatten(1).unsqueeze(1)

    def action_dim(self, num_waypoints: int) -> int:
        return 2 * num_waypoints
