"""`lerobot-a0-convert pixmo`: PixMo-Points -> PixMo-One-Point, one-frame contact-point episodes.

Reads the ``allenai/pixmo-points`` table (its parquet shards, or JSON lines with the same columns:
image_url, image_sha256, points [{x, y}], count, label, collection_method) row by row and keeps the
rows with exactly one point, as the paper's pretraining set does. Each kept row becomes a one-frame
episode: the image letterboxed to ``--image-size`` (scaled to fit, centred, padded), the point mapped
into the padded frame, ``observation.waypoints_mask`` = [1, 0, 0, 0, 0] and the instruction
"point to the <label>".

Images are looked up by their sha256 in ``--images`` (``<sha256>`` or ``<sha256>.<ext>``); with
``--download`` missing ones are fetched from ``image_url`` into that folder. Every image's sha256 is
checked against the table before use: a mismatch skips the sample with the reason.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import torch

from ..data.contract import WAYPOINTS, WAYPOINTS_MASK, image_key, waypoint_features
from ..data.waypoints import single_point_label
from ..data.writer import Episode, EpisodeError
from ..files import write_atomically
from ..letterbox import Letterbox
from ._common import SkipTally, add_frame_arguments, failed_episode
from ._images import load_rgb, sha256_of_file
from .registry import Conversion, register_source

REQUIRED_COLUMNS = ("image_sha256", "points", "label")
OPTIONAL_COLUMNS = ("image_url", "count", "collection_method")
IMAGE_EXTENSIONS = ("", ".jpg", ".jpeg", ".png", ".webp", ".gif", ".bmp")
DEFAULT_IMAGE_SIZE = 384  # SigLIP so400m-patch14-384, A0's image encoder
DEFAULT_PAD_VALUE = 127  # the grey A0's image processor pads with (SigLIP mean 0.5)


def instruction_for(label: str) -> str:
    label = " ".join(str(label).split())
    return f"point to {label}" if label.lower().startswith("the ") else f"point to the {label}"


# ------------------------------------------------------------------------------------------ table
def table_files(path: Path) -> list[Path]:
    if path.is_dir():
        files = sorted(p for p in path.rglob("*") if p.suffix in (".parquet", ".jsonl"))
        if not files:
            raise FileNotFoundError(
                f"No .parquet or .jsonl files in {path}: pass the pixmo-points table (its data/ folder)."
            )
        return files
    if not path.is_file():
        raise FileNotFoundError(
            f"PixMo table {path} not found: pass a parquet shard, a .jsonl file or their folder."
        )
    return [path]


def _parquet_columns(path: Path) -> list[str]:
    import pyarrow.parquet as pq

    try:
        return list(pq.ParquetFile(path).schema_arrow.names)
    except Exception as err:  # noqa: BLE001 - pyarrow raises several types for damaged files
        raise ValueError(f"{path} is not a readable parquet file ({err}); download it again.") from err


def check_table(files: list[Path]) -> None:
    """Fail early, naming the problem, if the first table file lacks the columns PixMo rows need."""
    first = files[0]
    if first.suffix == ".parquet":
        columns = _parquet_columns(first)
    else:
        with open(first, encoding="utf-8") as file:
            line = next((line for line in file if line.strip()), "{}")
        try:
            columns = list(json.loads(line))
        except json.JSONDecodeError as err:
            raise ValueError(
                f"{first} is not JSON lines ({err}); pass the pixmo-points parquet or .jsonl table."
            ) from err
    missing = [c for c in REQUIRED_COLUMNS if c not in columns]
    if missing:
        raise ValueError(
            f"{first} has no column(s) {missing} (it has {columns}); is it the allenai/pixmo-points table?"
        )


def iter_rows(files: list[Path]) -> Iterator[tuple[str, dict | Exception]]:
    """(row id, row) for every row of every table file, streamed; unreadable parts as exceptions."""
    import pyarrow.parquet as pq

    for path in files:
        if path.suffix == ".parquet":
            row = 0
            try:
                parquet = pq.ParquetFile(path)
                columns = [c for c in REQUIRED_COLUMNS + OPTIONAL_COLUMNS if c in parquet.schema_arrow.names]
                for batch in parquet.iter_batches(batch_size=1024, columns=columns):
                    for record in batch.to_pylist():
                        yield f"{path.name}:{row}", record
                        row += 1
            except Exception as err:  # noqa: BLE001
                yield (
                    f"{path.name}:{row}",
                    EpisodeError(f"{path} is damaged after row {row} ({err}); download it again"),
                )
        else:
            with open(path, encoding="utf-8") as file:
                for line_number, line in enumerate(file, start=1):
                    if not line.strip():
                        continue
                    try:
                        yield f"{path.name}:{line_number}", json.loads(line)
                    except json.JSONDecodeError as err:
                        yield (
                            f"{path.name}:{line_number}",
                            EpisodeError(f"line {line_number} of {path} is not JSON ({err})"),
                        )


# ----------------------------------------------------------------------------------------- images
class ImageStore:
    """Images keyed by sha256 in one folder; fetches missing ones from their URL when allowed."""

    def __init__(self, folder: Path, *, download: bool = False, timeout: float = 30.0):
        self.folder, self.download, self.timeout = folder, download, timeout
        self._verified: set[str] = set()

    def path_of(self, sha256: str, url: str | None) -> Path:
        """A local file whose sha256 is ``sha256``, fetched from ``url`` first if needed and allowed."""
        candidates = [self.folder / f"{sha256}{ext}" for ext in IMAGE_EXTENSIONS]
        path = next((p for p in candidates if p.is_file()), None)
        if path is None:
            if not self.download:
                raise EpisodeError(
                    f"no image for sha256 {sha256} in {self.folder} (looked for {sha256}[.jpg|.png|...]); "
                    "pass --download to fetch it from its URL"
                )
            return self._fetch(sha256, url)
        if sha256 not in self._verified:
            actual = sha256_of_file(path)
            if actual != sha256:
                raise EpisodeError(
                    f"image {path} has sha256 {actual}, expected {sha256}: it is not the annotated image "
                    "(corrupt or replaced); delete it, and re-fetch it with --download"
                )
            self._verified.add(sha256)
        return path

    def _fetch(self, sha256: str, url: str | None) -> Path:
        if not url:
            raise EpisodeError(f"no image for sha256 {sha256} in {self.folder} and the row has no image_url")
        request = urllib.request.Request(url, headers={"User-Agent": "lerobot-a0-convert"})
        try:
            with urllib.request.urlopen(request, timeout=self.timeout) as response:
                content = response.read()
        except (OSError, ValueError) as err:
            raise EpisodeError(f"could not fetch {url} ({err})") from err
        actual = hashlib.sha256(content).hexdigest()
        if actual != sha256:
            raise EpisodeError(
                f"{url} served an image with sha256 {actual}, expected {sha256}: the image changed "
                "since PixMo was annotated"
            )
        path = write_atomically(self.folder / sha256, content)
        self._verified.add(sha256)
        return path


# --------------------------------------------------------------------------------------- episodes
def _one_point(record: dict) -> tuple[float, float]:
    point = record["points"][0]
    if isinstance(point, dict):
        return float(point["x"]), float(point["y"])
    x, y = point
    return float(x), float(y)


def _letterboxed(letterbox: Letterbox, image: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 -> (S, S, 3) uint8 through the model's letterbox."""
    pixels = torch.tensor(image).permute(2, 0, 1).float() / 255  # a copy: decoded frames may be read-only
    square = letterbox.images(pixels).clamp(0, 1).mul(255).round().to(torch.uint8)
    return square.permute(1, 2, 0).numpy()


