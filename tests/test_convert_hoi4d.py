"""`lerobot-a0-convert hoi4d` on tiny sequences in HOI4D's on-disk layout, written by the tests:
an mp4 (PyAV), colour-coded PNG part masks and action/color.json in both of HOI4D's variants."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import av
import numpy as np
import pytest
from PIL import Image

from lerobot_a0.convert.cli import build_parser, convert
from lerobot_a0.convert.hoi4d.categories import CATEGORIES, event_verb, palette_color
from lerobot_a0.convert.hoi4d.episodes import fill_track
from lerobot_a0.data.writer import EpisodeError, load_bookkeeping

W, H = 64, 36
BOTTLE = "ZY20210800001/H1/C5/N10/S100/s01/T1"  # C5 Bottle: the object is part 1, colour (128, 0, 0)
DRAWER = "ZY20210800002/H2/C4/N20/S200/s02/T1"  # C4 T1 "Open and close the drawer": part 4, (0, 0, 128)
RED, GREEN, BLUE = (128, 0, 0), (0, 128, 0), (0, 0, 128)


def write_video(path: Path, frames: list[np.ndarray], rate: int = 10) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with av.open(str(path), "w") as container:
        stream = container.add_stream("mpeg4", rate=rate)
        stream.width, stream.height, stream.pix_fmt = W, H, "yuv420p"
        for image in frames:
            for packet in stream.encode(av.VideoFrame.from_ndarray(image, format="rgb24")):
                container.mux(packet)
        for packet in stream.encode():
            container.mux(packet)


def write_mask(path: Path, boxes: list[tuple[tuple[int, int, int], int, int, int, int]]) -> None:
    """boxes: (colour, x0, x1, y0, y1), inclusive pixel ranges."""
    mask = np.zeros((H, W, 3), dtype=np.uint8)
    for color, x0, x1, y0, y1 in boxes:
        mask[y0 : y1 + 1, x0 : x1 + 1] = color
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(mask).save(path)


def frames_of(n: int) -> list[np.ndarray]:
    return [np.full((H, W, 3), 10 * i, dtype=np.uint8) for i in range(n)]


def make_bottle(root: Path, *, skip_masks=(7,), drop_object_in=()) -> None:
    """20 frames at 10 fps (duration 2 s). The bottle is a 5x5 box at x = 10+f..14+f, y = 8..12,
    centroid (12 + f, 10); the hand (part 2) is painted next to it and must be ignored."""
    seq = root / BOTTLE
    write_video(seq / "align_rgb" / "image.mp4", frames_of(20))
    for f in range(20):
        if f in skip_masks:
            continue  # a missing mask file: a gap the converter interpolates
        boxes = [(GREEN, 40, 50, 20, 30)]
        if f not in drop_object_in:
            boxes.append((RED, 10 + f, 14 + f, 8, 12))
        write_mask(seq / "2Dseg" / "mask" / f"{f:05d}.png", boxes)
    (seq / "action").mkdir(parents=True)
    (seq / "action" / "color.json").write_text(
        json.dumps(
            {
                "info": {"duration": 2.0},
                "events": [
                    {"id": 1, "event": "Reachout", "startTime": 0.0, "endTime": 0.4},
                    {"id": 2, "event": "Pickup", "startTime": 0.4, "endTime": 1.4},
                    {"id": 3, "event": "putdown", "startTime": 1.4, "endTime": 2.0},
                ],
            }
        )
    )


def make_drawer(root: Path) -> None:
    """The markResult variant of color.json, masks in 2Dseg/shift_mask. The drawer (part 4) is a
    box x = 30..39, y = 5+f..9+f, centroid (34.5, 7 + f); the door (part 1) is a distractor."""
    seq = root / DRAWER
    write_video(seq / "align_rgb" / "image.mp4", frames_of(20))
    for f in range(20):
        write_mask(
            seq / "2Dseg" / "shift_mask" / f"{f:05d}.png", [(RED, 0, 5, 0, 5), (BLUE, 30, 39, 5 + f, 9 + f)]
        )
    (seq / "action").mkdir(parents=True)
    (seq / "action" / "color.json").write_text(
        json.dumps(
            {
                "info": {"Duration": 2.0},
                "markResult": {
                    "marks": [
                        {"event": "open", "hdTimeStart": 0.0, "hdTimeEnd": 1.0},
                        {"event": "close", "hdTimeStart": 1.0, "hdTimeEnd": 2.0},
                    ]
                },
            }
        )
    )


def run_convert(root: Path, output: Path, *extra: str):
    args = build_parser().parse_args(
        [
            "hoi4d",
            "--root",
            str(root),
            "--output",
            str(output),
            "--original-size",
            str(H),
            str(W),
            "--stride",
            "2",
            "--no-progress",
            *extra,
        ]
    )
    return convert(args)


def episode_labels(root: Path) -> dict[str, tuple[str, np.ndarray, np.ndarray]]:
    """source id -> (task, waypoints (N, T, 2), images (N, H, W, 3)) of a written dataset."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    dataset = LeRobotDataset("test/hoi4d", root=root)
    source_ids = load_bookkeeping(root)["source_ids"]
    out = {}
    for episode, source_id in enumerate(source_ids):
        start = int(dataset.meta.episodes["dataset_from_index"][episode])
        stop = int(dataset.meta.episodes["dataset_to_index"][episode])
        items = [dataset[i] for i in range(start, stop)]
        out[source_id] = (
            items[0]["task"],
            np.stack([item["observation.waypoints"].numpy() for item in items]),
            np.stack([item["observation.images.front"].numpy() for item in items]),
        )
    return out


