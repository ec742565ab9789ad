"""Labelled episodes of any subset -> episodes of contract frames (normalised, one frame size)."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from ...camera import pixels_to_uv
from ...data.contract import DEFAULT_NUM_WAYPOINTS, TASK, WAYPOINTS, WAYPOINTS_MASK, image_key
from ...data.writer import Episode, EpisodeError
from .._common import outside_unit_square
from .._images import image_size, load_rgb, resize_image
from .labels import LabelledEpisode, Reader, SubsetContext


def first_frame_size(ctx: SubsetContext, read: Reader) -> tuple[int, int]:
    """(height, width) of the first readable frame: the dataset's frame size without --resize."""
    for item in read(ctx):
        if isinstance(item, LabelledEpisode):
            try:
                width, height = image_size(item.image_paths[0])
                return height, width
            except EpisodeError:
                continue
    raise ValueError(
        f"No readable frame found for any episode under {ctx.folder}; check the folder layout and the frames."
    )


def contract_episode(item: LabelledEpisode, ctx: SubsetContext, frame_size: tuple[int, int]) -> Episode:
    """The episode's frames, read lazily; frames whose waypoints leave the image are skipped (counted)."""
    args, camera_key = ctx.args, image_key(ctx.args.camera)
    height, width = frame_size

    def frames() -> Iterator[dict]:
        original_w, original_h = image_size(item.image_paths[0])
        labels = item.labels.astype(np.float32)
        if ctx.coordinates == "pixels":
            labels = pixels_to_uv(item.labels, original_w, original_h, dtype=np.float32)
        keep = ~outside_unit_square(labels)
        if not keep.any():
            raise EpisodeError(
                f"every frame's waypoints leave the {original_w}x{original_h} image (first label "
                f"{item.labels[0].tolist()}); check --coordinates (this subset's points are "
                f"{ctx.coordinates})"
            )
        mask = np.ones(DEFAULT_NUM_WAYPOINTS, dtype=np.float32)
        for number, index in enumerate(np.flatnonzero(keep)):
            image = load_rgb(item.image_paths[index])
            if image.shape[:2] != (original_h, original_w):
                raise EpisodeError(
                    f"frame {item.image_paths[index]} is {image.shape[1]}x{image.shape[0]}, unlike the "
                    f"episode's first frame ({original_w}x{original_h}); its labels cannot share one "
                    "normalisation"
                )
            if args.resize:
                image = resize_image(image, height, width)
            elif image.shape[:2] != (height, width):
                raise EpisodeError(
                    f"frame {item.image_paths[index]} is {image.shape[1]}x{image.shape[0]} but this "
                    f"dataset's frames are {width}x{height} (set by the first episode); pass --resize HEIGHT "
                    "WIDTH to give every frame one size"
                )
            instructions = item.instructions
            cycle = args.instructions == "cycle"
            task = instructions[number % len(instructions)] if cycle else instructions[0]
            yield {camera_key: image, WAYPOINTS: labels[index], WAYPOINTS_MASK: mask, TASK: task}
        ctx.skips.add("frames", "a waypoint leaves the image", int((~keep).sum()))

    return Episode(source_id=item.source_id, task=item.instructions[0], frames=frames())


def contract_episodes(ctx: SubsetContext, read: Reader, frame_size: tuple[int, int]) -> Iterator[Episode]:
    for item in read(ctx):
        yield contract_episode(item, ctx, frame_size) if isinstance(item, LabelledEpisode) else item
