"""a0_tiny learns the synthetic fixture: held-out waypoint MAE falls below 25 % of the untrained
model's (slow: about 4 minutes on 2 CPU cores).

The frames come straight from the fixture's episode generator (`synthetic_episodes`, the scenes
`make_synthetic_dataset` writes), paired with their previous frame the way the trainer's
observation delta indices pair them (the current frame where the episode is shorter than the
stride), so the time goes into training rather than PNG round trips.

The fixture runs with `LEARNABLE_EPISODES` (24 frames, a waypoint at every frame). With its
defaults (12 frames, stride 2) the future path is so unpredictable from two frames that
extrapolating the true velocity scores 0.23 of the centre guess, leaving no room to show learning;
at 24 frames / stride 1 that floor is 0.03 (measured on 300 episodes).

Measured at these settings (1500 steps, batch 64, 500 episodes): ratios 0.186 / 0.179 / 0.211 for
torch seeds 0 / 1 / 2. The model finds the named object by its motion; on the first frames of an
episode (no earlier frame, so no motion) it mostly misses it (about 80 % of those contact points off
by more than 6 px): grounding the colour word alone is not learnt in this budget.
"""

import os

import pytest
import torch

from lerobot_a0.configuration_a0 import A0Config, preset_training
from lerobot_a0.data.contract import WAYPOINTS, WAYPOINTS_MASK, image_key
from lerobot_a0.fixtures.policies import tiny_config
from lerobot_a0.fixtures.synthetic_dataset import CAMERA, LEARNABLE_EPISODES, synthetic_episodes
from lerobot_a0.model.metrics import waypoint_mae_px
from lerobot_a0.modeling_a0 import A0Policy

KEY = image_key(CAMERA)
TRAIN_EPISODES = int(os.environ.get("A0_LEARN_EPISODES", 500))
STEPS = int(os.environ.get("A0_LEARN_STEPS", 1500))


class FixtureFrames:
    """All frames of some fixture episodes (uint8, stored once) with their labels and the index of
    each frame's previous frame; `batch(indices)` assembles a policy batch."""

    def __init__(self, num_episodes: int, seed: int, history_stride: int):
        pixels, previous, waypoints, masks, self.tasks = [], [], [], [], []
        for episode in synthetic_episodes(num_episodes, seed=seed, **LEARNABLE_EPISODES):
            start = len(pixels)
            for t, frame in enumerate(episode.frames):
                pixels.append(torch.from_numpy(frame[KEY]).permute(2, 0, 1))
                previous.append(start + (t - history_stride if t >= history_stride else t))
                waypoints.append(torch.from_numpy(frame[WAYPOINTS]))
                masks.append(torch.from_numpy(frame[WAYPOINTS_MASK]))
                self.tasks.append(episode.task)
        self.pixels = torch.stack(pixels)
        self.previous = torch.tensor(previous)
        self.waypoints, self.masks = torch.stack(waypoints), torch.stack(masks)

    def __len__(self) -> int:
        return len(self.tasks)

    def batch(self, indices: torch.Tensor) -> dict:
        frames = torch.stack([self.pixels[self.previous[indices]], self.pixels[indices]], dim=1)
        return {
            KEY: frames.float() / 255,  # (B, 2, 3, H, W) = [previous, current]
            WAYPOINTS: self.waypoints[indices],
            WAYPOINTS_MASK: self.masks[indices],
            "task": [self.tasks[i] for i in indices],
        }


def held_out_mae(policy: A0Policy, frames: FixtureFrames) -> float:
    policy.eval()
    batch = frames.batch(torch.arange(len(frames)))
    noise = torch.randn(len(frames), 5, 2, generator=torch.Generator().manual_seed(0))
    predicted = policy.predict_waypoints(batch, noise=noise)
    policy.train()
    return float(waypoint_mae_px(predicted, batch[WAYPOINTS], batch[WAYPOINTS_MASK], 64, 64)[0])


def tiny_preset_config() -> A0Config:
    preset = A0Config.from_preset("a0_tiny")
    keys = (
        "hidden_size",
        "depth",
        "num_heads",
        "conv_channels",
        "history_stride",
        "image_size",
        "text_max_length",
        "optimizer_lr",
        "optimizer_weight_decay",
        "scheduler_name",
        "scheduler_warmup_steps",
    )
    return tiny_config(**{key: getattr(preset, key) for key in keys})


@pytest.mark.slow
def test_a0_tiny_learns_the_fixture():
    torch.manual_seed(0)
    config = tiny_preset_config()
    train = FixtureFrames(TRAIN_EPISODES, seed=0, history_stride=config.history_stride)
    test = FixtureFrames(40, seed=12345, history_stride=config.history_stride)  # scenes never trained on

    policy = A0Policy(config)
    untrained = held_out_mae(policy, test)
    optimizer = config.get_optimizer_preset().build(policy.get_optim_params())
    scheduler = config.get_scheduler_preset().build(optimizer, STEPS)
    batch_size = preset_training("a0_tiny")["batch_size"]
    generator = torch.Generator().manual_seed(0)
    for _ in range(STEPS):
        loss, _ = policy.forward(
            train.batch(torch.randint(0, len(train), (batch_size,), generator=generator))
        )
        optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(policy.parameters(), config.optimizer_grad_clip_norm)
        optimizer.step()
        scheduler.step()
    trained = held_out_mae(policy, test)
    print(f"held-out waypoint MAE: untrained {untrained:.2f} px, after {STEPS} steps {trained:.2f} px")
    assert trained < 0.25 * untrained, (untrained, trained)