def expected(track_x, track_y, stride=2, num=5):
    """The paper's labels by hand: points i, i + stride, ... of the track, padded with the last."""
    n = len(track_x)
    rows = []
    for i in range(n):
        idx = [min(i + stride * k, n - 1) for k in range(num)]
        rows.append([[track_x[j] / W, track_y[j] / H] for j in idx])
    return np.array(rows, dtype=np.float32)


def test_palette_matches_hoi4d_colour_coding():
    assert [palette_color(i) for i in range(1, 6)] == [
        (128, 0, 0),
        (0, 128, 0),
        (128, 128, 0),
        (0, 0, 128),
        (128, 0, 128),
    ]


def test_event_verbs_and_instructions():
    assert event_verb("Pickup") == "pick up"
    assert event_verb("putdown") == "put down"
    assert event_verb("TurnOn") == "turn on"
    assert event_verb("open") == "open"
    parts, name = CATEGORIES["C4"].manipulated_object("Open and close the door")
    assert (parts, name) == ((1,), "cabinet door")
    assert CATEGORIES["C4"].manipulated_object("Put the drink in the drawer") == ((4,), "drawer")


def test_fill_track_interpolates_short_gaps_and_trims_ends():
    points = np.array([[np.nan, np.nan], [1.0, 2.0], [np.nan, np.nan], [3.0, 6.0], [np.nan, np.nan]])
    first, track = fill_track(points, max_gap=1, what="the mug")
    assert first == 1
    np.testing.assert_allclose(track, [[1, 2], [2, 4], [3, 6]])
    gap = np.array([[0.0, 0.0], [np.nan, np.nan], [np.nan, np.nan], [3.0, 3.0]])
    with pytest.raises(
        EpisodeError,
        match=r"the mug is missing from 2 consecutive masks \(segment frames 1-2\); "
        r"at most --max-gap 1 are interpolated",
    ):
        fill_track(gap, max_gap=1, what="the mug")


