"""`lerobot_a0.checkpoints.load_checkpoint`: the one loader of the evaluation, benchmarks and deployment."""

from __future__ import annotations

import pytest
import torch

from lerobot_a0.checkpoints import NotACheckpointError, load_checkpoint
from lerobot_a0.fixtures.policies import random_batch, tiny_policy
from lerobot_a0.planner.execution import ActionExecutionPlanner


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """A tiny random-weight policy written by ``save_pretrained`` (no processor files)."""
    folder = tmp_path_factory.mktemp("checkpoint")
    policy = tiny_policy()
    policy.save_pretrained(folder)
    return folder, policy


def test_loads_the_saved_policy_in_eval_mode_with_its_preprocessor(saved):
    folder, original = saved
    policy, preprocessor = load_checkpoint(folder)
    assert not policy.training and policy.config.device == "cpu"
    for name, parameter in original.state_dict().items():
        assert torch.equal(policy.state_dict()[name], parameter)
    batch = preprocessor(random_batch(1))
    assert batch["observation.images.front"].shape == (1, 3, 64, 64)


def test_config_overrides_take_effect(saved):
    folder, _ = saved
    policy, _ = load_checkpoint(folder, planner="action_execution", planner_kwargs={"robot": "panda"})
    assert policy.config.planner == "action_execution"
    assert isinstance(policy.planner, ActionExecutionPlanner)


def test_a_folder_without_config_json_is_not_a_checkpoint(tmp_path):
    with pytest.raises(NotACheckpointError, match=rf"{tmp_path} is not an A0 checkpoint \(no config.json\)"):
        load_checkpoint(tmp_path)
    assert issubclass(NotACheckpointError, FileNotFoundError)  # what the command-line tools report


def test_an_override_of_no_config_field_is_a_type_error(saved):
    folder, _ = saved
    with pytest.raises(TypeError, match="A0Config has no field 'planer'"):
        load_checkpoint(folder, planer="action_execution")