def _episode(record: dict, ctx: argparse.Namespace, store: ImageStore, last: dict) -> Episode:
    sha256, label = str(record["image_sha256"]).lower(), str(record.get("label") or "").strip()
    x, y = _one_point(record)
    source_id = f"pixmo/{sha256}/{label}@{x:.2f},{y:.2f}"
    camera_key, size = image_key(ctx.camera), ctx.image_size

    def frames() -> Iterator[dict]:
        if not label:
            raise EpisodeError("the row has an empty label, so there is no instruction")
        if ctx.point_units == "percent" and not (
            np.isfinite([x, y]).all() and 0 <= x <= 100 and 0 <= y <= 100
        ):
            raise EpisodeError(
                f"point ({x}, {y}) lies outside the image (PixMo points are percentages, 0-100)"
            )
        if last.get("sha256") != sha256:  # consecutive rows often share an image: decode it once
            image = load_rgb(store.path_of(sha256, record.get("image_url")))
            # The model's own letterbox: stored frames and labels follow the convention it trains with.
            letterbox = Letterbox(image.shape[0], image.shape[1], size, fill=ctx.pad_value / 255)
            last.update(sha256=sha256, image=_letterboxed(letterbox, image), letterbox=letterbox)
        letterbox = last["letterbox"]
        if ctx.point_units == "percent":
            uv = np.array([x / 100.0, y / 100.0])
        else:
            uv = np.array([x / letterbox.width, y / letterbox.height])
            if not (np.isfinite(uv).all() and (uv >= 0).all() and (uv <= 1).all()):
                raise EpisodeError(
                    f"point ({x}, {y}) lies outside the {letterbox.width}x{letterbox.height} image"
                )
        square_uv = letterbox.to_square(torch.from_numpy(uv[None])).numpy()[0]
        waypoints, mask = single_point_label(square_uv, 1, 1)
        yield {camera_key: last["image"], WAYPOINTS: waypoints, WAYPOINTS_MASK: mask}

    return Episode(source_id=source_id, task=instruction_for(label) if label else "point", frames=frames())


