"""Camera-to-base solvers: eye-to-hand with the board on the gripper, and the board on the table.

Conventions: ``a_to_b`` is the 4x4 rigid transform taking points from frame a to frame b (the pose
of a in b); lengths in metres. The camera is fixed (eye-to-hand) and the robot base is the world.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from .board import BoardDetection, CalibrationError, reprojection_errors, solve_pose

MIN_GRIPPER_POSES = 3  # the fewest poses (two independent rotations between them) hand-eye solves from
# The gripper's rotations relative to its first pose must spread this much (RMS, degrees) along
# their main axis and along a second axis: rotations about a single axis leave the translation
# along it unobservable, and pure translations leave the rotation so.
MIN_ROTATION_SPREAD_DEG = (10.0, 3.0)


@dataclass
class HandEyeResult:
    camera_to_base: np.ndarray  # (4, 4)
    board_to_gripper: np.ndarray  # (4, 4), the board's mount on the gripper, solved alongside
    translation_residuals_mm: np.ndarray  # (N,) per pose, see `hand_eye_residuals`
    rotation_residuals_deg: np.ndarray  # (N,)


def solve_eye_to_hand(
    board_to_camera: Sequence[np.ndarray], gripper_to_base: Sequence[np.ndarray]
) -> HandEyeResult:
    """Camera-to-base from N >= 3 views of a board held rigidly by the gripper.

    For every pose i, base <- camera <- board and base <- gripper <- board are the same chain:
    ``camera_to_base @ board_to_camera[i] = gripper_to_base[i] @ board_to_gripper``, i.e.
    ``board_to_camera[i] @ gripper_to_board = base_to_camera @ gripper_to_base[i]``. That is OpenCV's
    robot-world/hand-eye equation ^cT_w ^wT_b = ^cT_g ^gT_b (`cv2.calibrateRobotWorldHandEye`)
    with its frames renamed for eye-to-hand: its "world" is our board, its "base" our gripper and
    its "gripper" our robot base. So it takes the board poses as world2cam and the gripper poses
    exactly as the robot reports them (gripper-to-base) as base2gripper, and returns our
    base-to-camera as gripper2cam and gripper-to-board as base2world. Solving both unknowns at once
    avoids `cv2.calibrateHandEye`'s eye-to-hand trick of inverting every gripper pose.
    """
    if len(board_to_camera) != len(gripper_to_base):
        raise ValueError(f"{len(board_to_camera)} board poses but {len(gripper_to_base)} gripper poses")
    if len(board_to_camera) < MIN_GRIPPER_POSES:
        raise CalibrationError(
            f"hand-eye calibration needs at least {MIN_GRIPPER_POSES} usable gripper poses, got "
            f"{len(board_to_camera)}: record more poses, rotating the gripper about different axes"
        )
    check_rotation_spread(gripper_to_base)
    base_to_gripper_cv = [np.asarray(pose, dtype=np.float64) for pose in gripper_to_base]
    r_base2world, t_base2world, r_gripper2cam, t_gripper2cam = cv2.calibrateRobotWorldHandEye(
        [pose[:3, :3] for pose in board_to_camera],
        [pose[:3, 3] for pose in board_to_camera],
        [pose[:3, :3] for pose in base_to_gripper_cv],
        [pose[:3, 3] for pose in base_to_gripper_cv],
        method=cv2.CALIB_ROBOT_WORLD_HAND_EYE_SHAH,
    )
    camera_to_base = _orthonormalized(np.linalg.inv(_rigid(r_gripper2cam, t_gripper2cam)))
    board_to_gripper = _orthonormalized(np.linalg.inv(_rigid(r_base2world, t_base2world)))
    millimetres, degrees = hand_eye_residuals(
        camera_to_base, board_to_gripper, board_to_camera, gripper_to_base
    )
    return HandEyeResult(camera_to_base, board_to_gripper, millimetres, degrees)


def check_rotation_spread(gripper_to_base: Sequence[np.ndarray]) -> None:
    """Raise unless the gripper rotated enough, about at least two axes, between the poses."""
    first = gripper_to_base[0][:3, :3]
    relative = np.stack([cv2.Rodrigues(first.T @ pose[:3, :3])[0].ravel() for pose in gripper_to_base[1:]])
    spread = np.rad2deg(np.linalg.svd(relative, compute_uv=False) / np.sqrt(len(relative)))
    spread = np.pad(spread, (0, 2))[:2]
    main_minimum, second_minimum = MIN_ROTATION_SPREAD_DEG
    if spread[0] < main_minimum or spread[1] < second_minimum:
        raise CalibrationError(
            "the gripper poses rotate too little for hand-eye calibration (RMS "
            f"{spread[0]:.1f} deg about their main axis, {spread[1]:.1f} deg about a second; need "
            f"{main_minimum:g} and {second_minimum:g}): tilt the gripper about different axes between "
            "poses, 20 - 40 deg, not only move it"
        )


def hand_eye_residuals(
    camera_to_base: np.ndarray,
    board_to_gripper: np.ndarray,
    board_to_camera: Sequence[np.ndarray],
    gripper_to_base: Sequence[np.ndarray],
) -> tuple[np.ndarray, np.ndarray]:
    """Per pose, how far the board pose through the camera (``camera_to_base @ board_to_camera[i]``)
    is from the board pose through the robot (``gripper_to_base[i] @ board_to_gripper``): the
    AX = ZB residual, as (N,) translation mm (at the board origin) and (N,) rotation degrees."""
    millimetres, degrees = [], []
    for seen, held in zip(board_to_camera, gripper_to_base, strict=True):
        error = np.linalg.inv(held @ board_to_gripper) @ camera_to_base @ seen
        millimetres.append(1000 * np.linalg.norm(error[:3, 3]))
        degrees.append(rotation_angle_deg(error[:3, :3]))
    return np.array(millimetres), np.array(degrees)


@dataclass
class TableBoardResult:
    camera_to_base: np.ndarray  # (4, 4)
    reprojection_px: np.ndarray  # (N,) every corner of every image through the solved pose


def solve_table_board(
    detections: Sequence[BoardDetection],
    board_to_base: np.ndarray,
    intrinsics: np.ndarray,
    distortion: np.ndarray,
) -> TableBoardResult:
    """Camera-to-base from one or more views of a board lying still at a measured ``board_to_base``.

    All views' corners go into one PnP (the least-squares average of the detections, the camera
    and board having stayed put); camera_to_base = board_to_base @ inverse(board_to_camera).
    """
    if not detections:
        raise CalibrationError("no board detection to calibrate from")
    object_points = np.concatenate([detection.object_points for detection in detections])
    image_points = np.concatenate([detection.image_points for detection in detections])
    board_to_camera = solve_pose(object_points, image_points, intrinsics, distortion)
    errors = reprojection_errors(object_points, image_points, board_to_camera, intrinsics, distortion)
    camera_to_base = _orthonormalized(board_to_base @ np.linalg.inv(board_to_camera))
    return TableBoardResult(camera_to_base, errors)


def rotation_angle_deg(rotation: np.ndarray) -> float:
    cosine = (np.trace(rotation) - 1) / 2
    return float(np.rad2deg(np.arccos(np.clip(cosine, -1.0, 1.0))))


def _rigid(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    transform = np.eye(4)
    transform[:3, :3] = rotation
    transform[:3, 3] = np.asarray(translation).ravel()
    return transform


def _orthonormalized(transform: np.ndarray) -> np.ndarray:
    """The nearest rigid transform (rotation re-orthonormalised by SVD), against float drift."""
    u, _, vt = np.linalg.svd(transform[:3, :3])
    fixed = transform.copy()
    fixed[:3, :3] = u @ np.diag([1.0, 1.0, np.linalg.det(u @ vt)]) @ vt
    return fixed
