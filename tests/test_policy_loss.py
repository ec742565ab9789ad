"""The training loss: masked MSE, the contact-point weight, reductions and pixel metrics."""

import pytest
import torch

from lerobot_a0.fixtures.policies import random_batch, tiny_policy
from lerobot_a0.model.metrics import waypoint_mae_px


@pytest.fixture(scope="module")
def policy():
    policy = tiny_policy()
    # A non-zero decoder so predictions (and errors) differ per waypoint.
    torch.manual_seed(1)
    for parameter in policy.model.decoder.parameters():
        torch.nn.init.normal_(parameter, std=0.3)
    return policy


def loss_of(policy, batch, seed=0, **kwargs):
    torch.manual_seed(seed)  # same noise and timesteps for every call
    return policy.forward(batch, **kwargs)


def test_unsupervised_waypoints_do_not_count(policy):
    batch = random_batch(4)
    batch["observation.waypoints_mask"] = torch.tensor([[1.0, 0, 0, 0, 0]] * 4)
    reference, _ = loss_of(policy, batch)
    batch["observation.waypoints"][:, 1:] = torch.rand(4, 4, 2)  # change only unsupervised labels
    changed, _ = loss_of(policy, batch)
    assert torch.allclose(reference, changed)
    batch["observation.waypoints"][:, 0] = torch.rand(4, 2)  # the supervised contact point
    assert not torch.allclose(loss_of(policy, batch)[0], reference)


def test_loss_is_the_mean_over_supervised_elements(policy):
    batch = random_batch(2)
    batch["observation.waypoints_mask"] = torch.tensor([[1.0, 1, 0, 0, 0], [1, 1, 1, 1, 1]])
    per_sample, _ = loss_of(policy, batch, reduction="none")
    mean, _ = loss_of(policy, batch)
    assert per_sample.shape == (2,)
    # 2 supervised waypoints (4 elements) in sample 0, 5 (10 elements) in sample 1.
    assert torch.allclose(mean, (4 * per_sample[0] + 10 * per_sample[1]) / 14)
    with pytest.raises(ValueError, match="reduction must be 'mean' or 'none', got 'sum'"):
        policy.forward(batch, reduction="sum")


def test_contact_point_weight_really_changes_the_loss(policy):
    batch = random_batch(4)
    plain, _ = loss_of(policy, batch)
    policy.config.contact_point_weight = 0.6
    try:
        weighted, _ = loss_of(policy, batch)
        weights = policy._waypoint_weights(batch["observation.waypoints_mask"])
    finally:
        policy.config.contact_point_weight = None
    assert not torch.allclose(plain, weighted)
    assert torch.allclose(weights[0], torch.tensor([0.6, 0.1, 0.1, 0.1, 0.1]))
    # Weighted mean == sum(w * err) / sum(w): recompute it from the per-waypoint errors.
    torch.manual_seed(0)
    errors = per_waypoint_squared_error(policy, batch)
    expected = (errors * weights).sum() / (2 * weights.sum())
    assert torch.allclose(weighted, expected, atol=1e-6)


def per_waypoint_squared_error(policy, batch):
    """Re-run forward's noising with the same seed and return (B, T) squared errors."""
    from lerobot_a0.model.conditioning import split_frames
    from lerobot_a0.model.diffusion import to_diffusion_space

    images = batch["observation.images.front"]
    current, previous = split_frames(images)
    text, mask, tokens, _ = policy._conditioning(current, previous, batch["task"])
    clean = to_diffusion_space(policy.letterbox.to_square(batch["observation.waypoints"]))
    noise = torch.randn_like(clean)
    t = torch.randint(0, 1000, (len(clean),))
    out = policy.model(policy.train_scheduler.add_noise(clean, noise, t), t, text, mask, tokens)
    return ((out - clean) ** 2).sum(-1)


def test_metrics_are_in_pixels_of_the_original_frame(policy):
    _, metrics = loss_of(policy, random_batch(2))
    assert set(metrics) == {"waypoint_mse", "waypoint_mae_px", "first_point_mae_px"}
    assert all(isinstance(value, float) for value in metrics.values())
    predicted = torch.tensor([[[0.5, 0.5], [0.25, 0.0]]])
    target = torch.tensor([[[0.5, 0.75], [0.0, 0.0]]])
    mae, first = waypoint_mae_px(predicted, target, torch.ones(1, 2), width=200, height=100)
    assert first == pytest.approx((0 + 25) / 2)  # |dx| = 0 px, |dy| = 25 px
    assert mae == pytest.approx(((0 + 25) / 2 + (50 + 0) / 2) / 2)


def test_history_batches_use_the_current_frame_label(policy):
    single = random_batch(2)
    history = dict(single)
    history["observation.waypoints"] = torch.stack(
        [torch.rand(2, 5, 2), single["observation.waypoints"]], dim=1
    )
    history["observation.waypoints_mask"] = torch.stack(
        [torch.zeros(2, 5), single["observation.waypoints_mask"]], dim=1
    )
    assert torch.equal(policy._labels(history)[0], single["observation.waypoints"])
    assert torch.equal(policy._labels(history)[1], single["observation.waypoints_mask"])
