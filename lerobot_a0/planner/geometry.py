"""Camera geometry of action execution: waypoint pixels, robust depth look-up, 2-D -> 3-D.

Conventions (the data contract's): waypoints are normalised (u, v) = (x / W, y / H) of the
image, and pixel (x, y) has its centre at (x, y), so pixel column ``round(x)`` holds the depth
of point x. Cameras follow the OpenCV convention (x right, y down, z along the optical axis);
depth is the metric distance along the optical axis (MuJoCo's depth buffer, a RealSense's
aligned depth). ``extrinsics`` are 4x4 camera-to-world.

The paper's lifting, X = D(x) K^-1 x~, is `lerobot_a0.camera.deproject` at a depth read robustly
off the depth map (`lift_pixels`); `pixel_rays` gives the same ray without a depth so that a
waypoint can be placed at a chosen height along it (see `heights`). Calibration arriving with an
observation is checked here (`as_intrinsics`, `as_extrinsics`) before any of it is used.
"""

from __future__ import annotations

import numpy as np

from lerobot_a0 import camera


class DepthLookupError(ValueError):
    """No valid depth around a waypoint's pixel."""


def as_intrinsics(intrinsics) -> np.ndarray:
    """(9,) row-major or (3, 3) -> (3, 3) float64, checked."""
    matrix = np.asarray(intrinsics, dtype=np.float64)
    if matrix.shape == (9,):
        matrix = matrix.reshape(3, 3)
    if matrix.shape != (3, 3):
        raise ValueError(
            f"camera intrinsics must be a 3x3 matrix or its 9 row-major values, got shape {matrix.shape}."
        )
    if not camera.is_pinhole(matrix):
        raise ValueError(
            f"camera intrinsics {matrix.tolist()} are not a pinhole matrix [[fx,0,cx],[0,fy,cy],[0,0,1]] "
            "with fx, fy > 0."
        )
    return matrix


def as_extrinsics(extrinsics) -> np.ndarray:
    """(16,) row-major or (4, 4) camera-to-world -> (4, 4) float64, checked."""
    matrix = np.asarray(extrinsics, dtype=np.float64)
    if matrix.shape == (16,):
        matrix = matrix.reshape(4, 4)
    if matrix.shape != (4, 4):
        raise ValueError(
            f"camera extrinsics must be a 4x4 matrix or its 16 row-major values, got shape {matrix.shape}."
        )
    if not camera.is_rigid(matrix):
        raise ValueError(
            f"camera extrinsics {matrix.tolist()} are not a rigid camera-to-world transform [[R, t], [0, 0, "
            "0, 1]]."
        )
    return matrix


MAX_DEPTH = 10.0  # m: farther readings are the far plane or sensor noise, not a surface to act on


def _valid(depth: np.ndarray) -> np.ndarray:
    return np.isfinite(depth) & (depth > 0) & (depth < MAX_DEPTH)


def _nearest_pixel(pixel, shape) -> tuple[int, int]:
    """(col, row) of the pixel centre nearest to sub-pixel ``pixel`` = (x, y), inside the image."""
    height, width = shape
    return min(max(int(round(pixel[0])), 0), width - 1), min(max(int(round(pixel[1])), 0), height - 1)


def _window(depth: np.ndarray, col: int, row: int, radius: int) -> np.ndarray:
    """The depth readings within ``radius`` pixels (a square) of (col, row), cut at the image edge."""
    return depth[max(row - radius, 0) : row + radius + 1, max(col - radius, 0) : col + radius + 1]


def depth_at(depth: np.ndarray, pixel, *, max_radius: int = 4, edge_jump: float = 0.01) -> float:
    """Depth (m) seen at sub-pixel ``pixel`` = (x, y), robust to holes.

    Bilinear between the four surrounding pixel centres when all are valid and lie on one surface
    (spread < ``edge_jump``); otherwise the nearest valid pixel; otherwise the median of the valid
    pixels in a window growing up to ``max_radius`` pixels. Raises `DepthLookupError` if none is
    valid (the waypoint is off the image or the sensor saw nothing there).
    """
    height, width = depth.shape
    x, y = float(pixel[0]), float(pixel[1])
    if not (-0.5 <= x < width - 0.5 + 1e-9 and -0.5 <= y < height - 0.5 + 1e-9):
        raise DepthLookupError(
            f"pixel ({x:.1f}, {y:.1f}) is outside the {width}x{height} depth image; waypoints must be "
            "normalised (u, v) in [0, 1] of the image the depth map is aligned with."
        )
    x0, y0 = int(np.floor(x)), int(np.floor(y))
    x0c, y0c = min(max(x0, 0), width - 1), min(max(y0, 0), height - 1)
    x1c, y1c = min(x0c + 1, width - 1), min(y0c + 1, height - 1)
    corners = depth[[y0c, y0c, y1c, y1c], [x0c, x1c, x0c, x1c]]
    if _valid(corners).all() and corners.max() - corners.min() < edge_jump:
        ax, ay = np.clip(x - x0c, 0.0, 1.0), np.clip(y - y0c, 0.0, 1.0)
        top = corners[0] * (1 - ax) + corners[1] * ax
        bottom = corners[2] * (1 - ax) + corners[3] * ax
        return float(top * (1 - ay) + bottom * ay)
    col, row = _nearest_pixel((x, y), depth.shape)
    if _valid(depth[row, col]):
        return float(depth[row, col])
    for radius in range(1, max_radius + 1):
        window = _window(depth, col, row, radius)
        valid = window[_valid(window)]
        if valid.size:
            return float(np.median(valid))
    raise DepthLookupError(
        f"no valid depth within {max_radius} px of pixel ({x:.1f}, {y:.1f}) (depth is zero, NaN, inf or "
        f"beyond {MAX_DEPTH:g} m there): the waypoint points at a hole in the depth map. Check that the "
        "depth image is aligned with the RGB image and in metres, or move the waypoint onto a visible "
        "surface."
    )


