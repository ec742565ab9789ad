"""Heights of the post-contact waypoints: a discrete choice per waypoint, then a 3-D point.

A 2-D waypoint fixes a camera ray, not a point: the object may be pulled along the table, set
down on a plate or carried above it. The paper lets a VLM choose a height category per waypoint
("at target level", "above target") and samples the 3-D waypoint accordingly. Here the choice is
a `HeightChooser` (rule-based by default; a VLM or a learned head can implement the same
interface) and `resolve_heights` turns the choices into points on the waypoints' rays:

- ``at_contact_level``: the contact point keeps its height (pulling a drawer, sliding, pushing).
- ``at_target_level``: the object rests on the surface seen at the waypoint: the contact point
  sits as high above that surface as it sat above its own support (placing, wiping).
- ``above_target``: ``clearance`` higher than that, and at least ``clearance`` above the contact
  (carrying an object over the scene).
"""

from __future__ import annotations

import re
from abc import ABC, abstractmethod
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from .geometry import ray_at_height


class HeightLevel(StrEnum):
    AT_CONTACT_LEVEL = "at_contact_level"
    AT_TARGET_LEVEL = "at_target_level"
    ABOVE_TARGET = "above_target"


@dataclass(frozen=True)
class HeightQuery:
    """What a chooser may look at: the instruction, the interaction and the lifted geometry."""

    instruction: str
    interaction: str  # "grasp" or "press"
    contact: np.ndarray  # (3,) world contact point X_t
    support_height: float  # world z of the surface the contacted object stands on
    surface_points: np.ndarray  # (T - 1, 3) what the depth map shows at each post-contact waypoint


class HeightChooser(ABC):
    """Chooses a `HeightLevel` for each post-contact waypoint."""

    @abstractmethod
    def choose(self, query: HeightQuery) -> list[HeightLevel]:
        """One level per row of ``query.surface_points``."""


_PLANAR = re.compile(r"\b(open|close|pull|push|slide|drag|draw|tug|yank|press|shove)\w*", re.IGNORECASE)
_ON_SURFACE = re.compile(r"\b(wipe|wiping|clean|erase|scrub|rub|polish|marks|writing)\w*", re.IGNORECASE)


class RuleBasedHeightChooser(HeightChooser):
    """Keyword rules standing in for the paper's VLM prompt.

    Wiping-like instructions keep the tool on the surface (``at_target_level`` throughout);
    opening, pulling, pushing and pressing move at the contact's own level; everything else is
    pick-and-place: carried ``above_target`` and set down ``at_target_level`` at the last waypoint.
    """

    def choose(self, query: HeightQuery) -> list[HeightLevel]:
        count = len(query.surface_points)
        if count == 0:
            return []
        if _ON_SURFACE.search(query.instruction):
            return [HeightLevel.AT_TARGET_LEVEL] * count
        if query.interaction == "press" or _PLANAR.search(query.instruction):
            return [HeightLevel.AT_CONTACT_LEVEL] * count
        return [HeightLevel.ABOVE_TARGET] * (count - 1) + [HeightLevel.AT_TARGET_LEVEL]


class FixedHeightChooser(HeightChooser):
    """The same level for every waypoint (ablations, or a caller that already knows)."""

    def __init__(self, level: HeightLevel | str):
        self.level = HeightLevel(level)

    def choose(self, query: HeightQuery) -> list[HeightLevel]:
        return [self.level] * len(query.surface_points)


HEIGHT_CHOOSERS = {
    "rule": RuleBasedHeightChooser,
    **{lv.value: (lambda lv=lv: FixedHeightChooser(lv)) for lv in HeightLevel},
}


def make_height_chooser(spec: str | HeightChooser | None) -> HeightChooser:
    """``None`` / "rule" -> the rule-based default; a level name -> that level everywhere."""
    if spec is None:
        return RuleBasedHeightChooser()
    if isinstance(spec, HeightChooser):
        return spec
    if spec not in HEIGHT_CHOOSERS:
        raise ValueError(
            f"Unknown height chooser {spec!r}; choose one of {sorted(HEIGHT_CHOOSERS)} or pass a "
            "HeightChooser."
        )
    return HEIGHT_CHOOSERS[spec]()


def resolve_heights(
    levels: list[HeightLevel],
    ray_origin: np.ndarray,
    ray_directions: np.ndarray,
    query: HeightQuery,
    *,
    clearance: float = 0.08,
) -> np.ndarray:
    """3-D post-contact waypoints (T - 1, 3) of the contact point, one per level, on their rays.

    Where a ray cannot reach the chosen height (it points upward, or the height is behind the
    camera), the waypoint takes the surface point's horizontal position at that height instead.
    """
    if len(levels) != len(query.surface_points):
        raise ValueError(
            f"{len(levels)} height levels for {len(query.surface_points)} post-contact waypoints."
        )
    rise = float(query.contact[2] - query.support_height)  # the contact's height above its support
    points = []
    for level, direction, surface in zip(levels, ray_directions, query.surface_points, strict=True):
        level = HeightLevel(level)
        if level is HeightLevel.AT_CONTACT_LEVEL:
            z = float(query.contact[2])
        elif level is HeightLevel.AT_TARGET_LEVEL:
            z = float(surface[2]) + rise
        else:
            z = max(float(surface[2]) + rise, float(query.contact[2])) + clearance
        point = ray_at_height(ray_origin, direction, z)
        points.append(point if point is not None else np.array([surface[0], surface[1], z]))
    return np.array(points).reshape(-1, 3)
