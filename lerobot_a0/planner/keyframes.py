"""The keyframes of an executed motion: how a grasp, a press or a push reaches its waypoints.

A grasp goes pre-grasp -> grasp -> close -> (lift, carry) -> post-contact waypoints -> release ->
retreat; a press goes pre-press -> touch -> press -> (push along the waypoints) -> retreat. Each
keyframe is a TCP pose with a gripper command, a speed and a pause (`MotionSettings`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .grasp import GraspCandidate
from .heights import HeightLevel
from .trajectory import Keyframe

# The SO-101 points its jaws straight down only up to ~9 cm above the table (docs/robots.md): its
# stand-offs, lift and clearance are shorter than the 7-joint arms'.
_ROBOT_MOTION = {
    "so101": {"approach_distance": 0.04, "retreat_distance": 0.04, "lift_height": 0.03, "clearance": 0.04}
}


@dataclass
class MotionSettings:
    """Speeds (m/s), distances (m) and pauses (s) of the executed motion."""

    approach_distance: float = 0.10  # pre-approach stand-off along the approach axis
    retreat_distance: float = 0.10
    lift_height: float = 0.06  # straight up after grasping, before carrying
    clearance: float = 0.08  # "above target": how far above the target surface
    press_depth: float = 0.012  # how far past the contact a press pushes
    surface_press: float = 0.004  # how far into the target surface an on-surface tool is held
    free_speed: float = 0.30
    approach_speed: float = 0.10
    carry_speed: float = 0.15
    settle_time: float = 0.3
    close_time: float = 0.8
    release_time: float = 0.5
    min_waypoint_spacing: float = 0.005  # padded (repeated) waypoints closer than this are merged
    transfer_distance: float = 0.03  # a tool set down farther than this from where it was is carried over
    press_radius: float = (
        0.015  # post-contact waypoints of a press within this of the contact: press in place
    )


def motion_settings_for(robot: str, motion: MotionSettings | dict | None) -> MotionSettings:
    """``motion`` as `MotionSettings`, a dict's missing fields (or all, for None) the robot's defaults."""
    defaults = _ROBOT_MOTION.get(robot, {})
    if isinstance(motion, dict):
        return MotionSettings(**{**defaults, **motion})
    return motion or MotionSettings(**defaults)


def merge_repeats(contact, path, levels, min_spacing: float):
    """``path`` (K, 3) and its ``levels`` without the points closer than ``min_spacing`` to the one kept
    before them (the contact first): padded waypoints repeat the last one."""
    kept_points, kept_levels, previous = [], [], contact
    for point, level in zip(path, levels, strict=True):
        if np.linalg.norm(point - previous) >= min_spacing:
            kept_points.append(point)
            kept_levels.append(level)
            previous = point
    return np.array(kept_points).reshape(-1, 3), kept_levels


def grasp_keyframes(
    grasp: GraspCandidate, contact, path, levels: list[HeightLevel], m: MotionSettings
) -> list[Keyframe]:
    """Keyframes that grasp at ``grasp`` and carry the contact point through ``path``."""
    rotation, approach = grasp.rotation, grasp.approach
    offset = grasp.position - contact  # the object moves rigidly with the TCP once held
    keys = [
        Keyframe("pre-grasp", grasp.position - approach * m.approach_distance, rotation, 0.0, m.free_speed),
        Keyframe("grasp", grasp.position, rotation, 0.0, m.approach_speed, dwell=m.settle_time),
        Keyframe("close", grasp.position, rotation, 1.0, m.approach_speed, dwell=m.close_time),
    ]
    keys += _lift_keyframes(grasp, contact, path, levels, m)
    for index, (point, level) in enumerate(zip(path, levels, strict=True), start=1):
        target = point + offset
        if level is HeightLevel.AT_TARGET_LEVEL and _holds_tool_on_surface(levels):
            target = target - np.array([0.0, 0.0, m.surface_press])
        keys.append(
            Keyframe(f"waypoint {index} ({level.value})", target, rotation, 1.0, m.carry_speed, waypoint=True)
        )
    last = keys[-1].position
    keys.append(Keyframe("release", last, rotation, 0.0, m.carry_speed, dwell=m.release_time))
    keys.append(Keyframe("retreat", last - approach * m.retreat_distance, rotation, 0.0, m.free_speed))
    return keys


def _lift_keyframes(grasp: GraspCandidate, contact, path, levels, m: MotionSettings) -> list[Keyframe]:
    """Between closing and the first waypoint: lift to carry above the target, or lift, carry over
    and lower a tool set down away from where it was; nothing for a tool held where it is."""
    up = np.array([0.0, 0.0, 1.0])
    rotation, offset = grasp.rotation, grasp.position - contact
    if levels and levels[0] is HeightLevel.ABOVE_TARGET:
        lift = grasp.position + up * max(m.lift_height, path[0][2] - contact[2])
        return [Keyframe("lift", lift, rotation, 1.0, m.carry_speed)]
    if (
        levels
        and levels[0] is HeightLevel.AT_TARGET_LEVEL
        and np.linalg.norm((path[0] - contact)[:2]) > m.transfer_distance
    ):
        # The tool starts elsewhere (e.g. an eraser beside the board): carry it over, then lower it.
        height = max(contact[2], path[0][2]) + m.lift_height
        carry = np.array([*(path[0] + offset)[:2], height + offset[2]])
        return [
            Keyframe("lift", grasp.position + up * (height - contact[2]), rotation, 1.0, m.carry_speed),
            Keyframe("carry", carry, rotation, 1.0, m.carry_speed),
        ]
    return []


def press_keyframes(
    contact, path, reference_rotation: np.ndarray, tip_extension: float, m: MotionSettings
) -> list[Keyframe]:
    """Keyframes that press the closed fingertips (``tip_extension`` past the TCP) onto ``contact``
    from straight above, then push along ``path`` unless it stays within the press itself."""
    rotation = top_down_rotation(reference_rotation)
    down = rotation[:, 2]
    touch = contact - down * tip_extension  # closed fingertips on the contact point
    keys = [
        Keyframe("pre-press", touch - down * m.approach_distance, rotation, 1.0, m.free_speed),
        Keyframe("touch", touch, rotation, 1.0, m.approach_speed),
        Keyframe(
            "press",
            touch + down * m.press_depth,
            rotation,
            1.0,
            m.approach_speed / 2,
            dwell=m.settle_time,
            waypoint=True,
        ),
    ]
    if len(path) and np.max(np.linalg.norm(path - contact, axis=1)) < m.press_radius:
        path = path[:0]  # the path is the press stroke itself, not a push
    for index, point in enumerate(path, start=1):  # a push: slide the closed fingers along the path
        keys.append(
            Keyframe(
                f"waypoint {index} (push)",
                point - down * tip_extension + down * m.press_depth,
                rotation,
                1.0,
                m.carry_speed,
                waypoint=True,
            )
        )
    keys.append(
        Keyframe("retreat", keys[-1].position - down * m.retreat_distance, rotation, 1.0, m.free_speed)
    )
    return keys


def top_down_rotation(reference: np.ndarray) -> np.ndarray:
    """TCP rotation pointing straight down with the closing axis as close as possible to ``reference``'s."""
    z = np.array([0.0, 0.0, -1.0])
    x = reference[:, 0] - z * (reference[:, 0] @ z)
    x = x / np.linalg.norm(x) if np.linalg.norm(x) > 1e-6 else np.array([1.0, 0.0, 0.0])
    return np.stack([x, np.cross(z, x), z], axis=1)


def _holds_tool_on_surface(levels) -> bool:
    """A tool held on the target surface throughout (wiping) is pressed slightly into it."""
    return all(level is HeightLevel.AT_TARGET_LEVEL for level in levels)
