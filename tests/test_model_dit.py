"""The affordance DiT: adaptors, masks, alternating cross-attention, the aggregation layer."""

import pytest
import torch
from torch import nn

from lerobot_a0.model.dit import AffordanceDiT, build_adaptor


def make_dit(depth=2, **overrides):
    torch.manual_seed(0)
    settings = {
        "num_waypoints": 5,
        "hidden_size": 32,
        "depth": depth,
        "num_heads": 4,
        "ffn_hidden_size": 32,
        "text_dim": 12,
        "image_dim": 10,
        "image_grid": (2, 3, 3),
    }
    settings.update(overrides)
    return AffordanceDiT(**settings)


def inputs(batch=2, text_len=7, seed=0):
    g = torch.Generator().manual_seed(seed)
    return {
        "noisy_waypoints": torch.randn(batch, 5, 2, generator=g),
        "timesteps": torch.tensor([10, 900])[:batch],
        "text_tokens": torch.randn(batch, text_len, 12, generator=g),
        "text_mask": torch.ones(batch, text_len, dtype=torch.bool),
        "image_tokens": torch.randn(batch, 18, 10, generator=g),
    }


def randomise_decoder(model):
    for parameter in model.decoder.parameters():
        nn.init.normal_(parameter, std=0.5)


def test_adaptor_kinds():
    assert isinstance(build_adaptor("linear", 3, 4), nn.Linear)
    mlp = build_adaptor("mlp3x_gelu", 3, 4)
    assert [type(m).__name__ for m in mlp] == ["Linear", "GELU", "Linear", "GELU", "Linear"]
    with pytest.raises(ValueError, match="Unknown adaptor 'mlp_relu'"):
        build_adaptor("mlp_relu", 3, 4)


def test_untrained_model_predicts_zero_in_diffusion_space():
    out = make_dit()(**inputs())
    assert out.shape == (2, 5, 2)
    assert torch.count_nonzero(out) == 0  # zero-initialised last layer -> the image centre


def test_padded_text_tokens_are_ignored():
    model = make_dit()
    randomise_decoder(model)
    x = inputs()
    x["text_mask"][:, 5:] = False
    reference = model(**x)
    x["text_tokens"][:, 5:] = 1e3 * torch.randn(2, 2, 12)
    assert torch.allclose(model(**x), reference, atol=1e-5)
    x["text_tokens"][:, 2] += 1.0  # a valid token does matter
    assert not torch.allclose(model(**x), reference, atol=1e-5)


def test_even_layers_read_text_and_odd_layers_read_images():
    one_block = make_dit(depth=1)
    randomise_decoder(one_block)
    x = inputs()
    reference = one_block(**x)
    changed = dict(x, image_tokens=torch.randn_like(x["image_tokens"]))
    assert torch.allclose(one_block(**changed), reference)  # block 0 attends to text only
    two_blocks = make_dit(depth=2)
    randomise_decoder(two_blocks)
    assert not torch.allclose(two_blocks(**changed), two_blocks(**x))  # block 1 attends to the image


def test_wrong_number_of_image_tokens_is_named():
    x = inputs()
    x["image_tokens"] = x["image_tokens"][:, :9]
    with pytest.raises(ValueError, match=r"Expected 18 image tokens \(grid \(2, 3, 3\)\), got 9"):
        make_dit()(**x)


def test_spatial_aggregation_layer_switch():
    sial = make_dit().decoder.mlp
    linear = make_dit(spatial_aggregation_layer=False).decoder.mlp
    assert [type(m).__name__ for m in sial] == ["Linear", "GELU", "Linear"]
    assert [type(m).__name__ for m in linear] == ["Linear"]
    assert linear[0].in_features == 32 and linear[0].out_features == 2


def test_waypoint_tokens_know_their_index():
    """Identical noisy waypoints at different indices get different outputs (position embedding)."""
    model = make_dit()
    randomise_decoder(model)
    x = inputs(batch=1)
    x["timesteps"] = torch.tensor([100])
    x["noisy_waypoints"] = torch.zeros(1, 5, 2)
    out = model(**x)[0]
    assert not torch.allclose(out[0], out[1])


def test_position_embeddings_are_trained_and_text_longer_than_them_is_refused():
    model = make_dit(max_text_tokens=7)
    trained = {
        name
        for name, parameter in model.named_parameters()
        if "pos_embed" in name and parameter.requires_grad
    }
    assert trained == {"sequence_pos_embed", "image_pos_embed", "text_pos_embed"}
    assert model(**inputs(text_len=7)).shape == (2, 5, 2)
    with pytest.raises(
        ValueError, match=r"8 text tokens exceed the model's 7 text positions \(text_max_length\)"
    ):
        model(**inputs(text_len=8))
