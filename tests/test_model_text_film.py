"""The CPU preset's grounding path: FiLM of the conv encoder by the instruction, and the contact
pointer (a spatial-softmax heat map on the text-modulated features) that the DiT reads."""

import numpy as np
import pytest
import torch

from lerobot_a0.configuration_a0 import A0Config
from lerobot_a0.model.testing import random_batch, tiny_policy
from lerobot_a0.model.vision import ConvImageEncoder


def test_film_starts_as_the_identity_and_then_makes_tokens_depend_on_the_words():
    torch.manual_seed(0)
    plain = ConvImageEncoder(32, (8, 16))
    torch.manual_seed(0)
    film = ConvImageEncoder(32, (8, 16), text_dim=6)
    images, text = torch.rand(2, 3, 32, 32), torch.randn(2, 6)
    torch.testing.assert_close(film(images, text), plain(images))  # zero-initialised modulation
    with torch.no_grad():
        for layer in film.film:
            layer.weight.normal_()
    red, blue = film(images, text), film(images, -text)
    assert red.shape == (2, 8 * 8, 16) and not torch.allclose(red, blue)
    with pytest.raises(ValueError, match="pass the pooled instruction embedding"):
        film(images)


def test_pointer_is_the_expected_cell_centre_of_its_heat_map():
    encoder = ConvImageEncoder(32, (8, 16), text_dim=6, pointer=True)
    assert encoder.grid == (8, 8)
    # cell i of 8 over 32 px spans pixels [4i, 4i + 4): centre 4i + 1.5, normalised by 32
    assert torch.allclose(encoder.cell_centres[0], torch.tensor([1.5 / 32, 1.5 / 32]))
    assert torch.allclose(
        encoder.cell_centres[8 * 2 + 5], torch.tensor([(4 * 5 + 1.5) / 32, (4 * 2 + 1.5) / 32])
    )
    tokens, pointer = encoder.encode(torch.rand(3, 3, 32, 32), torch.randn(3, 6))
    assert tokens.shape == (3, 64, 16) and pointer.shape == (3, 2)
    low, high = encoder.cell_centres.min(), encoder.cell_centres.max()
    assert ((pointer >= low) & (pointer <= high)).all()
    with pytest.raises(ValueError, match="give text_dim with pointer=True"):
        ConvImageEncoder(32, (8, 16), pointer=True)


def test_policy_trains_the_pointer_on_the_contact_label():
    policy = tiny_policy(conv_text_film=True, contact_pointer=True)
    assert policy.image_encoder.has_pointer and policy.model.pointer_adaptor is not None
    loss, metrics = policy.forward(random_batch(4))
    assert metrics["pointer_l1"] > 0
    loss.backward()
    assert policy.image_encoder.pointer_head.weight.grad.abs().sum() > 0
    assert all(layer.weight.grad.abs().sum() > 0 for layer in policy.image_encoder.film)
    waypoints = policy.predict_waypoints(random_batch(2))
    assert waypoints.shape == (2, 5, 2) and ((waypoints >= 0) & (waypoints <= 1)).all()


def _still_scenes(count: int, seed: int) -> dict:
    """First frames of synthetic scenes (the named shape among distractors, nothing has moved)."""
    from lerobot_a0.data.fixtures import synthetic_episode

    rng = np.random.default_rng(seed)
    scenes = [synthetic_episode(rng, num_distractors=2) for _ in range(count)]
    return {
        "observation.images.front": torch.from_numpy(np.stack([s[1][0] for s in scenes])).permute(0, 3, 1, 2)
        / 255.0,
        "observation.waypoints": torch.from_numpy(np.stack([s[3][0] for s in scenes])),
        "observation.waypoints_mask": torch.from_numpy(np.stack([s[4][0] for s in scenes])),
        "task": [s[0] for s in scenes],
    }


def test_pointer_fits_the_named_shapes_of_still_scenes():
    """The instruction names one shape among distractors in a still frame: training drives the
    pointer's error on the contact labels down (the held-out grounding is measured by
    lerobot-a0-closed-loop)."""
    torch.manual_seed(0)
    scenes = _still_scenes(16, seed=0)
    policy = tiny_policy(conv_text_film=True, contact_pointer=True, contact_pointer_loss_weight=1.0)
    optimizer = torch.optim.AdamW(policy.get_optim_params(), lr=5e-3)
    policy.train()
    errors = []
    for _ in range(120):
        loss, metrics = policy.forward(scenes)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        errors.append(metrics["pointer_l1"])
    assert sum(errors[-10:]) / 10 < 0.5 * sum(errors[:10]) / 10


def test_config_refuses_a_pointer_without_film_and_film_on_siglip():
    with pytest.raises(ValueError, match="set conv_text_film=true too"):
        A0Config(contact_pointer=True)
    with pytest.raises(ValueError, match="conv_text_film needs vision_encoder='conv'"):
        A0Config(conv_text_film=True, vision_encoder="siglip")


def test_a_frozen_image_encoder_is_left_out_of_training():
    policy = tiny_policy(conv_text_film=True, contact_pointer=True, freeze_image_encoder=True)
    encoder = {id(p) for p in policy.image_encoder.parameters()}
    assert encoder and not encoder & {id(p) for p in policy.get_optim_params()}
    before = [p.clone() for p in policy.image_encoder.parameters()]
    optimizer = torch.optim.AdamW(policy.get_optim_params(), lr=1e-2)
    policy.train()
    assert not policy.image_encoder.training and policy.model.training
    loss, _ = policy.forward(random_batch(4))
    loss.backward()
    optimizer.step()
    assert all(torch.equal(a, b) for a, b in zip(before, policy.image_encoder.parameters(), strict=True))
