"""The official A0 training augmentation: a random crop and a random rotation, applied to both frames
of a sample and to its waypoints alike (torchvision's v2 geometry on images and key points).

Per sample, with probability ``crop_prob`` a window of ``crop_scale`` of the frame's width and
height at a random place is cut out and resized back to the frame size; then, with probability
``rotation_prob``, the frame turns about its centre by an angle drawn from
[-max_rotation_degrees, max_rotation_degrees], the corners filled with grey. As in the official
code, a crop that would cut off a supervised waypoint is not applied; unlike it, neither is a
rotation that would turn one out of the frame, so labels stay inside the image as the data
contract says.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torchvision import tv_tensors
from torchvision.transforms.v2 import functional as TF  # noqa: N812  (as torch.nn.functional is F)

# torchvision puts pixel i on [i, i + 1); the data contract puts its centre at i.
_PIXEL_CENTER = 0.5


@dataclass(frozen=True)
class CropRotateAugmentation:
    crop_prob: float = 0.15
    crop_scale: float = 0.85
    rotation_prob: float = 0.15
    max_rotation_degrees: float = 30.0
    fill: float = 0.5

    @property
    def enabled(self) -> bool:
        return self.crop_prob > 0 or self.rotation_prob > 0

    def __call__(
        self,
        frames: torch.Tensor,
        waypoints: torch.Tensor,
        mask: torch.Tensor,
        generator: torch.Generator | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """``frames`` (B, F, C, H, W) in [0, 1] (all frames of a sample move together), ``waypoints``
        (B, T, 2) normalised (u, v), ``mask`` (B, T); returns the augmented frames and waypoints."""
        height, width = frames.shape[-2:]
        size = torch.tensor([width, height], dtype=waypoints.dtype, device=waypoints.device)
        frames, waypoints = frames.clone(), waypoints.clone()
        draws = torch.rand(len(frames), 5, generator=generator)
        for index, (crop, rotate, left, top, angle) in enumerate(draws.tolist()):
            supervised = mask[index] > 0
            points = tv_tensors.KeyPoints(
                waypoints[index] * size + _PIXEL_CENTER, canvas_size=(height, width)
            )
            sample, changed = frames[index], False
            if crop < self.crop_prob:
                crop_h, crop_w = round(height * self.crop_scale), round(width * self.crop_scale)
                top_px, left_px = round(top * (height - crop_h)), round(left * (width - crop_w))
                cropped = TF.resized_crop(points, top_px, left_px, crop_h, crop_w, [height, width])
                if _inside(cropped[supervised], width, height):
                    sample = TF.resized_crop(
                        sample, top_px, left_px, crop_h, crop_w, [height, width], antialias=True
                    )
                    points, changed = cropped, True
            if rotate < self.rotation_prob:
                degrees = (2 * angle - 1) * self.max_rotation_degrees
                rotated = TF.rotate(points, degrees)
                if _inside(rotated[supervised], width, height):
                    sample = TF.rotate(
                        sample, degrees, interpolation=TF.InterpolationMode.BILINEAR, fill=self.fill
                    )
                    points, changed = rotated, True
            if changed:
                frames[index] = sample
                waypoints[index] = (points.as_subclass(torch.Tensor) - _PIXEL_CENTER) / size
        return frames, waypoints


def _inside(points: torch.Tensor, width: int, height: int) -> bool:
    """All points (torchvision's continuous pixel coordinates) within the frame."""
    points = points.as_subclass(torch.Tensor)
    return bool(
        (
            (points >= 0)
            & (points <= torch.tensor([width, height], dtype=points.dtype, device=points.device))
        ).all()
    )
