"""The HOI4D release on disk: the sequence folders, the action segments of ``action/color.json``
and the part masks of ``2Dseg/`` (layout in `lerobot_a0.convert.hoi4d`)."""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...data.writer import EpisodeError
from .categories import CATEGORIES

HOI4D_WIDTH, HOI4D_HEIGHT = 1920, 1080
HOI4D_FPS = 15  # 300 frames per 20 s video; the stored timestamps only order the frames
SEQUENCE_PATTERN = "ZY*/H*/C*/N*/S*/s*/T*"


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