def _episodes(
    args: argparse.Namespace, files: list[Path], store: ImageStore, skips: SkipTally
) -> Iterator[Episode]:
    last: dict = {}
    for row_id, record in iter_rows(files):
        if isinstance(record, Exception):
            yield failed_episode(f"pixmo/{row_id}", record)
            continue
        try:
            points = record.get("points") or []
            method = record.get("collection_method")
            if args.collection_method != "any" and method != args.collection_method:
                skips.add(
                    "rows", f"collected by '{method}', not '{args.collection_method}' (--collection-method)"
                )
                continue
            if len(points) != 1:
                skips.add(
                    "rows",
                    "without a point (PixMo-One-Point keeps exactly one)"
                    if not points
                    else "with 2 or more points (PixMo-One-Point keeps exactly one)",
                )
                continue
            yield _episode(record, args, store, last)
        except (KeyError, TypeError, ValueError) as err:
            yield failed_episode(f"pixmo/{row_id}", EpisodeError(f"row {row_id} is malformed ({err!r})"))


# -------------------------------------------------------------------------------------------- CLI
def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--table",
        type=Path,
        required=True,
        help="the allenai/pixmo-points table: a parquet shard, a .jsonl file, or a folder of them",
    )
    parser.add_argument(
        "--images",
        type=Path,
        required=True,
        help="folder of images named by their sha256 (<sha256> or <sha256>.<ext>); the download cache",
    )
    parser.add_argument(
        "--download",
        action="store_true",
        help="fetch images missing from --images from their image_url (needs internet); off by default",
    )
    parser.add_argument(
        "--timeout", type=float, default=30.0, help="seconds to wait for one image download (default: 30)"
    )
    parser.add_argument(
        "--image-size",
        type=int,
        default=DEFAULT_IMAGE_SIZE,
        help=f"side of the square frames: images are letterboxed into it (default: {DEFAULT_IMAGE_SIZE})",
    )
    parser.add_argument(
        "--pad-value",
        type=int,
        default=DEFAULT_PAD_VALUE,
        help=f"grey level of the letterbox padding (default: {DEFAULT_PAD_VALUE})",
    )
    parser.add_argument(
        "--point-units",
        choices=("percent", "pixels"),
        default="percent",
        help="units of the table's points: percent of the image, 0-100, as the released table stores "
        "them (default), or pixels",
    )
    parser.add_argument(
        "--collection-method",
        choices=("any", "pointing", "counting"),
        default="any",
        help="keep rows of one collection method only (default: any)",
    )
    add_frame_arguments(parser, default_fps=1, resize=False)


def prepare(args: argparse.Namespace) -> Conversion:
    """The episodes to write (one one-frame episode per PixMo point sample) and their features."""
    if args.image_size < 8:
        raise ValueError(f"--image-size must be at least 8 pixels, got {args.image_size}.")
    if not 0 <= args.pad_value <= 255:
        raise ValueError(f"--pad-value must be a grey level in 0-255, got {args.pad_value}.")
    files = table_files(args.table)
    check_table(files)
    if args.download:
        args.images.mkdir(parents=True, exist_ok=True)
    elif not args.images.is_dir():
        raise FileNotFoundError(
            f"Image folder {args.images} not found: pass the folder of PixMo images named by "
            "sha256, or add --download to fetch them into it."
        )
    skips = SkipTally()
    store = ImageStore(args.images, download=args.download, timeout=args.timeout)
    return Conversion(
        features=waypoint_features({args.camera: (args.image_size, args.image_size)}, use_videos=args.video),
        episodes=_episodes(args, files, store, skips),
        fps=args.fps,
        notes=skips,
    )


register_source(
    "pixmo",
    "PixMo-Points single-point samples (PixMo-One-Point) as one-frame episodes",
    add_arguments,
    prepare,
)
