"""The CPU preset's grounding path: FiLM of the conv encoder by the instruction, and the waypoint
pointer (spatial-softmax heat maps on the text-modulated features) that the DiT reads."""

import numpy as np
import pytest
import torch

from lerobot_a0.configuration_a0 import A0Config
from lerobot_a0.fixtures.policies import random_batch, tiny_policy
from lerobot_a0.model.dit import AffordanceDiT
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
    encoder = ConvImageEncoder(32, (8, 16), text_dim=6, pointer_points=5)
    assert encoder.grid == (8, 8)
    # cell i of 8 over 32 px spans pixels [4i, 4i + 4): centre 4i + 1.5, normalised by 32
    assert torch.allclose(encoder.cell_centers[0], torch.tensor([1.5 / 32, 1.5 / 32]))
    assert torch.allclose(
        encoder.cell_centers[8 * 2 + 5], torch.tensor([(4 * 5 + 1.5) / 32, (4 * 2 + 1.5) / 32])
    )
    tokens, pointer = encoder.encode(torch.rand(3, 3, 32, 32), torch.randn(3, 6))
    assert tokens.shape == (3, 64, 16) and pointer.shape == (3, 5, 2)
    low, high = encoder.cell_centers.min(), encoder.cell_centers.max()
    assert ((pointer >= low) & (pointer <= high)).all()
    # A heat map that is one cell's spike points at exactly that cell's centre.
    with torch.no_grad():
        encoder.pointer_head.weight.zero_()
        encoder.pointer_head.bias.zero_()
    assert torch.allclose(
        encoder.encode(torch.rand(1, 3, 32, 32), torch.randn(1, 6))[1],
        encoder.cell_centers.mean(dim=0).expand(1, 5, 2),
        atol=1e-6,
    )
    with pytest.raises(ValueError, match="give text_dim with pointer_points > 0"):
        ConvImageEncoder(32, (8, 16), pointer_points=1)


@pytest.mark.parametrize("pointer_waypoints", [1, 5])
def test_the_dit_reads_one_or_one_per_waypoint_pointer(pointer_waypoints):
    policy = tiny_policy(conv_text_film=True, contact_pointer=True, pointer_waypoints=pointer_waypoints)
    assert policy.image_encoder.pointer_head.out_channels == pointer_waypoints
    loss, metrics = policy.forward(random_batch(3))
    assert torch.isfinite(loss) and metrics["pointer_l1"] > 0
    network = AffordanceDiT(
        num_waypoints=5,
        hidden_size=16,
        depth=1,
        num_heads=2,
        ffn_hidden_size=32,
        text_dim=6,
        image_dim=8,
        image_grid=(1, 2, 2),
        pointer_conditioning=True,
    )
    inputs = (
        torch.randn(3, 5, 2),
        torch.zeros(3, dtype=torch.long),
        torch.randn(3, 4, 6),
        torch.ones(3, 4, dtype=torch.bool),
        torch.randn(3, 4, 8),
    )
    for count in (1, 5):
        assert network(*inputs, pointer=torch.zeros(3, count, 2)).shape == (3, 5, 2)
    with pytest.raises(ValueError, match=r"pointer must be \(B, 1, 2\) or \(B, 5, 2\), got \(3, 2, 2\)"):
        network(*inputs, pointer=torch.zeros(3, 2, 2))


def test_the_pointer_loss_skips_unsupervised_waypoints():
    """A pointing sample (mask [1, 0, 0, 0, 0]) trains only the contact heat map."""
    policy = tiny_policy(conv_text_film=True, contact_pointer=True, pointer_waypoints=5)
    batch = random_batch(4)
    batch["observation.waypoints_mask"] = torch.tensor([[1.0, 0, 0, 0, 0]]).repeat(4, 1)
    _, metrics = policy.forward(batch)
    # Garbage in the unsupervised labels changes nothing in the pointer loss.
    batch["observation.waypoints"][:, 1:] = 0.987
    torch.manual_seed(0)
    _, first = policy.forward(batch)
    batch["observation.waypoints"][:, 1:] = 0.013
    torch.manual_seed(0)
    _, second = policy.forward(batch)
    assert first["pointer_l1"] == pytest.approx(second["pointer_l1"])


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
    from lerobot_a0.fixtures.synthetic_dataset import synthetic_episode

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


def test_the_pointer_loss_is_the_contact_error_plus_the_mean_later_error():
    policy = tiny_policy(conv_text_film=True, contact_pointer=True, pointer_waypoints=5)
    with torch.no_grad():  # a flat heat map: every estimate is the mean cell center
        policy.image_encoder.pointer_head.weight.zero_()
        policy.image_encoder.pointer_head.bias.zero_()
    batch = random_batch(2)
    batch["observation.waypoints_mask"] = torch.tensor([[1.0, 1, 1, 0, 0], [1.0, 0, 0, 0, 0]])
    pointer = policy.image_encoder.cell_centers.mean(dim=0).expand(2, 5, 2)
    errors = (pointer - policy.letterbox.to_square(batch["observation.waypoints"])).abs().sum(dim=-1)
    expected = torch.stack([errors[0, 0] + errors[0, 1:3].mean(), errors[1, 0]])
    loss = policy._pointer_loss(
        pointer, batch["observation.waypoints"], batch["observation.waypoints_mask"], reduction="none"
    )
    torch.testing.assert_close(loss, expected)
    _, metrics = policy.forward(batch)
    assert metrics["pointer_l1"] == pytest.approx(float(expected.mean()), rel=1e-5)


def test_config_refuses_a_pointer_without_film_and_film_on_siglip():
    with pytest.raises(ValueError, match="set conv_text_film=true too"):
        A0Config(contact_pointer=True)
    with pytest.raises(ValueError, match="pointer_waypoints must be 1 .* or num_waypoints=5, got 3"):
        A0Config(conv_text_film=True, contact_pointer=True, pointer_waypoints=3)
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


def test_a_fine_grid_pointer_draws_its_heat_maps_on_the_stage_before_the_last():
    encoder = ConvImageEncoder(32, (8, 16), text_dim=6, pointer_points=5, pointer_fine_grid=True)
    assert encoder.grid == (8, 8)  # the tokens keep the last stage's grid
    assert encoder.cell_centers.shape == (16 * 16, 2)  # the heat maps have cells half as wide
    # cell i of 16 over 32 px spans pixels [2i, 2i + 2): centre 2i + 0.5, normalised by 32
    assert torch.allclose(encoder.cell_centers[16 * 3 + 7], torch.tensor([14.5 / 32, 6.5 / 32]))
    tokens, pointer = encoder.encode(torch.rand(2, 3, 32, 32), torch.randn(2, 6))
    assert tokens.shape == (2, 64, 16) and pointer.shape == (2, 5, 2)
    policy = tiny_policy(
        conv_text_film=True, contact_pointer=True, pointer_waypoints=5, pointer_fine_grid=True
    )
    loss, metrics = policy.forward(random_batch(2))
    assert torch.isfinite(loss) and metrics["pointer_l1"] > 0
    with pytest.raises(ValueError, match="pointer_fine_grid reads the last two stages"):
        ConvImageEncoder(32, (8,), text_dim=6, pointer_points=1, pointer_fine_grid=True)
