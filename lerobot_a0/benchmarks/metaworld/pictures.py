"""One GIF per Meta-World group from ``lerobot-eval``'s episode videos: a person looks, not reads."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

GIF_SIDE = 160  # px
FRAME_STRIDE = 4  # every 4th control step: a 500-step episode becomes 125 frames
FRAME_MS = 50


def video_frames(path: Path, stride: int = FRAME_STRIDE) -> list[np.ndarray]:
    """Every ``stride``-th frame of an mp4 as RGB arrays (PyAV, which LeRobot already depends on)."""
    import av

    with av.open(str(path)) as container:
        return [
            frame.to_ndarray(format="rgb24")
            for i, frame in enumerate(container.decode(video=0))
            if i % stride == 0
        ]


def write_gif(frames: list[np.ndarray], path: Path, side: int = GIF_SIDE) -> Path:
    if not frames:
        raise ValueError(f"no frames to write into {path}.")
    images = [Image.fromarray(frame).resize((side, side), Image.Resampling.BILINEAR) for frame in frames]
    path.parent.mkdir(parents=True, exist_ok=True)
    images[0].save(path, save_all=True, append_images=images[1:], duration=FRAME_MS, loop=0)
    return path


def group_gifs(eval_dir: Path, output: Path, successes: dict[str, dict[str, bool]], tasks) -> dict[str, str]:
    """``<output>/<group>.gif`` for each group: the first episode video of the group's first task that
    succeeded (else of its first task). ``tasks`` are (group, task) in lerobot-eval's order, whose
    videos lie in ``<eval_dir>/videos/<group>_<index>/``."""
    chosen: dict[str, tuple[int, bool]] = {}
    indices: dict[str, int] = {}
    for group, task in tasks:
        index = indices.get(group, 0)
        indices[group] = index + 1
        succeeded = any(successes.get(task, {}).values())
        if group not in chosen or (succeeded and not chosen[group][1]):
            chosen[group] = (index, succeeded)
    written = {}
    for group, (index, _) in chosen.items():
        videos = sorted((eval_dir / "videos" / f"{group}_{index}").glob("*.mp4"))
        if videos:
            written[group] = str(write_gif(video_frames(videos[0]), output / f"{group}.gif"))
    return written
