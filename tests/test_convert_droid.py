"""`lerobot-a0-convert droid` on a tiny dataset in the lerobot/droid_1.0.1 layout (LeRobot v3,
video frames, the port's feature names), written by the tests with LeRobotDataset.create.

The geometry is chosen so the projections are easy by hand: the exterior camera sits 2 m above the
base looking down, rotated by rpy = (pi, 0, pi/2), so a base point (x, y, z) is (y, x, 2 - z) in
the camera frame; with fx = fy = 30, cx = 31.5, cy = 17.5 on 64x36 frames a gripper at z = 0.5 m
projects to (u, v) = (20 y + 31.5, 20 x + 17.5) pixels.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from lerobot_a0.camera import pinhole_intrinsics, project, scale_intrinsics
from lerobot_a0.convert import droid
from lerobot_a0.convert.cli import build_parser, convert
from lerobot_a0.data.writer import EpisodeError, load_bookkeeping

H, W, T = 36, 64, 20
CAMERA_POSE = np.array([0.0, 0.0, 2.0, math.pi, 0.0, math.pi / 2], dtype=np.float32)
# Given for DROID's 320x180 frames; scaled by 1/5 they are fx = fy = 30, cx = 31.5, cy = 17.5 at 64x36.
INTRINSICS = ["150", "150", "159.5", "89.5", "--intrinsics-size", "180", "320"]
CONTACT, RELEASE = 6, 16


def droid_features(image_dtype: str = "video") -> dict:
    axes6 = {"axes": ["x", "y", "z", "roll", "pitch", "yaw"]}
    joints8 = {"axes": [f"joint_{i}" for i in range(7)] + ["gripper"]}
    features = {
        "language_instruction": {"dtype": "string", "shape": (1,), "names": None},
        "language_instruction_2": {"dtype": "string", "shape": (1,), "names": None},
        "language_instruction_3": {"dtype": "string", "shape": (1,), "names": None},
        "observation.state.gripper_position": {
            "dtype": "float32",
            "shape": (1,),
            "names": {"axes": ["gripper"]},
        },
        "observation.state.cartesian_position": {"dtype": "float32", "shape": (6,), "names": axes6},
        "observation.state.joint_position": {"dtype": "float32", "shape": (7,), "names": None},
        "observation.state": {"dtype": "float32", "shape": (8,), "names": joints8},
        "action": {"dtype": "float32", "shape": (8,), "names": joints8},
        "is_episode_successful": {"dtype": "bool", "shape": (1,), "names": None},
    }
    for camera in ("wrist_left", "exterior_1_left", "exterior_2_left"):
        features[f"observation.images.{camera}"] = {
            "dtype": image_dtype,
            "shape": (H, W, 3),
            "names": ["height", "width", "channels"],
        }
        features[f"camera_extrinsics.{camera}"] = {"dtype": "float32", "shape": (6,), "names": axes6}
    return features


def gripper_path(kind: str = "clean") -> np.ndarray:
    """(T, 3) base-frame positions: x = -0.3 + 0.02 t, y = 0.1 - 0.01 t, z = 0.5."""
    t = np.arange(T)
    path = np.stack([-0.3 + 0.02 * t, 0.1 - 0.01 * t, np.full(T, 0.5)], axis=1)
    if kind == "leaves_image":
        path[12:14, 1] = 2.0  # u = 71.5 > 64
    if kind == "behind_camera":
        path[10:12, 2] = 3.0  # above the camera: depth 2 - 3 < 0
    if kind == "nan":
        path[3, 0] = np.nan
    return path


def gripper_closing(closes: bool = True) -> np.ndarray:
    g = np.zeros(T, dtype=np.float32)
    if closes:
        g[CONTACT:RELEASE] = 0.8
    return g


EPISODES = [  # (kind, task, successful, gripper closes)
    ("clean", "put the marker in the cup", True, True),
    ("leaves_image", "wipe the table", True, True),
    ("behind_camera", "open the drawer", True, True),
    ("clean", "stack the blocks", False, True),
    ("clean", "do nothing", True, False),
    ("nan", "broken sensor", True, True),
]


def write_droid(root, image_dtype: str = "video", episodes=EPISODES) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    dataset = LeRobotDataset.create(
        "test/droid",
        fps=15,
        features=droid_features(image_dtype),
        root=root,
        robot_type="Franka",
        use_videos=image_dtype == "video",
    )
    for kind, task, successful, closes in episodes:
        path, g = gripper_path(kind), gripper_closing(closes)
        for t in range(T):
            frame = {
                "language_instruction": task,
                "language_instruction_2": "",
                "language_instruction_3": "",
                "observation.state.gripper_position": g[t : t + 1],
                "observation.state.cartesian_position": np.array([*path[t], 0.0, 0.0, 0.0], dtype=np.float32),
                "observation.state.joint_position": np.zeros(7, np.float32),
                "observation.state": np.array([t, 0, 0, 0, 0, 0, 0, g[t]], dtype=np.float32),
                "action": np.array([t + 1, 0, 0, 0, 0, 0, 0, g[t]], dtype=np.float32),
                "is_episode_successful": np.array([successful]),
                "task": task,
            }
            for camera in ("wrist_left", "exterior_1_left", "exterior_2_left"):
                frame[f"observation.images.{camera}"] = np.full((H, W, 3), 8 * t, dtype=np.uint8)
                frame[f"camera_extrinsics.{camera}"] = CAMERA_POSE
            dataset.add_frame(frame)
        dataset.save_episode()
    dataset.finalize()


@pytest.fixture(scope="module")
def droid_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("droid") / "droid_1.0.1"
    write_droid(root)
    return root


def run(droid_root, output, *extra):
    args = build_parser().parse_args(
        [
            "droid",
            "--root",
            str(droid_root),
            "--output",
            str(output),
            "--no-progress",
            "--intrinsics",
            *INTRINSICS,
            *extra,
        ]
    )
    return convert(args)


def expected_waypoints(path: np.ndarray, frames, stride: int = 5) -> np.ndarray:
    """By hand: frame t's waypoints are the projections of track points max(t, contact) + k stride,
    clipped to the last frame before the release."""
    u = 20 * path[:, 1] + 31.5
    v = 20 * path[:, 0] + 17.5
    rows = []
    for t in frames:
        idx = [min(max(t, CONTACT) + stride * k, RELEASE - 1) for k in range(5)]
        rows.append([[u[j] / W, v[j] / H] for j in idx])
    return np.array(rows, dtype=np.float32)


def read_episodes(root):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    dataset = LeRobotDataset("test/out", root=root)
    out = {}
    for episode, source_id in enumerate(load_bookkeeping(root)["source_ids"]):
        start = int(dataset.meta.episodes["dataset_from_index"][episode])
        stop = int(dataset.meta.episodes["dataset_to_index"][episode])
        out[source_id] = [dataset[i] for i in range(start, stop)]
    return out


def test_euler_convention_is_extrinsic_xyz():
    from scipy.spatial.transform import Rotation

    rpy = np.random.default_rng(0).uniform(-math.pi, math.pi, size=(16, 3))
    np.testing.assert_allclose(
        droid.euler_xyz_to_matrix(rpy), Rotation.from_euler("xyz", rpy).as_matrix(), atol=1e-12
    )


def test_projection_and_contact_by_hand():
    camera = droid.pose_to_matrix(CAMERA_POSE)[None]
    intrinsics = pinhole_intrinsics(30, 30, 31.5, 17.5)
    pixels, depth = project(np.array([[0.1, -0.2, 0.5]]), intrinsics, camera)
    np.testing.assert_allclose(pixels, [[20 * -0.2 + 31.5, 20 * 0.1 + 17.5]], atol=1e-5)  # float32 pi
    np.testing.assert_allclose(depth, [1.5], atol=1e-6)
    assert droid.contact_and_release(np.array([0, 0.1, 0.3, 0.9, 0.2, 0.9]), 0.25) == (2, 4)
    assert droid.contact_and_release(np.array([0, 0.5, 0.6]), 0.25) == (1, 3)
    assert droid.contact_and_release(np.zeros(4), 0.25) is None
    scaled = scale_intrinsics(pinhole_intrinsics(150, 150, 159.5, 89.5), (180, 320), (36, 64))
    np.testing.assert_allclose(scaled, pinhole_intrinsics(30, 30, 31.5, 17.5))


def test_converts_projected_gripper_labels_and_reports_skips(droid_root, tmp_path, capsys):
    summary = run(droid_root, tmp_path / "out")
    printed = capsys.readouterr().out
    assert summary.written == 3
    assert set(summary.failed) == {"episode_000004/exterior_1_left", "episode_000005/exterior_1_left"}
    assert summary.failed["episode_000004/exterior_1_left"] == (
        "the gripper never closes (max observation.state.gripper_position 0.000 < --close-threshold 0.25): "
        "no contact point"
    )
    assert summary.failed["episode_000005/exterior_1_left"] == (
        "the gripper, Cartesian or camera-extrinsics track contains NaN or inf"
    )
    assert "skipped 4 DROID frames: a waypoint leaves the image" in printed
    assert "skipped 9 DROID frames: a waypoint lies behind the camera" in printed
    assert "skipped 1 DROID episodes: not successful (pass --include-failures to keep them)" in printed
    assert "skipped 12 DROID frames: no post-contact label after the gripper reopens" in printed

    episodes = read_episodes(tmp_path / "out")
    clean = episodes["episode_000000/exterior_1_left"]
    assert len(clean) == RELEASE and clean[0]["task"] == "put the marker in the cup"
    waypoints = np.stack([f["observation.waypoints"].numpy() for f in clean])
    np.testing.assert_allclose(waypoints, expected_waypoints(gripper_path(), range(RELEASE)), atol=1e-5)
    assert clean[0]["observation.images.front"].shape == (3, H, W)
    np.testing.assert_allclose(
        clean[0]["observation.camera_intrinsics"].numpy().reshape(3, 3),
        [[30, 0, 31.5], [0, 30, 17.5], [0, 0, 1]],
        atol=1e-5,
    )
    np.testing.assert_allclose(
        clean[0]["observation.camera_extrinsics"].numpy().reshape(4, 4),
        droid.pose_to_matrix(CAMERA_POSE),
        atol=1e-6,
    )

    kept = [t for t in range(RELEASE) if t not in (7, 8, 12, 13)]
    leaves = np.stack(
        [f["observation.waypoints"].numpy() for f in episodes["episode_000001/exterior_1_left"]]
    )
    np.testing.assert_allclose(leaves, expected_waypoints(gripper_path("leaves_image"), kept), atol=1e-5)
    kept = [7, 8, 9, 12, 13, 14, 15]
    behind = np.stack(
        [f["observation.waypoints"].numpy() for f in episodes["episode_000002/exterior_1_left"]]
    )
    np.testing.assert_allclose(behind, expected_waypoints(gripper_path("behind_camera"), kept), atol=1e-5)
    # frames hold the right video frames: frame t was painted 8 t
    assert [
        round(float(f["observation.images.front"].mean()) * 255 / 8)
        for f in episodes["episode_000002/exterior_1_left"]
    ] == kept


def test_options_state_failures_stride_and_resume(droid_root, tmp_path):
    summary = run(
        droid_root,
        tmp_path / "out",
        "--include-failures",
        "--with-state",
        "--frame-stride",
        "4",
        "--stride",
        "4",
        "--max-episodes",
        "4",
    )
    assert summary.written == 4  # the unsuccessful episode 3 is kept
    episodes = read_episodes(tmp_path / "out")
    unsuccessful = episodes["episode_000003/exterior_1_left"]
    assert [int(f["observation.state"][0]) for f in unsuccessful] == [0, 4, 8, 12]
    assert [int(f["action"][0]) for f in unsuccessful] == [1, 5, 9, 13]
    np.testing.assert_allclose(
        np.stack([f["observation.waypoints"].numpy() for f in unsuccessful]),
        expected_waypoints(gripper_path(), [0, 4, 8, 12], stride=4),
        atol=1e-5,
    )
    again = run(
        droid_root,
        tmp_path / "out",
        "--include-failures",
        "--with-state",
        "--frame-stride",
        "4",
        "--stride",
        "4",
        "--resume",
    )
    assert (again.written, again.skipped_existing) == (0, 4)
    assert set(again.failed) == {"episode_000004/exterior_1_left", "episode_000005/exterior_1_left"}


def test_wrong_intrinsics_leave_every_frame_outside(droid_root, tmp_path):
    args = build_parser().parse_args(
        [
            "droid",
            "--root",
            str(droid_root),
            "--output",
            str(tmp_path / "out"),
            "--no-progress",
            "--max-episodes",
            "1",
        ]
    )  # defaults are for 320x180 frames
    summary = convert(args)
    assert summary.failed["episode_000000/exterior_1_left"] == (
        "no frame has all its waypoints in the image (16 leave it, 0 lie behind the camera); "
        "check --intrinsics, --cameras and --tcp-offset"
    )


def test_strict_and_bad_sources(droid_root, tmp_path):
    with pytest.raises(
        EpisodeError, match="episode episode_000004/exterior_1_left: the gripper never closes"
    ):
        run(droid_root, tmp_path / "strict", "--strict")
    with pytest.raises(FileNotFoundError, match="is not a local LeRobot dataset"):
        run(tmp_path / "missing", tmp_path / "out")
    from lerobot_a0.fixtures.synthetic_dataset import make_synthetic_dataset

    make_synthetic_dataset(tmp_path / "synthetic", num_episodes=1, num_frames=2)
    with pytest.raises(ValueError, match="not a DROID dataset in LeRobot format"):
        run(tmp_path / "synthetic", tmp_path / "out2")


def test_png_frames_and_second_camera(tmp_path):
    root = tmp_path / "droid_png"
    write_droid(root, image_dtype="image", episodes=EPISODES[:1])
    summary = run(root, tmp_path / "out", "--cameras", "exterior_2_left", "--camera", "exterior")
    assert summary.written == 1
    frames = read_episodes(tmp_path / "out")["episode_000000/exterior_2_left"]
    assert len(frames) == RELEASE and "observation.images.exterior" in frames[0]
    assert [round(float(f["observation.images.exterior"].mean()) * 255 / 8) for f in frames] == list(
        range(RELEASE)
    )
    info = json.loads((tmp_path / "out" / "meta" / "info.json").read_text())
    assert info["features"]["observation.waypoints"]["info"]["original_image_size"] == {
        "width": W,
        "height": H,
    }


def test_each_camera_gives_its_own_episodes(droid_root, tmp_path):
    summary = run(
        droid_root, tmp_path / "out", "--cameras", "exterior_1_left", "exterior_2_left", "--max-episodes", "2"
    )
    assert summary.written == 2
    assert load_bookkeeping(tmp_path / "out")["source_ids"] == [
        "episode_000000/exterior_1_left",
        "episode_000000/exterior_2_left",
    ]
