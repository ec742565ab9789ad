"""`lerobot-a0-convert hoi4d`: raw HOI4D (official release layout) -> A0 waypoint datasets.

One LeRobot episode per action segment of ``action/color.json``. The waypoints of every frame
follow the manipulated object: the centroid of its part mask in ``2Dseg/mask/<frame>.png``, taken
at a stride along the segment and padded with the last centroid (the paper's 2-D track labels),
normalised by the mask's own size (1920x1080 in the release). The instruction names the action
and the object ("pick up the mug", "open the drawer").

Layout read (one sequence per ``ZY2021080000*/H*/C*/N*/S*/s*/T*`` folder)::

    <root>/<seq>/align_rgb/image.mp4          RGB video (frames decoded with PyAV, streaming)
    <annotations>/<seq>/action/color.json     action segments, in seconds
    <annotations>/<seq>/2Dseg/mask/00042.png  colour-coded part masks (or 2Dseg/shift_mask/)

``color.json`` comes in two variants, both read: ``{"info": {"duration": s}, "events": [{"event",
"startTime", "endTime"}]}`` and ``{"info": {"Duration": s}, "markResult": {"marks": [{"event",
"hdTimeStart", "hdTimeEnd"}]}}``. A video holds 300 frames whatever its duration (20 s or 10 s), so
times map to frames with the video's own rate ``frames / duration``. Part masks use the PASCAL-VOC
colour palette: part label ``i`` of the category (HOI4D-Instructions ``definitions/motion
segmentation/label.csv``) is palette colour ``i``, e.g. label 1 = (128, 0, 0).
"""

from __future__ import annotations

import argparse
import json
import math
import re
from collections.abc import Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..data.contract import (
    DEFAULT_NUM_WAYPOINTS,
    WAYPOINTS,
    WAYPOINTS_MASK,
    image_key,
    record_original_image_size,
    waypoint_features,
)
from ..data.waypoints import waypoints_from_track
from ..data.writer import Episode, EpisodeError
from ._common import DEFAULT_CAMERA, DEFAULT_STRIDE, NON_MANIPULATION_EVENTS, failed_episode
from ._video import VideoReader
from .registry import ConversionPlan, register_source

HOI4D_WIDTH, HOI4D_HEIGHT = 1920, 1080
HOI4D_FPS = 15  # 300 frames per 20 s video; the stored timestamps only order the frames
SEQUENCE_PATTERN = "ZY*/H*/C*/N*/S*/s*/T*"
DEFAULT_INSTRUCTION_TEMPLATE = "{verb} the {object}"


# --------------------------------------------------------------------------- categories
@dataclass(frozen=True)
class Hoi4dCategory:
    """One HOI4D object category: its part labels, tasks and which parts are the manipulated object."""

    name: str
    parts: tuple[str, ...]  # motion-segmentation labels; label i (1-based) has palette colour i
    tasks: tuple[str, ...]  # T1, T2, ... (HOI4D-Instructions definitions/task/task_definitions.csv)
    object_parts: tuple[int, ...]  # 1-based part labels whose union is the manipulated object
    object_name: str  # how instructions name it
    # Task keyword -> (parts, name) where the manipulated part depends on the task.
    by_task: tuple[tuple[str, tuple[int, ...], str], ...] = ()

    def manipulated_object(self, task: str | None) -> tuple[tuple[int, ...], str]:
        for keyword, parts, name in self.by_task:
            if task and keyword in task.lower():
                return parts, name
        return self.object_parts, self.object_name


