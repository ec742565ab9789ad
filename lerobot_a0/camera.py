"""Pinhole camera maths, in OpenCV conventions, for the simulator, the planner and the converters.

Camera frame: x right, y down, z forward along the optical axis; depth is the distance along that
axis. ``intrinsics`` is the 3x3 K, ``camera_to_world`` the 4x4 rigid camera-to-world transform.
Pixel coordinates (x, y) = (column, row) put pixel centres at integer values, so the image centre
is ((W - 1) / 2, (H - 1) / 2) and pixel ``round(x)`` holds point x; the data contract's waypoints
are the normalised (u, v) = (x / W, y / H). MuJoCo cameras, like OpenGL's, look along their -z
with y up; `opengl_to_opencv` flips y and z.

Projection takes one camera, or one per point (a moving camera: (N, 3, 3) K, (N, 4, 4) poses).
"""

from __future__ import annotations

import numpy as np

# OpenGL / MuJoCo camera axes (x right, y up, looking along -z) -> OpenCV (x right, y down, along +z).
OPENGL_TO_OPENCV = np.diag([1.0, -1.0, -1.0])


# ------------------------------------------------------------------------------------ calibration
def pinhole_intrinsics(fx: float, fy: float, cx: float, cy: float) -> np.ndarray:
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])


def intrinsics_from_fovy(fovy_degrees: float, height: int, width: int) -> np.ndarray:
    """K of a MuJoCo camera: square pixels, focal length from the vertical field of view."""
    focal = (height / 2) / np.tan(np.deg2rad(fovy_degrees) / 2)
    return pinhole_intrinsics(focal, focal, (width - 1) / 2, (height - 1) / 2)


def scale_intrinsics(intrinsics: np.ndarray, from_hw: tuple[int, int], to_hw: tuple[int, int]) -> np.ndarray:
    """Intrinsics of the same camera at another resolution (pixel centres: x_new + 0.5 = s (x + 0.5))."""
    sx, sy = to_hw[1] / from_hw[1], to_hw[0] / from_hw[0]
    scaled = intrinsics.astype(np.float64).copy()
    scaled[0, 0], scaled[1, 1] = intrinsics[0, 0] * sx, intrinsics[1, 1] * sy
    scaled[0, 2], scaled[1, 2] = (intrinsics[0, 2] + 0.5) * sx - 0.5, (intrinsics[1, 2] + 0.5) * sy - 0.5
    return scaled


def is_pinhole(intrinsics: np.ndarray) -> bool:
    """Whether K (..., 3, 3) is finite, has fx, fy > 0 and the last row [0, 0, 1]."""
    intrinsics = np.asarray(intrinsics, dtype=np.float64)
    return bool(
        np.isfinite(intrinsics).all()
        and (intrinsics[..., 0, 0] > 0).all()
        and (intrinsics[..., 1, 1] > 0).all()
        and np.allclose(intrinsics[..., 2, :], [0, 0, 1])
    )


def is_rigid(transform: np.ndarray) -> bool:
    """Whether transforms (..., 4, 4) are finite [[R, t], [0, 0, 0, 1]] with R orthonormal (to 1e-4)."""
    transform = np.asarray(transform, dtype=np.float64)
    rotation = transform[..., :3, :3]
    return bool(
        np.isfinite(transform).all()
        and np.allclose(transform[..., 3, :], [0, 0, 0, 1])
        and np.allclose(rotation @ np.swapaxes(rotation, -1, -2), np.eye(3), atol=1e-4)
    )


def opengl_to_opencv(camera_to_world: np.ndarray) -> np.ndarray:
    """Camera-to-world transforms (..., 4, 4) of OpenGL-axes cameras -> the same cameras in OpenCV axes."""
    converted = np.array(camera_to_world, dtype=np.float64)
    converted[..., :3, :3] = converted[..., :3, :3] @ OPENGL_TO_OPENCV
    return converted


def look_at_xyaxes(position, target) -> np.ndarray:
    """MuJoCo ``xyaxes`` (6,) of a camera at ``position`` looking at ``target``, world z up."""
    forward = np.asarray(target, dtype=float) - np.asarray(position, dtype=float)
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    return np.concatenate([right, up])


def mujoco_camera_to_world(position: np.ndarray, xmat: np.ndarray) -> np.ndarray:
    """4x4 camera-to-world (OpenCV axes) from MuJoCo's ``cam_xpos`` and ``cam_xmat``."""
    transform = np.eye(4)
    transform[:3, :3] = np.asarray(xmat, dtype=float).reshape(3, 3)
    transform[:3, 3] = position
    return opengl_to_opencv(transform)


def mujoco_camera_calibration(
    model, data, camera: str | int, width: int, height: int
) -> tuple[np.ndarray, np.ndarray]:
    """(K (3, 3), camera-to-world (4, 4)) of a MuJoCo camera (name or id) rendered at width x height,
    from a `mujoco.MjModel` and its `MjData` after `mj_forward`."""
    camera_id = model.camera(camera).id
    intrinsics = intrinsics_from_fovy(float(model.cam_fovy[camera_id]), height, width)
    return intrinsics, mujoco_camera_to_world(data.cam_xpos[camera_id], data.cam_xmat[camera_id])