def test_converts_segments_with_hand_computed_centroid_tracks(tmp_path):
    make_bottle(tmp_path / "hoi4d")
    make_drawer(tmp_path / "hoi4d")
    summary = run_convert(tmp_path / "hoi4d", tmp_path / "out")
    assert (summary.written, summary.failed) == (4, {})
    labels = episode_labels(tmp_path / "out")
    assert sorted(labels) == [f"{BOTTLE}#1", f"{BOTTLE}#2", f"{DRAWER}#0", f"{DRAWER}#1"]  # Reachout left out

    # Pickup: 0.4-1.4 s at 20 frames / 2 s -> frames 4..13; mask 7 is missing and interpolated.
    task, waypoints, images = labels[f"{BOTTLE}#1"]
    assert task == "pick up the bottle"
    frames = np.arange(4, 14)
    np.testing.assert_allclose(waypoints, expected(12.0 + frames, np.full(10, 10.0)), atol=1e-6)
    assert images.shape == (10, 3, H, W)
    # putdown: frames 14..19
    task, waypoints, _ = labels[f"{BOTTLE}#2"]
    assert task == "put down the bottle"
    frames = np.arange(14, 20)
    np.testing.assert_allclose(waypoints, expected(12.0 + frames, np.full(6, 10.0)), atol=1e-6)

    # markResult variant, drawer part (not the door) of the storage furniture, shift_mask folder.
    task, waypoints, _ = labels[f"{DRAWER}#0"]
    assert task == "open the drawer"
    frames = np.arange(0, 10)
    np.testing.assert_allclose(waypoints, expected(np.full(10, 34.5), 7.0 + frames), atol=1e-6)
    assert labels[f"{DRAWER}#1"][0] == "close the drawer"

    info = json.loads((tmp_path / "out" / "meta" / "info.json").read_text())
    assert info["features"]["observation.waypoints"]["info"]["original_image_size"] == {
        "width": W,
        "height": H,
    }


def test_resize_keeps_labels_and_frame_stride_subsamples(tmp_path):
    make_bottle(tmp_path / "hoi4d")
    run_convert(tmp_path / "hoi4d", tmp_path / "out", "--resize", "18", "32", "--frame-stride", "3")
    task, waypoints, images = episode_labels(tmp_path / "out")[f"{BOTTLE}#1"]
    assert images.shape == (4, 3, 18, 32)  # frames 4, 7, 10, 13 of the segment
    frames = np.arange(4, 14)
    np.testing.assert_allclose(waypoints, expected(12.0 + frames, np.full(10, 10.0))[::3], atol=1e-6)


def test_resume_skips_finished_segments(tmp_path):
    make_bottle(tmp_path / "hoi4d")
    first = run_convert(tmp_path / "hoi4d", tmp_path / "out", "--max-episodes", "1")
    assert first.written == 1
    second = run_convert(tmp_path / "hoi4d", tmp_path / "out", "--resume")
    assert (second.written, second.skipped_existing) == (1, 1)
    assert load_bookkeeping(tmp_path / "out")["source_ids"] == [f"{BOTTLE}#1", f"{BOTTLE}#2"]


def test_bad_sequences_are_reported_and_skipped(tmp_path):
    root = tmp_path / "hoi4d"
    make_bottle(root, drop_object_in=range(14, 20))  # the bottle never shows during putdown
    make_drawer(root)
    corrupt = "ZY20210800003/H3/C5/N11/S101/s01/T2"
    (root / corrupt / "align_rgb").mkdir(parents=True)
    (root / corrupt / "action").mkdir(parents=True)
    (root / corrupt / "action" / "color.json").write_text('{"info": {"duration": 2.0}, "events": [{"ev')
    truncated = "ZY20210800004/H4/C7/N12/S102/s01/T1"
    make_drawer(tmp_path / "donor")
    (root / truncated).parent.mkdir(parents=True)
    (tmp_path / "donor" / DRAWER).rename(root / truncated)
    video = root / truncated / "align_rgb" / "image.mp4"
    video.write_bytes(video.read_bytes()[: video.stat().st_size // 3])
    no_video = "ZY20210800001/H1/C7/N13/S103/s01/T1"
    make_drawer(tmp_path / "donor2")
    (root / no_video).parent.mkdir(parents=True)
    (tmp_path / "donor2" / DRAWER).rename(root / no_video)
    (root / no_video / "align_rgb" / "image.mp4").unlink()

    summary = run_convert(root, tmp_path / "out")
    assert summary.written == 3  # bottle pickup, drawer open / close
    failed = summary.failed
    assert set(failed) == {
        f"{BOTTLE}#2",
        corrupt,
        f"{truncated}#0",
        f"{truncated}#1",
        f"{no_video}#0",
        f"{no_video}#1",
    }
    assert failed[f"{BOTTLE}#2"] == (
        "the bottle (part labels [1], colours [(128, 0, 0)]) appears in none of the 6 masks of this segment"
    )
    assert "is not valid JSON" in failed[corrupt] and "corrupt or truncated" in failed[corrupt]
    assert "truncated" in failed[f"{truncated}#0"] and str(root / truncated) in failed[f"{truncated}#0"]
    assert failed[f"{no_video}#0"] == f"missing video {root / no_video / 'align_rgb' / 'image.mp4'}"


def test_strict_stops_at_the_first_bad_segment(tmp_path):
    make_bottle(tmp_path / "hoi4d", drop_object_in=range(4, 14))
    with pytest.raises(
        EpisodeError, match=rf"episode {BOTTLE}#1: the bottle .* appears in none of the 10 masks"
    ):
        run_convert(tmp_path / "hoi4d", tmp_path / "out", "--strict")


def test_wrong_original_size_is_named(tmp_path):
    make_bottle(tmp_path / "hoi4d")
    args = build_parser().parse_args(
        ["hoi4d", "--root", str(tmp_path / "hoi4d"), "--output", str(tmp_path / "out"), "--no-progress"]
    )
    summary = convert(args)
    assert summary.written == 0
    assert summary.failed[f"{BOTTLE}#1"] == (
        f"video frames are {W}x{H} but the dataset records an original size of 1920x1080; "
        f"pass --original-size {H} {W}"
    )


def test_missing_root_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="HOI4D root .* does not exist"):
        run_convert(tmp_path / "nope", tmp_path / "out")
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match=r"No HOI4D sequences under .*ZY\*/H\*/C\*/N\*/S\*/s\*/T\*"):
        run_convert(tmp_path / "empty", tmp_path / "out")


