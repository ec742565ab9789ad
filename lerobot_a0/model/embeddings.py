"""Fixed sinusoidal embeddings: diffusion timesteps and multi-dimensional token positions.

Image tokens are placed on a (frame slot, patch row, patch column) grid and waypoint tokens on a
(token index) grid; each grid axis with more than one position gets an equal, even share of the
embedding channels (as in RDT, which A0 builds on), so two tokens differ in exactly the axes where
their positions differ.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import nn


def sincos_embedding_1d(
    positions: torch.Tensor, dim: int, max_period: float = 10000.0, *, dtype: torch.dtype = torch.float64
) -> torch.Tensor:
    """(N,) positions -> (N, dim) float32 with [sin | cos] halves; ``dim`` must be even.

    ``dtype`` is the precision the frequencies and angles are computed in (float64 by default; the
    official A0 code computes its timestep features in float32, which shifts angles of large
    timesteps by ~1e-4).
    """
    if dim % 2:
        raise ValueError(f"A sinusoidal embedding needs an even dimension, got {dim}.")
    half = dim // 2
    frequencies = torch.exp(
        -math.log(max_period) * torch.arange(half, dtype=dtype, device=positions.device) / half
    )
    angles = positions.to(dtype)[:, None] * frequencies[None]
    return torch.cat([torch.sin(angles), torch.cos(angles)], dim=-1).float()


def sincos_embedding_nd(grid_sizes: Sequence[int], dim: int) -> torch.Tensor:
    """Embeddings of every point of a grid, flattened in row-major order: (prod(grid_sizes), dim).

    Axes of size 1 carry no information and get no channels; the others share ``dim`` equally
    (rounded down to an even number, the remainder stays zero).
    """
    grid_sizes = tuple(int(size) for size in grid_sizes)
    embedding = torch.zeros(*grid_sizes, dim)
    varying = [axis for axis, size in enumerate(grid_sizes) if size > 1]
    if not varying:
        return embedding.reshape(-1, dim)
    per_axis = (dim // len(varying)) // 2 * 2
    if per_axis == 0:
        raise ValueError(f"dim={dim} is too small to embed a grid of shape {grid_sizes}.")
    for slot, axis in enumerate(varying):
        axis_embedding = sincos_embedding_1d(torch.arange(grid_sizes[axis]), per_axis)
        view_shape = [1] * len(grid_sizes) + [per_axis]
        view_shape[axis] = grid_sizes[axis]
        embedding[..., slot * per_axis : (slot + 1) * per_axis] += axis_embedding.reshape(view_shape)
    return embedding.reshape(-1, dim)


class TimestepEmbedder(nn.Module):
    """Diffusion timestep -> one token: sinusoidal features followed by a 2-layer SiLU MLP.

    ``frequency_dtype``: precision of the sinusoidal features (float64, or float32 as in the
    official code, whose imported weights are then reproduced to float32 rounding).
    """

    def __init__(
        self, hidden_size: int, frequency_dim: int = 256, frequency_dtype: torch.dtype = torch.float64
    ):
        super().__init__()
        self.frequency_dim = frequency_dim
        self.frequency_dtype = frequency_dtype
        self.mlp = nn.Sequential(
            nn.Linear(frequency_dim, hidden_size), nn.SiLU(), nn.Linear(hidden_size, hidden_size)
        )
        nn.init.normal_(self.mlp[0].weight, std=0.02)
        nn.init.normal_(self.mlp[2].weight, std=0.02)

    def forward(self, timesteps: torch.Tensor) -> torch.Tensor:
        """(B,) integer or fractional timesteps -> (B, hidden_size)."""
        features = sincos_embedding_1d(
            timesteps.reshape(-1), self.frequency_dim, dtype=self.frequency_dtype
        ).to(self.mlp[0].weight)
        return self.mlp(features)
