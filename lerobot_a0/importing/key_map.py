"""Official A0 state-dict keys -> `AffordanceDiT` parameter names, with the tensor conversions.

Each rule pairs an official key template with the project's; ``<i>`` / ``<n>`` stand for
integers, ``<p>`` for ``weight`` / ``bias``, ``<m>`` for an attention sub-module, ``<k>`` for the
rest of an adaptor key. Conversions on the way (all tensors end in float32, the official ones are
bfloat16):

- position embeddings: official (1, N, H) -> (N, H);
- the timestep embedder: the official sinusoidal features are ``[cos | sin]``, the project's
  ``[sin | cos]``, so the two halves of the input columns of its first linear layer swap.

The fused attention layouts need nothing: official self-attention ``qkv`` (3H, H) and
cross-attention ``kv`` (2H, H) split as (3 or 2, heads, head_dim), as the project's do.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping

import torch

from .architecture import OfficialCheckpointError

_PLACEHOLDERS = {
    "i": r"\d+",
    "n": r"\d+",
    "p": r"weight|bias",
    "m": r"qkv|q|kv|proj|q_norm|k_norm",
    "k": r"(?:\d+\.)?(?:weight|bias)",
}

# (official template, project template)
KEY_RULES: tuple[tuple[str, str], ...] = (
    ("model.x_pos_embed", "sequence_pos_embed"),
    ("model.lang_cond_pos_embed", "text_pos_embed"),
    ("model.img_cond_pos_embed", "image_pos_embed"),
    ("model.t_embedder.mlp.<n>.<p>", "timestep_embedder.mlp.<n>.<p>"),
    ("model.blocks.<i>.attn.<m>.<p>", "blocks.<i>.self_attn.<m>.<p>"),
    ("model.blocks.<i>.cross_attn.<m>.<p>", "blocks.<i>.cross_attn.<m>.<p>"),
    ("model.blocks.<i>.norm<n>.<p>", "blocks.<i>.norm<n>.<p>"),
    ("model.blocks.<i>.ffn.fc1.<p>", "blocks.<i>.ffn.0.<p>"),
    ("model.blocks.<i>.ffn.fc2.<p>", "blocks.<i>.ffn.2.<p>"),
    ("model.final_layer.norm_final.<p>", "decoder.norm.<p>"),
    ("model.final_layer.ffn_final.fc1.<p>", "decoder.mlp.0.<p>"),
    ("model.final_layer.ffn_final.fc2.<p>", "decoder.mlp.2.<p>"),
    ("lang_adaptor.<k>", "text_adaptor.<k>"),
    ("img_adaptor.<k>", "image_adaptor.<k>"),
    ("state_adaptor.<k>", "waypoint_adaptor.<k>"),
)


def _compile(template: str) -> re.Pattern:
    pattern = re.escape(template)
    for name, value in _PLACEHOLDERS.items():
        pattern = pattern.replace(re.escape(f"<{name}>"), f"(?P<{name}>{value})")
    return re.compile(pattern)


def _fill(template: str, groups: Mapping[str, str]) -> str:
    for name, value in groups.items():
        template = template.replace(f"<{name}>", value)
    return template


_FORWARD = tuple((_compile(official), project) for official, project in KEY_RULES)
_BACKWARD = tuple((_compile(project), official) for official, project in KEY_RULES)


def project_key(official_key: str) -> str | None:
    """The `AffordanceDiT` parameter an official key fills (None: no rule takes it)."""
    for pattern, template in _FORWARD:
        if match := pattern.fullmatch(official_key):
            return _fill(template, match.groupdict())
    return None


def official_key(project_key_: str) -> str | None:
    """The official key that fills an `AffordanceDiT` parameter (None: no rule gives it)."""
    for pattern, template in _BACKWARD:
        if match := pattern.fullmatch(project_key_):
            return _fill(template, match.groupdict())
    return None


def _drop_batch_axis(tensor: torch.Tensor) -> torch.Tensor:
    """(1, N, H) -> (N, H); any other shape is left for the shape check to report."""
    return tensor[0] if tensor.ndim == 3 and tensor.shape[0] == 1 else tensor


def _sin_cos_columns(weight: torch.Tensor) -> torch.Tensor:
    """Input columns ordered for [cos | sin] features -> ordered for [sin | cos]."""
    half = weight.shape[1] // 2
    return torch.cat([weight[:, half:], weight[:, :half]], dim=1)


def _add_batch_axis(tensor: torch.Tensor) -> torch.Tensor:
    return tensor[None]


CONVERSIONS: dict[str, Callable[[torch.Tensor], torch.Tensor]] = {
    "sequence_pos_embed": _drop_batch_axis,
    "text_pos_embed": _drop_batch_axis,
    "image_pos_embed": _drop_batch_axis,
    "timestep_embedder.mlp.0.weight": _sin_cos_columns,
}
INVERSE_CONVERSIONS: dict[str, Callable[[torch.Tensor], torch.Tensor]] = {
    "sequence_pos_embed": _add_batch_axis,
    "text_pos_embed": _add_batch_axis,
    "image_pos_embed": _add_batch_axis,
    "timestep_embedder.mlp.0.weight": _sin_cos_columns,  # swapping the halves is its own inverse
}


def _shape(shape) -> str:
    return "(" + ", ".join(str(int(size)) for size in shape) + ("," if len(shape) == 1 else "") + ")"


def convert_state_dict(
    official: Mapping[str, torch.Tensor], expected: Mapping[str, torch.Size]
) -> dict[str, torch.Tensor]:
    """The official tensors as an `AffordanceDiT` state dict (float32) whose keys and shapes are
    exactly ``expected`` (e.g. ``{k: v.shape for k, v in network.state_dict().items()}``).

    Every official key must be consumed and every expected parameter filled with its shape;
    otherwise `OfficialCheckpointError` lists each unmatched key with its shape.
    """
    converted: dict[str, torch.Tensor] = {}
    problems: list[str] = []
    misshapen: set[str] = set()
    for key, tensor in official.items():
        target = project_key(key)
        if target is None or target not in expected:
            problems.append(
                f"unexpected official key {key} {_shape(tensor.shape)}: no A0 parameter takes it"
                + (f" (it would fill {target})" if target is not None else "")
            )
            continue
        value = CONVERSIONS.get(target, lambda t: t)(tensor).to(torch.float32)
        if tuple(value.shape) != tuple(expected[target]):
            problems.append(
                f"shape mismatch: official {key} {_shape(tensor.shape)} -> A0 {target} "
                f"{_shape(value.shape)}, the network needs {_shape(expected[target])}"
            )
            misshapen.add(target)
            continue
        converted[target] = value.contiguous()
    for target, shape in expected.items():
        if target not in converted and target not in misshapen:
            source = official_key(target)
            problems.append(
                f"missing official key {source or '(none)'} for A0 {target} {_shape(shape)}"
                if source
                else f"A0 parameter {target} {_shape(shape)} has no official counterpart"
            )
    if problems:
        raise OfficialCheckpointError(
            f"The official state dict does not match the A0 network ({len(problems)} problem"
            f"{'s' if len(problems) > 1 else ''}):\n  " + "\n  ".join(problems)
        )
    return converted


def to_official_state_dict(
    network: Mapping[str, torch.Tensor], dtype: torch.dtype = torch.bfloat16
) -> dict[str, torch.Tensor]:
    """An `AffordanceDiT` state dict in the official layout (keys, shapes, ``dtype``): the inverse of
    `convert_state_dict`, e.g. to write official-format checkpoints of random weights for
    benchmarks. A network with parts the official model lacks (a contact pointer) is refused."""
    official = {}
    for key, tensor in network.items():
        source = official_key(key)
        if source is None:
            raise OfficialCheckpointError(
                f"A0 parameter {key} {_shape(tensor.shape)} has no official counterpart: the official "
                "layout has no such part."
            )
        official[source] = INVERSE_CONVERSIONS.get(key, lambda t: t)(tensor).to(dtype).contiguous()
    return official
