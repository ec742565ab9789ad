"""The ChArUco board: its spec, its printable image, its detection in a camera image and its pose.

Board frame (OpenCV's): the origin is the board's outer corner at the top-left of the generated
image, x runs along the ``squares_x`` squares (to the right of the image), y along the
``squares_y`` squares (down the image) and z = x cross y points into the board, away from the
printed side. Lengths are in metres.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import cv2
import numpy as np

# Fewest ChArUco corners a view needs for its board pose: solvePnP needs 4, a few more keep one
# mis-detected corner from deciding the pose.
MIN_CORNERS = 6
METRES_PER_INCH = 0.0254


class CalibrationError(ValueError):
    """A calibration input is unusable or the result fails its quality thresholds."""


@dataclass(frozen=True)
class BoardSpec:
    squares_x: int
    squares_y: int
    square_length: float  # m, side of one chessboard square
    marker_length: float  # m, side of one ArUco marker (inside a white square)
    dictionary: str = "DICT_5X5_100"  # a cv2.aruco predefined dictionary name
    legacy_pattern: bool = False  # boards printed with OpenCV < 4.6 and an even squares_y

    def __post_init__(self):
        if self.squares_x < 2 or self.squares_y < 2:
            raise CalibrationError(
                f"a ChArUco board needs at least 2 x 2 squares, got {self.squares_x} x {self.squares_y}"
            )
        if not 0 < self.marker_length < self.square_length:
            raise CalibrationError(
                f"marker length {self.marker_length} m must be positive and shorter than the square "
                f"length {self.square_length} m (both in metres)"
            )
        if not self.dictionary.startswith("DICT_") or not hasattr(cv2.aruco, self.dictionary):
            known = sorted(name for name in dir(cv2.aruco) if name.startswith("DICT_"))
            raise CalibrationError(f"unknown ArUco dictionary {self.dictionary!r}; one of {known}")

    @classmethod
    def from_dict(cls, fields: dict) -> BoardSpec:
        return cls(**fields)

    def to_dict(self) -> dict:
        return asdict(self)

    def board(self) -> cv2.aruco.CharucoBoard:
        dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        board = cv2.aruco.CharucoBoard(
            (self.squares_x, self.squares_y), self.square_length, self.marker_length, dictionary
        )
        board.setLegacyPattern(self.legacy_pattern)
        return board

    @property
    def size(self) -> tuple[float, float]:
        """(width, height) of the squared area in metres."""
        return self.squares_x * self.square_length, self.squares_y * self.square_length

    def image(self, pixels_per_metre: float, margin_px: int = 0) -> np.ndarray:
        """The board as a grey uint8 image: ``pixels_per_metre`` px per metre of board, plus a white
        margin of ``margin_px`` on every side. Board point (X, Y) lies at pixel (centre convention)
        (margin_px + X * pixels_per_metre - 0.5, margin_px + Y * pixels_per_metre - 0.5)."""
        width, height = (round(side * pixels_per_metre) for side in self.size)
        if (
            width % self.squares_x
            or height % self.squares_y
            or width // self.squares_x != height // self.squares_y
        ):
            raise CalibrationError(f"{pixels_per_metre} px/m does not give whole, equal squares")
        return self.board().generateImage(
            (width + 2 * margin_px, height + 2 * margin_px), marginSize=margin_px, borderBits=1
        )

    def printable_image(self, dpi: float, margin_mm: float = 10.0) -> np.ndarray:
        """The board at ``dpi`` dots per inch with a white margin: print it at 100 % scale."""
        pixels_per_metre = round(self.square_length * dpi / METRES_PER_INCH) / self.square_length
        return self.image(pixels_per_metre, margin_px=round(margin_mm / 1000 * dpi / METRES_PER_INCH))

    def describe(self) -> str:
        return (
            f"{self.squares_x} x {self.squares_y} squares of {self.square_length * 1000:g} mm, markers of "
            f"{self.marker_length * 1000:g} mm, {self.dictionary}"
        )


@dataclass
class BoardDetection:
    """The ChArUco corners found in one image."""

    ids: np.ndarray  # (N,) int, corner ids of the board
    image_points: np.ndarray  # (N, 2) float64 pixels (x, y), pixel centres at integers
    object_points: np.ndarray  # (N, 3) float64 metres, board frame


def detect_board(image: np.ndarray, spec: BoardSpec) -> BoardDetection | None:
    """The board's corners in an image (grey or BGR), or None with fewer than ``MIN_CORNERS``."""
    grey = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    board = spec.board()
    corners, ids, _, _ = cv2.aruco.CharucoDetector(board).detectBoard(grey)
    if ids is None or len(ids) < MIN_CORNERS:
        return None
    corners = _refine_corners(grey, corners.reshape(-1, 2))
    object_points = board.getChessboardCorners()[ids.ravel()]
    return BoardDetection(ids.ravel().astype(int), corners, object_points.astype(np.float64))


