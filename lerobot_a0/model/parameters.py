"""Parameter counts of A0 presets without loading any encoder weights.

The transformer and its adaptors are built on PyTorch's ``meta`` device (shapes only, no memory);
the encoders contribute only their token shapes, read from a table of the paper's encoders or
from the encoder's ``config.json`` (a local folder or the hub cache).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch

from .factory import make_network
from .text import _MINILM_ALIASES, PACKAGED_MINILM

if TYPE_CHECKING:
    from ..configuration_a0 import A0Config

# name -> hidden size of the text model's last hidden state
KNOWN_TEXT_ENCODERS = {"Qwen/Qwen2.5-7B": 3584, **dict.fromkeys(_MINILM_ALIASES, 384)}
# name -> (token dim, image size, patch size)
KNOWN_VISION_ENCODERS = {"google/siglip-so400m-patch14-384": (1152, 384, 14)}


def text_token_dim(name_or_path: str) -> int:
    if name_or_path in KNOWN_TEXT_ENCODERS:
        return KNOWN_TEXT_ENCODERS[name_or_path]
    from transformers import AutoConfig

    return int(AutoConfig.from_pretrained(name_or_path).hidden_size)


def vision_token_shape(config: A0Config) -> tuple[int, tuple[int, int]]:
    """(token dim, (rows, cols)) of the configured image encoder."""
    if config.vision_encoder == "conv":
        side = config.image_size // 2 ** len(config.conv_channels)
        return config.conv_channels[-1], (side, side)
    name = config.vision_encoder_name_or_path
    if name in KNOWN_VISION_ENCODERS:
        dim, image_size, patch = KNOWN_VISION_ENCODERS[name]
    else:
        from transformers import AutoConfig

        vision = AutoConfig.from_pretrained(name)
        vision = getattr(vision, "vision_config", vision)
        dim, image_size, patch = vision.hidden_size, vision.image_size, vision.patch_size
    return int(dim), (image_size // patch, image_size // patch)


def count_network_parameters(config: A0Config) -> int:
    """Parameters of the transformer and adaptors of ``config`` (encoders excluded)."""
    image_dim, grid = vision_token_shape(config)
    with torch.device("meta"):
        network = make_network(
            config,
            text_dim=text_token_dim(config.text_encoder_name_or_path),
            image_dim=image_dim,
            image_grid=grid,
        )
    return sum(parameter.numel() for parameter in network.parameters())


__all__ = ["KNOWN_TEXT_ENCODERS", "KNOWN_VISION_ENCODERS", "PACKAGED_MINILM", "count_network_parameters"]
