"""One image convention for training and inference: resize to fit a square, pad centred.

`Letterbox` maps a (H, W) frame onto an S x S model input (aspect ratio kept, grey bars split
evenly on both sides), and maps waypoints between the contract's normalised (u, v) = (x / W,
y / H) of the original frame and normalised coordinates of the square input, exactly both ways.
Pixel centres sit at integer coordinates (the contract's convention); resizing is bilinear with
``align_corners=False``, under which original pixel x lands at ``(x + 0.5) * W' / W - 0.5``.

The official A0 code pads from the top-left in training and centred at inference while scaling
points by the original size; here both paths share this one class.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F  # noqa: N812  (the PyTorch idiom)


@dataclass(frozen=True)
class Letterbox:
    height: int
    width: int
    size: int
    fill: float = 0.5

    def __post_init__(self):
        if min(self.height, self.width, self.size) < 1:
            raise ValueError(
                f"Letterbox needs positive sizes, got {self.height}x{self.width} -> {self.size}."
            )

    @property
    def resized_hw(self) -> tuple[int, int]:
        scale = self.size / max(self.height, self.width)
        return max(1, round(self.height * scale)), max(1, round(self.width * scale))

    @property
    def offset_xy(self) -> tuple[int, int]:
        resized_h, resized_w = self.resized_hw
        return (self.size - resized_w) // 2, (self.size - resized_h) // 2

    def _affine(self, device: torch.device) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Per-axis (scale, shift) with  x_square_pixels = scale * x_original_pixels + shift, and
        the original (W, H)."""
        resized_h, resized_w = self.resized_hw
        offset_x, offset_y = self.offset_xy
        scale = torch.tensor(
            [resized_w / self.width, resized_h / self.height], dtype=torch.float64, device=device
        )
        offset = torch.tensor([offset_x, offset_y], dtype=torch.float64, device=device)
        original_size = torch.tensor([self.width, self.height], dtype=torch.float64, device=device)
        return scale, 0.5 * scale - 0.5 + offset, original_size

    def images(self, images: torch.Tensor) -> torch.Tensor:
        """(..., C, H, W) float in [0, 1] -> (..., C, S, S)."""
        if tuple(images.shape[-2:]) != (self.height, self.width):
            raise ValueError(
                f"Letterbox for {self.height}x{self.width} frames got {tuple(images.shape[-2:])}."
            )
        leading = images.shape[:-3]
        flat = self.resize(images.reshape(-1, *images.shape[-3:]))
        resized_h, resized_w = self.resized_hw
        offset_x, offset_y = self.offset_xy
        pad = (offset_x, self.size - resized_w - offset_x, offset_y, self.size - resized_h - offset_y)
        if any(pad):
            flat = F.pad(flat, pad, value=self.fill)
        return flat.reshape(*leading, *flat.shape[-3:])

    def resize(self, images: torch.Tensor) -> torch.Tensor:
        """(N, C, H, W) -> (N, C, h, w): the resize step alone (datasets store frames shrunk this way)."""
        resized_h, resized_w = self.resized_hw
        if (resized_h, resized_w) == tuple(images.shape[-2:]):
            return images
        return F.interpolate(
            images, size=(resized_h, resized_w), mode="bilinear", align_corners=False, antialias=True
        )

    def to_square(self, points_uv: torch.Tensor) -> torch.Tensor:
        """Normalised (u, v) of the original frame -> normalised coordinates of the square input."""
        scale, shift, original_size = self._affine(points_uv.device)
        square = (points_uv.to(torch.float64) * original_size * scale + shift) / self.size
        return square.to(points_uv.dtype)

    def from_square(self, points_square: torch.Tensor) -> torch.Tensor:
        """Exact inverse of `to_square`."""
        scale, shift, original_size = self._affine(points_square.device)
        uv = ((points_square.to(torch.float64) * self.size - shift) / scale) / original_size
        return uv.to(points_square.dtype)
