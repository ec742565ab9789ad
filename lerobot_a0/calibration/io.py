"""The calibration files: camera intrinsics in, robot poses in, the camera calibration out.

A calibration JSON (``SCHEMA``, version ``SCHEMA_VERSION``) holds::

    {"schema": "lerobot_a0/camera_calibration", "schema_version": 1,
     "camera_serial": "...", "image_width": W, "image_height": H,
     "K": 3x3, "distortion": [k1, k2, p1, p2, k3, ...],      # OpenCV's model, pixels of W x H
     "camera_to_base": 4x4,                                  # metres, OpenCV camera axes
     "method": "gripper_board" | "table_board", "intrinsics_source": "file" | "estimated",
     "board": {...BoardSpec...}, "images": [...], "created_utc": "...",
     "residuals": {"reprojection_px": {"mean", "max"},
                   "hand_eye_mm": {"mean", "max"}, "hand_eye_deg": {"mean", "max"}},  # gripper_board only
     "board_to_gripper": 4x4}                                # gripper_board only

An intrinsics file needs only ``camera_serial``, ``image_width``, ``image_height``, ``K`` and
``distortion``, so a calibration file is also an intrinsics file. A pose is a 4x4 row-major
matrix, or ``{"position": [x, y, z], "quaternion_wxyz": [w, x, y, z]}`` (or ``"quaternion_xyzw"``).
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ..camera import is_pinhole, is_rigid
from ..files import write_atomically
from .board import BoardSpec, CalibrationError

SCHEMA = "lerobot_a0/camera_calibration"
SCHEMA_VERSION = 1
METHODS = ("gripper_board", "table_board")
DISTORTION_LENGTHS = (4, 5, 8, 12, 14)  # the coefficient counts OpenCV's camera model accepts


@dataclass
class CameraIntrinsics:
    camera_serial: str
    image_size: tuple[int, int]  # (width, height) the intrinsics are for
    intrinsics: np.ndarray  # (3, 3) K
    distortion: np.ndarray  # (4 | 5 | 8 | 12 | 14,) OpenCV distortion coefficients


@dataclass
class CameraCalibration(CameraIntrinsics):
    camera_to_base: np.ndarray  # (4, 4) metres, OpenCV camera axes
    method: str  # one of METHODS
    residuals: dict = field(default_factory=dict)
    intrinsics_source: str = "file"
    board: BoardSpec | None = None
    images: list[str] = field(default_factory=list)
    board_to_gripper: np.ndarray | None = None
    created_utc: str = ""

    def to_dict(self) -> dict:
        record = {
            "schema": SCHEMA,
            "schema_version": SCHEMA_VERSION,
            "camera_serial": self.camera_serial,
            "image_width": int(self.image_size[0]),
            "image_height": int(self.image_size[1]),
            "K": np.asarray(self.intrinsics, dtype=float).tolist(),
            "distortion": np.asarray(self.distortion, dtype=float).ravel().tolist(),
            "camera_to_base": np.asarray(self.camera_to_base, dtype=float).tolist(),
            "method": self.method,
            "intrinsics_source": self.intrinsics_source,
            "board": None if self.board is None else self.board.to_dict(),
            "images": list(self.images),
            "created_utc": self.created_utc,
            "residuals": self.residuals,
        }
        if self.board_to_gripper is not None:
            record["board_to_gripper"] = np.asarray(self.board_to_gripper, dtype=float).tolist()
        return record


def _read_json(path: Path, what: str) -> dict:
    path = Path(path)
    if not path.is_file():
        raise CalibrationError(f"{what} file {path} does not exist")
    try:
        record = json.loads(path.read_text())
    except json.JSONDecodeError as error:
        raise CalibrationError(f"{path} is not valid JSON ({error})") from error
    if not isinstance(record, dict):
        raise CalibrationError(f"{path} must hold a JSON object, not {type(record).__name__}")
    return record


def _numbers(value, where: str) -> np.ndarray:
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise CalibrationError(f"{where} must be a (nested) list of numbers, got {value!r}") from error


def _intrinsics_fields(record: dict, path: Path) -> CameraIntrinsics:
    missing = [
        key
        for key in ("camera_serial", "image_width", "image_height", "K", "distortion")
        if key not in record
    ]
    if missing:
        raise CalibrationError(
            f"{path} lacks {missing}: an intrinsics file holds camera_serial, image_width, image_height, "
            "K and distortion"
        )
    intrinsics = _numbers(record["K"], f"{path}: K")
    if intrinsics.shape != (3, 3) or not is_pinhole(intrinsics):
        raise CalibrationError(
            f"{path}: K must be a 3x3 pinhole matrix [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0, "
            f"got {record['K']}"
        )
    distortion = _numbers(record["distortion"], f"{path}: distortion").ravel()
    if len(distortion) not in DISTORTION_LENGTHS or not np.isfinite(distortion).all():
        raise CalibrationError(
            f"{path}: distortion must hold 4, 5, 8, 12 or 14 finite OpenCV coefficients "
            f"(k1, k2, p1, p2[, k3, ...]), got {record['distortion']}"
        )
    width, height = record["image_width"], record["image_height"]
    if not (isinstance(width, int) and isinstance(height, int) and width > 0 and height > 0):
        raise CalibrationError(f"{path}: image_width and image_height must be positive integers")
    return CameraIntrinsics(str(record["camera_serial"]), (width, height), intrinsics, distortion)


def load_intrinsics(path: str | Path) -> CameraIntrinsics:
    """A camera's K, distortion, image size and serial (an intrinsics or a calibration file)."""
    return _intrinsics_fields(_read_json(path, "intrinsics"), Path(path))


