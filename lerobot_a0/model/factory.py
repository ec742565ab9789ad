"""Build A0's encoders and network from an `A0Config`.

Frozen encoders are loaded once per process and shared by every policy built with the same
source (tests and evaluations build many policies); the trainable parts are always fresh.
"""

from __future__ import annotations

from functools import lru_cache
from typing import TYPE_CHECKING

import torch

from .dit import AffordanceDiT
from .text import FrozenTextEncoder
from .vision import ConvImageEncoder, SiglipImageEncoder

if TYPE_CHECKING:
    from ..configuration_a0 import A0Config

_DTYPES = {"float32": torch.float32, "bfloat16": torch.bfloat16, "float16": torch.float16}


@lru_cache(maxsize=2)
def load_text_encoder(name_or_path: str, max_length: int, dtype: str) -> FrozenTextEncoder:
    return FrozenTextEncoder(name_or_path, max_length=max_length, dtype=_DTYPES[dtype])


@lru_cache(maxsize=2)
def load_siglip_encoder(name_or_path: str, dtype: str) -> SiglipImageEncoder:
    return SiglipImageEncoder(name_or_path, dtype=_DTYPES[dtype])


def make_text_encoder(config: A0Config) -> FrozenTextEncoder:
    return load_text_encoder(config.text_encoder_name_or_path, config.text_max_length, config.encoder_dtype)


def make_image_encoder(
    config: A0Config, text_dim: int | None = None
) -> ConvImageEncoder | SiglipImageEncoder:
    """``text_dim``: width of the pooled instruction embedding FiLM reads (``conv_text_film``)."""
    if config.vision_encoder == "conv":
        return ConvImageEncoder(
            config.image_size,
            config.conv_channels,
            text_dim if config.conv_text_film else None,
            pointer_points=config.pointer_waypoints if config.contact_pointer else 0,
            pointer_fine_grid=config.pointer_fine_grid,
        )
    return load_siglip_encoder(config.vision_encoder_name_or_path, config.encoder_dtype)


def make_network(
    config: A0Config, *, text_dim: int, image_dim: int, image_grid: tuple[int, int]
) -> AffordanceDiT:
    return AffordanceDiT(
        num_waypoints=config.num_waypoints,
        hidden_size=config.hidden_size,
        depth=config.depth,
        num_heads=config.num_heads,
        ffn_hidden_size=config.ffn_hidden_size,
        text_dim=text_dim,
        image_dim=image_dim,
        image_grid=(config.image_frame_slots, *image_grid),
        text_adaptor=config.text_adaptor,
        image_adaptor=config.image_adaptor,
        waypoint_adaptor=config.waypoint_adaptor,
        spatial_aggregation_layer=config.use_spatial_aggregation_layer,
        max_text_tokens=config.text_max_length,
        pointer_conditioning=config.contact_pointer,
        rms_norm_variant=config.rms_norm_variant,
        # The official code computes the timestep's sinusoids in float32; its weights expect them.
        timestep_frequency_dtype=torch.float32 if config.convention == "official" else torch.float64,
    )
