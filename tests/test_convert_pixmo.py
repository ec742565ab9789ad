"""`lerobot-a0-convert pixmo` on a small pixmo-points table (parquet and JSON lines) written by the tests."""

import hashlib
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from PIL import Image

from lerobot_a0.convert import cli
from lerobot_a0.convert.pixmo import _letterboxed
from lerobot_a0.data.writer import BOOKKEEPING_FILE
from lerobot_a0.letterbox import Letterbox

REPO_ID = "lerobot_a0/pixmo"
SIZE = 32


def _png(path: Path, width: int, height: int, colour) -> str:
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.full((height, width, 3), colour, dtype=np.uint8)).save(path, format="PNG")
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _row(sha, points, label="red car", method="pointing", url=None):
    return {
        "image_url": url or f"https://example.invalid/{sha[:8]}.png",
        "image_sha256": sha,
        "points": [{"x": float(x), "y": float(y)} for x, y in points],
        "count": len(points),
        "label": label,
        "collection_method": method,
    }


@pytest.fixture
def pixmo(tmp_path):
    images = tmp_path / "images"
    wide = _png(tmp_path / "src" / "wide.png", 40, 20, (200, 0, 0))
    tall = _png(tmp_path / "src" / "tall.png", 20, 40, (0, 200, 0))
    (images).mkdir()
    (images / f"{wide}.png").write_bytes((tmp_path / "src" / "wide.png").read_bytes())
    (images / tall).write_bytes((tmp_path / "src" / "tall.png").read_bytes())  # no extension: also found
    replaced = "c" * 64
    (images / f"{replaced}.png").write_bytes((tmp_path / "src" / "wide.png").read_bytes())
    rows = [
        _row(wide, [(25, 75)]),
        _row(tall, [(50, 10)], label="the green door", method="counting"),
        _row(wide, [], label="unicorn", method="counting"),
        _row(wide, [(10, 10), (90, 90)], label="corners"),
        _row(replaced, [(50, 50)], label="swapped image"),
        _row("d" * 64, [(50, 50)], label="never downloaded"),
        _row(wide, [(120, 50)], label="off the edge"),
    ]
    table = tmp_path / "pixmo-points" / "data" / "train-00000-of-00001.parquet"
    table.parent.mkdir(parents=True)
    pq.write_table(pa.Table.from_pylist(rows), table)
    return {"table": table, "images": images, "wide": wide, "tall": tall, "tmp": tmp_path}


def run(*argv: str):
    return cli.convert(cli.build_parser().parse_args([*argv, "--no-progress"]))


def test_one_point_rows_become_letterboxed_episodes(pixmo, capsys):
    out = pixmo["tmp"] / "out"
    summary = run(
        "pixmo",
        "--table",
        str(pixmo["table"].parent),
        "--images",
        str(pixmo["images"]),
        "--image-size",
        str(SIZE),
        "--output",
        str(out),
    )
    assert summary.written == 2 and summary.frames == 2
    images = pixmo["images"]
    assert summary.failed == {
        f"pixmo/{'c' * 64}/swapped image@50.00,50.00": (
            f"image {images / ('c' * 64 + '.png')} has sha256 {pixmo['wide']}, expected {'c' * 64}: it is "
            "not the annotated image (corrupt or replaced); delete it, and re-fetch it with --download"
        ),
        f"pixmo/{'d' * 64}/never downloaded@50.00,50.00": (
            f"no image for sha256 {'d' * 64} in {images} (looked for {'d' * 64}[.jpg|.png|...]); pass "
            "--download to fetch it from its URL"
        ),
        f"pixmo/{pixmo['wide']}/off the edge@120.00,50.00": (
            "point (120.0, 50.0) lies outside the image (PixMo points are percentages, 0-100)"
        ),
    }
    printed = capsys.readouterr().out
    assert "skipped 1 rows: without a point (PixMo-One-Point keeps exactly one)" in printed
    assert "skipped 1 rows: with 2 or more points (PixMo-One-Point keeps exactly one)" in printed

    dataset = LeRobotDataset(REPO_ID, root=out)
    wide, tall = dataset[0], dataset[1]
    assert wide["task"] == "point to the red car" and tall["task"] == "point to the green door"
    # 40x20 -> 32x16 centred at y = 8, pixel centres at integers (the model's letterbox): the point at
    # (25 %, 75 %) = (10, 15) px lands at 0.8 * (10, 15) + 0.8 / 2 - 0.5 + (0, 8) = (7.9, 19.9) px
    np.testing.assert_allclose(
        wide["observation.waypoints"].numpy(), np.tile([7.9 / 32, 19.9 / 32], (5, 1)), atol=1e-6
    )
    np.testing.assert_array_equal(wide["observation.waypoints_mask"].numpy(), [1, 0, 0, 0, 0])
    # 20x40 -> 16x32 centred at x = 8: (50 %, 10 %) = (10, 4) px -> (8 + 7.9, 3.1) px
    np.testing.assert_allclose(tall["observation.waypoints"].numpy()[0], [15.9 / 32, 3.1 / 32], atol=1e-6)
    pixels = (wide["observation.images.front"].numpy().transpose(1, 2, 0) * 255).round().astype(int)
    assert (pixels[:8] == 127).all() and (pixels[24:] == 127).all()
    assert (pixels[8:24] == [200, 0, 0]).all()
    pixels = (tall["observation.images.front"].numpy().transpose(1, 2, 0) * 255).round().astype(int)
    assert (pixels[:, :8] == 127).all() and (pixels[:, 8:24] == [0, 200, 0]).all()