def load_calibration(path: str | Path, expected_serial: str | None = None) -> CameraCalibration:
    """A calibration written by `lerobot-a0-calibrate`, validated; with ``expected_serial`` (the
    serial of the camera about to be used), a file made for another camera is an error."""
    path = Path(path)
    record = _read_json(path, "calibration")
    if record.get("schema") != SCHEMA:
        raise CalibrationError(
            f"{path} is not a camera calibration (schema {record.get('schema')!r}, want {SCHEMA!r})"
        )
    if record.get("schema_version") != SCHEMA_VERSION:
        raise CalibrationError(
            f"{path} has calibration schema version {record.get('schema_version')!r}; this version of "
            f"lerobot_a0 reads version {SCHEMA_VERSION}: re-run lerobot-a0-calibrate"
        )
    base = _intrinsics_fields(record, path)
    if expected_serial is not None and base.camera_serial != str(expected_serial):
        raise CalibrationError(
            f"{path} calibrates camera serial {base.camera_serial!r}, not the camera in use, serial "
            f"{str(expected_serial)!r}: pass that camera's calibration file, or calibrate it with "
            "lerobot-a0-calibrate"
        )
    camera_to_base = _numbers(record.get("camera_to_base"), f"{path}: camera_to_base")
    if camera_to_base.shape != (4, 4) or not is_rigid(camera_to_base):
        raise CalibrationError(f"{path}: camera_to_base must be a rigid 4x4 transform [[R, t], [0, 0, 0, 1]]")
    board_to_gripper = record.get("board_to_gripper")
    if board_to_gripper is not None:
        board_to_gripper = _numbers(board_to_gripper, f"{path}: board_to_gripper")
        if board_to_gripper.shape != (4, 4) or not is_rigid(board_to_gripper):
            raise CalibrationError(f"{path}: board_to_gripper must be a rigid 4x4 transform")
    if record.get("method") not in METHODS:
        raise CalibrationError(f"{path}: method must be one of {METHODS}, got {record.get('method')!r}")
    board = record.get("board")
    return CameraCalibration(
        camera_serial=base.camera_serial,
        image_size=base.image_size,
        intrinsics=base.intrinsics,
        distortion=base.distortion,
        camera_to_base=camera_to_base,
        method=record["method"],
        residuals=dict(record.get("residuals", {})),
        intrinsics_source=record.get("intrinsics_source", "file"),
        board=None if board is None else BoardSpec.from_dict(board),
        images=list(record.get("images", [])),
        board_to_gripper=board_to_gripper,
        created_utc=record.get("created_utc", ""),
    )


