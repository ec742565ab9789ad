"""A0's processors are LeRobot's standard steps with identity normalisation, found by convention."""

import torch
from lerobot.policies.factory import make_pre_post_processors

from lerobot_a0.fixtures.policies import random_batch, tiny_config
from lerobot_a0.processor_a0 import make_a0_pre_post_processors


def stats():
    # Real-looking stats: identity normalisation must ignore them.
    return {
        "observation.images.front": {"mean": torch.full((3, 1, 1), 0.3), "std": torch.full((3, 1, 1), 0.2)},
        "observation.waypoints": {
            "mean": torch.full((5, 2), 0.5),
            "std": torch.full((5, 2), 0.1),
            "min": torch.zeros(5, 2),
            "max": torch.ones(5, 2),
        },
        "observation.state": {
            "mean": torch.ones(2),
            "std": torch.full((2,), 3.0),
            "min": torch.zeros(2),
            "max": torch.ones(2),
        },
        "action": {
            "mean": torch.ones(2),
            "std": torch.full((2,), 3.0),
            "min": torch.zeros(2),
            "max": torch.ones(2),
        },
    }


def test_factory_finds_the_a0_processors_by_convention():
    config = tiny_config()
    pre, post = make_pre_post_processors(config, dataset_stats=stats())
    names = [type(step).__name__ for step in pre.steps]
    assert names == [
        "RenameObservationsProcessorStep",
        "AddBatchDimensionProcessorStep",
        "DeviceProcessorStep",
        "NormalizerProcessorStep",
    ]
    assert [type(step).__name__ for step in post.steps] == [
        "UnnormalizerProcessorStep",
        "DeviceProcessorStep",
    ]


def test_nothing_is_normalised():
    config = tiny_config()
    pre, post = make_a0_pre_post_processors(config, dataset_stats=stats())
    batch = random_batch(2)
    batch["observation.state"] = torch.tensor([[0.25, 4.0], [1.0, -2.0]])
    out = pre(dict(batch))
    for key in ("observation.images.front", "observation.waypoints", "observation.state"):
        assert torch.equal(out[key], batch[key]), key
    assert out["task"] == batch["task"]
    action = torch.tensor([[0.1, 0.9]])
    assert torch.equal(post(action), action)


def test_single_observation_gets_a_batch_axis():
    pre, _ = make_a0_pre_post_processors(tiny_config())
    out = pre({"observation.images.front": torch.rand(3, 64, 64), "task": "push the red square left"})
    assert out["observation.images.front"].shape == (1, 3, 64, 64)
    assert out["task"] == ["push the red square left"]


def test_processors_round_trip(tmp_path):
    config = tiny_config()
    pre, post = make_a0_pre_post_processors(config, dataset_stats=stats())
    pre.save_pretrained(tmp_path)
    post.save_pretrained(tmp_path)
    loaded_pre, loaded_post = make_pre_post_processors(config, pretrained_path=str(tmp_path))
    batch = random_batch(1)
    assert torch.equal(
        loaded_pre(dict(batch))["observation.images.front"], pre(dict(batch))["observation.images.front"]
    )
    assert [s.__class__ for s in loaded_post.steps] == [s.__class__ for s in post.steps]
