"""The A0-Dataset's ``maniskill`` subset.

``maniskill/<task>/label/out*.json``: the DROID subsets' keys, but ``waypoints2d`` and
``cam_highs`` start at ``validRange.start``, points are pixels, and frame paths are relative to
``maniskill/<task>``.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

from ...data.writer import Episode, EpisodeError
from .._common import failed_episode
from .labels import LabelledEpisode, Subset, SubsetContext, read_json, track_episode, valid_range


def label_files(folder: Path) -> list[Path]:
    return sorted(folder.glob("*/label/out*.json"))


def read(ctx: SubsetContext) -> Iterator[LabelledEpisode | Episode]:
    for path in label_files(ctx.folder):
        if not ctx.split_filter(path):
            continue
        task_folder = path.parent.parent
        source_id = f"{ctx.name}/{task_folder.name}/{path.stem}"
        try:
            data = read_json(path)
            metadata = data.get("metadata", {})
            start, _ = valid_range(metadata, path)
            # ManiSkill labels and frame lists begin at validRange.start.
            yield track_episode(ctx, source_id, path, data, metadata, image_root=task_folder, offset=start)
        except EpisodeError as err:
            yield failed_episode(source_id, err)


MANISKILL = Subset("maniskill", 20, "pixels", read, label_files, "train_test_split.json")
