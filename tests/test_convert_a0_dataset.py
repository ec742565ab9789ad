"""`lerobot-a0-convert a0-dataset` on a tiny A0-Dataset written by the tests in the authors' layout."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from PIL import Image

from lerobot_a0.convert import cli
from lerobot_a0.convert.a0_dataset import episodes, hoi4d_frame
from lerobot_a0.data import load_split, waypoints_from_track
from lerobot_a0.data.contract import original_image_size
from lerobot_a0.data.writer import BOOKKEEPING_FILE

REPO_ID = "lerobot_a0/a0-dataset"
DROID_W, DROID_H = 32, 18
HOI4D_W, HOI4D_H = 24, 12
HOI4D_VIDEO = "ZY20210800001/H1/C1/N01/S1/s01/T1"


def _image(path: Path, value: int, width: int, height: int) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    pixels = np.zeros((height, width, 3), dtype=np.uint8)
    pixels[..., 0], pixels[..., 1] = value, np.arange(width, dtype=np.uint8)[None] * 4
    Image.fromarray(pixels).save(path)


def _droid_episode(folder: Path, name: str, track, *, start, end, instructions, **metadata) -> None:
    frames = [f"frames/{name}/{i:03d}.png" for i in range(len(track))]
    for i, frame in enumerate(frames):
        _image(folder / frame, 10 * i, DROID_W, DROID_H)
    label = {
        "metadata": {"validRange": {"start": start, "end": end}, "instructions": instructions, **metadata},
        "waypoints2d": track,
        "cam_highs": frames,
    }
    (folder / f"{name}.json").write_text(json.dumps(label))


def droid_track(n=10):
    return [[0.1 + 0.05 * i, 0.2 + 0.02 * i] for i in range(n)]


@pytest.fixture
def a0_root(tmp_path) -> Path:
    """An A0-Dataset folder with droid-cotrack, maniskill, hoi4d_metadata, hoi4d_frame and HOI4D_release."""
    root = tmp_path / "A0-Dataset"
    _write_droid_cotrack(root / "droid-cotrack")
    _write_maniskill(root / "maniskill" / "PushCube")
    _write_hoi4d_metadata(root)
    _write_hoi4d_frame(root / "hoi4d_frame")
    return root


def _write_droid_cotrack(droid: Path) -> None:
    _droid_episode(
        droid,
        "episode_0",
        droid_track(),
        start=1,
        end=8,
        instructions=["open the drawer", "", "pull the drawer open"],
    )
    _droid_episode(droid, "episode_1", droid_track(6), start=0, end=5, instructions=["x"], is_valid=False)
    nan_track = droid_track()
    nan_track[3] = None
    _droid_episode(droid, "episode_2", nan_track, start=0, end=9, instructions=["wipe the table"])
    (droid / "episode_3.json").write_text('{"metadata": {"validRange": {"start": 0,')  # truncated download
    away = [[0.5, 0.5]] * 10
    away[5] = [1.0625, 0.5]  # the tracked point leaves the image at frame 5 only
    _droid_episode(droid, "episode_4", away, start=0, end=9, instructions="close the lid")
    _droid_episode(droid, "episode_5", droid_track(), start=0, end=9, instructions=["stack the cups"])
    broken = droid / "frames/episode_5/002.png"
    broken.write_bytes(broken.read_bytes()[:60])
    (droid / "train_test_split.json").write_text(
        json.dumps({"train": ["episode_2.json"], "test": ["episode_0.json"]})
    )


def _write_maniskill(maniskill: Path) -> None:
    frames = [f"images/out_0/{i:03d}.png" for i in range(6)]
    for i, frame in enumerate(frames):
        _image(maniskill / frame, 20 * i, 16, 16)
    track = [[2 + i, 4 + 2 * i] for i in range(6)]  # pixels, starting at validRange.start = 3
    (maniskill / "label").mkdir(parents=True)
    (maniskill / "label" / "out_0.json").write_text(
        json.dumps(
            {
                "metadata": {
                    "validRange": {"start": 3, "end": 8},
                    "instructions": "push the cube to the goal",
                },
                "waypoints2d": track,
                "cam_highs": frames,
            }
        )
    )


def _write_hoi4d_metadata(root: Path) -> None:
    """The hoi4d_metadata subset and the HOI4D_release frames it points at."""
    release = root / "HOI4D_release" / HOI4D_VIDEO / "align_rgb"
    for i in range(20):
        _image(release / f"{i:05d}.jpg", 10 * i, HOI4D_W, HOI4D_H)
    metadata = root / "hoi4d_metadata" / HOI4D_VIDEO
    metadata.mkdir(parents=True)
    centres = [
        {"frame_index": i, "center": None if i == 15 else [10 + i, 5], "event": None} for i in range(20)
    ]
    events = [
        {"id": 0, "event": "Reachout", "start_frame": 0, "end_frame": 3},
        {"id": 1, "event": "Pushing", "start_frame": 2, "end_frame": 12},
        {"id": 2, "event": "Pulling", "start_frame": 13, "end_frame": 19},
        {"id": 3, "event": "Grasp", "start_frame": 0, "end_frame": 4},
    ]
    (metadata / "metadata.json").write_text(
        json.dumps(
            {
                "image_dir": f"{HOI4D_VIDEO}/align_rgb",
                "label_name": "toy car",
                "task_name": "push toy car",
                "frames": centres,
                "events_frame": events,
            }
        )
    )


def _write_hoi4d_frame(frame_root: Path) -> None:
    entry = {"index": HOI4D_VIDEO, "img": 3, "kpst_part": "", "instruction": ""}
    (frame_root / "HOI4D_points_molmo" / "val").mkdir(parents=True)
    (frame_root / "HOI4D_points_molmo" / "test").mkdir(parents=True)
    (frame_root / HOI4D_FRAME_METADATA).write_text(
        json.dumps(
            {
                "train": [dict(entry, id=1, action="pickup", object="Bottle")],
                "val": [
                    dict(
                        entry,
                        id=2,
                        action="open",
                        object="Storage Furniture",
                        kpst_part="Drawer of the Body of the Cabinet",
                    )
                ],
                "test": [dict(entry, id=3, action="pickup", object="Mug", instruction="grab the mug")],
            }
        )
    )
    (frame_root / hoi4d_frame.HOI4D_FRAME_CSV).write_text(
        "id,molmo,manual,base,instruction\n1,0,0,1,\n2,1,0,0,\n3,0,1,0,lift the mug\n4,0,0,0,\n"
    )
    base = frame_root / "HOI4D_points" / "train" / HOI4D_VIDEO / "00003"
    base.mkdir(parents=True)
    four = np.array([[0, 0], [4, 2], [8, 4], [12, 6]], dtype=np.float64)
    np.save(base / "points2d.npy", np.stack([four] * 5))  # (5, 4, 2): the authors read [0]
    np.save(frame_root / "HOI4D_points_molmo" / "val" / "2_points2d_molmo.npy", four + 1)
    np.save(frame_root / "HOI4D_points_molmo" / "test" / "3_points2d_manual.npy", four + 2)


HOI4D_FRAME_METADATA = hoi4d_frame.HOI4D_FRAME_METADATA


def run(*argv: str):
    return cli.convert(cli.build_parser().parse_args([*argv, "--no-progress"]))


def labels_of(root: Path):
    dataset = LeRobotDataset(REPO_ID, root=root)
    return dataset, [dataset[i] for i in range(len(dataset))]


def test_droid_cotrack_labels_instructions_and_skips(a0_root, tmp_path, capsys):
    out = tmp_path / "droid"
    summary = run(
        "a0-dataset",
        "--root",
        str(a0_root),
        "--subset",
        "droid-cotrack",
        "--stride",
        "2",
        "--output",
        str(out),
    )

    assert summary.written == 2 and summary.frames == 8 + 7
    assert summary.failed["droid-cotrack/episode_2"].endswith(
        "the 2-D track is NaN or missing at frame(s) [3], which this episode's waypoints need; the episode "
        "cannot be labelled"
    )
    assert "episode_3.json is corrupt or truncated (Expecting" in summary.failed["droid-cotrack/episode_3"]
    assert summary.failed["droid-cotrack/episode_5"].startswith(
        f"image {a0_root / 'droid-cotrack/frames/episode_5/002.png'} is corrupt or truncated"
    )
    printed = capsys.readouterr().out
    assert "skipped 1 episodes: marked metadata.is_valid = false by the authors" in printed
    assert "skipped 3 frames: a waypoint leaves the image" in printed

    dataset, frames = labels_of(out)
    assert dataset.meta.total_episodes == 2 and dataset.meta.shapes["observation.images.front"] == (
        DROID_H,
        DROID_W,
        3,
    )
    # Frame 0 is track frame 1 (validRange.start): points 1, 3, 5, 7, 9 of the normalised track.
    expected = np.array([[0.1 + 0.05 * i, 0.2 + 0.02 * i] for i in (1, 3, 5, 7, 9)])
    np.testing.assert_allclose(frames[0]["observation.waypoints"].numpy(), expected, atol=1e-6)
    # The last frame (validRange.end = 8) pads with the track's last point.
    expected = np.array([[0.1 + 0.05 * i, 0.2 + 0.02 * i] for i in (8, 9, 9, 9, 9)])
    np.testing.assert_allclose(frames[7]["observation.waypoints"].numpy(), expected, atol=1e-6)
    for t in range(8):  # the shared definition of the paper's waypoints agrees
        np.testing.assert_allclose(
            frames[t]["observation.waypoints"].numpy(),
            waypoints_from_track(np.array(droid_track()), t + 1, 1, 1, stride=2),
            atol=1e-6,
        )
    np.testing.assert_array_equal(frames[0]["observation.waypoints_mask"].numpy(), np.ones(5))
    assert [frames[t]["task"] for t in range(3)] == [
        "open the drawer",
        "pull the drawer open",
        "open the drawer",
    ]
    image = (frames[2]["observation.images.front"].numpy() * 255).round().astype(np.uint8)
    assert image[0].max() == 30 and image[1, 0, 3] == 12  # track frame 3 (red 30, green 4 * x)
    # episode_4 keeps frames 0, 2, 4, 6, 7, 8, 9: frames 1, 3, 5 would need the point outside the image.
    assert [frames[8 + i]["frame_index"].item() for i in range(7)] == list(range(7))
    assert all(frames[8 + i]["task"] == "close the lid" for i in range(7))
    bookkeeping = json.loads((out / BOOKKEEPING_FILE).read_text())
    assert bookkeeping["source_ids"] == ["droid-cotrack/episode_0", "droid-cotrack/episode_4"]


def test_authors_test_split_and_first_instruction(a0_root, tmp_path):
    out = tmp_path / "droid-test"
    summary = run(
        "a0-dataset",
        "--root",
        str(a0_root),
        "--subset",
        "droid-cotrack",
        "--split",
        "test",
        "--instructions",
        "first",
        "--output",
        str(out),
    )
    assert summary.written == 1 and not summary.failed
    _, frames = labels_of(out)
    assert {frame["task"] for frame in frames} == {"open the drawer"}
    # default stride 5: frame 0 (track frame 1) uses points 1, 6, 9, 9, 9
    expected = np.array([[0.1 + 0.05 * i, 0.2 + 0.02 * i] for i in (1, 6, 9, 9, 9)])
    np.testing.assert_allclose(frames[0]["observation.waypoints"].numpy(), expected, atol=1e-6)


def test_maniskill_labels_are_normalised_by_the_frame_size(a0_root, tmp_path):
    out = tmp_path / "maniskill"
    summary = run(
        "a0-dataset",
        "--root",
        str(a0_root),
        "--subset",
        "maniskill",
        "--stride",
        "1",
        "--last-at-track-end",
        "--output",
        str(out),
    )
    assert summary.written == 1 and summary.frames == 6
    dataset, frames = labels_of(out)
    # Track points 0, 1, 2, 3 and the track's final point 5, in pixels of the 16 x 16 frames.
    expected = np.array([[2, 4], [3, 6], [4, 8], [5, 10], [7, 14]]) / 16
    np.testing.assert_allclose(frames[0]["observation.waypoints"].numpy(), expected, atol=1e-6)
    assert frames[0]["task"] == "push the cube to the goal"
    assert json.loads((out / BOOKKEEPING_FILE).read_text())["source_ids"] == ["maniskill/PushCube/out_0"]


def test_resize_keeps_normalised_labels(a0_root, tmp_path):
    out = tmp_path / "maniskill-small"
    run(
        "a0-dataset",
        "--root",
        str(a0_root),
        "--subset",
        "maniskill",
        "--stride",
        "2",
        "--resize",
        "8",
        "12",
        "--output",
        str(out),
    )
    dataset, frames = labels_of(out)
    assert dataset.meta.shapes["observation.images.front"] == (8, 12, 3)
    assert original_image_size(dataset.meta.features, "observation.images.front") == (
        (16, 16),
        "recorded by the converter",
    )
    expected = np.array([[2, 4], [4, 8], [6, 12], [7, 14], [7, 14]]) / 16
    np.testing.assert_allclose(frames[0]["observation.waypoints"].numpy(), expected, atol=1e-6)


def test_hoi4d_events_become_episodes(a0_root, tmp_path, capsys):
    out = tmp_path / "hoi4d"
    summary = run(
        "a0-dataset", "--root", str(a0_root), "--subset", "hoi4d", "--stride", "2", "--output", str(out)
    )
    source = f"hoi4d/{HOI4D_VIDEO}"
    assert summary.written == 1 and summary.frames == 11
    assert summary.failed == {
        f"{source}/event2": (
            f"label file {a0_root / 'hoi4d_metadata' / HOI4D_VIDEO / 'metadata.json'}: event 'Pulling' "
            "(frames 13-19) has no mask centre at frame(s) [15]; the episode cannot be labelled"
        )
    }
    printed = capsys.readouterr().out
    assert "skipped 1 episodes: HOI4D events rest / Reachout / Stop" in printed
    assert "skipped 1 episodes: HOI4D segments shorter than 7 frames" in printed
    _, frames = labels_of(out)
    assert frames[0]["task"] == "Task: push toy car. Pushing toy car."
    # Frame 2 starts the segment: centres of frames 2, 4, 6, 8, 10 are x = 12 ... 20, y = 5.
    expected = np.array(
        [[12 / 24, 5 / 12], [14 / 24, 5 / 12], [16 / 24, 5 / 12], [18 / 24, 5 / 12], [20 / 24, 5 / 12]]
    )
    np.testing.assert_allclose(frames[0]["observation.waypoints"].numpy(), expected, atol=1e-6)
    # The stride stops at the segment's end (frame 12, x = 22), not in the next action.
    np.testing.assert_allclose(
        frames[8]["observation.waypoints"].numpy()[:, 0], np.array([20, 22, 22, 22, 22]) / 24, atol=1e-6
    )


def test_hoi4d_segment_end_sampling_matches_the_authors(a0_root, tmp_path):
    out = tmp_path / "hoi4d-linspace"
    run(
        "a0-dataset",
        "--root",
        str(a0_root),
        "--subset",
        "hoi4d",
        "--sampling",
        "segment-end",
        "--output",
        str(out),
    )
    _, frames = labels_of(out)
    # linspace(2, 12, 5) = 2, 4.5, 7, 9.5, 12 -> frames 2, 4, 7, 9, 12 -> x = 12, 14, 17, 19, 22
    np.testing.assert_allclose(
        frames[0]["observation.waypoints"].numpy()[:, 0], np.array([12, 14, 17, 19, 22]) / 24, atol=1e-6
    )


def test_hoi4d_frame_points_sources_and_instructions(a0_root, tmp_path, capsys):
    out = tmp_path / "hoi4d-frame"
    summary = run("a0-dataset", "--root", str(a0_root), "--subset", "hoi4d-frame", "--output", str(out))
    assert summary.written == 3 and summary.frames == 3
    assert "skipped 1 samples: not accepted in HOI4D_points_rectification.csv" in capsys.readouterr().out
    dataset, frames = labels_of(out)
    assert [f["task"] for f in frames] == [
        "pick up the bottle",
        "open the drawer of the cabinet body in the storage furniture.",
        "lift the mug",
    ]
    # The midpoint joins the last two.
    five = np.array([[0, 0], [4, 2], [8, 4], [10, 5], [12, 6]], dtype=np.float64)
    for frame, offset in zip(frames, (0, 1, 2), strict=True):
        np.testing.assert_allclose(
            frame["observation.waypoints"].numpy(), (five + offset) / [24, 12], atol=1e-6
        )
    out_test = tmp_path / "hoi4d-frame-test"
    assert (
        run(
            "a0-dataset",
            "--root",
            str(a0_root),
            "--subset",
            "hoi4d-frame",
            "--split",
            "test",
            "--output",
            str(out_test),
        ).written
        == 1
    )
    assert json.loads((out_test / BOOKKEEPING_FILE).read_text())["source_ids"] == ["hoi4d-frame/3"]


def test_resume_and_interrupted_run(a0_root, tmp_path, monkeypatch):
    out = tmp_path / "droid"
    args = ["a0-dataset", "--root", str(a0_root), "--subset", "droid-cotrack", "--output", str(out)]
    assert run(*args, "--max-episodes", "1").written == 1

    calls = {"n": 0}
    real_load = episodes.load_rgb

    def interrupt_in_episode_4(path):
        if "episode_4" in str(path):
            calls["n"] += 1
            if calls["n"] == 3:
                raise KeyboardInterrupt
        return real_load(path)

    monkeypatch.setattr(episodes, "load_rgb", interrupt_in_episode_4)
    with pytest.raises(KeyboardInterrupt):
        run(*args, "--resume")
    dataset, _ = labels_of(out)  # the interrupted run left a dataset that loads, without a half episode
    assert dataset.meta.total_episodes == 1 and len(dataset) == 8

    monkeypatch.setattr(episodes, "load_rgb", real_load)
    summary = run(*args, "--resume")
    assert summary.skipped_existing == 1 and summary.written == 1 and len(summary.failed) == 3
    dataset, _ = labels_of(out)
    # default stride 5: only frames 0 and 5 of episode_4 need the point outside the image
    assert dataset.meta.total_episodes == 2 and len(dataset) == 8 + 8
    assert sorted(load_split(out, "train") + load_split(out, "test")) == [0, 1]


def test_existing_output_strict_and_missing_folder_errors(a0_root, tmp_path, capsys):
    out = tmp_path / "exists"
    out.mkdir()
    base = ["a0-dataset", "--root", str(a0_root), "--no-progress"]
    assert cli.main([*base, "--subset", "droid-cotrack", "--output", str(out)]) == 2
    assert (
        f"error: Output folder {out} already exists. Pass resume=True (CLI: --resume)"
        in capsys.readouterr().err
    )

    assert (
        cli.main([*base, "--subset", "droid-cotrack", "--strict", "--output", str(tmp_path / "strict")]) == 2
    )
    assert "error: episode droid-cotrack/episode_2: label file" in capsys.readouterr().err

    assert cli.main([*base, "--subset", "droid-molmo-sam2", "--output", str(tmp_path / "none")]) == 2
    assert (
        f"error: A0-Dataset folder {a0_root / 'droid_molmo_sam2'} not found: unzip the 'droid_molmo_sam2' "
        "archive" in capsys.readouterr().err
    )

    assert (
        cli.main([*base, "--subset", "maniskill", "--split", "test", "--output", str(tmp_path / "nosplit")])
        == 2
    )
    assert "--split test needs the authors' split file" in capsys.readouterr().err


def test_hoi4d_frames_need_the_release_folder(a0_root, tmp_path, capsys):
    code = cli.main(
        [
            "a0-dataset",
            "--root",
            str(a0_root),
            "--subset",
            "hoi4d",
            "--hoi4d-release",
            str(tmp_path / "nowhere"),
            "--output",
            str(tmp_path / "x"),
            "--no-progress",
        ]
    )
    assert code == 2
    assert f"error: HOI4D frames folder {tmp_path / 'nowhere'} not found" in capsys.readouterr().err


@pytest.mark.slow
def test_console_script_writes_a_video_dataset(a0_root, tmp_path):
    script = Path(sys.executable).with_name("lerobot-a0-convert")
    out = tmp_path / "video"
    # --resize: LeRobot's AV1 encoder (SVT-AV1) dies with SIGFPE on frames narrower than 32 px.
    done = subprocess.run(
        [
            str(script),
            "a0-dataset",
            "--root",
            str(a0_root),
            "--subset",
            "maniskill",
            "--video",
            "--resize",
            "32",
            "32",
            "--output",
            str(out),
            "--no-progress",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert "written 1 episodes (6 frames)" in done.stdout
    dataset, frames = labels_of(out)
    assert dataset.meta.features["observation.images.front"]["dtype"] == "video"
    np.testing.assert_allclose(frames[0]["observation.waypoints"].numpy()[0], [2 / 16, 4 / 16], atol=1e-6)
