"""`lerobot-a0-convert maniskill` on ManiSkill3 demo files (h5 + json) written by the tests in
ManiSkill's layout."""

import json
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from lerobot_a0.camera import opengl_to_opencv
from lerobot_a0.convert import cli
from lerobot_a0.convert.maniskill import quaternion_to_matrix
from lerobot_a0.data.contract import original_image_size
from lerobot_a0.data.writer import BOOKKEEPING_FILE

REPO_ID = "lerobot_a0/maniskill"
W, H = 32, 24
K = np.array([[10.0, 0, 16], [0, 10.0, 12], [0, 0, 1]])
# OpenCV camera 1 m above the table origin, looking straight down: a table point (x, y, 0) lands on
# pixel (16 + 10 x, 12 - 10 y).
CAM_TO_WORLD = np.array([[1.0, 0, 0, 0], [0, -1, 0, 0], [0, 0, -1, 1], [0, 0, 0, 1]])
STEPS = 7  # 6 actions, 7 states and frames
QUARTER_TURN_Z = [np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)]


def _trajectory(
    h5: h5py.File, episode_id: int, positions, *, success=True, quaternion=(1, 0, 0, 0), rgb=True
):
    group = h5.create_group(f"traj_{episode_id}")
    group["actions"] = np.zeros((STEPS - 1, 8), dtype=np.float32)
    group["terminated"] = np.zeros(STEPS - 1, dtype=bool)
    group["truncated"] = np.zeros(STEPS - 1, dtype=bool)
    group["success"] = np.array([False] * (STEPS - 2) + [success])
    cube = np.zeros((STEPS, 13), dtype=np.float32)
    cube[:, :3], cube[:, 3:7] = positions, quaternion
    group["env_states/actors/cube"] = cube
    group["env_states/actors/goal_region"] = np.zeros((STEPS, 13), dtype=np.float32)
    group["env_states/articulations/panda"] = np.zeros((STEPS, 31), dtype=np.float32)
    group["obs/agent/qpos"] = np.zeros((STEPS, 9), dtype=np.float32)
    if rgb:
        frames = np.zeros((STEPS, H, W, 3), dtype=np.uint8)
        frames[..., 0] = (10 * np.arange(STEPS, dtype=np.uint8))[:, None, None]
        group["obs/sensor_data/base_camera/rgb"] = frames
        world_to_camera = np.linalg.inv(CAM_TO_WORLD)[:3]
        group["obs/sensor_param/base_camera/intrinsic_cv"] = np.repeat(K[None], STEPS, 0).astype(np.float32)
        group["obs/sensor_param/base_camera/extrinsic_cv"] = np.repeat(
            world_to_camera[None], STEPS, 0
        ).astype(np.float32)
        # The y/z axis flip is its own inverse, so opengl_to_opencv also turns OpenCV axes into OpenGL's.
        group["obs/sensor_param/base_camera/cam2world_gl"] = np.repeat(
            opengl_to_opencv(CAM_TO_WORLD)[None], STEPS, 0
        ).astype(np.float32)


def write_demos(folder: Path, *, rgb=True, extra_listed=0, nan_pose=False, malformed_entry=False) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "trajectory.rgb.pd_joint_pos.physx_cpu.h5"
    steps = np.arange(STEPS)
    along_x = np.stack([0.1 * steps, 0 * steps, 0 * steps], 1)
    excursion = along_x.copy()
    excursion[1] = [2.0, 0, 0]  # off the image at step 1
    excursion[4] = [0.4, 0, 1.5]  # above (behind) the camera at step 4
    with h5py.File(path, "w") as h5:
        _trajectory(h5, 0, along_x, quaternion=QUARTER_TURN_Z, rgb=rgb)
        _trajectory(h5, 1, excursion, rgb=rgb)
        _trajectory(h5, 2, along_x, success=False, rgb=rgb)
        if nan_pose:
            bad = along_x.copy()
            bad[3] = np.nan
            _trajectory(h5, 3, bad, rgb=rgb)
    ids = [0, 1, 2] + ([3] if nan_pose else []) + list(range(10, 10 + extra_listed))
    episodes = [
        {
            "episode_id": i,
            "episode_seed": i,
            "control_mode": "pd_joint_pos",
            "elapsed_steps": STEPS - 1,
            "reset_kwargs": {"seed": i},
            "success": i != 2,
        }
        for i in ids
    ]
    episodes += [{"episode_seed": 99}] if malformed_entry else []
    path.with_suffix(".json").write_text(
        json.dumps(
            {
                "env_info": {
                    "env_id": "PushCube-v1",
                    "max_episode_steps": 50,
                    "env_kwargs": {
                        "obs_mode": "rgb",
                        "control_mode": "pd_joint_pos",
                        "sim_backend": "physx_cpu",
                    },
                },
                "episodes": episodes,
            }
        )
    )
    return path


