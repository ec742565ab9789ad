"""The A0-Dataset's DROID subsets: ``droid-cotrack`` (CoTracker tracks) and ``droid-molmo-sam2``.

``<subset>/episode_*.json``: ``metadata.validRange`` {start, end}, ``metadata.instructions`` (a
list for CoTracker labels, a string for Molmo+SAM2), optional ``metadata.is_valid``,
``waypoints2d`` (one normalised (u, v) per frame) and ``cam_highs`` (frame paths relative to the
subset folder), both indexed by frame number.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

from ...data.writer import Episode, EpisodeError
from .._common import failed_episode
from .labels import LabelledEpisode, Subset, SubsetContext, read_json, track_episode


def label_files(folder: Path) -> list[Path]:
    return sorted(folder.glob("episode*.json"))


def read(ctx: SubsetContext) -> Iterator[LabelledEpisode | Episode]:
    for path in label_files(ctx.folder):
        if not ctx.split_filter(path):
            continue
        source_id = f"{ctx.name}/{path.stem}"
        try:
            data = read_json(path)
            metadata = data.get("metadata", {})
            if not metadata.get("is_valid", True):
                ctx.skips.add("episodes", "marked metadata.is_valid = false by the authors")
                continue
            yield track_episode(ctx, source_id, path, data, metadata, image_root=ctx.folder, offset=0)
        except EpisodeError as err:
            yield failed_episode(source_id, err)


DROID_COTRACK = Subset("droid-cotrack", 15, "normalized", read, label_files, "train_test_split.json")
DROID_MOLMO_SAM2 = Subset(
    "droid_molmo_sam2", 15, "normalized", read, label_files, "train_test_split_droid.json"
)