# Part and task tables from HOI4D-Instructions; the choice of manipulated part follows the A0 authors'
# HOI4D preprocessing (e.g. the safe's door, the trash can's lid, the bucket's handles), except that
# scissors and pliers use both halves so the centroid is the tool's, not one blade's.
CATEGORIES: dict[str, Hoi4dCategory] = {
    "C1": Hoi4dCategory(
        "Toy Car",
        ("Toy Car", "Right Hand"),
        ("Pick and place", "Push toy car", "Put it in the drawer", "Take it out of the drawer"),
        (1,),
        "toy car",
    ),
    "C2": Hoi4dCategory(
        "Mug",
        ("Mug", "Right Hand", "Mug"),
        (
            "Pick and place",
            "Put it in the drawer",
            "Take it out of the drawer",
            "Fill with water by a kettle",
            "Pour water into another mug",
            "Pick and place (with water)",
        ),
        (1,),
        "mug",
    ),
    "C3": Hoi4dCategory(
        "Laptop",
        ("Screen", "Right Hand", "Keyboard"),
        ("Pick and place", "Open and close the display"),
        (1,),
        "laptop",
    ),
    "C4": Hoi4dCategory(
        "Storage Furniture",
        ("Door", "Right Hand", "Body of the Cabinet", "Drawer", "Bottle"),
        (
            "Open and close the drawer",
            "Open and close the door",
            "Put the drink in the door",
            "Put the drink in the drawer",
        ),
        (1,),
        "cabinet door",
        by_task=(("drawer", (4,), "drawer"), ("door", (1,), "cabinet door")),
    ),
    "C5": Hoi4dCategory(
        "Bottle",
        ("Bottle", "Right Hand", "Mug"),
        (
            "Pick and place",
            "Pour all the water into a mug",
            "Put it in the drawer",
            "Take it out of the drawer",
            "Reposition the bottle",
            "Pick and place (with water)",
        ),
        (1,),
        "bottle",
    ),
    "C6": Hoi4dCategory(
        "Safe",
        ("Body of the Safe", "Right Hand", "Door", "Bottle"),
        ("Open and close the door", "Put something in it", "Take something out of it"),
        (3,),
        "safe door",
    ),
    "C7": Hoi4dCategory(
        "Bowl",
        ("Bowl", "Right Hand", "Ball"),
        (
            "Pick and place",
            "Put it in the drawer",
            "Take it out of the drawer",
            "Take the ball out of the bowl",
            "Put the ball in the bowl",
            "Pick and place (with ball)",
        ),
        (1,),
        "bowl",
    ),
    "C8": Hoi4dCategory(
        "Bucket",
        ("Body of the Bucket", "Right Hand", "Handle", "Body of the Bucket", "Handle", "Left Hand"),
        ("Pick and place", "Pour water into another bucket"),
        (3, 5),
        "bucket",
    ),
    "C9": Hoi4dCategory(
        "Scissors",
        ("Left Part of the Scissors", "Right Hand", "Right Part of the Scissors"),
        ("Pick and place", "Cut something"),
        (1, 3),
        "scissors",
    ),
    "C11": Hoi4dCategory(
        "Pliers",
        ("Left Part of the Pliers", "Right Hand", "Right Part of the Pliers"),
        ("Pick and place", "Take it out of the drawer", "Put it in the drawer", "Clamp something"),
        (1, 3),
        "pliers",
    ),
    "C12": Hoi4dCategory(
        "Kettle", ("Kettle", "Right Hand", "Mug"), ("Pick and place", "Pour water into a mug"), (1,), "kettle"
    ),
    "C13": Hoi4dCategory(
        "Knife",
        ("Knife", "Right Hand", "Apple"),
        ("Pick and place", "Take it out of the drawer", "Put it in the drawer", "Cut apple"),
        (1,),
        "knife",
    ),
    "C14": Hoi4dCategory(
        "Trash Can",
        ("Body of the Trash Can", "Right Hand", "Lid", "Bottle"),
        ("Open and close", "Throw something in it"),
        (3,),
        "trash can lid",
    ),
    "C17": Hoi4dCategory(
        "Lamp",
        ("Base", "Right Hand", "Tube", "Top Link", "Bottom Link", "Left Hand"),
        ("Pick and place", "Turn and fold", "Turn on and turn off"),
        (3,),
        "lamp",
    ),
    "C18": Hoi4dCategory(
        "Stapler",
        ("Base", "Right Hand", "Slot", "Lid", "Paper"),
        ("Pick and place", "Bind the paper"),
        (4,),
        "stapler",
    ),
    "C20": Hoi4dCategory(
        "Chair",
        ("Chair", "Right Hand", "Left Hand"),
        (
            "Pick and place to the original position",
            "Pick and place to the original position",
            "Pick and place to a new position",
            "Pick and place to a new position",
        ),
        (1,),
        "chair",
    ),
}

