"""Visual conditioning: the current and previous frame, and Position Offset Attention tokens."""

from __future__ import annotations

import torch


def split_frames(
    images: torch.Tensor, is_pad: torch.Tensor | None = None
) -> tuple[torch.Tensor, torch.Tensor]:
    """Current and previous frame of a batch.

    ``images`` is (B, C, H, W) (a single frame: it is its own previous frame) or (B, F, C, H, W)
    from LeRobot's observation delta indices, oldest first (previous = index 0, current = -1).
    Where ``is_pad`` (B, F) marks the previous frame as padding (the episode had not started yet),
    the current frame stands in for it.
    """
    if images.ndim == 4:
        return images, images
    if images.ndim != 5:
        raise ValueError(
            f"Expected images of shape (B, C, H, W) or (B, F, C, H, W), got {tuple(images.shape)}."
        )
    current, previous = images[:, -1], images[:, 0]
    if is_pad is not None:
        padded = is_pad[:, 0].to(torch.bool).view(-1, 1, 1, 1)
        previous = torch.where(padded, current, previous)
    return current, previous


def position_offset_tokens(current: torch.Tensor, previous: torch.Tensor | None) -> torch.Tensor:
    """Position Offset Attention: ``[enc(I_t) - enc(I_prev) ; enc(I_t)]`` along the token axis.

    Both inputs are (B, N, D) encoder tokens; returns (B, 2N, D), frame slot 0 the offset and slot
    1 the current frame. With ``previous=None`` (POA switched off) the current tokens alone.
    """
    if previous is None:
        return current
    if previous.shape != current.shape:
        raise ValueError(
            f"Current and previous tokens differ in shape: {tuple(current.shape)} vs {tuple(previous.shape)}."
        )
    return torch.cat([current - previous, current], dim=1)


def blank_like(images: torch.Tensor) -> torch.Tensor:
    """Flat images of each frame's mean colour (the official training replaces the previous frame
    by one of these 40% of the time, so the model also works without motion cues)."""
    return images.mean(dim=(-2, -1), keepdim=True).expand_as(images)
