"""What the converters share: lazy failures, skip counts, waypoint sampling along 2-D tracks, the
frame options and HOI4D's non-manipulation events."""

from __future__ import annotations

import argparse
from collections import Counter
from collections.abc import Iterator

import numpy as np

from ..data.contract import DEFAULT_NUM_WAYPOINTS
from ..data.writer import Episode

DEFAULT_CAMERA = "front"
# The authors sample k in {5, 4} per training sample (`sample_rate=5`); a dataset stores one label per frame.
DEFAULT_STRIDE = 5
SAMPLINGS = ("stride", "segment-end")
# HOI4D segments without object motion, as HOI4D spells them: the authors' loader (and the a0-dataset
# converter) drops exactly these names, the raw HOI4D converter drops them case-insensitively.
NON_MANIPULATION_EVENTS = ("rest", "Reachout", "Stop")


def failed_episode(source_id: str, error: Exception) -> Episode:
    """An episode that raises ``error`` as soon as the writer reads it, so that one bad source item
    is reported (and skipped, unless --strict) by the shared writer like any other failure."""

    def frames() -> Iterator[dict]:
        raise error
        yield  # pragma: no cover - makes this a generator

    return Episode(source_id=source_id, task="(unreadable source episode)", frames=frames())


class SkipTally:
    """Counts of frames / rows / episodes left out on purpose, by reason.

    Iterating yields one summary line per reason, so a tally can be handed to the driver as
    `Conversion.notes` and filled while the episodes stream past.
    """

    def __init__(self) -> None:
        self.counts: Counter[tuple[str, str]] = Counter()

    def add(self, unit: str, reason: str, count: int = 1) -> None:
        if count:
            self.counts[(unit, reason)] += count

    def __iter__(self) -> Iterator[str]:
        for (unit, reason), count in sorted(self.counts.items()):
            yield f"skipped {count} {unit}: {reason}"

    def __len__(self) -> int:
        return len(self.counts)


def waypoint_indices(
    track_length: int,
    starts: np.ndarray,
    *,
    stride: int = DEFAULT_STRIDE,
    sampling: str = "stride",
    last_at_track_end: bool = False,
    num_waypoints: int = DEFAULT_NUM_WAYPOINTS,
) -> np.ndarray:
    """Indices into a track of length ``track_length`` of each start frame's waypoints, (len(starts), T).

    ``stride`` (the paper): points start, start + k, ... padded with the track's last point.
    ``segment-end`` (the authors' HOI4D loader): T points evenly spaced from the start to the
    track's last point, truncated to integers. ``last_at_track_end`` (the authors' ManiSkill
    loader) makes the final waypoint the track's last point.
    """
    if sampling not in SAMPLINGS:
        raise ValueError(f"sampling must be one of {SAMPLINGS}, got {sampling!r}.")
    if stride < 1:
        raise ValueError(f"stride must be >= 1, got {stride}.")
    starts = np.asarray(starts, dtype=np.int64)
    last = track_length - 1
    if (starts < 0).any() or (starts > last).any():
        raise ValueError(
            f"start frames must lie in the track of {track_length} points, got {starts.tolist()}."
        )
    if sampling == "stride":
        indices = np.minimum(starts[:, None] + stride * np.arange(num_waypoints)[None], last)
    else:
        indices = np.stack([np.linspace(start, last, num_waypoints).astype(np.int64) for start in starts])
    if last_at_track_end:
        indices[:, -1] = last
    return indices


def outside_unit_square(waypoints: np.ndarray) -> np.ndarray:
    """Per frame of (N, T, 2) labels: does any waypoint leave the image?"""
    return ((waypoints < 0.0) | (waypoints > 1.0)).any(axis=(1, 2))


# ---------------------------------------------------------------------------------------- options
def add_frame_arguments(
    parser: argparse.ArgumentParser, *, default_fps: int | None, resize: bool = True
) -> None:
    group = parser.add_argument_group("frames")
    group.add_argument(
        "--camera",
        default=DEFAULT_CAMERA,
        help=f"camera name of the frames: key observation.images.<camera> (default: {DEFAULT_CAMERA})",
    )
    group.add_argument(
        "--video", action="store_true", help="store frames as video (much smaller) instead of PNG images"
    )
    if default_fps is not None:
        group.add_argument(
            "--fps",
            type=int,
            default=default_fps,
            help=f"frame rate recorded in the dataset (default: {default_fps})",
        )
    if resize:
        group.add_argument(
            "--resize",
            type=int,
            nargs=2,
            metavar=("HEIGHT", "WIDTH"),
            default=None,
            help=(
                "stretch every frame to HEIGHT x WIDTH; normalised waypoints stay exact "
                "(default: original size)"
            ),
        )


def add_track_arguments(parser: argparse.ArgumentParser, *, default_sampling: str = "stride") -> None:
    group = parser.add_argument_group("waypoints")
    group.add_argument(
        "--stride",
        type=int,
        default=DEFAULT_STRIDE,
        help=(
            f"frames between consecutive waypoints along the track (default: {DEFAULT_STRIDE}; "
            "the authors use 4 or 5)"
        ),
    )
    group.add_argument(
        "--sampling",
        choices=SAMPLINGS,
        default=default_sampling,
        help="'stride': the paper's k-frame stride, padded with the last point; "
        f"'segment-end': {DEFAULT_NUM_WAYPOINTS} points evenly spaced to the end of the episode (the "
        f"authors' HOI4D loader) (default: {default_sampling})",
    )
    group.add_argument(
        "--last-at-track-end",
        action="store_true",
        help="make the last waypoint the track's final point (the authors' ManiSkill loader)",
    )