# HOI4D event names -> instruction verbs; other names are lower-cased and split ("TurnOn" -> "turn on").
EVENT_VERBS = {
    "pickup": "pick up",
    "putdown": "put down",
    "reachout": "reach for",
    "pickandplace": "pick and place",
}


def palette_color(label: int) -> tuple[int, int, int]:
    """PASCAL-VOC palette colour of a label index (HOI4D's 2-D mask colour coding)."""
    r = g = b = 0
    c = label
    for bit in range(8):
        r |= ((c >> 0) & 1) << (7 - bit)
        g |= ((c >> 1) & 1) << (7 - bit)
        b |= ((c >> 2) & 1) << (7 - bit)
        c >>= 3
    return r, g, b


def event_verb(event: str) -> str:
    key = re.sub(r"[\s_-]+", "", event).lower()
    if key in EVENT_VERBS:
        return EVENT_VERBS[key]
    spaced = re.sub(r"(?<=[a-z])(?=[A-Z])", " ", event.strip())
    return re.sub(r"[\s_-]+", " ", spaced).lower()


# --------------------------------------------------------------------------- sequences and events
@dataclass(frozen=True)
class Hoi4dEvent:
    index: int  # position in color.json: part of the episode's stable source id
    name: str
    start_s: float
    end_s: float


@dataclass(frozen=True)
class Hoi4dSequence:
    relative: str  # "ZY20210800001/H1/C1/N19/S100/s02/T1"
    video: Path
    annotations: Path

    @property
    def category_id(self) -> str:
        return next((p for p in self.relative.split("/") if re.fullmatch(r"C\d+", p)), "")

    @property
    def task_id(self) -> str:
        return next((p for p in self.relative.split("/") if re.fullmatch(r"T\d+", p)), "")

    @property
    def task_name(self) -> str | None:
        category = CATEGORIES.get(self.category_id)
        number = int(self.task_id[1:]) if self.task_id else 0
        if category is None or not 1 <= number <= len(category.tasks):
            return None
        return category.tasks[number - 1]


def read_events(path: Path) -> tuple[list[Hoi4dEvent], float | None]:
    """Action segments of one ``action/color.json`` and the annotated duration in seconds (if any)."""
    if not path.is_file():
        raise EpisodeError(f"missing action annotation {path}")
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise EpisodeError(f"{path} is not valid JSON ({err}); the file is corrupt or truncated") from err
    if isinstance(data.get("events"), list):
        marks = data["events"]
    elif isinstance(data.get("markResult"), dict) and isinstance(data["markResult"].get("marks"), list):
        marks = data["markResult"]["marks"]
    else:
        raise EpisodeError(
            f"{path} has neither an 'events' nor a 'markResult.marks' list: not a HOI4D action file"
        )
    info = data.get("info") or {}
    duration = info.get("duration", info.get("Duration"))
    events = []
    for index, mark in enumerate(marks):
        start = mark.get("startTime", mark.get("hdTimeStart"))
        end = mark.get("endTime", mark.get("hdTimeEnd"))
        name = mark.get("event")
        if not isinstance(name, str) or not all(isinstance(t, (int, float)) for t in (start, end)):
            raise EpisodeError(f"{path}: event {index} needs a name and numeric start/end times, got {mark}")
        if not (math.isfinite(start) and math.isfinite(end)) or end <= start:
            raise EpisodeError(
                f"{path}: event {index} ({name}) ends at {end} s, not after its start {start} s"
            )
        events.append(Hoi4dEvent(index, name, float(start), float(end)))
    if duration is not None and (not isinstance(duration, (int, float)) or duration <= 0):
        raise EpisodeError(f"{path}: info.duration must be a positive number of seconds, got {duration!r}")
    return events, (float(duration) if duration is not None else None)


