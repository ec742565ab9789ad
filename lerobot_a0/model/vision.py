"""Image encoders: frames (N, 3, S, S) in [0, 1] -> a grid of tokens (N, rows * cols, dim).

- `ConvImageEncoder`: a small trainable CNN, for training from scratch on a CPU.
- `SiglipImageEncoder`: a frozen SigLIP vision tower loaded through transformers from a hub id or
  a local folder (the paper's ``google/siglip-so400m-patch14-384``: 27 x 27 = 729 tokens x 1152).

Frozen encoders are kept out of the policy's module tree (see `FrozenModule`), so checkpoints hold
only what A0 trains and the encoder is reloaded from its own source.
"""

from __future__ import annotations

import logging

import torch
from torch import nn

from ._hf import quiet_loading

logger = logging.getLogger(__name__)


class FrozenModule:
    """Holds a frozen ``nn.Module`` without registering it as a submodule of its owner.

    Its weights stay out of ``state_dict()``, ``parameters()`` (so out of the optimiser and DDP)
    and checkpoints; it follows its inputs to their device on first use.
    """

    def __init__(self, module: nn.Module):
        module.eval()
        module.requires_grad_(False)
        self.module = module

    def to_device_of(self, tensor: torch.Tensor) -> nn.Module:
        parameter = next(self.module.parameters(), None)
        if parameter is not None and parameter.device != tensor.device:
            self.module.to(tensor.device)
        return self.module


