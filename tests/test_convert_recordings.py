"""`lerobot-a0-convert lerobot`: a user's own recording -> waypoint labels from the joint state, the
arm's kinematics and the camera calibration. Fixtures are built joint trajectories of the SO-101
and the Panda, written the way `lerobot-record` writes them, seen by a synthetic camera."""

import json

import numpy as np
import pytest

from lerobot_a0.calibration.io import CameraCalibration, save_calibration
from lerobot_a0.camera import look_at_xyaxes, pinhole_intrinsics, project
from lerobot_a0.convert.cli import main as convert_main
from lerobot_a0.convert.joint_states import state_layout
from lerobot_a0.convert.tcp_labels import ContactSettings, corner_frames, find_contact, frame_labels
from lerobot_a0.data.contract import WAYPOINTS, WAYPOINTS_MASK
from lerobot_a0.data.writer import Episode
from lerobot_a0.fixtures.plain_recording import PlainEpisode, write_plain_recording
from lerobot_a0.hardware.so101 import ARM_MOTORS, SO101JointMap
from lerobot_a0.planner.ik import ArmKinematics
from lerobot_a0.robots import get_robot_spec

SIZE = 64  # frame height = width
SO101_NAMES = [f"{motor}.pos" for motor in (*ARM_MOTORS, "gripper")]


def _camera_to_base(position, target) -> np.ndarray:
    """OpenCV camera-to-base of a camera at ``position`` looking at ``target`` (z up)."""
    xyaxes = look_at_xyaxes(np.asarray(position, float), np.asarray(target, float))
    x, y = xyaxes[:3], xyaxes[3:]
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([x, -y, -np.cross(x, y)])  # OpenGL axes -> OpenCV
    pose[:3, 3] = position
    return pose


def _calibration(path, *, size=SIZE, position=(0.6, 0.0, 0.4), target=(0.2, 0.0, 0.03), focal=50.0):
    calibration = CameraCalibration(
        camera_serial="cam-1",
        image_size=(size, size),
        intrinsics=pinhole_intrinsics(focal * size / 64, focal * size / 64, (size - 1) / 2, (size - 1) / 2),
        distortion=np.zeros(5),
        camera_to_base=_camera_to_base(position, target),
        method="table_board",
        created_utc="synthetic",
    )
    save_calibration(calibration, path)
    return calibration


def _kinematics(robot: str) -> ArmKinematics:
    spec = get_robot_spec(robot, "builtin")
    return ArmKinematics(spec.model(), spec.arm_joints, spec.tcp_site, spec.home, spec.velocity_limits)


