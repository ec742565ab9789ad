"""Waypoint labels from 2-D tracks: the paper's T points at a stride, padded with the last point."""

from __future__ import annotations

import numpy as np

from ..camera import pixels_to_uv
from .contract import DEFAULT_NUM_WAYPOINTS


def waypoints_from_track(
    track_xy: np.ndarray,
    start: int,
    width: int,
    height: int,
    *,
    num_waypoints: int = DEFAULT_NUM_WAYPOINTS,
    stride: int = 4,
) -> np.ndarray:
    """Waypoints of the frame ``start`` from a per-frame 2-D track of the manipulated object.

    Takes points ``start, start + stride, ...`` of ``track_xy`` (N, 2, pixels of the original
    image), pads with the track's last point once the track ends, and normalises by (W, H).
    Returns float32 (num_waypoints, 2).
    """
    track = np.asarray(track_xy, dtype=np.float64)
    if track.ndim != 2 or track.shape[1] != 2:
        raise ValueError(f"A 2-D track must have shape (N, 2), got {track.shape}.")
    if not 0 <= start < len(track):
        raise ValueError(f"start={start} is outside the track of {len(track)} points.")
    if stride < 1:
        raise ValueError(f"stride must be >= 1, got {stride}.")
    indices = np.minimum(start + stride * np.arange(num_waypoints), len(track) - 1)
    return pixels_to_uv(track[indices], width, height, dtype=np.float32)


def track_waypoint_labels(
    track_xy: np.ndarray,
    width: int,
    height: int,
    *,
    num_waypoints: int = DEFAULT_NUM_WAYPOINTS,
    stride: int = 4,
) -> tuple[np.ndarray, np.ndarray]:
    """Labels for every frame of a tracked episode: waypoints (N, T, 2) and masks (N, T), all ones."""
    track = np.asarray(track_xy)
    waypoints = np.stack(
        [
            waypoints_from_track(track, start, width, height, num_waypoints=num_waypoints, stride=stride)
            for start in range(len(track))
        ]
    )
    return waypoints, np.ones(waypoints.shape[:2], dtype=np.float32)


def single_point_label(
    point_xy: np.ndarray, width: int, height: int, num_waypoints: int = DEFAULT_NUM_WAYPOINTS
):
    """A contact-point-only label (PixMo-One-Point pretraining): mask [1, 0, ..., 0]."""
    waypoints = np.repeat(
        pixels_to_uv(np.asarray(point_xy)[None], width, height, dtype=np.float32), num_waypoints, axis=0
    )
    mask = np.zeros(num_waypoints, dtype=np.float32)
    mask[0] = 1.0
    return waypoints, mask
