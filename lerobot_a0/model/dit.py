"""A0's affordance diffusion transformer: adaptors, DiT blocks and the Spatial Information
Aggregation Layer.

The sequence it denoises is ``[timestep token ; T waypoint tokens]``. Every block is RMSNorm ->
self-attention (RMS-normalised queries and keys) -> RMSNorm -> cross-attention -> RMSNorm -> FFN,
each with a residual. Cross-attention alternates between the instruction's text tokens (even
layers, with their padding mask) and the image tokens (odd layers), so each condition is seen at
every other depth.

Every norm (blocks, queries/keys, decoder) is an `RMSNorm` of one ``rms_norm_variant``:
"standard" divides by the root mean square, "variance" by the root of the unbiased variance about
the mean, which is what the RMSNorm of timm 1.0.3 (pinned by the official A0 code, so in the
authors' checkpoints) computes.
"""

from __future__ import annotations

import re

import torch
import torch.nn.functional as F  # noqa: N812  (the PyTorch idiom)
from torch import nn

from lerobot_a0.configuration_a0 import RMS_NORM_VARIANTS

from .embeddings import TimestepEmbedder, sincos_embedding_1d, sincos_embedding_nd


class RMSNorm(nn.RMSNorm):
    """`torch.nn.RMSNorm` (same ``weight`` parameter, so the same checkpoints) with a choice of the
    statistic it divides by: ``"standard"``, ``x / sqrt(mean(x^2) + eps)``, or ``"variance"``,
    ``x / sqrt(var(x) + eps)`` with the unbiased variance about the mean (timm 1.0.3's RmsNorm,
    the norm of the official A0 weights)."""

    def __init__(self, dim: int, eps: float = 1e-6, variant: str = "standard"):
        if variant not in RMS_NORM_VARIANTS:
            raise ValueError(f"rms_norm_variant must be one of {RMS_NORM_VARIANTS}, got {variant!r}.")
        super().__init__(dim, eps=eps)
        self.variant = variant

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.variant == "standard":
            return super().forward(x)
        return x * torch.rsqrt(torch.var(x, dim=-1, keepdim=True) + self.eps) * self.weight

    def extra_repr(self) -> str:
        return f"{super().extra_repr()}, variant={self.variant}"


def build_adaptor(kind: str, in_features: int, out_features: int) -> nn.Module:
    """``"linear"`` or ``"mlp<N>x_gelu"`` (N linear layers with tanh-GELU between them)."""
    if kind == "linear":
        return nn.Linear(in_features, out_features)
    match = re.fullmatch(r"mlp(\d+)x_gelu", kind)
    if match is None or int(match.group(1)) < 1:
        raise ValueError(f"Unknown adaptor {kind!r}: use 'linear' or 'mlp<N>x_gelu', e.g. 'mlp2x_gelu'.")
    layers: list[nn.Module] = [nn.Linear(in_features, out_features)]
    for _ in range(int(match.group(1)) - 1):
        layers += [nn.GELU(approximate="tanh"), nn.Linear(out_features, out_features)]
    return nn.Sequential(*layers)


class _Attention(nn.Module):
    """Multi-head attention with RMS-normalised queries and keys (qk-norm)."""

    def __init__(self, hidden_size: int, num_heads: int, *, cross: bool, norm_variant: str = "standard"):
        super().__init__()
        if hidden_size % num_heads:
            raise ValueError(f"hidden_size={hidden_size} must be divisible by num_heads={num_heads}.")
        self.num_heads = num_heads
        self.head_dim = hidden_size // num_heads
        self.cross = cross
        if cross:
            self.q = nn.Linear(hidden_size, hidden_size)
            self.kv = nn.Linear(hidden_size, 2 * hidden_size)
        else:
            self.qkv = nn.Linear(hidden_size, 3 * hidden_size)
        self.q_norm = RMSNorm(self.head_dim, eps=1e-6, variant=norm_variant)
        self.k_norm = RMSNorm(self.head_dim, eps=1e-6, variant=norm_variant)
        self.proj = nn.Linear(hidden_size, hidden_size)

    def _heads(self, x: torch.Tensor, count: int) -> tuple[torch.Tensor, ...]:
        batch, length, _ = x.shape
        return x.reshape(batch, length, count, self.num_heads, self.head_dim).permute(2, 0, 3, 1, 4).unbind(0)

    def forward(
        self, x: torch.Tensor, context: torch.Tensor | None = None, mask: torch.Tensor | None = None
    ) -> torch.Tensor:
        if self.cross:
            (q,) = self._heads(self.q(x), 1)
            k, v = self._heads(self.kv(context), 2)
        else:
            q, k, v = self._heads(self.qkv(x), 3)
        q, k = self.q_norm(q), self.k_norm(k)
        attn_mask = None if mask is None else mask[:, None, None, :].to(torch.bool)  # (B, 1, 1, L)
        out = F.scaled_dot_product_attention(q, k, v, attn_mask=attn_mask)
        return self.proj(out.transpose(1, 2).flatten(2))


