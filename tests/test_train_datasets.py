"""A0 trains from LeRobot datasets in the A0 contract, with and without robot actions, and its
loss falls."""

import pytest
import torch
from lerobot.datasets import LeRobotDataset, LeRobotDatasetMetadata
from lerobot.datasets.factory import resolve_delta_timestamps
from lerobot.policies.factory import make_policy, make_pre_post_processors

from lerobot_a0.configuration_a0 import A0Config
from lerobot_a0.fixtures.policies import TINY_NETWORK
from lerobot_a0.fixtures.synthetic_dataset import make_synthetic_dataset

REPO_ID = "lerobot_a0/synthetic"


def tiny(**overrides):
    return A0Config(device="cpu", history_stride=2, **{**TINY_NETWORK, **overrides})


def first_batch(root, config, batch_size=8):
    meta = LeRobotDatasetMetadata(REPO_ID, root=root)
    dataset = LeRobotDataset(REPO_ID, root=root, delta_timestamps=resolve_delta_timestamps(config, meta))
    torch.manual_seed(0)
    batch = next(iter(torch.utils.data.DataLoader(dataset, batch_size=batch_size, shuffle=True)))
    return meta, batch


@pytest.fixture(scope="module")
def dataset_with_actions(tmp_path_factory):
    root = tmp_path_factory.mktemp("with_actions") / "dataset"
    make_synthetic_dataset(root, num_episodes=3, with_actions=True, seed=1)
    return root


def test_human_video_dataset_without_actions(synthetic_dataset_root):
    config = tiny()
    meta, batch = first_batch(synthetic_dataset_root, config)
    assert "action" not in meta.features
    policy = make_policy(config, ds_meta=meta)
    assert policy.config.output_features == {}
    preprocessor, _ = make_pre_post_processors(policy.config, dataset_stats=meta.stats)
    batch = preprocessor(batch)
    assert batch["observation.images.front"].shape == (8, 2, 3, 64, 64)  # [previous, current]
    loss, metrics = policy.forward(batch)
    loss.backward()
    assert torch.isfinite(loss) and metrics["waypoint_mae_px"] > 0


def test_robot_dataset_with_actions(dataset_with_actions):
    config = tiny()
    meta, batch = first_batch(dataset_with_actions, config)
    policy = make_policy(config, ds_meta=meta)
    assert set(policy.config.output_features) == {"action"}
    assert "observation.state" in policy.config.input_features
    preprocessor, postprocessor = make_pre_post_processors(policy.config, dataset_stats=meta.stats)
    raw_state = batch["observation.state"].clone()
    batch = preprocessor(batch)
    assert torch.equal(batch["observation.state"], raw_state)  # identity normalisation
    loss, _ = policy.forward(batch)
    loss.backward()
    policy.eval()
    single = {
        "observation.images.front": batch["observation.images.front"][:, -1],
        "observation.state": batch["observation.state"][:, -1],
        "task": batch["task"],
    }
    action = postprocessor(policy.select_action(single))
    assert action.shape == (8, 10)  # the default planner: flattened waypoints


def test_loss_falls_when_fitting_a_batch(synthetic_dataset_root):
    torch.manual_seed(0)
    config = tiny()
    meta, batch = first_batch(synthetic_dataset_root, config, batch_size=16)
    policy = make_policy(config, ds_meta=meta)
    optimizer = torch.optim.AdamW(policy.get_optim_params(), lr=2e-3)

    def fixed_seed_loss():
        torch.manual_seed(123)  # same timesteps and noise each time
        with torch.no_grad():
            return float(policy.forward(batch)[0])

    before = fixed_seed_loss()
    for _ in range(40):
        loss, _ = policy.forward(batch)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    after = fixed_seed_loss()
    assert after < 0.5 * before, (before, after)
