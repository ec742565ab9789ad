"""The A0-Dataset's ``hoi4d`` subset: one episode per manipulation event of a HOI4D video.

``hoi4d_metadata/**/metadata.json``: ``image_dir`` (relative to ``HOI4D_release``), ``label_name``,
``task_name``, ``frames`` [{frame_index, center: [x, y] pixels or null}], ``events_frame``
[{id, event, start_frame, end_frame}]; frames ``HOI4D_release/<image_dir>/<frame:05d>.jpg``
(decoded from the release videos).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from ...data.contract import DEFAULT_NUM_WAYPOINTS
from ...data.writer import Episode, EpisodeError
from .._common import NON_MANIPULATION_EVENTS, failed_episode
from .labels import LabelledEpisode, Subset, SubsetContext, read_json, require, track_indices


def label_files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*.json") if p.name != "train_test_split.json")


def read(ctx: SubsetContext) -> Iterator[LabelledEpisode | Episode]:
    for path in label_files(ctx.folder):
        if not ctx.split_filter(path):
            continue
        video_id = path.parent.relative_to(ctx.folder).as_posix()
        try:
            data = read_json(path)
            image_dir = ctx.hoi4d_release / str(require(data, "image_dir", path))
            object_label, task_name = require(data, "label_name", path), require(data, "task_name", path)
            frames = require(data, "frames", path)
            centres = {int(frame["frame_index"]): frame.get("center") for frame in frames}
            events = require(data, "events_frame", path)
        except (EpisodeError, KeyError, TypeError, ValueError) as err:
            if not isinstance(err, EpisodeError):
                err = EpisodeError(f"label file {path} is malformed ({err!r})")
            yield failed_episode(f"hoi4d/{video_id}", err)
            continue
        for number, event in enumerate(events):
            source_id = f"hoi4d/{video_id}/event{event.get('id', number)}"
            try:
                episode = _event_episode(
                    ctx, path, event, centres, image_dir, object_label, task_name, source_id
                )
            except EpisodeError as err:
                yield failed_episode(source_id, err)
                continue
            if episode is not None:
                yield episode


def _event_episode(
    ctx, path, event, centres, image_dir, object_label, task_name, source_id
) -> LabelledEpisode | None:
    name = event.get("event")
    if name in NON_MANIPULATION_EVENTS:  # as written: the authors' loader compares the names exactly
        events = " / ".join(NON_MANIPULATION_EVENTS)
        ctx.skips.add("episodes", f"HOI4D events {events} (not manipulations; the authors drop them)")
        return None
    try:
        start, end = int(event["start_frame"]), int(event["end_frame"])
    except (KeyError, TypeError, ValueError) as err:
        raise EpisodeError(
            f"label file {path}: event {event!r} has no integer start_frame / end_frame"
        ) from err
    end = min(end, max(centres) if centres else -1)
    if end - start - 1 < DEFAULT_NUM_WAYPOINTS:  # the authors' minimum segment length
        shortest = DEFAULT_NUM_WAYPOINTS + 2
        ctx.skips.add("episodes", f"HOI4D segments shorter than {shortest} frames (the authors' minimum)")
        return None
    track = np.full((end - start + 1, 2), np.nan)
    for frame in range(start, end + 1):
        centre = centres.get(frame)
        if centre is not None:
            try:
                track[frame - start] = np.asarray(centre, dtype=np.float64).reshape(2)
            except (TypeError, ValueError) as err:
                raise EpisodeError(
                    f"label file {path}: frame {frame} has centre {centre!r}, not an (x, y) point"
                ) from err
    missing = np.flatnonzero(~np.isfinite(track).all(axis=1)) + start
    if len(missing):
        raise EpisodeError(
            f"label file {path}: event {name!r} (frames {start}-{end}) has no mask centre at frame(s) "
            f"{missing[:10].tolist()}; the episode cannot be labelled"
        )
    label_track, indices = track_indices(ctx, track, np.arange(len(track)), len(track) - 1)
    instruction = f"Task: {task_name}. {name} {object_label}."  # the authors' wording
    images = [image_dir / f"{frame:05d}.jpg" for frame in range(start, end + 1)]
    return LabelledEpisode(source_id, [instruction], images, label_track[indices])


HOI4D = Subset("hoi4d_metadata", 15, "pixels", read, None, "train_test_split.json", needs_hoi4d_release=True)
