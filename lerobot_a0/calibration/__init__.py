"""Camera calibration for real robots: a fixed camera's extrinsics from a ChArUco board.

`board` (the board, its detection and pose), `hand_eye` (the solvers), `intrinsics` (K from board
views), `io` (the JSON files), `cli` (`lerobot-a0-calibrate`). Imports only `lerobot_a0.camera`
of the project, so a real-robot driver can read a calibration without the simulator or the model.
"""

from .board import BoardDetection, BoardSpec, CalibrationError, detect_board
from .hand_eye import hand_eye_residuals, solve_eye_to_hand, solve_table_board
from .io import CameraCalibration, CameraIntrinsics, load_calibration, load_intrinsics, save_calibration