@pytest.fixture
def demos(tmp_path):
    path = write_demos(tmp_path / "PushCube-v1")
    camera = tmp_path / "camera.json"
    camera.write_text(json.dumps({"intrinsics": K.tolist(), "extrinsics": CAM_TO_WORLD.tolist()}))
    return path, camera


def run(*argv: str):
    return cli.convert(cli.build_parser().parse_args([*argv, "--no-progress"]))


def waypoints_of(root: Path) -> tuple[LeRobotDataset, np.ndarray]:
    dataset = LeRobotDataset(REPO_ID, root=root)
    return dataset, np.stack([dataset[i]["observation.waypoints"].numpy() for i in range(len(dataset))])


def test_projected_object_track_gives_the_waypoints(demos, tmp_path, capsys):
    path, camera = demos
    out = tmp_path / "out"
    summary = run(
        "maniskill",
        "--trajectory",
        str(path),
        "--actor",
        "cube",
        "--camera-json",
        str(camera),
        "--stride",
        "2",
        "--output",
        str(out),
    )
    # traj_0 keeps its 7 frames; traj_1 loses frames 0, 2, 4 (step 4 behind the camera) and 1 (step 1
    # off the image)
    assert summary.written == 2 and summary.frames == 7 + 3 and not summary.failed
    printed = capsys.readouterr().out
    assert "skipped 1 trajectories: not successful (pass --include-failed to keep them)" in printed
    assert "skipped 3 frames: a waypoint lies behind the camera" in printed
    assert "skipped 1 frames: a waypoint leaves the image" in printed

    dataset, waypoints = waypoints_of(out)
    # step i is at x = 0.1 i -> pixel (16 + i, 12); frame 0 uses steps 0, 2, 4, 6, 6
    np.testing.assert_allclose(
        waypoints[0], np.array([[16, 12], [18, 12], [20, 12], [22, 12], [22, 12]]) / [W, H], atol=1e-6
    )
    np.testing.assert_allclose(waypoints[6], np.tile([22 / W, 12 / H], (5, 1)), atol=1e-6)
    assert [dataset[7 + i]["frame_index"].item() for i in range(3)] == [0, 1, 2]  # traj_1 frames 3, 5, 6
    np.testing.assert_allclose(
        waypoints[7], np.array([[19, 12], [21, 12], [22, 12], [22, 12], [22, 12]]) / [W, H], atol=1e-6
    )
    frame = dataset[8]
    assert frame["task"] == "push the cube to the goal"
    assert round(frame["observation.images.front"][0, 0, 0].item() * 255) == 50  # traj_1 step 5
    np.testing.assert_allclose(frame["observation.camera_intrinsics"].numpy(), K.reshape(9), atol=1e-6)
    np.testing.assert_allclose(
        frame["observation.camera_extrinsics"].numpy(), CAM_TO_WORLD.reshape(16), atol=1e-6
    )
    assert json.loads((out / BOOKKEEPING_FILE).read_text())["source_ids"] == [
        "maniskill/PushCube-v1/trajectory.rgb.pd_joint_pos.physx_cpu/traj_0",
        "maniskill/PushCube-v1/trajectory.rgb.pd_joint_pos.physx_cpu/traj_1",
    ]


def test_every_way_of_giving_the_camera_agrees(demos, tmp_path):
    path, camera = demos
    base = ["maniskill", "--trajectory", str(path), "--actor", "cube"]
    run(*base, "--camera-json", str(camera), "--output", str(tmp_path / "json"))
    gl = opengl_to_opencv(CAM_TO_WORLD).reshape(16).astype(str).tolist()  # OpenCV -> OpenGL: the same flip
    run(
        *base,
        "--intrinsics",
        "10",
        "10",
        "16",
        "12",
        "--extrinsics",
        *gl,
        "--extrinsics-convention",
        "opengl",
        "--output",
        str(tmp_path / "cli"),
    )
    run(*base, "--camera-from-obs", "--output", str(tmp_path / "obs"))
    _, expected = waypoints_of(tmp_path / "json")
    np.testing.assert_allclose(waypoints_of(tmp_path / "cli")[1], expected, atol=1e-6)
    np.testing.assert_allclose(waypoints_of(tmp_path / "obs")[1], expected, atol=1e-5)


