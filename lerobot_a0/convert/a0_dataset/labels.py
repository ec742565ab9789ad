"""What the A0-Dataset subsets share: their label files, 2-D tracks, valid ranges and split files.

Each subset module reads its label files into `LabelledEpisode`s (frames on disk and one (T, 2)
label per frame, in the subset's own coordinates); `episodes` turns those into contract frames.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

import numpy as np

from ...data.writer import Episode, EpisodeError
from .._common import SkipTally, waypoint_indices


@dataclass
class LabelledEpisode:
    """One episode as the authors label it: frames on disk and a (T, 2) label per frame."""

    source_id: str
    instructions: list[str]
    image_paths: list[Path]
    labels: np.ndarray  # (N, T, 2) in the subset's coordinates (pixels or normalised)


@dataclass
class SubsetContext:
    name: str
    folder: Path
    hoi4d_release: Path | None
    args: argparse.Namespace
    skips: SkipTally
    split_filter: Callable[[Path], bool] = lambda path: True
    coordinates: str = "pixels"


# A subset's label-file reader: labelled episodes, and failed ones as `failed_episode`s.
Reader = Callable[[SubsetContext], Iterator[LabelledEpisode | Episode]]


@dataclass(frozen=True)
class Subset:
    folder: str  # default folder name under --root
    fps: int
    coordinates: str  # how the authors store points: "pixels" or "normalized"
    read: Reader
    label_files: Callable[[Path], list[Path]] | None = None  # for the progress total and split files
    split_file: str | None = None
    needs_hoi4d_release: bool = False
    required_files: tuple[str, ...] = ()  # files the subset folder must hold besides its label files


# ------------------------------------------------------------------------------------ label files
def read_json(path: Path) -> dict:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as err:
        raise EpisodeError(f"label file {path} is corrupt or truncated ({err}); download it again") from err
    except OSError as err:
        raise EpisodeError(f"label file {path} cannot be read ({err})") from err


def require(mapping: dict, key: str, path: Path, where: str = ""):
    if not isinstance(mapping, dict) or key not in mapping:
        raise EpisodeError(f"label file {path} has no '{where}{key}'")
    return mapping[key]


def parse_track(points, path: Path) -> np.ndarray:
    """Per-frame points ([x, y], [[x, y]] or null) -> (N, 2) float64, NaN where a point is missing."""
    if not isinstance(points, list) or not points:
        raise EpisodeError(f"label file {path}: waypoints2d must be a non-empty list of per-frame points")
    track = np.full((len(points), 2), np.nan)
    for index, point in enumerate(points):
        if point is None:
            continue
        try:
            track[index] = np.asarray(point, dtype=np.float64).reshape(2)
        except (TypeError, ValueError) as err:
            raise EpisodeError(
                f"label file {path}: waypoints2d[{index}] = {point!r} is not an (x, y) point"
            ) from err
    return track


def check_finite(track: np.ndarray, indices: np.ndarray, where: str) -> None:
    used = np.unique(indices)
    bad = used[~np.isfinite(track[used]).all(axis=1)]
    if len(bad):
        raise EpisodeError(
            f"{where}: the 2-D track is NaN or missing at frame(s) {bad[:10].tolist()}, which this episode's "
            "waypoints need; the episode cannot be labelled"
        )


def valid_range(metadata: dict, path: Path) -> tuple[int, int]:
    valid = require(metadata, "validRange", path, "metadata.")
    try:
        return int(valid["start"]), int(valid["end"])
    except (KeyError, TypeError, ValueError) as err:
        raise EpisodeError(
            f"label file {path}: metadata.validRange must hold integer 'start' and 'end', got {valid!r}"
        ) from err


def read_instructions(metadata: dict, path: Path) -> list[str]:
    raw = require(metadata, "instructions", path, "metadata.")
    items = [raw] if isinstance(raw, str) else list(raw) if isinstance(raw, list) else []
    instructions = [str(item).strip() for item in items if item and str(item).strip()]
    if not instructions:
        raise EpisodeError(f"label file {path} has no instruction (metadata.instructions is {raw!r})")
    return instructions


def track_indices(
    ctx: SubsetContext, track: np.ndarray, starts: np.ndarray, end: int
) -> tuple[np.ndarray, np.ndarray]:
    """(track used for labels, indices) for frames ``starts``: ``segment-end`` sampling stops at the
    episode's end, the paper's stride runs on along the whole track as in the authors' loaders."""
    args = ctx.args
    if args.sampling == "segment-end":
        track = track[: end + 1]
    indices = waypoint_indices(
        len(track),
        starts,
        stride=args.stride,
        sampling=args.sampling,
        last_at_track_end=args.last_at_track_end,
    )
    return track, indices


def track_episode(
    ctx: SubsetContext,
    source_id: str,
    path: Path,
    data: dict,
    metadata: dict,
    *,
    image_root: Path,
    offset: int,
) -> LabelledEpisode:
    """A DROID or ManiSkill label file's episode: ``waypoints2d`` and ``cam_highs`` indexed by frame
    number minus ``offset``, every frame of ``metadata.validRange`` labelled."""
    track = parse_track(require(data, "waypoints2d", path), path)
    frames = require(data, "cam_highs", path)
    if not isinstance(frames, list) or not frames:
        raise EpisodeError(f"label file {path}: cam_highs must be a non-empty list of frame paths")
    start, end = valid_range(metadata, path)
    instructions = read_instructions(metadata, path)
    start, end = start - offset, end - offset
    end = min(end, len(frames) - 1, len(track) - 1)
    if not 0 <= start <= end:
        raise EpisodeError(
            f"label file {path}: validRange {metadata['validRange']} holds no frame of its {len(frames)} "
            f"frames and {len(track)} track points"
        )
    starts = np.arange(start, end + 1)
    label_track, indices = track_indices(ctx, track, starts, end)
    check_finite(label_track, indices, f"label file {path}")
    images = [image_root / frames[i] for i in starts]
    return LabelledEpisode(source_id, instructions, images, label_track[indices])


# ------------------------------------------------------------------------------- authors' split
def split_filter(folder: Path, split_file: str | None, split: str) -> Callable[[Path], bool]:
    """Keep only label files of the authors' ``split`` (their split files list names or paths)."""
    if split == "all" or split_file is None:
        return lambda path: True
    path = folder / split_file
    if not path.is_file():
        raise FileNotFoundError(
            f"--split {split} needs the authors' split file {path}, which is missing. Convert with --split "
            "all (the default): the dataset then carries its own deterministic 8:2 split in "
            "meta/a0_episodes.json."
        )
    try:
        listed = json.loads(path.read_text())[split]
    except (json.JSONDecodeError, KeyError, TypeError) as err:
        raise ValueError(f"split file {path} is corrupt or has no '{split}' list ({err!r})") from err
    suffixes = set()
    for entry in listed:
        parts = PurePosixPath(str(entry).replace("\\", "/")).parts
        suffixes.update("/".join(parts[i:]) for i in range(len(parts)))
    return lambda label_file: label_file.relative_to(folder).as_posix() in suffixes