def event_frames(event: Hoi4dEvent, frames_per_second: float, num_frames: int) -> range:
    """Frames ``[floor(start * rate), floor(end * rate))`` of the video, clipped to its length."""
    start = math.floor(event.start_s * frames_per_second + 1e-6)
    stop = min(math.floor(event.end_s * frames_per_second + 1e-6), num_frames)
    return range(max(start, 0), stop)


def find_sequences(root: Path, annotations: Path, sequence_list: Path | None = None) -> list[Hoi4dSequence]:
    if not root.is_dir():
        raise FileNotFoundError(
            f"HOI4D root {root} does not exist; pass the folder holding the ZY2021080000* folders."
        )
    if sequence_list is not None:
        relatives = [
            line.strip().strip("/") for line in sequence_list.read_text().splitlines() if line.strip()
        ]
    else:
        relatives = sorted(str(p.relative_to(root)) for p in root.glob(SEQUENCE_PATTERN) if p.is_dir())
    if not relatives:
        raise FileNotFoundError(
            f"No HOI4D sequences under {root} (expected folders {SEQUENCE_PATTERN}, e.g. "
            "ZY20210800001/H1/C1/N19/S100/s02/T1, each with align_rgb/image.mp4)."
        )
    return [
        Hoi4dSequence(rel, root / rel / "align_rgb" / "image.mp4", annotations / rel) for rel in relatives
    ]


# --------------------------------------------------------------------------- masks -> track
def mask_path(sequence: Hoi4dSequence, frame: int) -> Path | None:
    for folder in ("mask", "shift_mask"):
        path = sequence.annotations / "2Dseg" / folder / f"{frame:05d}.png"
        if path.is_file():
            return path
    return None


def read_mask(path: Path) -> np.ndarray:
    from PIL import Image

    try:
        with Image.open(path) as image:
            return np.asarray(image.convert("RGB"))
    except (OSError, SyntaxError, ValueError) as err:
        raise EpisodeError(f"cannot read mask {path} ({err}); the file is corrupt or truncated") from err


def mask_centroid(mask_rgb: np.ndarray, colors: Sequence[tuple[int, int, int]]) -> tuple[float, float] | None:
    """Mean pixel (x, y) of the pixels painted in any of ``colours``; None if there are none."""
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


# --------------------------------------------------------------------------- episodes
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
    """What the plan learns from the annotation files alone (no video or mask is read)."""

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


