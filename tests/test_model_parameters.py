"""Parameter counts of the presets (transformer + adaptors, encoders excluded), on the meta device."""

import json
from pathlib import Path

import pytest

from lerobot_a0.configuration_a0 import A0Config
from lerobot_a0.fixtures.policies import tiny_policy
from lerobot_a0.model.parameters import count_network_parameters

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def preset(name: str) -> A0Config:
    settings = json.loads((CONFIGS / f"{name}.json").read_text())["policy"]
    settings.pop("type")
    return A0Config(**{**settings, "device": "cpu"})


def closed_form(
    d: int, depth: int, heads: int, text_dim: int, image_dim: int, image_tokens=2 * 27 * 27
) -> int:
    """The official A0 architecture counted by hand: qkv-biased attention with per-head RMS qk-norm,
    FFN of width d, mlp2x text/image adaptors, mlp3x waypoint adaptor, timestep MLP, MLP decoder,
    trainable position embeddings (6 sequence tokens, the image tokens, 1024 text positions)."""
    head_dim = d // heads
    attention = 4 * d * d + 4 * d + 2 * head_dim
    block = 2 * attention + 3 * d + (2 * d * d + 2 * d)
    mlp2 = lambda n: n * d + d + d * d + d  # noqa: E731
    adaptors = mlp2(text_dim) + mlp2(image_dim) + (2 * d + d + 2 * (d * d + d))
    timestep = 256 * d + d + d * d + d
    decoder = d + (d * d + d) + (2 * d + 2)
    positions = (6 + image_tokens + 1024) * d
    return depth * block + adaptors + timestep + decoder + positions


def test_a0_170m_has_170m_parameters():
    count = count_network_parameters(preset("a0_170m"))
    assert count == closed_form(1024, 14, 32, text_dim=3584, image_dim=1152)
    assert abs(count - 1.7e8) / 1.7e8 <= 0.15, count


def test_a0_1b_has_the_official_1b_architecture():
    count = count_network_parameters(preset("a0_1b"))
    assert count == closed_form(2048, 28, 32, text_dim=3584, image_dim=1152)
    # 1.22e9: the 28 official blocks alone hold 28 x 10 x 2048^2 = 1.17e9, so hidden 2048 / depth 28
    # cannot sit within 1.0e9 +- 15% (RDT calls the same shape "1.2B"); see docs/policy.md.
    assert 0.85e9 <= count <= 1.25e9, count


def test_meta_count_matches_a_built_policy():
    policy = tiny_policy()
    assert count_network_parameters(policy.config) == policy.network_parameter_count()
    # The trainable CNN is trained but is an encoder: it is not in the network count.
    assert policy.num_trainable_parameters == policy.network_parameter_count() + sum(
        p.numel() for p in policy.image_encoder.parameters()
    )


@pytest.mark.parametrize("switch", ["use_spatial_aggregation_layer", "use_position_offset_attention"])
def test_ablation_switches_keep_the_model_buildable(switch):
    config = preset("a0_170m")
    setattr(config, switch, False)
    count = count_network_parameters(config)
    if switch == "use_spatial_aggregation_layer":
        assert count == count_network_parameters(preset("a0_170m")) - (1024 * 1024 + 1024)
    else:  # POA doubles the image tokens: only their position embeddings differ
        assert count == count_network_parameters(preset("a0_170m")) - 27 * 27 * 1024
