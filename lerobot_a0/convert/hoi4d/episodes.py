"""HOI4D action segments -> A0 episodes: the manipulated object's part-mask centroid over a
segment becomes the 2-D track its frames' waypoints follow."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...data.contract import DEFAULT_NUM_WAYPOINTS, WAYPOINTS, WAYPOINTS_MASK, image_key
from ...data.waypoints import waypoints_from_track
from ...data.writer import Episode, EpisodeError
from .._common import DEFAULT_CAMERA, DEFAULT_STRIDE, NON_MANIPULATION_EVENTS, failed_episode
from .._video import VideoReader
from .categories import CATEGORIES, event_verb, palette_color
from .layout import (
    HOI4D_FPS,
    HOI4D_HEIGHT,
    HOI4D_WIDTH,
    Hoi4dEvent,
    Hoi4dSequence,
    event_frames,
    find_sequences,
    mask_path,
    read_events,
    read_mask,
)

DEFAULT_INSTRUCTION_TEMPLATE = "{verb} the {object}"


@dataclass
class Hoi4dOptions:
    root: Path
    annotations: Path
    camera: str = DEFAULT_CAMERA
    original_size: tuple[int, int] = (HOI4D_WIDTH, HOI4D_HEIGHT)  # (width, height) of the release's frames
    image_size: tuple[int, int] | None = None  # (width, height) of the stored frames; None = original
    num_waypoints: int = DEFAULT_NUM_WAYPOINTS
    stride: int = DEFAULT_STRIDE
    frame_stride: int = 1
    max_gap: int = 5
    min_frames: int = 5
    excluded_events: tuple[str, ...] = NON_MANIPULATION_EVENTS
    instruction_template: str = DEFAULT_INSTRUCTION_TEMPLATE
    sequence_list: Path | None = None
    workers: int = 2  # threads reading masks

    @property
    def stored_size(self) -> tuple[int, int]:
        return self.image_size or self.original_size


@dataclass
class IndexedSequence:
    sequence: Hoi4dSequence
    events: list[Hoi4dEvent]
    duration: float | None = None  # seconds, from color.json's info
    error: str | None = None  # why the annotation could not be read


@dataclass
class Hoi4dIndex:
    """What the annotation files alone tell (read before any video or mask) (no video or mask is read)."""

    segments: list[IndexedSequence] = field(default_factory=list)
    excluded: int = 0

    @property
    def total(self) -> int:
        return sum(len(s.events) if s.error is None else 1 for s in self.segments)


def index_sequences(options: Hoi4dOptions) -> Hoi4dIndex:
    excluded = {name.lower() for name in options.excluded_events}
    index = Hoi4dIndex()
    for sequence in find_sequences(options.root, options.annotations, options.sequence_list):
        try:
            events, duration = read_events(sequence.annotations / "action" / "color.json")
        except EpisodeError as err:
            index.segments.append(IndexedSequence(sequence, [], error=str(err)))
            continue
        kept = sorted(
            (event for event in events if event.name.lower() not in excluded), key=lambda e: e.start_s
        )
        index.excluded += len(events) - len(kept)
        index.segments.append(IndexedSequence(sequence, kept, duration))
    return index


def instruction(options: Hoi4dOptions, sequence: Hoi4dSequence, event: Hoi4dEvent) -> str:
    category = CATEGORIES[sequence.category_id]
    _, object_name = category.manipulated_object(sequence.task_name)
    return options.instruction_template.format(
        verb=event_verb(event.name),
        object=object_name,
        event=event.name,
        task=sequence.task_name or "",
        category=category.name,
    ).strip()


def mask_centroid(mask_rgb: np.ndarray, colors: Sequence[tuple[int, int, int]]) -> tuple[float, float] | None:
    """Mean pixel (x, y) of the pixels painted in any of ``colors``; None if there are none."""
    hit = np.zeros(mask_rgb.shape[:2], dtype=bool)
    for r, g, b in colors:  # uint8 comparisons: ~5x cheaper than packing 1080p pixels into keys
        hit |= (mask_rgb[..., 0] == r) & (mask_rgb[..., 1] == g) & (mask_rgb[..., 2] == b)
    count = int(np.count_nonzero(hit))
    if count == 0:
        return None
    columns, rows = hit.sum(axis=0, dtype=np.int64), hit.sum(axis=1, dtype=np.int64)
    return float(columns @ np.arange(len(columns))) / count, float(rows @ np.arange(len(rows))) / count


def fill_track(points: np.ndarray, max_gap: int, what: str) -> tuple[int, np.ndarray]:
    """Trim frames without the object at both ends and interpolate inner gaps of at most ``max_gap``
    frames. Returns (offset of the first kept frame, track (N, 2))."""
    visible = np.isfinite(points).all(axis=1)
    if not visible.any():
        raise EpisodeError(f"{what} appears in none of the {len(points)} masks of this segment")
    first, last = int(np.argmax(visible)), len(visible) - 1 - int(np.argmax(visible[::-1]))
    track, visible = points[first : last + 1].copy(), visible[first : last + 1]
    hidden = np.flatnonzero(~visible)
    if hidden.size:
        runs = np.split(hidden, np.flatnonzero(np.diff(hidden) > 1) + 1)
        longest = max(runs, key=len)
        if len(longest) > max_gap:
            raise EpisodeError(
                f"{what} is missing from {len(longest)} consecutive masks (segment frames "
                f"{first + longest[0]}-{first + longest[-1]}); at most --max-gap {max_gap} are interpolated"
            )
        known = np.flatnonzero(visible)
        for axis in range(2):
            track[hidden, axis] = np.interp(hidden, known, track[known, axis])
    return first, track


def _object_track(
    options: Hoi4dOptions, sequence: Hoi4dSequence, frames: range, colors, what: str
) -> tuple[int, np.ndarray]:
    """(first frame, centroid track (N, 2) in pixels) of the manipulated object over a segment."""
    if not (sequence.annotations / "2Dseg").is_dir():
        raise EpisodeError(
            f"missing mask folder {sequence.annotations / '2Dseg'} (expected 2Dseg/mask/*.png)"
        )

    def measure(frame: int) -> tuple[Path, tuple[int, int], tuple[float, float] | None] | None:
        path = mask_path(sequence, frame)
        if path is None:
            return None  # a missing mask is a gap, filled like an occlusion
        mask = read_mask(path)
        return path, (mask.shape[1], mask.shape[0]), mask_centroid(mask, colors)

    points = np.full((len(frames), 2), np.nan)
    found = 0
    # PNG decoding dominates at 1080p and releases the GIL: read a segment's masks in threads.
    with ThreadPoolExecutor(max_workers=options.workers) as pool:
        for offset, measured in enumerate(pool.map(measure, frames)):
            if measured is None:
                continue
            path, size, center = measured
            found += 1
            if size != options.original_size:
                raise EpisodeError(
                    f"mask {path} is {size[0]}x{size[1]}, the video frames "
                    f"{options.original_size[0]}x{options.original_size[1]}"
                )
            if center is not None:
                points[offset] = center
    if not found:
        raise EpisodeError(
            f"no mask for frames {frames.start}-{frames.stop - 1} in {sequence.annotations / '2Dseg'}"
        )
    first, track = fill_track(points, options.max_gap, what)
    if len(track) < options.min_frames:
        raise EpisodeError(
            f"{what} is visible in only {len(track)} frames of this segment; --min-frames is "
            f"{options.min_frames}"
        )
    return frames.start + first, track


def _segment_frames(
    options: Hoi4dOptions,
    sequence: Hoi4dSequence,
    event: Hoi4dEvent,
    duration: float | None,
    reader: VideoReader,
) -> Iterator[dict]:
    parts, object_name = CATEGORIES[sequence.category_id].manipulated_object(sequence.task_name)
    colors = [palette_color(label) for label in parts]
    if not reader.is_open:
        reader.open()
    if reader.original_size != options.original_size:
        width, height = reader.original_size
        raise EpisodeError(
            f"video frames are {width}x{height} but the dataset records an original size of "
            f"{options.original_size[0]}x{options.original_size[1]}; pass --original-size {height} {width}"
        )
    rate = reader.num_frames / duration if duration and reader.num_frames else reader.rate
    frames = event_frames(event, rate, reader.num_frames or 10**9)
    if len(frames) < options.min_frames:
        raise EpisodeError(
            f"segment {event.name!r} spans {len(frames)} frames ({event.start_s}-{event.end_s} s at {rate:g} "
            f"fps); --min-frames is {options.min_frames}"
        )
    what = f"the {object_name} (part labels {list(parts)}, colours {colors})"
    start, track = _object_track(options, sequence, frames, colors, what)
    width, height = options.original_size
    mask = np.ones(options.num_waypoints, dtype=np.float32)
    for i, image in enumerate(reader.read(range(start, start + len(track)))):
        if i % options.frame_stride == 0:
            waypoints = waypoints_from_track(
                track, i, width, height, num_waypoints=options.num_waypoints, stride=options.stride
            )
            yield {image_key(options.camera): image, WAYPOINTS: waypoints, WAYPOINTS_MASK: mask}


def hoi4d_episodes(options: Hoi4dOptions, index: Hoi4dIndex | None = None) -> Iterator[Episode]:
    """Episodes of every kept action segment, lazily: nothing is decoded until the writer reads frames."""
    index = index or index_sequences(options)
    for indexed in index.segments:
        sequence = indexed.sequence
        if indexed.error is not None:
            yield failed_episode(sequence.relative, EpisodeError(indexed.error))
            continue
        if sequence.category_id not in CATEGORIES:
            for event in indexed.events:
                known = sorted(CATEGORIES, key=lambda c: int(c[1:]))
                yield failed_episode(
                    f"{sequence.relative}#{event.index}",
                    EpisodeError(f"unknown HOI4D category {sequence.category_id!r}; known: {known}"),
                )
            continue
        reader = VideoReader(
            sequence.video, options.image_size, remedy="download it again", default_rate=HOI4D_FPS
        )
        try:
            for event in indexed.events:
                yield Episode(
                    source_id=f"{sequence.relative}#{event.index}",
                    task=instruction(options, sequence, event),
                    frames=_segment_frames(options, sequence, event, indexed.duration, reader),
                )
        finally:
            reader.close()