class ConvImageEncoder(nn.Module):
    """Stride-2 conv stages (3x3 conv -> GroupNorm -> GELU): an S x S frame becomes an (S / 2^n)^2
    grid of tokens with ``channels[-1]`` features.

    The frame enters with two extra channels holding each pixel's (x, y) in [-1, 1] (CoordConv), so
    token features can say exactly where in their patch an object sits: a from-scratch encoder then
    learns sub-patch localisation in minutes instead of inferring it from border effects.

    With ``text_dim``, every stage is FiLM-modulated by a pooled instruction embedding
    (``features * (1 + gamma) + beta`` after the norm, gamma and beta linear in the text, zero at
    initialisation): the words reach the image features early, so a still scene's tokens already
    single out the object the instruction names. Late cross-attention alone does not learn that at
    CPU scale (docs/policy.md, "Grounding").

    With ``pointer_points`` = K > 0 (needs ``text_dim``), a 1x1 conv turns the last text-modulated
    feature map into K heat maps whose spatial-softmax expectations over the cell centres are the
    encoder's own estimates of the first K waypoints (normalised coordinates of the square input):
    `encode` returns them beside the tokens, the policy supervises them with the waypoint labels and
    hands them to the DiT. A heat map localises far better than attention over tokens at CPU
    scale: with the contact alone (K = 1) the plate a block goes to and the board an eraser wipes
    stay unlocalised (docs/closed_loop.md). ``pointer_fine_grid`` draws the heat maps on the grid
    of the last-but-one stage (cells half as wide; the last stage's features upsampled beside that
    stage's, a 3x3 head): on held-out wipe_board scenes the contact's mean error fell from 2.6 to
    1.1 px of 224.
    """

    frozen = False

    def __init__(
        self,
        input_size: int,
        channels: tuple[int, ...] = (32, 64, 128),
        text_dim: int | None = None,
        pointer_points: int = 0,
        pointer_fine_grid: bool = False,
    ):
        super().__init__()
        downsample = 2 ** len(channels)
        if input_size % downsample:
            raise ValueError(
                f"ConvImageEncoder with {len(channels)} stride-2 stages needs an image size divisible by "
                f"{downsample}, got {input_size}; change image_size or conv_channels."
            )
        self.stages = nn.ModuleList()
        in_channels = 3 + 2
        for out_channels in channels:
            self.stages.append(
                nn.Sequential(
                    nn.Conv2d(in_channels, out_channels, 3, stride=2, padding=1),
                    nn.GroupNorm(max(1, out_channels // 16), out_channels),
                )
            )
            in_channels = out_channels
        self.film = None
        if text_dim is not None:
            self.film = nn.ModuleList(nn.Linear(text_dim, 2 * c) for c in channels)
            for layer in self.film:
                nn.init.zeros_(layer.weight)
                nn.init.zeros_(layer.bias)
        if pointer_points < 0:
            raise ValueError(f"pointer_points must be >= 0, got {pointer_points}.")
        if pointer_points and text_dim is None:
            raise ValueError(
                "The waypoint pointer reads text-modulated features: give text_dim with pointer_points > 0."
            )
        if pointer_fine_grid and len(channels) < 2:
            raise ValueError("pointer_fine_grid reads the last two stages: give at least two conv_channels.")
        self.pointer_fine_grid = pointer_fine_grid
        pointer_in = channels[-1] + (channels[-2] if pointer_fine_grid else 0)
        kernel = 3 if pointer_fine_grid else 1
        self.pointer_head = (
            nn.Conv2d(pointer_in, pointer_points, kernel, padding=kernel // 2) if pointer_points else None
        )
        self.activation = nn.GELU()
        self.input_size = input_size
        self.grid = (input_size // downsample, input_size // downsample)
        self.token_dim = channels[-1]
        coords = torch.linspace(-1.0, 1.0, input_size)
        grid_y, grid_x = torch.meshgrid(coords, coords, indexing="ij")
        self.register_buffer("coordinates", torch.stack([grid_x, grid_y])[None], persistent=False)
        # Cell centres of the heat maps' grid in normalised square coordinates (x / S, pixel
        # centres at integers: cell i of g spans input pixels [i S/g, (i+1) S/g)).
        rows, cols = (2 * self.grid[0], 2 * self.grid[1]) if pointer_fine_grid else self.grid
        center_y = ((torch.arange(rows) + 0.5) * input_size / rows - 0.5) / input_size
        center_x = ((torch.arange(cols) + 0.5) * input_size / cols - 0.5) / input_size
        cy, cx = torch.meshgrid(center_y, center_x, indexing="ij")
        self.register_buffer("cell_centers", torch.stack([cx, cy], dim=-1).reshape(-1, 2), persistent=False)

    @property
    def has_pointer(self) -> bool:
        return self.pointer_head is not None

    @property
    def text_conditioned(self) -> bool:
        return self.film is not None

    def forward(self, images: torch.Tensor, text: torch.Tensor | None = None) -> torch.Tensor:
        """``images`` (N, 3, S, S) in [0, 1]; ``text`` (N, text_dim), required with FiLM."""
        return self.encode(images, text)[0]

    def encode(
        self, images: torch.Tensor, text: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """Tokens (N, rows * cols, C) and, with a pointer, the waypoint estimates (N, K, 2) in
        [0, 1] of the square input (else None)."""
        if self.film is not None and text is None:
            raise ValueError(
                "This ConvImageEncoder is text-conditioned (FiLM): pass the pooled instruction embedding."
            )
        coordinates = self.coordinates.to(images.dtype).expand(len(images), -1, -1, -1)
        features = torch.cat([images * 2.0 - 1.0, coordinates], dim=1)
        for index, stage in enumerate(self.stages):
            finer = features  # the input of the last stage: the last-but-one stage's output
            features = stage(features)
            if self.film is not None:
                gamma, beta = self.film[index](text).unsqueeze(-1).unsqueeze(-1).chunk(2, dim=1)
                features = features * (1.0 + gamma) + beta
            features = self.activation(features)
        pointer = None
        if self.pointer_head is not None:
            maps = features
            if self.pointer_fine_grid:  # the last stage's features upsampled beside the stage before's
                maps = torch.cat([nn.functional.interpolate(features, scale_factor=2.0), finer], dim=1)
            weights = self.pointer_head(maps).flatten(2).softmax(dim=-1)  # (N, K, rows * cols)
            pointer = weights @ self.cell_centers.to(weights.dtype)  # (N, K, 2)
        return features.flatten(2).transpose(1, 2), pointer  # (N, rows * cols, C)


class SiglipImageEncoder:
    """Frozen SigLIP vision tower; the last hidden state is the token grid (no pooling head)."""

    frozen = True

    def __init__(self, name_or_path: str, *, dtype: torch.dtype = torch.float32):
        from transformers import SiglipVisionModel

        try:
            with quiet_loading():
                model = SiglipVisionModel.from_pretrained(name_or_path, dtype=dtype)
        except OSError as err:
            raise OSError(
                f"Could not load the SigLIP vision encoder {name_or_path!r}: {err}. Pass a local folder "
                "(saved with save_pretrained) as vision_encoder_name_or_path, or download the model while "
                "online."
            ) from err
        self._model = FrozenModule(model)
        vision_config = model.config
        self.input_size = int(vision_config.image_size)
        side = self.input_size // int(vision_config.patch_size)
        self.grid = (side, side)
        self.token_dim = int(vision_config.hidden_size)
        self.mean, self.std = _normalization_of(name_or_path)

    @classmethod
    def from_model(cls, model: nn.Module, mean=(0.5, 0.5, 0.5), std=(0.5, 0.5, 0.5)) -> SiglipImageEncoder:
        """Wrap an already built ``SiglipVisionModel`` (e.g. random weights, for benchmarks)."""
        encoder = cls.__new__(cls)
        encoder._model = FrozenModule(model)
        encoder.input_size = int(model.config.image_size)
        side = encoder.input_size // int(model.config.patch_size)
        encoder.grid = (side, side)
        encoder.token_dim = int(model.config.hidden_size)
        encoder.mean, encoder.std = tuple(mean), tuple(std)
        return encoder

    @torch.no_grad()
    def __call__(self, images: torch.Tensor) -> torch.Tensor:
        """(N, 3, S, S) frames in [0, 1] -> (N, rows * cols, dim) float32 tokens."""
        mean = torch.tensor(self.mean, device=images.device).view(1, 3, 1, 1)
        std = torch.tensor(self.std, device=images.device).view(1, 3, 1, 1)
        return self.from_pixel_values((images - mean) / std)

    @torch.no_grad()
    def from_pixel_values(self, pixel_values: torch.Tensor) -> torch.Tensor:
        """Already normalised (N, 3, S, S) pixel values (e.g. from SigLIP's image processor) ->
        the last hidden state (N, rows * cols, dim) in float32."""
        model = self._model.to_device_of(pixel_values)
        dtype = next(model.parameters()).dtype
        return model(pixel_values=pixel_values.to(dtype)).last_hidden_state.float()


def _normalization_of(name_or_path: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Pixel mean/std from the model's image processor config; SigLIP's (0.5, 0.5) if it has none."""
    try:
        from transformers import AutoImageProcessor

        processor = AutoImageProcessor.from_pretrained(name_or_path)
        return tuple(processor.image_mean), tuple(processor.image_std)
    except (OSError, ValueError, AttributeError, TypeError) as err:
        logger.info("No image processor config for %s (%s); using SigLIP's mean/std 0.5.", name_or_path, err)
        return (0.5, 0.5, 0.5), (0.5, 0.5, 0.5)