# --------------------------------------------------------------------------- CLI
def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--root",
        type=Path,
        required=True,
        help="HOI4D release folder holding ZY2021080000*/.../T*/align_rgb/image.mp4",
    )
    parser.add_argument(
        "--annotations",
        type=Path,
        default=None,
        help="HOI4D annotations folder (action/color.json, 2Dseg/); default: --root",
    )
    parser.add_argument(
        "--sequences",
        type=Path,
        default=None,
        help="text file of sequence paths to convert, one per line (e.g. HOI4D's release.txt)",
    )
    parser.add_argument(
        "--original-size",
        type=int,
        nargs=2,
        metavar=("HEIGHT", "WIDTH"),
        default=(HOI4D_HEIGHT, HOI4D_WIDTH),
        help="size of the release's frames and masks, which normalise the labels (default "
        f"{HOI4D_HEIGHT} {HOI4D_WIDTH}); a sequence of another size is reported and skipped",
    )
    parser.add_argument(
        "--resize",
        "--image-size",
        dest="resize",
        type=int,
        nargs=2,
        metavar=("HEIGHT", "WIDTH"),
        default=None,
        help="store frames resized to HEIGHT WIDTH, e.g. 270 480 (labels are "
        "normalised, so they stay exact; default: original size)",
    )
    parser.add_argument(
        "--camera",
        default=DEFAULT_CAMERA,
        help=f"camera name of the stored frames, observation.images.<camera> (default: {DEFAULT_CAMERA})",
    )
    parser.add_argument(
        "--num-waypoints", type=int, default=DEFAULT_NUM_WAYPOINTS, help="waypoints per frame (T)"
    )
    parser.add_argument(
        "--stride",
        type=int,
        default=DEFAULT_STRIDE,
        help=f"frames between consecutive waypoints along the track (default {DEFAULT_STRIDE}; "
        "the paper uses 4 or 5)",
    )
    parser.add_argument("--frame-stride", type=int, default=1, help="store every k-th frame of a segment")
    parser.add_argument(
        "--max-gap",
        type=int,
        default=5,
        help="interpolate the object's centroid over at most this many frames without its mask",
    )
    parser.add_argument(
        "--min-frames", type=int, default=5, help="skip segments shorter than this many frames"
    )
    parser.add_argument(
        "--exclude-events",
        nargs="*",
        default=list(NON_MANIPULATION_EVENTS),
        help="event names to leave out, case-insensitive (default: rest reachout stop)",
    )
    parser.add_argument(
        "--instruction-template",
        default=DEFAULT_INSTRUCTION_TEMPLATE,
        help="format of the instruction; fields {verb} {object} {event} {task} {category} "
        "(the authors' style: 'Task: {task}. {event} {object}.')",
    )
    parser.add_argument(
        "--video", action="store_true", help="store frames as AV1 video instead of PNG images"
    )
    parser.add_argument("--workers", type=int, default=2, help="threads reading part masks (default 2)")


def options_from_args(args: argparse.Namespace) -> Hoi4dOptions:
    for name in ("num_waypoints", "stride", "frame_stride", "min_frames", "workers"):
        if getattr(args, name) < 1:
            raise ValueError(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}.")
    if args.max_gap < 0:
        raise ValueError(f"--max-gap must be >= 0, got {args.max_gap}.")
    for name in ("resize", "original_size"):
        size = getattr(args, name)
        if size is not None and min(size) < 1:
            raise ValueError(
                f"--{name.replace('_', '-')} needs a positive HEIGHT and WIDTH, got {list(size)}."
            )
    return Hoi4dOptions(
        root=args.root,
        annotations=args.annotations or args.root,
        camera=args.camera,
        original_size=(args.original_size[1], args.original_size[0]),
        image_size=(args.resize[1], args.resize[0]) if args.resize else None,
        num_waypoints=args.num_waypoints,
        stride=args.stride,
        frame_stride=args.frame_stride,
        max_gap=args.max_gap,
        min_frames=args.min_frames,
        excluded_events=tuple(args.exclude_events),
        instruction_template=args.instruction_template,
        sequence_list=args.sequences,
        workers=args.workers,
    )


def plan(args: argparse.Namespace) -> ConversionPlan:

    options = options_from_args(args)
    index = index_sequences(options)
    width, height = options.stored_size
    features = waypoint_features(
        {options.camera: (height, width)}, options.num_waypoints, use_videos=args.video
    )
    record_original_image_size(features, *options.original_size)
    notes = [
        f"left out {index.excluded} segments named {', '.join(options.excluded_events)} (no object motion)"
    ]
    return ConversionPlan(
        features,
        hoi4d_episodes(options, index),
        HOI4D_FPS,
        total=index.total,
        robot_type="human_hand",
        notes=notes,
    )


register_source(
    "hoi4d",
    "raw HOI4D: part-mask centroid tracks per action segment of action/color.json",
    add_arguments,
    plan,
)