# ------------------------------------------------------------------------------------- projection
def transform_points(transform: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Points (N, 3) through one rigid transform (4, 4) or one per point (N, 4, 4)."""
    points = np.asarray(points, dtype=np.float64)
    transform = np.asarray(transform, dtype=np.float64)
    if transform.ndim == 3:
        return np.einsum("nij,nj->ni", transform[:, :3, :3], points) + transform[:, :3, 3]
    return points @ transform[:3, :3].T + transform[:3, 3]


def project(
    points: np.ndarray, intrinsics: np.ndarray, camera_to_world: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World points (N, 3) -> pixels (N, 2) as (x, y) and their depth along the optical axis (N,).

    Points on or behind the camera plane (depth <= 0) get meaningless pixels (inf or NaN at depth 0),
    without a warning: callers decide from the depth what to do with them.
    """
    points = np.atleast_2d(np.asarray(points, dtype=np.float64))
    intrinsics = np.asarray(intrinsics, dtype=np.float64)
    in_camera = transform_points(np.linalg.inv(camera_to_world), points)
    if intrinsics.ndim == 3:
        homogeneous = np.einsum("nij,nj->ni", intrinsics, in_camera)
    else:
        homogeneous = in_camera @ intrinsics.T
    with np.errstate(divide="ignore", invalid="ignore"):
        return homogeneous[:, :2] / homogeneous[:, 2:3], in_camera[:, 2]


def project_distorted(
    points: np.ndarray, intrinsics: np.ndarray, distortion: np.ndarray, camera_to_world: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """`project` through OpenCV's lens model (``distortion`` = k1, k2, p1, p2[, k3, ...], as a
    calibration file holds them): the pixels a real, uncorrected frame shows the points at."""
    distortion = np.asarray(distortion, dtype=np.float64).ravel()
    pixels, depth = project(points, intrinsics, camera_to_world)
    if not distortion.any():
        return pixels, depth
    import cv2

    in_camera = transform_points(np.linalg.inv(camera_to_world), np.atleast_2d(points))
    ahead = depth > 0  # OpenCV's model folds points behind the camera back onto the image
    if ahead.any():
        distorted, _ = cv2.projectPoints(
            in_camera[ahead], np.zeros(3), np.zeros(3), np.asarray(intrinsics, np.float64), distortion
        )
        pixels[ahead] = distorted.reshape(-1, 2)
    return pixels, depth


def deproject(
    pixels: np.ndarray, depth: np.ndarray, intrinsics: np.ndarray, camera_to_world: np.ndarray | None = None
) -> np.ndarray:
    """Pixels (N, 2) with their depth along the optical axis (N,) -> points (N, 3): the paper's
    X = D(x) K^-1 x~, in the world frame, or in the camera frame without ``camera_to_world``."""
    pixels = np.atleast_2d(np.asarray(pixels, dtype=np.float64))
    homogeneous = np.concatenate([pixels, np.ones((len(pixels), 1))], axis=1)
    rays = homogeneous @ np.linalg.inv(intrinsics).T
    in_camera = rays * np.asarray(depth, dtype=np.float64).reshape(-1, 1)
    return in_camera if camera_to_world is None else transform_points(camera_to_world, in_camera)


# ---------------------------------------------------------------------------- normalised (u, v)
def uv_to_pixels(uv: np.ndarray, width: int, height: int) -> np.ndarray:
    """Normalised (u, v) -> pixel coordinates (x, y) = (u W, v H), float64."""
    return np.asarray(uv, dtype=np.float64) * np.array([width, height], dtype=np.float64)


def pixels_to_uv(
    pixels: np.ndarray, width: int, height: int, *, clip: bool = False, dtype=np.float64
) -> np.ndarray:
    """Pixel coordinates (x, y) -> normalised (u, v) = (x / W, y / H), computed in float64 and
    returned as ``dtype`` (waypoint labels are stored as float32). ``clip``: a point off the image
    lands on its border ([0, 1]), as the simulator's labels keep a point that left the frame."""
    uv = np.asarray(pixels, dtype=np.float64) / np.array([width, height], dtype=np.float64)
    return (np.clip(uv, 0.0, 1.0) if clip else uv).astype(dtype, copy=False)


def inside_image(pixels: np.ndarray, width: int, height: int) -> np.ndarray:
    """(N,) whether pixels (N, 2) lie on the image, edges included (the contract's (u, v) in [0, 1])."""
    pixels = np.asarray(pixels, dtype=float)
    return (pixels[:, 0] >= 0) & (pixels[:, 0] <= width) & (pixels[:, 1] >= 0) & (pixels[:, 1] <= height)
