"""Camera intrinsics (K, distortion) estimated from ChArUco views, for a camera without a factory
calibration: OpenCV's calibrateCamera on the detected corners (what the removed
``cv2.aruco.calibrateCameraCharuco`` did)."""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from .board import BoardDetection, CalibrationError

MIN_INTRINSICS_VIEWS = 3


def estimate_intrinsics(
    detections: Sequence[BoardDetection], image_size: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray, float]:
    """(K (3, 3), distortion (5,), RMS reprojection px) from board views at varied orientations;
    ``image_size`` is (width, height). A still board (the table mode) cannot give them.

    k3 stays 0 (``CALIB_FIX_K3``): with a few views of a board that covers the middle of the image
    it absorbs the noise and swings to tens (measured on the synthetic renders); narrow lenses need
    only k1, k2, p1, p2. The principal point is the weak part (see docs/real_robot.md): a dedicated
    intrinsics capture, the board filling the corners of the image, is better.
    """
    if len(detections) < MIN_INTRINSICS_VIEWS:
        raise CalibrationError(
            f"estimating intrinsics needs at least {MIN_INTRINSICS_VIEWS} views of the board, got "
            f"{len(detections)}"
        )
    rms, intrinsics, distortion, _, _ = cv2.calibrateCamera(
        [detection.object_points.astype(np.float32) for detection in detections],
        [detection.image_points.astype(np.float32) for detection in detections],
        tuple(image_size),
        None,
        None,
        flags=cv2.CALIB_FIX_K3,
    )
    return intrinsics, distortion.ravel(), float(rms)
