"""Pinhole camera maths in OpenCV conventions.

Camera frame: x right, y down, z forward (along the optical axis). ``camera_extrinsics`` is the
4x4 camera-to-world transform, ``camera_intrinsics`` the 3x3 K; pixel (u, v) = (column, row)
with integer values at pixel centres, so the image centre is ((W-1)/2, (H-1)/2). MuJoCo cameras
look along their -z with y up; `mujoco_camera_to_world` flips y and z to get OpenCV's frame.
"""

from __future__ import annotations

import numpy as np

# MuJoCo camera frame (x right, y up, -z forward) -> OpenCV camera frame (x right, y down, z forward).
_MUJOCO_TO_OPENCV = np.diag([1.0, -1.0, -1.0])


def intrinsics_from_fovy(fovy_degrees: float, height: int, width: int) -> np.ndarray:
    """K of a MuJoCo camera: square pixels, focal length from the vertical field of view."""
    focal = (height / 2) / np.tan(np.deg2rad(fovy_degrees) / 2)
    return np.array([[focal, 0.0, (width - 1) / 2], [0.0, focal, (height - 1) / 2], [0.0, 0.0, 1.0]])


def mujoco_camera_to_world(position: np.ndarray, xmat: np.ndarray) -> np.ndarray:
    """4x4 camera-to-world (OpenCV axes) from MuJoCo's ``cam_xpos`` and ``cam_xmat``."""
    transform = np.eye(4)
    transform[:3, :3] = np.asarray(xmat, dtype=float).reshape(3, 3) @ _MUJOCO_TO_OPENCV
    transform[:3, 3] = position
    return transform


def inside_image(pixels: np.ndarray, width: int, height: int) -> np.ndarray:
    """(N,) whether pixels (N, 2) lie on the image, edges included (the contract's (u, v) in [0, 1])."""
    pixels = np.asarray(pixels, dtype=float)
    return (pixels[:, 0] >= 0) & (pixels[:, 0] <= width) & (pixels[:, 1] >= 0) & (pixels[:, 1] <= height)


def project(points: np.ndarray, intrinsics: np.ndarray, camera_to_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World points (N, 3) -> pixels (N, 2) as (u, v) and their depth along the optical axis (N,)."""
    points = np.atleast_2d(np.asarray(points, dtype=float))
    world_to_camera = np.linalg.inv(camera_to_world)
    in_camera = points @ world_to_camera[:3, :3].T + world_to_camera[:3, 3]
    depth = in_camera[:, 2]
    pixels = in_camera @ np.asarray(intrinsics, dtype=float).T
    return pixels[:, :2] / pixels[:, 2:3], depth


def deproject(pixels: np.ndarray, depth: np.ndarray, intrinsics: np.ndarray, camera_to_world: np.ndarray) -> np.ndarray:
    """Pixels (N, 2) as (u, v) with depth along the optical axis (N,) -> world points (N, 3):
    X = D(x) K^-1 x~, then camera to world."""
    pixels = np.atleast_2d(np.asarray(pixels, dtype=float))
    homogeneous = np.concatenate([pixels, np.ones((len(pixels), 1))], axis=1)
    rays = homogeneous @ np.linalg.inv(intrinsics).T
    in_camera = rays * np.asarray(depth, dtype=float).reshape(-1, 1)
    return in_camera @ camera_to_world[:3, :3].T + camera_to_world[:3, 3]
