"""The architecture of an official A0 checkpoint, read from its tensor shapes, and its check
against this project's presets.

The official state dict (`JianZhangAI/A0-1B`, `A0-170M`, `A0-1B-pretrain`) holds the DiT under
``model.*`` and the condition adaptors under ``lang_adaptor.*`` / ``img_adaptor.*`` /
``state_adaptor.*``; every size of the network can be read off it:

- hidden size: the last axis of ``model.x_pos_embed`` (1, T + 1, H), T waypoints from its length;
- depth: the block indices of ``model.blocks.<i>.*``;
- heads: H / the width of ``model.blocks.0.attn.q_norm.weight`` (the per-head query norm);
- FFN width: the rows of ``model.blocks.0.ffn.fc1.weight``;
- text / image / point token widths: the input columns of the first linear layer of each adaptor,
  the adaptor kind (``linear`` / ``mlp<N>x_gelu``) from its number of linear layers;
- text positions: ``model.lang_cond_pos_embed`` (1, 1024, H); image tokens:
  ``model.img_cond_pos_embed`` (1, 1458, H) = 2 frames x 729 SigLIP patches.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass

import torch

PRESET_BY_SHAPE = {(2048, 28): "a0_1b", (1024, 14): "a0_170m"}
CUSTOM = "custom"
REQUIRED_KEYS = (
    "model.x_pos_embed",
    "model.lang_cond_pos_embed",
    "model.img_cond_pos_embed",
    "model.t_embedder.mlp.0.weight",
    "model.blocks.0.attn.q_norm.weight",
    "model.blocks.0.ffn.fc1.weight",
    "model.final_layer.ffn_final.fc2.weight",
)
_BLOCK = re.compile(r"model\.blocks\.(\d+)\.")


class OfficialCheckpointError(ValueError):
    """An official checkpoint that cannot become an A0 policy; the message names every problem."""


@dataclass(frozen=True)
class OfficialArchitecture:
    hidden_size: int
    depth: int
    num_heads: int
    ffn_hidden_size: int
    num_waypoints: int
    point_dim: int
    text_dim: int
    image_dim: int
    max_text_tokens: int
    image_tokens: int
    frequency_dim: int
    text_adaptor: str
    image_adaptor: str
    waypoint_adaptor: str

    @property
    def ffn_ratio(self) -> float:
        return self.ffn_hidden_size / self.hidden_size


def _adaptor(state_dict: Mapping[str, torch.Tensor], prefix: str) -> tuple[str, int]:
    """(kind, input width) of the adaptor stored under ``prefix``."""
    if f"{prefix}.weight" in state_dict:
        return "linear", int(state_dict[f"{prefix}.weight"].shape[1])
    indices = sorted(
        int(match.group(1))
        for key in state_dict
        if (match := re.fullmatch(rf"{re.escape(prefix)}\.(\d+)\.weight", key))
    )
    if not indices:
        raise OfficialCheckpointError(
            f"The checkpoint has no {prefix}.* adaptor weights: is this an official A0 state dict?"
        )
    return f"mlp{len(indices)}x_gelu", int(state_dict[f"{prefix}.{indices[0]}.weight"].shape[1])


def infer_architecture(
    state_dict: Mapping[str, torch.Tensor], official_config: Mapping | None = None
) -> OfficialArchitecture:
    """Read the architecture off the tensor shapes; ``official_config`` (the checkpoint's own
    config, if it ships one) is cross-checked where it states a size."""
    missing = [key for key in REQUIRED_KEYS if key not in state_dict]
    if missing:
        raise OfficialCheckpointError(
            f"Not an official A0 state dict: it lacks {', '.join(missing)} (its first keys: "
            f"{', '.join(list(state_dict)[:5]) or 'none'})."
        )
    position = state_dict["model.x_pos_embed"]
    hidden = int(position.shape[-1])
    blocks = sorted({int(match.group(1)) for key in state_dict if (match := _BLOCK.match(key))})
    if blocks != list(range(len(blocks))):
        raise OfficialCheckpointError(f"The checkpoint's block indices are not 0..N-1: {blocks}.")
    head_dim = int(state_dict["model.blocks.0.attn.q_norm.weight"].shape[0])
    if hidden % head_dim:
        raise OfficialCheckpointError(
            f"model.blocks.0.attn.q_norm.weight has {head_dim} channels, which do not divide the hidden "
            f"size {hidden}."
        )
    text_adaptor, text_dim = _adaptor(state_dict, "lang_adaptor")
    image_adaptor, image_dim = _adaptor(state_dict, "img_adaptor")
    waypoint_adaptor, point_dim = _adaptor(state_dict, "state_adaptor")
    architecture = OfficialArchitecture(
        hidden_size=hidden,
        depth=len(blocks),
        num_heads=hidden // head_dim,
        ffn_hidden_size=int(state_dict["model.blocks.0.ffn.fc1.weight"].shape[0]),
        num_waypoints=int(position.shape[-2]) - 1,
        point_dim=point_dim,
        text_dim=text_dim,
        image_dim=image_dim,
        max_text_tokens=int(state_dict["model.lang_cond_pos_embed"].shape[-2]),
        image_tokens=int(state_dict["model.img_cond_pos_embed"].shape[-2]),
        frequency_dim=int(state_dict["model.t_embedder.mlp.0.weight"].shape[1]),
        text_adaptor=text_adaptor,
        image_adaptor=image_adaptor,
        waypoint_adaptor=waypoint_adaptor,
    )
    problems = []
    out_dim = int(state_dict["model.final_layer.ffn_final.fc2.weight"].shape[0])
    if point_dim != 2 or out_dim != 2:
        problems.append(f"A0 predicts 2-D points; this checkpoint reads {point_dim}-D and writes {out_dim}-D")
    if architecture.frequency_dim != 256:
        problems.append(
            f"the timestep embedder reads {architecture.frequency_dim} sinusoidal features, A0 uses 256"
        )
    for name, value in _stated_sizes(official_config or {}).items():
        if value != getattr(architecture, name):
            found = getattr(architecture, name)
            problems.append(f"the checkpoint's config says {name}={value} but its tensors have {found}")
    if problems:
        raise OfficialCheckpointError("Cannot import this checkpoint: " + "; ".join(problems) + ".")
    return architecture


def _stated_sizes(config: Mapping) -> dict[str, int]:
    """hidden_size / depth / num_heads where the official config states them: its ``model.rdt``
    section (the YAML), ``config.rdt`` (the hub mixin's config.json) or a flat config."""
    section = config
    for key in ("config", "model", "rdt"):
        if isinstance(section.get(key), Mapping):
            section = section[key]
    return {name: int(section[name]) for name in ("hidden_size", "depth", "num_heads") if name in section}


def pick_preset(architecture: OfficialArchitecture, preset: str = "auto") -> str:
    """``auto``: the preset of the checkpoint's hidden size and depth (a0_1b: 2048 / 28, a0_170m:
    1024 / 14); a named preset or ``custom`` (the paper's settings with the checkpoint's sizes) as is."""
    if preset != "auto":
        return preset
    shape = (architecture.hidden_size, architecture.depth)
    if shape not in PRESET_BY_SHAPE:
        known = ", ".join(f"{name}: {h} / {d}" for (h, d), name in PRESET_BY_SHAPE.items())
        raise OfficialCheckpointError(
            f"The checkpoint's hidden size / depth {shape[0]} / {shape[1]} match no preset ({known}); pass "
            f"--preset {CUSTOM} to import it with its own sizes."
        )
    return PRESET_BY_SHAPE[shape]


def preset_mismatches(architecture: OfficialArchitecture, preset_policy: Mapping) -> list[str]:
    """Every setting of a preset's policy that the checkpoint contradicts, as 'name: preset X,
    checkpoint Y'."""
    hidden = preset_policy.get("hidden_size", architecture.hidden_size)
    expected = {
        "hidden_size": hidden,
        "depth": preset_policy.get("depth"),
        "num_heads": preset_policy.get("num_heads"),
        "ffn_hidden_size": max(1, round(hidden * preset_policy.get("ffn_ratio", 1.0))),
        "num_waypoints": preset_policy.get("num_waypoints"),
        "max_text_tokens": preset_policy.get("text_max_length"),
        "text_adaptor": preset_policy.get("text_adaptor"),
        "image_adaptor": preset_policy.get("image_adaptor"),
        "waypoint_adaptor": preset_policy.get("waypoint_adaptor"),
    }
    return [
        f"{name}: preset {value}, checkpoint {getattr(architecture, name)}"
        for name, value in expected.items()
        if value is not None and value != getattr(architecture, name)
    ]