class DiTBlock(nn.Module):
    def __init__(
        self, hidden_size: int, num_heads: int, ffn_hidden_size: int, norm_variant: str = "standard"
    ):
        super().__init__()
        self.norm1 = RMSNorm(hidden_size, eps=1e-6, variant=norm_variant)
        self.self_attn = _Attention(hidden_size, num_heads, cross=False, norm_variant=norm_variant)
        self.norm2 = RMSNorm(hidden_size, eps=1e-6, variant=norm_variant)
        self.cross_attn = _Attention(hidden_size, num_heads, cross=True, norm_variant=norm_variant)
        self.norm3 = RMSNorm(hidden_size, eps=1e-6, variant=norm_variant)
        self.ffn = nn.Sequential(
            nn.Linear(hidden_size, ffn_hidden_size),
            nn.GELU(approximate="tanh"),
            nn.Linear(ffn_hidden_size, hidden_size),
        )

    def forward(
        self, x: torch.Tensor, context: torch.Tensor, context_mask: torch.Tensor | None
    ) -> torch.Tensor:
        x = x + self.self_attn(self.norm1(x))
        x = x + self.cross_attn(self.norm2(x), context, context_mask)
        return x + self.ffn(self.norm3(x))


class WaypointDecoder(nn.Module):
    """Hidden states -> 2-D points. With ``nonlinear`` this is the paper's Spatial Information
    Aggregation Layer (RMSNorm + hidden->hidden->2 tanh-GELU MLP); without, the ablation's single
    linear layer. The last layer starts at zero so an untrained model predicts the image centre."""

    def __init__(
        self, hidden_size: int, out_dim: int = 2, *, nonlinear: bool = True, norm_variant: str = "standard"
    ):
        super().__init__()
        self.norm = RMSNorm(hidden_size, eps=1e-6, variant=norm_variant)
        if nonlinear:
            self.mlp = nn.Sequential(
                nn.Linear(hidden_size, hidden_size),
                nn.GELU(approximate="tanh"),
                nn.Linear(hidden_size, out_dim),
            )
        else:
            self.mlp = nn.Sequential(nn.Linear(hidden_size, out_dim))
        nn.init.zeros_(self.mlp[-1].weight)
        nn.init.zeros_(self.mlp[-1].bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.mlp(self.norm(x))


class AffordanceDiT(nn.Module):
    """The trainable core of A0: condition adaptors + DiT + decoder (encoders excluded).

    Args:
        num_waypoints: T.
        hidden_size / depth / num_heads / ffn_hidden_size: transformer width and shape.
        text_dim / image_dim: channels of the text and image encoder tokens.
        image_grid: (frame slots, patch rows, patch cols) of the image tokens it will receive.
        text_adaptor / image_adaptor / waypoint_adaptor: `build_adaptor` kinds.
        spatial_aggregation_layer: nonlinear decoder (True, the paper) or a linear one (ablation).
        rms_norm_variant: "standard" or "variance" (the official checkpoints'), see `RMSNorm`.
        timestep_frequency_dtype: precision of the timestep's sinusoidal features (float64, or
            float32 as the official code computes them).
    """

    def __init__(
        self,
        *,
        num_waypoints: int,
        hidden_size: int,
        depth: int,
        num_heads: int,
        ffn_hidden_size: int,
        text_dim: int,
        image_dim: int,
        image_grid: tuple[int, int, int],
        text_adaptor: str = "mlp2x_gelu",
        image_adaptor: str = "mlp2x_gelu",
        waypoint_adaptor: str = "mlp3x_gelu",
        spatial_aggregation_layer: bool = True,
        point_dim: int = 2,
        max_text_tokens: int = 1024,
        pointer_conditioning: bool = False,
        rms_norm_variant: str = "standard",
        timestep_frequency_dtype: torch.dtype = torch.float64,
    ):
        super().__init__()
        self.num_waypoints = num_waypoints
        self.hidden_size = hidden_size
        self.image_grid = tuple(image_grid)
        self.text_adaptor = build_adaptor(text_adaptor, text_dim, hidden_size)
        self.image_adaptor = build_adaptor(image_adaptor, image_dim, hidden_size)
        self.waypoint_adaptor = build_adaptor(waypoint_adaptor, point_dim, hidden_size)
        self.timestep_embedder = TimestepEmbedder(hidden_size, frequency_dtype=timestep_frequency_dtype)
        # Optional: the image encoder's own estimates of the waypoints (see ConvImageEncoder), each
        # added to its waypoint token (a single contact estimate to all of them), so the denoiser
        # starts from grounded locations.
        self.pointer_adaptor = (
            build_adaptor("mlp2x_gelu", point_dim, hidden_size) if pointer_conditioning else None
        )
        self.blocks = nn.ModuleList(
            DiTBlock(hidden_size, num_heads, ffn_hidden_size, norm_variant=rms_norm_variant)
            for _ in range(depth)
        )
        self.decoder = WaypointDecoder(
            hidden_size, point_dim, nonlinear=spatial_aggregation_layer, norm_variant=rms_norm_variant
        )
        self._init_linear_layers()
        # Position embeddings start as sinusoids and are trained, as in the official code.
        # Token 0 is the timestep, tokens 1..T the waypoints: one axis, T + 1 positions.
        self.sequence_pos_embed = nn.Parameter(sincos_embedding_nd((num_waypoints + 1,), hidden_size))
        self.image_pos_embed = nn.Parameter(sincos_embedding_nd(self.image_grid, hidden_size))
        self.text_pos_embed = nn.Parameter(sincos_embedding_1d(torch.arange(max_text_tokens), hidden_size))

    def _init_linear_layers(self) -> None:
        for name, module in self.named_modules():
            if isinstance(module, nn.Linear) and not name.startswith(("decoder", "timestep_embedder")):
                nn.init.xavier_uniform_(module.weight)
                nn.init.zeros_(module.bias)

    @property
    def num_image_tokens(self) -> int:
        slots, rows, cols = self.image_grid
        return slots * rows * cols

    def forward(
        self,
        noisy_waypoints: torch.Tensor,
        timesteps: torch.Tensor,
        text_tokens: torch.Tensor,
        text_mask: torch.Tensor,
        image_tokens: torch.Tensor,
        pointer: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Predict the denoising target of (B, T, 2) waypoints in [-1, 1].

        text_tokens (B, L, text_dim) with text_mask (B, L) True where valid; image_tokens
        (B, slots * rows * cols, image_dim) in the grid order of ``image_grid``; pointer (B, K, 2) in
        [-1, 1] with K = 1 or T, required with ``pointer_conditioning``. Inputs are cast to the
        network's dtype (so a bfloat16 network takes float32 tokens); the output is float32.
        """
        if (pointer is None) != (self.pointer_adaptor is None):
            raise ValueError(
                "pointer must be given exactly when the network was built with pointer_conditioning."
            )
        batch = noisy_waypoints.shape[0]
        dtype = self.sequence_pos_embed.dtype
        noisy_waypoints, text_tokens, image_tokens = (
            tensor.to(dtype) for tensor in (noisy_waypoints, text_tokens, image_tokens)
        )
        if image_tokens.shape[1] != self.num_image_tokens:
            raise ValueError(
                f"Expected {self.num_image_tokens} image tokens (grid {self.image_grid}), got "
                f"{image_tokens.shape[1]}."
            )
        timestep_token = self.timestep_embedder(
            timesteps.expand(batch) if timesteps.numel() == 1 else timesteps
        )
        waypoint_tokens = self.waypoint_adaptor(noisy_waypoints)
        if pointer is not None:
            if pointer.ndim != 3 or pointer.shape[1] not in (1, self.num_waypoints):
                raise ValueError(
                    f"pointer must be (B, 1, 2) or (B, {self.num_waypoints}, 2), got {tuple(pointer.shape)}."
                )
            waypoint_tokens = waypoint_tokens + self.pointer_adaptor(pointer.to(waypoint_tokens.dtype))
        x = torch.cat([timestep_token[:, None], waypoint_tokens], dim=1)
        x = x + self.sequence_pos_embed.to(x.dtype)
        if text_tokens.shape[1] > self.text_pos_embed.shape[0]:
            raise ValueError(
                f"{text_tokens.shape[1]} text tokens exceed the model's {self.text_pos_embed.shape[0]} text "
                "positions (text_max_length); use a text encoder that truncates to text_max_length."
            )
        text = self.text_adaptor(text_tokens) + self.text_pos_embed[: text_tokens.shape[1]].to(x.dtype)
        image = self.image_adaptor(image_tokens) + self.image_pos_embed.to(x.dtype)
        for index, block in enumerate(self.blocks):
            x = block(x, text, text_mask) if index % 2 == 0 else block(x, image, None)
        return self.decoder(x[:, 1:]).float()
