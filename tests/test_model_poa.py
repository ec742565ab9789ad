"""Position Offset Attention token math and the choice of the previous frame."""

import pytest
import torch

from lerobot_a0.fixtures.policies import random_batch, tiny_policy
from lerobot_a0.model.conditioning import blank_like, position_offset_tokens, split_frames


def test_offset_tokens_are_difference_then_current():
    current = torch.randn(2, 6, 4)
    previous = torch.randn(2, 6, 4)
    tokens = position_offset_tokens(current, previous)
    assert tokens.shape == (2, 12, 4)
    assert torch.equal(tokens[:, :6], current - previous)
    assert torch.equal(tokens[:, 6:], current)


def test_switched_off_it_is_the_current_frame_alone():
    current = torch.randn(2, 6, 4)
    assert torch.equal(position_offset_tokens(current, None), current)


def test_previous_frame_is_the_first_of_the_delta_window_unless_padded():
    frames = torch.arange(2 * 2 * 3 * 2 * 2, dtype=torch.float32).reshape(2, 2, 3, 2, 2)
    is_pad = torch.tensor([[False, False], [True, False]])
    current, previous = split_frames(frames, is_pad)
    assert torch.equal(current, frames[:, 1])
    assert torch.equal(previous[0], frames[0, 0])  # a real earlier frame
    assert torch.equal(previous[1], frames[1, 1])  # episode start: the current frame stands in


def test_single_frame_is_its_own_previous_frame():
    frame = torch.rand(2, 3, 8, 8)
    current, previous = split_frames(frame)
    assert current is frame and previous is frame


def test_blank_frame_is_the_mean_colour():
    images = torch.rand(2, 3, 8, 8)
    blank = blank_like(images)
    assert torch.allclose(blank[:, :, 3, 5], images.mean(dim=(-2, -1)))
    assert torch.allclose(blank.std(dim=(-2, -1)), torch.zeros(2, 3), atol=1e-6)


def test_policy_conditions_on_twice_the_tokens_with_poa():
    with_poa = tiny_policy()
    without = tiny_policy(use_position_offset_attention=False)
    batch = random_batch(2, frames=2)
    tokens_poa = with_poa._conditioning(
        *split_frames(batch["observation.images.front"]), batch["task"]
    ).image_tokens
    tokens_cur = without._conditioning(
        *split_frames(batch["observation.images.front"]), batch["task"]
    ).image_tokens
    grid = with_poa.image_encoder.grid
    assert tokens_poa.shape[1] == 2 * grid[0] * grid[1]
    assert tokens_cur.shape[1] == grid[0] * grid[1]
    assert with_poa.config.observation_delta_indices == [-2, 0]
    assert without.config.observation_delta_indices is None


def test_static_scene_gives_zero_offset_tokens():
    policy = tiny_policy()
    frame = torch.rand(1, 3, 64, 64)
    tokens = policy._conditioning(frame, frame.clone(), ["push the red square left"]).image_tokens
    half = tokens.shape[1] // 2
    assert torch.count_nonzero(tokens[:, :half]) == 0
    assert torch.count_nonzero(tokens[:, half:]) > 0


def _sensitive_policy(**overrides):
    """A tiny policy whose zero-initialised decoder is randomised, so outputs depend on the inputs."""
    policy = tiny_policy(**overrides)
    torch.manual_seed(1)
    for parameter in policy.model.decoder.parameters():
        torch.nn.init.normal_(parameter, std=0.3)
    return policy


def _loss(policy, batch, seed=0):
    torch.manual_seed(seed)  # the same drop draws, noise and timesteps for every call
    return policy.forward(batch)[0]


def test_dropped_previous_frames_are_the_current_frame_in_training():
    policy = _sensitive_policy(previous_frame_drop_prob=1.0)
    batch = random_batch(3, frames=2)
    frames = batch["observation.images.front"]
    static = {**batch, "observation.images.front": torch.stack([frames[:, 1], frames[:, 1]], dim=1)}
    assert torch.allclose(_loss(policy, batch), _loss(policy, static), atol=1e-6)
    kept = _sensitive_policy(previous_frame_drop_prob=0.0)
    assert not torch.allclose(_loss(kept, batch), _loss(kept, static), atol=1e-4)
    policy.eval()  # never at inference: the real previous frame is used
    noise = torch.randn(3, 5, 2)
    assert not torch.allclose(
        policy.predict_waypoints(batch, noise=noise), policy.predict_waypoints(static, noise=noise)
    )


def test_drop_and_blank_probabilities_must_leave_room_for_each_other():
    with pytest.raises(
        ValueError,
        match=r"previous_frame_drop_prob must be in \[0, 1 - previous_frame_blank_prob\], "
        r"got 0.7 with previous_frame_blank_prob 0.4",
    ):
        tiny_policy(previous_frame_blank_prob=0.4, previous_frame_drop_prob=0.7)