def _so101_pick(frames: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """Joint angles (N, 5) moving from home down to a grasp pose, then over; gripper opening (N,) m:
    open, closing at frame 15, reopening at frame 32."""
    spec = get_robot_spec("so101", "builtin")
    low = spec.home + np.array([0.3, 0.5, -0.3, 0.0, 0.0])
    moved = spec.home + np.array([-0.3, 0.3, -0.1, 0.1, 0.0])
    t = np.arange(frames)
    angles = np.where(
        (t < 15)[:, None],
        spec.home + (low - spec.home) * np.clip(t / 12, 0, 1)[:, None],
        low + (moved - low) * np.clip((t - 17) / 12, 0, 1)[:, None],
    )
    opening = np.where((t >= 15) & (t < 32), 0.2 * spec.max_opening, spec.max_opening)
    return angles, opening


def _so101_degrees(angles: np.ndarray, opening: np.ndarray) -> np.ndarray:
    """The follower's ``observation.state`` (LeRobot degrees, gripper 0..100) for those angles."""
    joint_map, spec = SO101JointMap(use_degrees=True), get_robot_spec("so101", "builtin")
    return np.array(
        [
            [*joint_map.joint_positions(q).values(), 100.0 * width / spec.max_opening]
            for q, width in zip(angles, opening, strict=True)
        ]
    )


def _write(root, state, names, task="pick up the cube", episodes=1, frames=None):
    count = len(state)
    images = np.zeros((count, SIZE, SIZE, 3), dtype=np.uint8)
    images[..., 0] = np.arange(count, dtype=np.uint8)[:, None, None]  # frame t has red value t
    episode = PlainEpisode(task, images, state, np.zeros((count, len(names))))
    return write_plain_recording(
        root,
        [episode] * episodes,
        camera="front",
        image_size=(SIZE, SIZE),
        state_names=names,
        action_names=names,
        fps=10,
        robot_type="so101_follower",
    )


@pytest.fixture(scope="module")
def so101_recording(tmp_path_factory):
    root = tmp_path_factory.mktemp("so101")
    angles, opening = _so101_pick()
    _write(root / "recording", _so101_degrees(angles, opening), SO101_NAMES, episodes=2)
    calibration = _calibration(root / "calib.json")
    _calibration(root / "other_size.json", size=96)
    return root, angles, opening, calibration


# ------------------------------------------------------------------------------ units
def test_so101_degrees_and_range_round_trip_to_the_same_radians(tmp_path):
    angles, opening = _so101_pick()
    layout = state_layout(SO101_NAMES, "so101")
    track = layout.track(_so101_degrees(angles, opening))
    np.testing.assert_allclose(track.angles, angles, atol=1e-9)
    np.testing.assert_allclose(track.closure[[0, 20]], [0.0, 0.8], atol=1e-9)
    ranges = {
        m: {"id": i, "drive_mode": 0, "homing_offset": 0, "range_min": 1000, "range_max": 3000}
        for i, m in enumerate([*ARM_MOTORS, "gripper"])
    }
    (tmp_path / "follower.json").write_text(json.dumps(ranges))
    ranged = state_layout(
        SO101_NAMES, "so101", so101_units="range", so101_calibration=tmp_path / "follower.json"
    )
    positions = SO101JointMap(use_degrees=False, calibration=ranged.so101_map.calibration)
    state = np.array([[*positions.joint_positions(q).values(), 100.0] for q in angles])
    np.testing.assert_allclose(ranged.track(state).angles, angles, atol=1e-9)


def test_planner_radians_are_read_as_they_are():
    spec = get_robot_spec("panda")
    names = [f"{joint}.pos" for joint in spec.arm_joints] + ["gripper.width"]
    state = np.concatenate([np.tile(spec.home, (3, 1)), [[0.08], [0.04], [0.0]]], axis=1)
    track = state_layout(names, "panda").track(state)
    np.testing.assert_allclose(track.angles, np.tile(spec.home, (3, 1)))
    np.testing.assert_allclose(track.closure, [0.0, 0.5, 1.0])


def test_state_names_of_another_robot_are_refused():
    with pytest.raises(ValueError, match=r"do not match the panda description.*Pass the --robot"):
        state_layout(SO101_NAMES, "panda")
    with pytest.raises(ValueError, match="--so101-calibration"):
        state_layout(SO101_NAMES, "so101", so101_units="range")
    with pytest.raises(ValueError, match="NaN or inf at frames \\[1\\]"):
        state_layout(SO101_NAMES, "so101").track(np.array([[0.0] * 6, [np.nan] * 6]))


# ------------------------------------------------------------------------------ contact rules
def _straight_tcp(heights, xs=None) -> np.ndarray:
    tcp = np.tile(np.eye(4), (len(heights), 1, 1))
    tcp[:, :3, :3] = np.diag([1.0, -1.0, -1.0])  # approach (z) points down
    tcp[:, 2, 3] = heights
    tcp[:, 0, 3] = 0.4 if xs is None else xs
    return tcp


def test_a_grasp_is_where_the_gripper_closes_after_the_arm_moved():
    heights = np.array([0.3, 0.2, 0.1, 0.05, 0.05, 0.05, 0.15, 0.15, 0.15])
    closure = np.array([0, 0, 0, 0, 0.6, 0.6, 0.6, 0.0, 0.0])
    contact = find_contact(_straight_tcp(heights), closure, ContactSettings())
    assert (contact.rule, contact.start, contact.end) == ("grasp", 4, 7)


def test_pressing_with_closed_fingers_uses_the_lowest_point():
    heights = np.array([0.3, 0.3, 0.2, 0.1, 0.052, 0.05, 0.051, 0.2])
    closure = np.array([0, 1, 1, 1, 1, 1, 1, 1.0])  # closes before the arm moves: no grasp
    contact = find_contact(_straight_tcp(heights), closure, ContactSettings())
    assert (contact.rule, contact.start, contact.end) == ("lowest", 4, 7)
    with pytest.raises(ValueError, match="never closes on anything.*--contact lowest"):
        find_contact(_straight_tcp(heights), closure, ContactSettings(rule="grasp"))


def test_corners_are_where_the_path_turns():
    # Lift, carry, lower: the corners are the top of the lift, the end of the carry and the end.
    path = np.concatenate(
        [
            np.stack([np.zeros(5), np.zeros(5), np.linspace(0, 0.1, 5)], 1),
            np.stack([np.linspace(0, 0.3, 10)[1:], np.zeros(9), np.full(9, 0.1)], 1),
            np.stack([np.full(4, 0.3), np.zeros(4), np.linspace(0.1, 0, 5)[1:]], 1),
        ]
    )
    frames = corner_frames(path, 4)
    assert frames[-1] == len(path) - 1 and {4, 13} <= set(frames.tolist())
    assert corner_frames(path[:2], 4).tolist() == [1, 1, 1, 1]


def test_labels_shift_forward_and_mask_what_does_not_remain():
    heights = np.array([0.3, 0.2, 0.1, 0.05, 0.05, 0.05, 0.15, 0.15, 0.15, 0.15])
    xs = np.array([0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.5, 0.6, 0.6])
    closure = np.array([0, 0, 0, 0, 0.6, 0.6, 0.6, 0.6, 0.6, 0.0])
    intrinsics, pose = pinhole_intrinsics(50, 50, 31.5, 31.5), _camera_to_base((0.9, 0, 0.6), (0.4, 0, 0.05))
    settings = ContactSettings(grasp_depth=0.02)
    labels = frame_labels(_straight_tcp(heights, xs), closure, intrinsics, pose, (SIZE, SIZE), settings)
    # Before the grasp (frame 4) every frame points at the part's top, 2 cm above the TCP there.
    top, _ = project(np.array([[0.4, 0.0, 0.07]]), intrinsics, pose)
    np.testing.assert_allclose(labels.waypoints[:5, 0], np.repeat(top / SIZE, 5, axis=0), atol=1e-6)
    assert labels.mask[0].tolist() == [1, 1, 1, 1, 1]
    # Later frames move the points still ahead forward and repeat the last one (the part rests
    # there); after the release the point stays where it was let go.
    np.testing.assert_allclose(labels.waypoints[-1], np.repeat(labels.waypoints[8, :1], 5, axis=0))
    assert labels.mask.min() == 1  # all in the image, the repeats included
    np.testing.assert_allclose(labels.waypoints[7, -1], labels.waypoints[8, 0])
    masked = frame_labels(
        _straight_tcp(heights, xs),
        closure,
        intrinsics,
        pose,
        (SIZE, SIZE),
        ContactSettings(grasp_depth=0.02, mask_padding=True),
    )
    np.testing.assert_allclose(masked.waypoints, labels.waypoints)
    assert masked.mask[7, 0] == 1 and masked.mask[7].sum() < 5 and (np.diff(masked.mask[7]) <= 0).all()
    assert masked.mask[-1].tolist() == [1, 0, 0, 0, 0]


# ------------------------------------------------------------------------------ the converter
def test_so101_recording_converts_to_the_projected_tcp(so101_recording, tmp_path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    root, angles, _, calibration = so101_recording
    output = tmp_path / "converted"
    argv = ["lerobot", "--root", str(root / "recording"), "--robot", "so101", "--camera", "front"]
    argv += ["--calibration", str(root / "calib.json"), "--output", str(output), "--no-progress"]
    argv += ["--grasp-depth", "0"]
    assert convert_main(argv) == 0
    dataset = LeRobotDataset("local/converted", root=output)
    assert dataset.meta.total_episodes == 2 and dataset.meta.total_frames == 2 * len(angles)
    first = dataset[0]
    # The hand computation: FK of the grasp frame's angles (15), projected with the calibration.
    tcp = _kinematics("so101").forward(angles[15])[:3, 3]
    pixels, _ = project(tcp[None], calibration.intrinsics, calibration.camera_to_base)
    np.testing.assert_allclose(first[WAYPOINTS][0].numpy(), pixels[0] / SIZE, atol=1e-5)
    assert first[WAYPOINTS_MASK].tolist() == [1, 1, 1, 1, 1]
    # Frames and the other features pass through unchanged.
    assert round(float(dataset[7]["observation.images.front"][0].mean()) * 255) == 7
    np.testing.assert_allclose(
        dataset[3]["observation.state"].numpy(), _so101_degrees(*_so101_pick())[3], rtol=1e-6
    )
    assert dataset[0]["task"] == "pick up the cube"


def test_a_rerun_resumes_and_an_existing_output_is_refused(so101_recording, tmp_path, capsys):
    root, *_ = so101_recording
    argv = ["lerobot", "--root", str(root / "recording"), "--robot", "so101", "--camera", "front"]
    argv += ["--calibration", str(root / "calib.json"), "--output", str(tmp_path / "out"), "--no-progress"]
    assert convert_main([*argv, "--max-episodes", "1"]) == 0
    assert convert_main(argv) == 2
    assert "already exists" in capsys.readouterr().err
    assert convert_main([*argv, "--resume"]) == 0
    assert "written 1 episodes" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"--camera": "wrist"}, "has no camera 'wrist'.*its cameras are \\['front'\\]"),
        ({"--robot": "panda"}, "do not match the panda description"),
        ({"--calibration": "other_size.json"}, "calibrates 96x96 frames.*frames are 64x64"),
        ({"--calibration": None}, "carries no camera calibration: pass --calibration"),
    ],
)
def test_refusals_name_the_problem(so101_recording, tmp_path, capsys, change, message):
    root, *_ = so101_recording
    options = {"--robot": "so101", "--camera": "front", "--calibration": "calib.json", **change}
    argv = ["lerobot", "--root", str(root / "recording"), "--output", str(tmp_path / "out"), "--no-progress"]
    for flag, value in options.items():
        if value is not None:
            argv += [flag, str(root / value) if flag == "--calibration" else value]
    assert convert_main(argv) == 2
    assert capsys.readouterr().err.startswith("error: ") and not (tmp_path / "out").exists()
    with pytest.raises(ValueError, match=message):
        from lerobot_a0.convert.cli import build_parser, convert

        convert(build_parser().parse_args(argv))


