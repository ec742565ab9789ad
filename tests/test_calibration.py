"""`lerobot-a0-calibrate` on synthetic renders of a ChArUco board with known ground truth.

The renders (`lerobot_a0.fixtures.charuco_scenes`) ray-cast the board image into a pinhole camera
with a small OpenCV distortion; the scenes know the camera-to-base, the gripper poses and the
board's mount. Each calibration must recover camera-to-base within 2 mm and 0.2 deg.
"""

import json
import tomllib
from pathlib import Path

import cv2
import numpy as np
import pytest

from lerobot_a0.calibration import BoardSpec, CalibrationError, detect_board, load_calibration
from lerobot_a0.calibration.cli import main
from lerobot_a0.calibration.hand_eye import rotation_angle_deg
from lerobot_a0.calibration.io import parse_pose
from lerobot_a0.fixtures import charuco_scenes as scenes

SERIAL = "cam-0042"
MAX_MM, MAX_DEG = 2.0, 0.2


def board_arguments(spec: BoardSpec) -> list[str]:
    return [
        "--squares", str(spec.squares_x), str(spec.squares_y),
        "--square-length", str(spec.square_length),
        "--marker-length", str(spec.marker_length),
        "--dictionary", spec.dictionary,
    ]  # fmt: skip


def pose_error(estimate: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    """(mm, deg) between two 4x4 poses."""
    error = np.linalg.inv(truth) @ estimate
    return 1000 * float(np.linalg.norm(error[:3, 3])), rotation_angle_deg(error[:3, :3])


def write_intrinsics(path: Path, serial: str = SERIAL) -> Path:
    record = {
        "camera_serial": serial,
        "image_width": scenes.WIDTH,
        "image_height": scenes.HEIGHT,
        "K": scenes.INTRINSICS.tolist(),
        "distortion": scenes.DISTORTION.tolist(),
    }
    path.write_text(json.dumps(record))
    return path


def write_images(folder: Path, images: list[np.ndarray]) -> list[str]:
    folder.mkdir(parents=True, exist_ok=True)
    names = [f"view_{index:03d}.png" for index in range(len(images))]
    for name, image in zip(names, images, strict=True):
        cv2.imwrite(str(folder / name), image)
    return names


@pytest.fixture(scope="module")
def gripper_scene():
    return scenes.gripper_board_scene(num_poses=8, seed=0)


@pytest.fixture(scope="module")
def table_scene():
    return scenes.table_board_scene(num_images=2)


@pytest.fixture
def gripper_inputs(tmp_path, gripper_scene):
    """(arguments for gripper-board without --output, the images folder, the poses file)."""
    names = write_images(tmp_path / "images", gripper_scene.images)
    poses = {name: pose.tolist() for name, pose in zip(names, gripper_scene.gripper_to_base, strict=True)}
    poses_path = tmp_path / "poses.json"
    poses_path.write_text(json.dumps({"gripper_to_base": poses}))
    arguments = [
        "gripper-board",
        "--images", str(tmp_path / "images"),
        "--gripper-poses", str(poses_path),
        "--intrinsics", str(write_intrinsics(tmp_path / "intrinsics.json")),
        *board_arguments(scenes.BOARD),
    ]  # fmt: skip
    return arguments, tmp_path / "images", poses_path


@pytest.fixture
def table_inputs(tmp_path, table_scene):
    write_images(tmp_path / "table", table_scene.images)
    pose_path = tmp_path / "board_pose.json"
    pose_path.write_text(json.dumps({"board_to_base": table_scene.board_to_base.tolist()}))
    return [
        "table-board",
        "--images", str(tmp_path / "table"),
        "--board-pose", str(pose_path),
        "--intrinsics", str(write_intrinsics(tmp_path / "intrinsics.json")),
        *board_arguments(scenes.TABLE_BOARD),
    ]  # fmt: skip


def test_detection_finds_the_corners_where_they_are():
    """On the flat board image the corners sit at known pixels: no +0.5 px detector bias."""
    pixels_per_metre = 5000.0
    image = cv2.GaussianBlur(scenes.BOARD.image(pixels_per_metre), (0, 0), 1.0)
    detection = detect_board(image, scenes.BOARD)
    expected = detection.object_points[:, :2] * pixels_per_metre - 0.5
    assert len(detection.ids) == (scenes.BOARD.squares_x - 1) * (scenes.BOARD.squares_y - 1)
    assert np.abs(detection.image_points - expected).max() < 0.05


def test_gripper_board_recovers_camera_to_base(gripper_inputs, gripper_scene, capsys):
    arguments, _, _ = gripper_inputs
    output = gripper_inputs[1].parent / "calibration.json"
    assert main([*arguments, "--output", str(output)]) == 0
    calibration = load_calibration(output, expected_serial=SERIAL)
    millimetres, degrees = pose_error(calibration.camera_to_base, gripper_scene.camera_to_base)
    mount_mm, mount_deg = pose_error(calibration.board_to_gripper, gripper_scene.board_to_gripper)
    with capsys.disabled():
        print(
            f"gripper-board: camera_to_base off by {millimetres:.3f} mm, {degrees:.4f} deg; board mount "
            f"by {mount_mm:.3f} mm, {mount_deg:.4f} deg"
        )
    assert millimetres < MAX_MM and degrees < MAX_DEG
    assert mount_mm < MAX_MM and mount_deg < MAX_DEG
    assert calibration.method == "gripper_board" and calibration.intrinsics_source == "file"
    assert calibration.image_size == (scenes.WIDTH, scenes.HEIGHT) and len(calibration.images) == 8
    np.testing.assert_allclose(calibration.intrinsics, scenes.INTRINSICS)
    residuals = calibration.residuals
    assert 0 < residuals["reprojection_px"]["mean"] <= residuals["reprojection_px"]["max"] < 1.0
    assert 0 < residuals["hand_eye_mm"]["mean"] < 1.0 and 0 < residuals["hand_eye_deg"]["mean"] < 0.2
    assert calibration.board == scenes.BOARD
    out = capsys.readouterr().out
    assert "reprojection: mean" in out and "hand_eye: mean" in out and f"camera serial {SERIAL!r}" in out


def test_table_board_recovers_camera_to_base(table_inputs, table_scene, tmp_path):
    output = tmp_path / "table_calibration.json"
    assert main([*table_inputs, "--output", str(output)]) == 0
    calibration = load_calibration(output, expected_serial=SERIAL)
    millimetres, degrees = pose_error(calibration.camera_to_base, table_scene.camera_to_base)
    print(f"table-board: camera_to_base off by {millimetres:.3f} mm, {degrees:.4f} deg")
    assert millimetres < MAX_MM and degrees < MAX_DEG
    assert calibration.method == "table_board" and calibration.board_to_gripper is None
    assert set(calibration.residuals) == {"reprojection_px"}
    assert calibration.residuals["reprojection_px"]["max"] < 1.0


def test_estimated_intrinsics_are_close(gripper_inputs, gripper_scene, tmp_path):
    arguments, _, _ = gripper_inputs
    index = arguments.index("--intrinsics")
    arguments = [
        *arguments[:index],
        "--estimate-intrinsics",
        "--camera-serial",
        SERIAL,
        *arguments[index + 2 :],
    ]
    output = tmp_path / "estimated.json"
    assert main([*arguments, "--output", str(output)]) == 0
    calibration = load_calibration(output)
    assert calibration.intrinsics_source == "estimated" and calibration.camera_serial == SERIAL
    focal_error = np.abs(np.diag(calibration.intrinsics)[:2] / np.diag(scenes.INTRINSICS)[:2] - 1)
    centre_error = np.abs(calibration.intrinsics[:2, 2] - scenes.INTRINSICS[:2, 2])
    millimetres, degrees = pose_error(calibration.camera_to_base, gripper_scene.camera_to_base)
    print(
        f"estimated intrinsics: focal off by {100 * focal_error.max():.2f} %, principal point by "
        f"{centre_error.max():.1f} px, camera_to_base by {millimetres:.2f} mm, {degrees:.3f} deg"
    )
    # Eight views of a board in the middle of the image pin the focal length, not the principal
    # point: the camera's rotation is off by ~1 deg, hence the dedicated-capture advice in the docs.
    assert focal_error.max() < 0.01 and centre_error.max() < 15
    assert millimetres < 5 and degrees < 1.5


def test_a_blank_image_is_named(gripper_inputs, tmp_path, capsys):
    arguments, images, poses_path = gripper_inputs
    cv2.imwrite(str(images / "view_100.png"), np.full((scenes.HEIGHT, scenes.WIDTH), 200, np.uint8))
    poses = json.loads(poses_path.read_text())
    poses["gripper_to_base"]["view_100.png"] = np.eye(4).tolist()
    poses_path.write_text(json.dumps(poses))
    output = tmp_path / "calibration.json"
    assert main([*arguments, "--output", str(output)]) == 1
    error = capsys.readouterr().err
    assert "no board found in view_100.png (7 x 5 squares of 30 mm, markers of 22 mm, DICT_5X5_100)" in error
    assert "--skip-undetected" in error and not output.exists()
    assert main([*arguments, "--output", str(output), "--skip-undetected"]) == 0
    assert "skipping view_100.png" in capsys.readouterr().out
    assert "view_100.png" not in load_calibration(output).images


def test_fewer_than_three_poses_are_refused(gripper_inputs, tmp_path, capsys):
    arguments, images, _ = gripper_inputs
    for path in sorted(images.iterdir())[2:]:
        path.unlink()
    output = tmp_path / "calibration.json"
    assert main([*arguments, "--output", str(output)]) == 1
    assert (
        "only 2 usable gripper poses (board found in 2 of 2 images), hand-eye calibration needs at least 3"
        in capsys.readouterr().err
    )
    assert not output.exists()


def test_poses_rotating_about_one_axis_are_refused(gripper_inputs, gripper_scene, tmp_path, capsys):
    """Every gripper pose with the first one's orientation (the gripper only moved): refused."""
    arguments, _, poses_path = gripper_inputs
    poses = json.loads(poses_path.read_text())["gripper_to_base"]
    rotation = np.asarray(poses["view_000.png"])[:3, :3]
    for pose in poses.values():
        for row in range(3):
            pose[row][:3] = rotation[row].tolist()
    poses_path.write_text(json.dumps({"gripper_to_base": poses}))
    output = tmp_path / "calibration.json"
    assert main([*arguments, "--output", str(output)]) == 1
    error = capsys.readouterr().err
    assert (
        "the gripper poses rotate too little for hand-eye calibration (RMS 0.0 deg about their main axis"
        in error
    )
    assert not output.exists()


def test_an_image_without_a_gripper_pose_is_named(gripper_inputs, tmp_path, capsys):
    arguments, _, poses_path = gripper_inputs
    poses = json.loads(poses_path.read_text())
    del poses["gripper_to_base"]["view_003.png"]
    poses_path.write_text(json.dumps(poses))
    assert main([*arguments, "--output", str(tmp_path / "calibration.json")]) == 1
    assert f"{poses_path} has no gripper pose for ['view_003.png']" in capsys.readouterr().err


def test_a_bad_reprojection_is_refused_and_nothing_written(table_inputs, tmp_path, capsys):
    output = tmp_path / "calibration.json"
    assert main([*table_inputs, "--output", str(output), "--max-reprojection-px", "0.01"]) == 1
    error = capsys.readouterr().err
    assert "calibration refused, nothing written: mean reprojection_px" in error
    assert "> --max-reprojection-px 0.01" in error
    assert not output.exists() and not list(tmp_path.glob(".*.tmp"))


def test_swapped_gripper_poses_are_refused(gripper_inputs, tmp_path, capsys):
    """Two images with each other's gripper poses: the hand-eye residual exceeds the default limit."""
    arguments, _, poses_path = gripper_inputs
    poses = json.loads(poses_path.read_text())["gripper_to_base"]
    poses["view_001.png"], poses["view_005.png"] = poses["view_005.png"], poses["view_001.png"]
    poses_path.write_text(json.dumps({"gripper_to_base": poses}))
    output = tmp_path / "calibration.json"
    assert main([*arguments, "--output", str(output)]) == 1
    error = capsys.readouterr().err
    assert (
        "calibration refused, nothing written: mean hand_eye_mm" in error and "> --max-hand-eye-mm 3" in error
    )
    assert not output.exists()


def test_an_existing_output_needs_overwrite(table_inputs, tmp_path, capsys):
    output = tmp_path / "calibration.json"
    output.write_text("keep me")
    assert main([*table_inputs, "--output", str(output)]) == 1
    assert f"{output} already exists: pass --overwrite to replace it" in capsys.readouterr().err
    assert output.read_text() == "keep me"
    assert main([*table_inputs, "--output", str(output), "--overwrite"]) == 0
    assert load_calibration(output).method == "table_board"


def test_a_calibration_for_another_camera_is_an_error(table_inputs, tmp_path):
    output = tmp_path / "calibration.json"
    assert main([*table_inputs, "--output", str(output)]) == 0
    with pytest.raises(CalibrationError) as error:
        load_calibration(output, expected_serial="cam-0777")
    assert str(error.value) == (
        f"{output} calibrates camera serial 'cam-0042', not the camera in use, serial 'cam-0777': pass that "
        "camera's calibration file, or calibrate it with lerobot-a0-calibrate"
    )


def test_images_at_another_resolution_are_named(table_inputs, tmp_path, capsys):
    images = Path(table_inputs[table_inputs.index("--images") + 1])
    cv2.imwrite(str(images / "view_001.png"), np.zeros((240, 320), np.uint8))
    assert main([*table_inputs, "--output", str(tmp_path / "calibration.json")]) == 1
    assert "view_001.png is 320 x 240 px but the intrinsics are for 640 x 480" in capsys.readouterr().err


def test_load_calibration_validates_the_matrices(table_inputs, tmp_path):
    output = tmp_path / "calibration.json"
    assert main([*table_inputs, "--output", str(output)]) == 0
    record = json.loads(output.read_text())
    record["camera_to_base"][0][0] = 2.0
    output.write_text(json.dumps(record))
    with pytest.raises(CalibrationError, match="camera_to_base must be a rigid 4x4 transform"):
        load_calibration(output)
    record = json.loads((tmp_path / "intrinsics.json").read_text())
    record.update(schema="lerobot_a0/camera_calibration", schema_version=1, camera_to_base=np.eye(4).tolist())
    record.update(method="table_board", K=[[600, 0, 320], [0, 600, 240], [0, 0, 2]])
    output.write_text(json.dumps(record))
    with pytest.raises(CalibrationError, match="K must be a 3x3 pinhole matrix"):
        load_calibration(output)


def test_poses_as_quaternions_match_matrices(gripper_scene):
    pose = gripper_scene.gripper_to_base[0]
    from scipy.spatial.transform import Rotation

    xyzw = Rotation.from_matrix(pose[:3, :3]).as_quat()
    wxyz = np.roll(xyzw, 1)
    position = pose[:3, 3].tolist()
    np.testing.assert_allclose(
        parse_pose({"position": position, "quaternion_wxyz": wxyz.tolist()}, "x"), pose, atol=1e-9
    )
    np.testing.assert_allclose(
        parse_pose({"position": position, "quaternion_xyzw": xyzw.tolist()}, "x"), pose, atol=1e-9
    )
    with pytest.raises(CalibrationError, match="a pose must be a rigid 4x4 transform"):
        parse_pose(np.diag([1.0, 1.0, 2.0, 1.0]).tolist(), "poses.json ['a.png']")


def test_board_image_prints_at_scale(tmp_path):
    output = tmp_path / "board.png"
    assert main(["board-image", "--output", str(output), "--dpi", "254", *board_arguments(scenes.BOARD)]) == 0
    image = cv2.imread(str(output), cv2.IMREAD_GRAYSCALE)
    # 254 dpi = 10 px per mm: 210 x 150 mm of squares plus a 10 mm margin on each side.
    assert image.shape == (170 * 10, 230 * 10)
    detection = detect_board(image, scenes.BOARD)
    assert detection is not None and len(detection.ids) == 24


def test_the_console_script_is_declared():
    pyproject = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())
    assert pyproject["project"]["scripts"]["lerobot-a0-calibrate"] == "lerobot_a0.calibration.cli:main"


@pytest.mark.parametrize("mode", [None, "gripper-board", "table-board", "board-image"])
def test_help_prints(mode, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--help"] if mode is None else [mode, "--help"])
    assert exit_info.value.code == 0
    assert "usage: lerobot-a0-calibrate" in capsys.readouterr().out