def _refine_corners(grey: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """Corners re-refined with cornerSubPix in absolute coordinates.

    `CharucoDetector.detectBoard` of OpenCV 4.7 - 4.13 returns its corners shifted by +0.5 px
    (opencv/opencv#25539, fixed after 4.13 by opencv/opencv#28380): a bias that moves every board
    pose. cornerSubPix converges on the saddle point whatever the start, so its result is right with
    and without the fix. The window stays inside a quarter of the smallest corner spacing.
    """
    spacing = np.linalg.norm(corners[:, None] - corners[None], axis=-1)
    np.fill_diagonal(spacing, np.inf)
    half_window = int(np.clip(spacing.min() / 4, 2, 10))
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-4)
    refined = cv2.cornerSubPix(
        grey, corners.astype(np.float32).reshape(-1, 1, 2), (half_window, half_window), (-1, -1), criteria
    )
    return refined.reshape(-1, 2).astype(np.float64)


def rigid(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """4x4 transform from a rotation (3x3 matrix or Rodrigues vector) and a translation (3,)."""
    rotation = np.asarray(rotation, dtype=np.float64)
    if rotation.size == 3:
        rotation = cv2.Rodrigues(rotation.reshape(3, 1))[0]
    transform = np.eye(4)
    transform[:3, :3] = rotation
    transform[:3, 3] = np.asarray(translation, dtype=np.float64).ravel()
    return transform


def reprojection_errors(
    object_points: np.ndarray,
    image_points: np.ndarray,
    object_to_camera: np.ndarray,
    intrinsics: np.ndarray,
    distortion: np.ndarray,
) -> np.ndarray:
    """(N,) pixel distances between detected corners and the corners projected with the pose."""
    rvec = cv2.Rodrigues(object_to_camera[:3, :3])[0]
    projected, _ = cv2.projectPoints(object_points, rvec, object_to_camera[:3, 3], intrinsics, distortion)
    return np.linalg.norm(projected.reshape(-1, 2) - image_points, axis=1)


def solve_pose(
    object_points: np.ndarray, image_points: np.ndarray, intrinsics: np.ndarray, distortion: np.ndarray
) -> np.ndarray:
    """Object-to-camera 4x4 of points seen by a calibrated camera: IPPE for a planar board (all
    z = 0), iterative otherwise, then Levenberg-Marquardt on the reprojection error."""
    planar = np.allclose(object_points[:, 2], 0.0)
    method = cv2.SOLVEPNP_IPPE if planar else cv2.SOLVEPNP_ITERATIVE
    ok, rvec, tvec = cv2.solvePnP(object_points, image_points, intrinsics, distortion, flags=method)
    if not ok:
        raise CalibrationError("solvePnP found no pose for the detected board corners")
    rvec, tvec = cv2.solvePnPRefineLM(object_points, image_points, intrinsics, distortion, rvec, tvec)
    return rigid(rvec, tvec)