def test_frames_whose_contact_leaves_the_image_are_dropped_and_reported(so101_recording, tmp_path, capsys):
    root, angles, _, _ = so101_recording
    # A narrow camera on the grasp: the part leaves its view once carried away.
    grasp = _kinematics("so101").forward(angles[15])[:3, 3]
    _calibration(root / "low.json", target=grasp, focal=400.0)
    argv = ["lerobot", "--root", str(root / "recording"), "--robot", "so101", "--camera", "front"]
    argv += ["--calibration", str(root / "low.json"), "--output", str(tmp_path / "out"), "--no-progress"]
    assert convert_main(argv) == 0
    out = capsys.readouterr().out
    assert "episode 0:" in out and "frames dropped (contact point outside the image: frames" in out


@pytest.mark.slow
def test_a_recorded_simulator_set_converts_and_trains_with_lerobot_train(tmp_path):
    """End to end: expert episodes as lerobot-record would write them -> lerobot-a0-convert lerobot
    (console script) -> a few lerobot-train steps of the tiny preset on the result."""
    import subprocess
    import sys
    from pathlib import Path

    from lerobot_a0.benchmarks.tabletop.record import record
    from lerobot_a0.fixtures.plain_recording import plain_copy, recorded_calibration

    bin_dir, env = Path(sys.executable).parent, {**__import__("os").environ, "HF_HUB_OFFLINE": "1"}
    record(tmp_path / "labelled", ["press_button"], "panda", 2, frame_size=64, progress=False)
    names = [f"{joint}.pos" for joint in get_robot_spec("panda").arm_joints] + ["gripper.width"]
    plain_copy(tmp_path / "labelled", tmp_path / "plain", camera="front", state_names=names)
    calibration = recorded_calibration(
        tmp_path / "labelled", tmp_path / "calib.json", camera="front", serial="s"
    )
    converted = tmp_path / "converted"
    command = [bin_dir / "lerobot-a0-convert", "lerobot", "--root", tmp_path / "plain", "--robot", "panda"]
    command += ["--camera", "front", "--calibration", calibration, "--output", converted, "--no-progress"]
    result = subprocess.run(command, env=env, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "written 2 episodes" in result.stdout
    repo = Path(__file__).resolve().parents[1]
    train = [bin_dir / "lerobot-train", f"--config_path={repo / 'configs' / 'a0_tiny.json'}"]
    train += [
        f"--dataset.root={converted}",
        "--dataset.repo_id=local/converted",
        f"--output_dir={tmp_path / 'run'}",
    ]
    train += ["--steps=3", "--batch_size=4", "--save_freq=3", "--log_freq=1", "--policy.push_to_hub=false"]
    result = subprocess.run(train, env=env, capture_output=True, text=True, timeout=900, cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    assert (tmp_path / "run" / "checkpoints" / "000003" / "pretrained_model" / "model.safetensors").is_file()


def test_a_video_recording_converts_like_an_image_one(tmp_path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    angles, opening = _so101_pick(30)
    state = _so101_degrees(angles, opening)
    images = np.zeros((len(state), SIZE, SIZE, 3), dtype=np.uint8)
    images[:, :32] = 200  # a bright upper half survives the codec
    episode = PlainEpisode("pick up the cube", images, state, state)
    root = write_plain_recording(
        tmp_path / "video",
        [episode],
        camera="front",
        image_size=(SIZE, SIZE),
        state_names=SO101_NAMES,
        action_names=SO101_NAMES,
        use_videos=True,
    )
    calibration = _calibration(tmp_path / "calib.json")
    argv = ["lerobot", "--root", str(root), "--robot", "so101", "--camera", "front", "--video"]
    argv += [
        "--calibration",
        str(tmp_path / "calib.json"),
        "--output",
        str(tmp_path / "out"),
        "--no-progress",
    ]
    assert convert_main([*argv, "--grasp-depth", "0"]) == 0
    dataset = LeRobotDataset("local/out", root=tmp_path / "out")
    assert dataset.meta.features["observation.images.front"]["dtype"] == "video"
    frame = dataset[5]["observation.images.front"]
    assert frame[:, :28].mean() > 0.7 and frame[:, 36:].mean() < 0.1
    tcp = _kinematics("so101").forward(angles[15])[:3, 3]
    pixels, _ = project(tcp[None], calibration.intrinsics, calibration.camera_to_base)
    np.testing.assert_allclose(dataset[0][WAYPOINTS][0].numpy(), pixels[0] / SIZE, atol=1e-5)


def _deployment_recording(root, angles, opening, calibration):
    """A run as lerobot-a0-deploy records it (its own writer): predicted waypoints, depth and the
    calibration in every frame, the planner's joint names in radians."""
    from lerobot_a0.deploy.recording import deployment_features, frame_record, open_recording

    spec = get_robot_spec("so101", "builtin")
    names = [f"{joint}.pos" for joint in spec.arm_joints]
    features = deployment_features(
        "front", SIZE, SIZE, 5, [*names, "gripper.width"], [*names, "gripper.close"]
    )
    frames = [
        frame_record(
            "front",
            np.zeros((SIZE, SIZE, 3), np.uint8),
            np.ones((SIZE, SIZE), np.float32),
            [*q, width],
            [*q, 0.0],
            np.full((5, 2), 0.5),  # what the model predicted, not what happened
            calibration.intrinsics,
            calibration.camera_to_base,
            "pick up the cube",
        )
        for q, width in zip(angles, opening, strict=True)
    ]
    with open_recording(root, "local/deploy", 10, features, "a0_so101") as writer:
        writer.add_episode(Episode("deploy_000", "pick up the cube", frames))


def test_a_deployment_recording_converts_with_its_own_calibration(tmp_path, capsys):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    angles, opening = _so101_pick()
    calibration = _calibration(tmp_path / "calib.json")
    _deployment_recording(tmp_path / "run", angles, opening, calibration)
    argv = ["lerobot", "--root", str(tmp_path / "run"), "--robot", "so101", "--camera", "front"]
    argv += ["--no-progress", "--grasp-depth", "0"]
    assert convert_main([*argv, "--output", str(tmp_path / "out")]) == 0
    dataset = LeRobotDataset("local/out", root=tmp_path / "out")
    tcp = _kinematics("so101").forward(angles[15])[:3, 3]
    pixels, _ = project(tcp[None], calibration.intrinsics, calibration.camera_to_base)
    np.testing.assert_allclose(dataset[0][WAYPOINTS][0].numpy(), pixels[0] / SIZE, atol=1e-5)
    assert tuple(dataset[0]["observation.depth"].shape) == (SIZE, SIZE)  # depth passes through
    # A calibration of the camera somewhere else is not the one the run was recorded with.
    _calibration(tmp_path / "moved.json", position=(0.6, 0.1, 0.4))
    moved = [*argv, "--calibration", str(tmp_path / "moved.json"), "--output", str(tmp_path / "out2")]
    assert convert_main(moved) == 2
    assert "is not the calibration this dataset was recorded with" in capsys.readouterr().err


def test_the_lens_model_matches_a_hand_computation():
    from lerobot_a0.camera import project_distorted

    intrinsics, pose = pinhole_intrinsics(100, 110, 32, 30), np.eye(4)
    points = np.array([[0.1, -0.05, 1.0], [0.0, 0.0, 2.0], [0.2, 0.1, -1.0]])
    k1, k2, p1, p2 = -0.2, 0.05, 0.001, -0.002
    pixels, depth = project_distorted(points, intrinsics, [k1, k2, p1, p2], pose)
    x, y = points[0, 0] / points[0, 2], points[0, 1] / points[0, 2]
    r2 = x * x + y * y
    radial = 1 + k1 * r2 + k2 * r2 * r2
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    np.testing.assert_allclose(pixels[0], [100 * xd + 32, 110 * yd + 30], atol=1e-9)
    np.testing.assert_allclose(pixels[1], [32, 30], atol=1e-9)  # the optical axis does not move
    assert depth[2] < 0  # behind the camera: left to the caller, not folded onto the image
    no_lens, _ = project(points, intrinsics, pose)
    np.testing.assert_allclose(project_distorted(points, intrinsics, np.zeros(5), pose)[0], no_lens)
