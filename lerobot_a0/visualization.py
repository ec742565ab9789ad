"""Waypoints drawn on their frames: one drawing (`draw_waypoints`) for the grids of ``lerobot-a0-eval``
and ``lerobot-a0-quickstart``, the benchmarks' GIFs and task pictures, and the deployment preview."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

TRUE_COLOR, PREDICTED_COLOR = (40, 220, 40), (235, 40, 40)
CAPTION_HEIGHT = 14
OUTLINE = (0, 0, 0)
Color = tuple[int, int, int]


def draw_waypoints(
    draw,
    points_xy: Sequence[tuple[float, float]],
    color: Color | Sequence[Color],
    *,
    line_width: int = 2,
    line_color: Color | None = None,
    contact_radius: float = 5,
    radius: float = 3,
    outline: Color | None = OUTLINE,
    numbered: bool = False,
) -> None:
    """Waypoints in pixels on a ``PIL.ImageDraw``: a line through them, then a dot each, the contact
    point (the first) larger. ``color`` is one color or one per waypoint (the line takes the first,
    or ``line_color``); ``numbered`` writes each waypoint's index beside its dot."""
    points = [(float(x), float(y)) for x, y in points_xy]
    colors = [color] * len(points) if isinstance(color[0], int) else list(color)
    if len(points) > 1 and line_width > 0:
        draw.line(points, fill=line_color or colors[0], width=line_width)
    for k, (x, y) in enumerate(points):
        r = contact_radius if k == 0 else radius
        fill = colors[min(k, len(colors) - 1)]
        draw.ellipse((x - r, y - r, x + r, y + r), fill=fill, outline=outline)
        if numbered:
            draw.text((x + r + 1, y - 2 * r), str(k), fill=fill)


@dataclass
class GridSample:
    image: np.ndarray  # uint8 H x W x 3
    predicted: np.ndarray  # (T, 2) normalised
    true: np.ndarray
    mask: np.ndarray  # (T,): unsupervised true waypoints are not drawn
    task: str


def draw_waypoint_grid(
    samples: Sequence[GridSample], path: str | Path, *, tile: int = 224, columns: int = 4
) -> Path:
    """A PNG grid of frames with true (green) and predicted (red) waypoints; larger dot = contact point."""
    from PIL import Image, ImageDraw

    if not samples:
        raise ValueError("No samples to draw.")
    columns = min(columns, len(samples))
    rows = math.ceil(len(samples) / columns)
    sheet = Image.new("RGB", (columns * tile, rows * (tile + CAPTION_HEIGHT)), (255, 255, 255))
    for n, sample in enumerate(samples):
        height, width = sample.image.shape[:2]
        scale = tile / max(width, height)
        size = (max(1, round(width * scale)), max(1, round(height * scale)))
        image = Image.fromarray(sample.image).resize(size, Image.Resampling.BILINEAR)
        canvas = Image.new("RGB", (tile, tile), (0, 0, 0))
        canvas.paste(image, (0, 0))
        draw = ImageDraw.Draw(canvas)
        everything = np.ones(len(sample.predicted), dtype=bool)
        for points, color, drawn in (
            (sample.true, TRUE_COLOR, sample.mask > 0.5),
            (sample.predicted, PREDICTED_COLOR, everything),
        ):
            xy = [
                (float(u) * size[0], float(v) * size[1])
                for (u, v), keep in zip(points, drawn, strict=True)
                if keep
            ]
            draw_waypoints(draw, xy, color)
        x0, y0 = (n % columns) * tile, (n // columns) * (tile + CAPTION_HEIGHT)
        sheet.paste(canvas, (x0, y0))
        ImageDraw.Draw(sheet).text((x0 + 2, y0 + tile), sample.task[:40], fill=(0, 0, 0))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    sheet.save(path)
    return path


def frame_to_image(frame) -> np.ndarray:
    """A (3, H, W) float frame in [0, 1] (torch) as the H x W x 3 uint8 image `GridSample` holds."""
    return (frame.permute(1, 2, 0).numpy() * 255).round().clip(0, 255).astype(np.uint8)
