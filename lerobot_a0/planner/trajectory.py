"""SE(3) keyframes of a manipulation and their time-sampled interpolation.

A plan is a list of `Keyframe`s (TCP pose + gripper command + how to get there). `sample_path`
interpolates between consecutive keyframes with a smooth (minimum-jerk) time profile, positions
in a straight line and orientations along the shortest rotation, at the control period; each
segment lasts as long as its distance at the keyframe's speed (and its rotation at the angular
speed) requires, and a keyframe may add a dwell (e.g. while the jaws close).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation, Slerp


@dataclass(frozen=True)
class Keyframe:
    """Reach ``position`` / ``rotation`` (3x3 world TCP frame) with the gripper at ``gripper``.

    ``speed`` (m/s) sets how fast the segment into this keyframe moves, ``dwell`` (s) how long
    the pose is held afterwards; ``waypoint`` marks the keyframes where the object reaches one of
    the post-contact waypoints. ``gripper`` is a command in [0, 1] (0 open, 1 closed), applied
    from the start of the segment.
    """

    name: str
    position: np.ndarray
    rotation: np.ndarray
    gripper: float
    speed: float = 0.2
    dwell: float = 0.0
    waypoint: bool = False  # reaching this keyframe realises a post-contact waypoint (or the press)


@dataclass
class SampledPath:
    positions: np.ndarray  # (N, 3)
    rotations: np.ndarray  # (N, 3, 3)
    gripper: np.ndarray  # (N,)
    keyframe_index: np.ndarray  # (N,) index of the keyframe each sample heads to


def minimum_jerk(s: np.ndarray) -> np.ndarray:
    """0 -> 1 with zero velocity and acceleration at both ends."""
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def rotation_angle(start: np.ndarray, end: np.ndarray) -> float:
    """Angle (rad) of the rotation that turns the 3x3 frame ``start`` into ``end``."""
    return float(Rotation.from_matrix(start.T @ end).magnitude())


def interpolate_poses(
    start_position: np.ndarray,
    start_rotation: np.ndarray,
    end_position: np.ndarray,
    end_rotation: np.ndarray,
    phase: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Poses at ``phase`` (N,) in [0, 1] from start to end: positions (N, 3) on the straight line and
    rotations (N, 3, 3) along the shortest rotation (slerp)."""
    slerp = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([start_rotation, end_rotation])))
    positions = start_position + phase[:, None] * (end_position - start_position)
    return positions, slerp(phase).as_matrix()


def sample_path(
    start_position: np.ndarray,
    start_rotation: np.ndarray,
    keyframes: list[Keyframe],
    dt: float,
    *,
    angular_speed: float = 1.2,
    min_duration: float = 0.1,
) -> SampledPath:
    """Samples every ``dt`` seconds from the start pose through all keyframes (the start pose itself
    excluded)."""
    if dt <= 0:
        raise ValueError(f"the control period dt must be positive, got {dt}.")
    positions, rotations, gripper, owner = [], [], [], []
    position, rotation = np.asarray(start_position, float), np.asarray(start_rotation, float)
    for index, key in enumerate(keyframes):
        target_position, target_rotation = np.asarray(key.position, float), np.asarray(key.rotation, float)
        angle = rotation_angle(rotation, target_rotation)
        distance = float(np.linalg.norm(target_position - position))
        duration = max(distance / key.speed, angle / angular_speed, min_duration)
        steps = max(int(np.ceil(duration / dt)), 1)
        phase = minimum_jerk(np.arange(1, steps + 1) / steps)
        segment_positions, segment_rotations = interpolate_poses(
            position, rotation, target_position, target_rotation, phase
        )
        positions.append(segment_positions)
        rotations.append(segment_rotations)
        hold = int(round(key.dwell / dt))
        if hold:
            positions.append(np.repeat(target_position[None], hold, axis=0))
            rotations.append(np.repeat(target_rotation[None], hold, axis=0))
        gripper.append(np.full(steps + hold, key.gripper, dtype=np.float64))
        owner.append(np.full(steps + hold, index))
        position, rotation = target_position, target_rotation
    return SampledPath(
        positions=np.concatenate(positions),
        rotations=np.concatenate(rotations),
        gripper=np.concatenate(gripper),
        keyframe_index=np.concatenate(owner),
    )