def save_calibration(calibration: CameraCalibration, path: str | Path, overwrite: bool = False) -> Path:
    """Write the calibration JSON (atomically: a temporary file renamed into place)."""
    path = Path(path)
    check_output(path, overwrite)
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_atomically(path, _dumps(calibration.to_dict()))


_NUMBER_LIST = re.compile(r"\[\s+([-+0-9.eE,\s]+?)\s+\]")


def _dumps(record: dict) -> str:
    """Indented JSON with each innermost list of numbers (a matrix row, the distortion) on one line."""

    def one_line(match: re.Match) -> str:
        return "[" + ", ".join(number.strip() for number in match[1].split(",")) + "]"

    return _NUMBER_LIST.sub(one_line, json.dumps(record, indent=2)) + "\n"


def check_output(path: Path, overwrite: bool) -> None:
    if Path(path).exists() and not overwrite:
        raise CalibrationError(
            f"{path} already exists: pass --overwrite to replace it, or choose another --output"
        )


def parse_pose(value, where: str) -> np.ndarray:
    """A 4x4 pose from a 4x4 matrix or {"position", "quaternion_wxyz" | "quaternion_xyzw"}."""
    if isinstance(value, dict):
        if "position" not in value or not {"quaternion_wxyz", "quaternion_xyzw"} & value.keys():
            raise CalibrationError(
                f"{where}: a pose is a 4x4 matrix or {{'position': [x, y, z], 'quaternion_wxyz': "
                f"[w, x, y, z]}} (or 'quaternion_xyzw'), got keys {sorted(value)}"
            )
        scalar_first = "quaternion_wxyz" in value
        quaternion = np.asarray(value["quaternion_wxyz" if scalar_first else "quaternion_xyzw"], dtype=float)
        position = np.asarray(value["position"], dtype=float)
        if (
            quaternion.shape != (4,)
            or position.shape != (3,)
            or not np.isclose(np.linalg.norm(quaternion), 1, atol=1e-3)
        ):
            raise CalibrationError(f"{where}: need a 3-vector position and a unit quaternion, got {value}")
        pose = np.eye(4)
        pose[:3, :3] = Rotation.from_quat(quaternion, scalar_first=scalar_first).as_matrix()
        pose[:3, 3] = position
        return pose
    pose = _numbers(value, where)
    if pose.shape != (4, 4) or not is_rigid(pose):
        raise CalibrationError(
            f"{where}: a pose must be a rigid 4x4 transform [[R, t], [0, 0, 0, 1]] (metres)"
        )
    return pose


def load_gripper_poses(path: str | Path) -> dict[str, np.ndarray]:
    """{image file name: gripper-to-base 4x4} from ``{"gripper_to_base": {"pose_000.png": pose, ...}}``:
    the gripper (TCP or flange, any fixed frame) in the robot base frame, metres, as reported by
    the robot when the image was taken."""
    record = _read_json(path, "gripper poses")
    poses = record.get("gripper_to_base")
    if not isinstance(poses, dict) or not poses:
        raise CalibrationError(
            f"{path} needs a 'gripper_to_base' object mapping each image file name to the gripper's pose "
            "in the robot base frame (4x4 or position + quaternion, metres)"
        )
    return {str(name): parse_pose(pose, f"{path} [{name!r}]") for name, pose in poses.items()}


def load_board_pose(path: str | Path) -> np.ndarray:
    """The table board's measured pose, board-to-base, from ``{"board_to_base": pose}``."""
    record = _read_json(path, "board pose")
    if "board_to_base" not in record:
        raise CalibrationError(
            f"{path} needs a 'board_to_base' pose: the board frame (origin at its top-left outer corner, "
            "z into the board) in the robot base frame (4x4 or position + quaternion, metres)"
        )
    return parse_pose(record["board_to_base"], f"{path} ['board_to_base']")
