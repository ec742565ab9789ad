"""Waypoint errors in pixels of the original image (the paper's MAE metric).

The error of a waypoint is the mean of |dx| and |dy| in pixels (L1 per coordinate, as the paper
reports). `waypoint_mae_px` averages it over one batch (the training metrics); `WaypointErrors`
sums it over many batches (``lerobot-a0-eval``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch


def pixel_deltas(
    predicted_uv: torch.Tensor, target_uv: torch.Tensor, width: int, height: int
) -> torch.Tensor:
    """(|dx|, |dy|) in pixels, (B, T, 2), of (B, T, 2) normalised (u, v) of a W x H image."""
    scale = torch.tensor([width, height], dtype=predicted_uv.dtype, device=predicted_uv.device)
    return (predicted_uv - target_uv).abs() * scale


def waypoint_mae_px(
    predicted_uv: torch.Tensor, target_uv: torch.Tensor, mask: torch.Tensor, width: int, height: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """Mean absolute error in pixels over supervised waypoints, and over contact points alone.

    ``predicted_uv`` / ``target_uv`` are (B, T, 2) normalised (u, v) of a W x H image, ``mask``
    (B, T). The all-waypoint MAE averages over every supervised waypoint of the batch, the
    first-point MAE over the contact points (waypoint 0).
    """
    error = pixel_deltas(predicted_uv, target_uv, width, height).mean(dim=-1)  # (B, T)
    mask = mask.to(error.dtype)
    all_points = (error * mask).sum() / mask.sum().clamp_min(1.0)
    first = (error[:, 0] * mask[:, 0]).sum() / mask[:, 0].sum().clamp_min(1.0)
    return all_points, first


@dataclass
class WaypointErrors:
    """Running sums of waypoint errors in original-image pixels."""

    abs_px_sum: float = 0.0  # sum over supervised waypoints of (|du| W + |dv| H) / 2
    distance_px_sum: float = 0.0
    points: int = 0
    first_abs_px_sum: float = 0.0
    first_points: int = 0

    def add(
        self, predicted_uv: np.ndarray, true_uv: np.ndarray, mask: np.ndarray, width: int, height: int
    ) -> None:
        """Add a batch: predicted / true (B, T, 2) normalised (u, v), mask (B, T) of 0 / 1."""
        # float64: sums over a whole dataset must not lose the small errors
        predicted_uv, true_uv = (torch.as_tensor(np.asarray(a, np.float64)) for a in (predicted_uv, true_uv))
        supervised = torch.as_tensor(np.asarray(mask, np.float64)) > 0.5
        shapes_match = predicted_uv.shape == true_uv.shape and predicted_uv.shape[:2] == supervised.shape
        if not shapes_match or predicted_uv.shape[-1] != 2:
            raise ValueError(
                f"Shapes do not match: predicted {tuple(predicted_uv.shape)}, true {tuple(true_uv.shape)}, "
                f"mask {tuple(supervised.shape)}; expected (B, T, 2), (B, T, 2) and (B, T)."
            )
        deltas = pixel_deltas(predicted_uv, true_uv, width, height)
        per_point = deltas.mean(dim=-1)
        self.abs_px_sum += float(per_point[supervised].sum())
        self.distance_px_sum += float(torch.linalg.vector_norm(deltas, dim=-1)[supervised].sum())
        self.points += int(supervised.sum())
        self.first_abs_px_sum += float(per_point[:, 0][supervised[:, 0]].sum())
        self.first_points += int(supervised[:, 0].sum())

    @property
    def mae_px(self) -> float:
        return self.abs_px_sum / self.points if self.points else math.nan

    @property
    def first_point_mae_px(self) -> float:
        return self.first_abs_px_sum / self.first_points if self.first_points else math.nan

    @property
    def mean_distance_px(self) -> float:
        return self.distance_px_sum / self.points if self.points else math.nan