def test_letterbox_maps_labels_onto_the_same_content():
    box = Letterbox(height=100, width=300, size=60, fill=127 / 255)
    assert box.resized_hw == (20, 60) and box.offset_xy == (0, 20)
    image = np.zeros((100, 300, 3), dtype=np.uint8)
    image[40:61, 90:121] = 255  # a block centred on pixel (105, 50) = (0.35, 0.5) of the frame
    square = _letterboxed(box, image)
    assert square.shape == (60, 60, 3) and square.dtype == np.uint8
    assert (square[:20] == 127).all() and (square[40:] == 127).all()  # grey bars above and below
    weights = square[..., 0].astype(float)
    weights[:20] = weights[40:] = 0  # the white block only, not the grey bars
    ys, xs = np.indices(weights.shape)
    u, v = box.to_square(torch.tensor([[0.35, 0.5]], dtype=torch.float64))[0].tolist()
    centroid = np.array([(xs * weights).sum(), (ys * weights).sum()]) / weights.sum()
    np.testing.assert_allclose(centroid, [u * 60, v * 60], atol=0.05)


def test_download_fills_the_cache_and_checks_hashes(pixmo):
    source = pixmo["tmp"] / "src"
    cache = pixmo["tmp"] / "cache"
    rows = [
        _row(pixmo["wide"], [(50, 50)], url=(source / "wide.png").as_uri()),
        _row(pixmo["tall"], [(50, 50)], label="moved image", url=(source / "wide.png").as_uri()),
    ]
    table = pixmo["tmp"] / "rows.jsonl"
    table.write_text("\n".join(json.dumps(r) for r in rows) + "\n{broken\n")
    out = pixmo["tmp"] / "downloaded"
    summary = run(
        "pixmo",
        "--table",
        str(table),
        "--images",
        str(cache),
        "--download",
        "--image-size",
        str(SIZE),
        "--output",
        str(out),
    )
    assert summary.written == 1
    assert summary.failed[f"pixmo/{pixmo['tall']}/moved image@50.00,50.00"] == (
        f"{(source / 'wide.png').as_uri()} served an image with sha256 {pixmo['wide']}, expected "
        f"{pixmo['tall']}: the image changed since PixMo was annotated"
    )
    assert summary.failed["pixmo/rows.jsonl:3"].startswith(f"line 3 of {table} is not JSON")
    assert (cache / pixmo["wide"]).read_bytes() == (source / "wide.png").read_bytes()
    assert not (cache / pixmo["tall"]).exists()
    # The cache serves a second conversion without --download.
    again = run(
        "pixmo",
        "--table",
        str(table),
        "--images",
        str(cache),
        "--image-size",
        str(SIZE),
        "--output",
        str(pixmo["tmp"] / "from-cache"),
    )
    assert again.written == 1


def test_resume_skips_finished_samples(pixmo):
    out = pixmo["tmp"] / "out"
    args = [
        "pixmo",
        "--table",
        str(pixmo["table"]),
        "--images",
        str(pixmo["images"]),
        "--image-size",
        str(SIZE),
        "--output",
        str(out),
    ]
    assert run(*args, "--max-episodes", "1").written == 1
    summary = run(*args, "--resume")
    assert summary.skipped_existing == 1 and summary.written == 1 and len(summary.failed) == 3
    assert LeRobotDataset(REPO_ID, root=out).meta.total_episodes == 2
    assert len(json.loads((out / BOOKKEEPING_FILE).read_text())["source_ids"]) == 2


def test_table_and_output_errors(pixmo, capsys):
    tmp = pixmo["tmp"]
    base = ["pixmo", "--images", str(pixmo["images"]), "--no-progress"]
    broken = tmp / "broken.parquet"
    broken.write_bytes(b"PAR1 this is not parquet")
    assert cli.main([*base, "--table", str(broken), "--output", str(tmp / "a")]) == 2
    assert f"error: {broken} is not a readable parquet file (" in capsys.readouterr().err

    no_points = tmp / "no-points.parquet"
    pq.write_table(pa.Table.from_pylist([{"image_sha256": "a" * 64, "label": "x"}]), no_points)
    assert cli.main([*base, "--table", str(no_points), "--output", str(tmp / "b")]) == 2
    assert f"error: {no_points} has no column(s) ['points']" in capsys.readouterr().err

    (tmp / "exists").mkdir()
    assert cli.main([*base, "--table", str(pixmo["table"]), "--output", str(tmp / "exists")]) == 2
    assert "already exists. Pass resume=True (CLI: --resume)" in capsys.readouterr().err

    assert (
        cli.main(
            [
                "pixmo",
                "--table",
                str(pixmo["table"]),
                "--images",
                str(tmp / "nowhere"),
                "--output",
                str(tmp / "c"),
                "--no-progress",
            ]
        )
        == 2
    )
    assert f"error: Image folder {tmp / 'nowhere'} not found" in capsys.readouterr().err


@pytest.mark.slow
def test_console_script_converts_the_table(pixmo, tmp_path):
    script = Path(sys.executable).with_name("lerobot-a0-convert")
    out = tmp_path / "cli"
    done = subprocess.run(
        [
            str(script),
            "pixmo",
            "--table",
            str(pixmo["table"]),
            "--images",
            str(pixmo["images"]),
            "--image-size",
            str(SIZE),
            "--output",
            str(out),
            "--no-progress",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert "written 2 episodes (2 frames), skipped 0 already present, failed 3" in done.stdout
    assert LeRobotDataset(REPO_ID, root=out).meta.total_episodes == 2