def test_masks_of_another_size_and_unknown_categories_are_named(tmp_path):
    root = tmp_path / "hoi4d"
    make_bottle(root)
    small = root / BOTTLE / "2Dseg" / "mask" / "00005.png"
    Image.fromarray(np.zeros((H // 2, W // 2, 3), np.uint8)).save(small)
    unknown = "ZY20210800001/H1/C10/N1/S1/s01/T1"
    make_drawer(tmp_path / "donor")
    (root / unknown).parent.mkdir(parents=True)
    (tmp_path / "donor" / DRAWER).rename(root / unknown)
    summary = run_convert(root, tmp_path / "out")
    assert summary.failed[f"{BOTTLE}#1"] == f"mask {small} is {W // 2}x{H // 2}, the video frames {W}x{H}"
    assert f"{BOTTLE}#2" not in summary.failed  # frame 5 belongs to the first segment only
    assert summary.failed[f"{unknown}#0"].startswith("unknown HOI4D category 'C10'; known: ['C1', 'C2', 'C3'")


def test_evaluator_measures_resized_hoi4d_frames_in_original_pixels(tmp_path):
    """Frames stored at 18x32, labels normalised by the recorded 64x36 original: a constant
    prediction's MAE is measured in 64x36 pixels."""

    import torch

    from lerobot_a0 import evaluate

    make_bottle(tmp_path / "hoi4d")
    run_convert(tmp_path / "hoi4d", tmp_path / "out", "--resize", "18", "32", "--test-fraction", "1.0")

    class Constant(torch.nn.Module):
        config = SimpleNamespace(
            image_key="observation.images.front",
            num_waypoints=5,
            image_shape=(3, 18, 32),
            observation_delta_indices=None,
        )

        def __init__(self):
            super().__init__()
            self.dummy = torch.nn.Parameter(torch.zeros(1))

        def predict_waypoints(self, batch, noise=None):
            return torch.full((len(batch["task"]), 5, 2), 0.5)

    result, _ = evaluate.evaluate_dataset(Constant(), lambda batch: batch, tmp_path / "out", grid_size=0)
    track = np.concatenate(
        [
            expected(12.0 + np.arange(4, 14), np.full(10, 10.0)),
            expected(12.0 + np.arange(14, 20), np.full(6, 10.0)),
        ]
    )
    by_hand = ((np.abs(track[..., 0] - 0.5) * W + np.abs(track[..., 1] - 0.5) * H) / 2).mean()
    assert (result.original_width, result.original_height, result.original_size_source) == (
        W,
        H,
        "recorded by the converter",
    )
    assert result.frames == 16 and result.mae_px == pytest.approx(by_hand, rel=1e-5)