def test_point_offset_rotates_with_the_object_and_failed_demos_on_request(demos, tmp_path):
    path, camera = demos
    out = tmp_path / "offset"
    summary = run(
        "maniskill",
        "--trajectory",
        str(path),
        "--actor",
        "cube",
        "--camera-json",
        str(camera),
        "--point-offset",
        "0.1",
        "0",
        "0",
        "--include-failed",
        "--max-episodes",
        "3",
        "--output",
        str(out),
    )
    assert summary.written == 3
    _, waypoints = waypoints_of(out)
    # traj_0 is turned 90 deg about z: the offset (0.1, 0, 0) points along +y -> pixel row 12 - 1
    np.testing.assert_allclose(waypoints[0, :, 1], np.full(5, 11 / H), atol=1e-6)
    np.testing.assert_allclose(
        quaternion_to_matrix(np.array([QUARTER_TURN_Z])) @ [0.1, 0, 0], [[0, 0.1, 0]], atol=1e-9
    )


def _video(path: Path, steps: int) -> None:
    import av

    path.parent.mkdir(parents=True, exist_ok=True)
    with av.open(str(path), "w") as container:
        stream = container.add_stream("mpeg4", rate=20)
        stream.width, stream.height, stream.pix_fmt = W, H, "yuv420p"
        for step in range(steps):
            frame = av.VideoFrame.from_ndarray(np.full((H, W, 3), 30 * step, dtype=np.uint8), format="rgb24")
            container.mux(stream.encode(frame))
        container.mux(stream.encode())


def test_rendered_videos_give_the_frames(demos, tmp_path):
    _, camera = demos
    state_only = write_demos(tmp_path / "state-only", rgb=False)
    videos = tmp_path / "videos"
    _video(videos / "0.mp4", STEPS)  # traj_1's video is cut short; traj_2 did not succeed
    _video(videos / "1.mp4", STEPS)
    (videos / "1.mp4").write_bytes((videos / "1.mp4").read_bytes()[:300])
    summary = run(
        "maniskill",
        "--trajectory",
        str(state_only),
        "--actor",
        "cube",
        "--camera-json",
        str(camera),
        "--videos",
        str(videos),
        "--stride",
        "2",
        "--output",
        str(tmp_path / "out"),
    )
    assert summary.written == 1 and summary.frames == STEPS
    assert summary.failed == {
        "maniskill/PushCube-v1/trajectory.rgb.pd_joint_pos.physx_cpu/traj_1": (
            f"video {videos / '1.mp4'} has no video stream: it is corrupt or truncated; render it again"
        )
    }
    dataset, waypoints = waypoints_of(tmp_path / "out")
    np.testing.assert_allclose(
        waypoints[0], np.array([[16, 12], [18, 12], [20, 12], [22, 12], [22, 12]]) / [W, H], atol=1e-6
    )
    grey = [dataset[i]["observation.images.front"].mean().item() * 255 for i in range(STEPS)]
    np.testing.assert_allclose(grey, 30 * np.arange(STEPS), atol=4)  # each video frame matches its env state


def test_resize_scales_the_stored_intrinsics(demos, tmp_path):
    path, camera = demos
    out = tmp_path / "small"
    run(
        "maniskill",
        "--trajectory",
        str(path),
        "--actor",
        "cube",
        "--camera-json",
        str(camera),
        "--resize",
        "12",
        "16",
        "--max-episodes",
        "1",
        "--output",
        str(out),
    )
    dataset, waypoints = waypoints_of(out)
    assert dataset.meta.shapes["observation.images.front"] == (12, 16, 3)
    assert original_image_size(dataset.meta.features, "observation.images.front") == (
        (W, H),
        "recorded by the converter",
    )
    np.testing.assert_allclose(
        dataset[0]["observation.camera_intrinsics"].numpy(), [5, 0, 8, 0, 5, 6, 0, 0, 1], atol=1e-6
    )
    np.testing.assert_allclose(waypoints[0, 0], [16 / W, 12 / H], atol=1e-6)  # normalised labels unchanged