def nearer_surface_depth(
    depth: np.ndarray, pixel, own: float, *, radius_px: int, jump: float
) -> float | None:
    """The depth (m) of the nearest surface within ``radius_px`` of ``pixel`` where it is more than
    ``jump`` nearer than ``own`` (what the pixel itself sees, `depth_at`), else None.

    For a point in the air beside a surface, such as the centre between two fingertips that touch a
    button: its ray passes the button and reads the wall behind it, while the button, a few pixels
    away, is at about the point's own depth."""
    window = _window(depth, *_nearest_pixel(pixel, depth.shape), radius_px)
    valid = window[_valid(window)]
    nearest = float(valid.min()) if valid.size else own
    return nearest if own - nearest > jump else None


def lift_pixels(pixels: np.ndarray, depth: np.ndarray, intrinsics, extrinsics) -> np.ndarray:
    """World points (N, 3) seen at pixels (N, 2) of a depth map (robust look-up, see `depth_at`)."""
    pixels = np.atleast_2d(np.asarray(pixels, dtype=np.float64))
    depths = np.array([depth_at(depth, p) for p in pixels])
    return camera.deproject(pixels, depths, as_intrinsics(intrinsics), as_extrinsics(extrinsics))


def pixel_rays(pixels: np.ndarray, intrinsics, extrinsics) -> tuple[np.ndarray, np.ndarray]:
    """World rays through pixels: the camera centre (3,) and unit directions (N, 3)."""
    camera_to_world = as_extrinsics(extrinsics)
    in_camera = camera.deproject(pixels, np.ones(len(np.atleast_2d(pixels))), as_intrinsics(intrinsics))
    directions = in_camera @ camera_to_world[:3, :3].T
    return camera_to_world[:3, 3].copy(), directions / np.linalg.norm(directions, axis=1, keepdims=True)


def ray_at_height(origin: np.ndarray, direction: np.ndarray, z: float) -> np.ndarray | None:
    """The point of the ray (origin, direction) at world height z, or None if the ray never gets there."""
    if abs(direction[2]) < 1e-6:
        return None
    t = (z - origin[2]) / direction[2]
    return None if t <= 0 else origin + t * direction


def project(points_world: np.ndarray, intrinsics, extrinsics) -> np.ndarray:
    """World points (N, 3) -> pixel coordinates (N, 2) (the inverse of `lift_pixels`); points behind
    the camera are an error here, as they have no pixel to act on."""
    pixels, depth = camera.project(points_world, as_intrinsics(intrinsics), as_extrinsics(extrinsics))
    if (depth <= 0).any():
        raise ValueError("some points are behind the camera and have no pixel.")
    return pixels


def point_cloud(depth: np.ndarray, intrinsics, extrinsics, *, center=None, radius_px: int | None = None):
    """World points (N, 3) and their pixels (N, 2) of the valid depth pixels (optionally a window)."""
    height, width = depth.shape
    if center is None:
        rows, cols = np.mgrid[0:height, 0:width]
    else:
        cx, cy = int(round(center[0])), int(round(center[1]))
        rows, cols = np.mgrid[
            max(cy - radius_px, 0) : min(cy + radius_px + 1, height),
            max(cx - radius_px, 0) : min(cx + radius_px + 1, width),
        ]
    rows, cols = rows.ravel(), cols.ravel()
    values = depth[rows, cols]
    keep = _valid(values)
    pixels = np.stack([cols[keep], rows[keep]], axis=1).astype(np.float64)
    points = camera.deproject(pixels, values[keep], as_intrinsics(intrinsics), as_extrinsics(extrinsics))
    return points, pixels


def raised_pixels_near(
    depth: np.ndarray,
    intrinsics,
    extrinsics,
    pixel,
    *,
    radius_px: float,
    above: float,
    min_rise: float = 0.01,
) -> tuple[np.ndarray, np.ndarray]:
    """Pixels (N, 2) within ``radius_px`` of ``pixel`` whose surface stands at least ``min_rise``
    above world height ``above``, nearest first, and their world points (N, 3).

    A pixel or two past an object's silhouette, the depth ray hits what lies behind it: at a
    grazing view that is centimetres away on the table. These pixels are where the object itself
    is seen.
    """
    points, pixels = point_cloud(
        depth, intrinsics, extrinsics, center=pixel, radius_px=int(np.ceil(radius_px))
    )
    distance = np.linalg.norm(pixels - np.asarray(pixel, dtype=np.float64), axis=1)
    keep = (distance <= radius_px) & (points[:, 2] >= above + min_rise)
    order = np.argsort(distance[keep], kind="stable")
    return pixels[keep][order], points[keep][order]
