"""Frames stored at the model's input size.

Training reads every frame from disk; a policy that looks at 64 x 64 pays for decoding 224 x 224
PNGs it immediately shrinks. Writers can store frames already shrunk with the exact resize the
model's `Letterbox` applies at inference (aspect ratio kept, bilinear with antialiasing), and note
the original size in the features, so waypoints keep referring to the original frame and the
model sees the same pixels in training and on the env's full-size frames.
"""

from __future__ import annotations

import numpy as np
import torch

from lerobot_a0.letterbox import Letterbox


def stored_frame_size(height: int, width: int, model_input_size: int | None) -> tuple[int, int]:
    """(H, W) frames of (height, width) are stored at: fitted into ``model_input_size`` (None: as is)."""
    if model_input_size is None:
        return int(height), int(width)
    if model_input_size < 8:
        raise ValueError(f"model_input_size must be at least 8 pixels, got {model_input_size}.")
    return Letterbox(int(height), int(width), int(model_input_size)).resized_hw


def shrink_frame(frame: np.ndarray, model_input_size: int | None) -> np.ndarray:
    """uint8 (H, W, 3) -> uint8 (h, w, 3) resized as `Letterbox.images` resizes (no padding stored)."""
    frame = np.asarray(frame)
    if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
        raise ValueError(f"Expected a uint8 (H, W, 3) frame, got {frame.dtype} {frame.shape}.")
    size = stored_frame_size(frame.shape[0], frame.shape[1], model_input_size)
    if size == frame.shape[:2]:
        return frame
    pixels = torch.from_numpy(np.ascontiguousarray(frame)).permute(2, 0, 1)[None].float() / 255.0
    small = Letterbox(frame.shape[0], frame.shape[1], int(model_input_size)).resize(pixels)
    return (small[0].permute(1, 2, 0).clamp(0.0, 1.0) * 255.0).round().to(torch.uint8).numpy()