def test_resume_and_per_trajectory_failures(tmp_path):
    path = write_demos(tmp_path / "demos", extra_listed=1, nan_pose=True, malformed_entry=True)
    camera = tmp_path / "camera.json"
    camera.write_text(
        json.dumps(
            {"intrinsics": {"fx": 10, "fy": 10, "cx": 16, "cy": 12}, "extrinsics": CAM_TO_WORLD.tolist()}
        )
    )
    args = [
        "maniskill",
        "--trajectory",
        str(path),
        "--actor",
        "cube",
        "--camera-json",
        str(camera),
        "--output",
        str(tmp_path / "out"),
    ]
    assert run(*args, "--max-episodes", "1").written == 1
    summary = run(*args, "--resume")
    prefix = "maniskill/PushCube-v1/trajectory.rgb.pd_joint_pos.physx_cpu"
    assert summary.skipped_existing == 1 and summary.written == 1
    assert summary.failed == {
        f"{prefix}/traj_3": "traj_3: the pose of actor 'cube' is NaN at step(s) [3]",
        f"{prefix}/traj_10": (
            "traj_10 is listed in trajectory.rgb.pd_joint_pos.physx_cpu.json but missing from "
            "trajectory.rgb.pd_joint_pos.physx_cpu.h5 (the file may be truncated)"
        ),
        f"{prefix}/episodes[5]": "episodes[5] of the JSON is malformed (KeyError('episode_id'))",
    }
    assert LeRobotDataset(REPO_ID, root=tmp_path / "out").meta.total_episodes == 2


def test_source_errors_are_clear(demos, tmp_path, capsys):
    path, camera = demos
    base = ["maniskill", "--actor", "cube", "--camera-json", str(camera), "--no-progress"]

    truncated = tmp_path / "truncated" / path.name
    truncated.parent.mkdir()
    truncated.write_bytes(path.read_bytes()[:4000])
    truncated.with_suffix(".json").write_text(path.with_suffix(".json").read_text())
    assert cli.main([*base, "--trajectory", str(truncated), "--output", str(tmp_path / "a")]) == 2
    err = capsys.readouterr().err
    assert (
        err.startswith(f"error: {truncated} cannot be read as HDF5 (")
        and "The file is corrupt or truncated" in err
    )

    assert (
        cli.main(
            [
                "maniskill",
                "--trajectory",
                str(path),
                "--actor",
                "peg",
                "--camera-json",
                str(camera),
                "--output",
                str(tmp_path / "b"),
                "--no-progress",
            ]
        )
        == 2
    )
    assert (
        "error: Actor 'peg' is not in /traj_0/env_states/actors of trajectory.rgb.pd_joint_pos.physx_cpu.h5; "
        "its actors are ['cube', 'goal_region']"
    ) in capsys.readouterr().err

    no_rgb = write_demos(tmp_path / "state-only", rgb=False)
    assert cli.main([*base, "--trajectory", str(no_rgb), "--output", str(tmp_path / "c")]) == 2
    assert (
        "stores no RGB frames (no obs/sensor_data/<camera>/rgb in /traj_0); replay the demos"
        in capsys.readouterr().err
    )

    assert (
        cli.main(
            [
                "maniskill",
                "--trajectory",
                str(path),
                "--actor",
                "cube",
                "--output",
                str(tmp_path / "d"),
                "--no-progress",
            ]
        )
        == 2
    )
    assert "error: Give the camera that took the frames: --camera-json FILE" in capsys.readouterr().err

    (tmp_path / "exists").mkdir()
    assert cli.main([*base, "--trajectory", str(path), "--output", str(tmp_path / "exists")]) == 2
    assert "already exists. Pass resume=True (CLI: --resume)" in capsys.readouterr().err


@pytest.mark.slow
def test_console_script_writes_a_video_dataset(demos, tmp_path):
    path, camera = demos
    script = Path(sys.executable).with_name("lerobot-a0-convert")
    out = tmp_path / "video"
    done = subprocess.run(
        [
            str(script),
            "maniskill",
            "--trajectory",
            str(path),
            "--actor",
            "cube",
            "--camera-from-obs",
            "--video",
            "--output",
            str(out),
            "--no-progress",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert "skipped 1 trajectories: not successful" in done.stdout
    dataset, waypoints = waypoints_of(out)
    assert (
        dataset.meta.total_episodes == 2
        and dataset.meta.features["observation.images.front"]["dtype"] == "video"
    )
    np.testing.assert_allclose(waypoints[0, 0], [16 / W, 12 / H], atol=1e-5)
