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


def group_gif(
    eval_dir: Path, group: str, tasks: list[str], successes: dict[str, dict[str, bool]], path: Path
) -> Path | None:
    """``path``: the first episode video of the first of ``group``'s ``tasks`` that succeeded (else of
    its first task), from the group's ``lerobot-eval`` run in ``eval_dir``, whose videos lie in
    ``videos/<group>_<task index>/``. None when that run wrote no video."""
    succeeded = [index for index, task in enumerate(tasks) if any(successes.get(task, {}).values())]
    index = succeeded[0] if succeeded else 0
    videos = sorted((eval_dir / "videos" / f"{group}_{index}").glob("*.mp4"))
    return write_gif(video_frames(videos[0]), path) if videos else None
