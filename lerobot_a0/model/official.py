"""The official A0 code's input conventions (`A0Config.convention = "official"`).

The authors' model was trained on frames padded to a square at their native resolution with
SigLIP's mean colour anchored at the top-left, then put through SigLIP's own image processor
(resize to 384 x 384, bicubic, mean/std 0.5); its waypoints are (u, v) in [0, 1] of the original
frame, diffused as such; a blank previous frame is a uniform grey at SigLIP's mean. The project's
own convention (`Letterbox`, centered, [-1, 1]) lives in `lerobot_a0.letterbox` and `diffusion.py`;
`conventions.py` wraps both as the objects `A0Policy` calls.
"""

from __future__ import annotations

import numpy as np
import torch


def mean_color_uint8(mean: tuple[float, ...]) -> tuple[int, ...]:
    """The padding / blank colour of the official code: ``int(m * 255)`` per channel (127 for 0.5)."""
    return tuple(int(m * 255) for m in mean)


def to_uint8(images: torch.Tensor) -> torch.Tensor:
    """Float frames in [0, 1] -> uint8 (the official code reads 8-bit image files)."""
    return (images.clamp(0.0, 1.0) * 255.0).round().to(torch.uint8)


def pad_to_square_top_left(images: torch.Tensor, fill: tuple[int, ...]) -> torch.Tensor:
    """(N, C, H, W) -> (N, C, S, S), S = max(H, W): the frame at the top-left corner, the rest
    ``fill`` (one value per channel)."""
    height, width = images.shape[-2:]
    side = max(height, width)
    if height == width:
        return images
    canvas = torch.tensor(fill, dtype=images.dtype, device=images.device).view(1, -1, 1, 1)
    canvas = canvas.expand(images.shape[0], -1, side, side).clone()
    canvas[..., :height, :width] = images
    return canvas


def uniform_blank(images: torch.Tensor, mean: tuple[float, ...]) -> torch.Tensor:
    """Frames of a uniform grey at the encoder's mean, as 8-bit values (the official blank
    previous image, 127 / 255 for SigLIP), shaped like ``images``."""
    grey = torch.tensor(mean_color_uint8(mean), dtype=images.dtype, device=images.device) / 255.0
    return grey.view(*[1] * (images.ndim - 3), -1, 1, 1).expand_as(images)


class OfficialFramePreprocessor:
    """Frames (N, 3, H, W) float in [0, 1], any H and W -> SigLIP pixel values (N, 3, S, S).

    Quantise to 8 bits, pad to a square top-left with the mean colour, then transformers'
    `SiglipImageProcessorPil` (the PIL-backed SigLIP processor, as in the official code) with the
    settings of ``google/siglip-so400m-patch14-384``: resize to ``size`` x ``size`` (bicubic),
    rescale by 1/255, normalise by ``mean`` / ``std``.
    """

    def __init__(self, size: int, mean=(0.5, 0.5, 0.5), std=(0.5, 0.5, 0.5)):
        from transformers.image_utils import PILImageResampling
        from transformers.models.siglip.image_processing_pil_siglip import SiglipImageProcessorPil

        self.size = int(size)
        self.mean = tuple(float(m) for m in mean)
        self.std = tuple(float(s) for s in std)
        self.fill = mean_color_uint8(self.mean)
        self.processor = SiglipImageProcessorPil(
            do_resize=True,
            size={"height": self.size, "width": self.size},
            resample=PILImageResampling.BICUBIC,
            do_rescale=True,
            rescale_factor=1 / 255,
            do_normalize=True,
            image_mean=list(self.mean),
            image_std=list(self.std),
        )

    def squares(self, images: torch.Tensor) -> torch.Tensor:
        """The padded 8-bit squares (N, 3, S', S') the processor resizes."""
        if images.ndim != 4 or images.shape[1] != 3:
            raise ValueError(f"Expected frames of shape (N, 3, H, W), got {tuple(images.shape)}.")
        return pad_to_square_top_left(to_uint8(images), self.fill)

    def __call__(self, images: torch.Tensor) -> torch.Tensor:
        squares = self.squares(images).permute(0, 2, 3, 1).cpu().numpy()
        pixels = self.processor(
            [np.ascontiguousarray(square) for square in squares],
            return_tensors="pt",
            input_data_format="channels_last",
        )["pixel_values"]
        return pixels.to(device=images.device, dtype=torch.float32)
