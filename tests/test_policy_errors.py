"""Bad input gets an error that names the problem and the fix."""

import re

import pytest
import torch

from lerobot_a0.configuration_a0 import A0Config
from lerobot_a0.fixtures.policies import random_batch, tiny_config, tiny_policy


@pytest.fixture(scope="module")
def policy():
    return tiny_policy()


def test_missing_instruction(policy):
    batch = random_batch(2)
    del batch["task"]
    with pytest.raises(
        ValueError, match=re.escape("A0 needs a language instruction: the batch has no 'task'")
    ):
        policy.forward(batch)
    with pytest.raises(ValueError, match="the batch has no 'task'"):
        policy.predict_waypoints(batch)


def test_frames_of_another_size_with_the_same_aspect_ratio_give_the_same_model_input(policy):
    """A dataset stored at the model's input size (64 px) and the env's full-size frames (128 px)
    letterbox onto the same input: the waypoints agree up to the resize's rounding."""
    small = random_batch(1)
    large = {
        **small,
        "observation.images.front": torch.nn.functional.interpolate(
            small["observation.images.front"], size=(128, 128), mode="nearest"
        ),
    }
    noise = torch.zeros(1, policy.config.num_waypoints, 2)
    torch.testing.assert_close(
        policy.predict_waypoints(large, noise=noise),
        policy.predict_waypoints(small, noise=noise),
        atol=1e-3,
        rtol=0,
    )


def test_empty_instruction(policy):
    batch = random_batch(3)
    batch["task"] = ["push the red square left", "", "   "]
    with pytest.raises(ValueError, match=re.escape("batch['task'] is empty at indices [1, 2]")):
        policy.forward(batch)


def test_instruction_count_must_match_the_batch(policy):
    batch = random_batch(2)
    batch["task"] = ["push the red square left"]
    with pytest.raises(
        ValueError, match=re.escape("batch['task'] has 1 instructions for a batch of 2 frames")
    ):
        policy.predict_waypoints(batch)


def test_wrong_image_shape_names_expected_and_actual(policy):
    batch = random_batch(2, image_hw=(32, 48))
    expected = (
        "observation.images.front: expected frames of shape (3, 64, 64) (channels, height, width) as in the "
        "policy's input features (or of any size with that aspect ratio), with a leading batch (and "
        "optionally frame) axis; got (2, 3, 32, 48)."
    )
    with pytest.raises(ValueError, match=re.escape(expected)):
        policy.forward(batch)
    with pytest.raises(ValueError, match=re.escape("Resize the frames to 64x64 (width x height)")):
        policy.predict_waypoints(batch)


def test_missing_camera_lists_what_the_batch_has(policy):
    batch = random_batch(2, camera="wrist")
    with pytest.raises(
        KeyError, match=re.escape("at 'observation.images.front'; the batch has ['observation.images.wrist']")
    ):
        policy.forward(batch)


def test_uint8_frames_are_refused(policy):
    batch = random_batch(1)
    batch["observation.images.front"] = (batch["observation.images.front"] * 255).to(torch.uint8)
    with pytest.raises(ValueError, match="expected float frames in \\[0, 1\\], got dtype torch.uint8"):
        policy.predict_waypoints(batch)


def test_nan_waypoints_name_the_samples(policy):
    batch = random_batch(4)
    batch["observation.waypoints"][2, 3, 0] = float("nan")
    batch["observation.waypoints"][3, 0, 1] = float("inf")
    with pytest.raises(
        ValueError, match=re.escape("observation.waypoints holds NaN or inf in batch samples [2, 3]")
    ):
        policy.forward(batch)


def test_missing_labels(policy):
    batch = random_batch(2)
    del batch["observation.waypoints"]
    with pytest.raises(
        KeyError, match="A0 trains on waypoint labels: the batch has no 'observation.waypoints'"
    ):
        policy.forward(batch)


def test_config_problems_are_listed_together():
    with pytest.raises(ValueError) as err:
        A0Config(device="cpu", num_waypoints=0, vision_encoder="resnet", hidden_size=30, num_heads=4)
    message = str(err.value)
    assert "num_waypoints must be >= 1, got 0" in message
    assert "vision_encoder must be one of ('conv', 'siglip'), got 'resnet'" in message
    assert "hidden_size=30 must be divisible by num_heads=4" in message


def test_dataset_without_cameras_is_refused():
    config = tiny_config()
    config.input_features = {k: v for k, v in config.input_features.items() if "images" not in k}
    with pytest.raises(ValueError, match="A0 needs a camera: no observation.images.<camera> feature"):
        config.validate_features()


def test_waypoint_count_mismatch_names_the_flag():
    config = tiny_config(num_waypoints=5)
    config.num_waypoints = 4
    with pytest.raises(ValueError, match=re.escape("set --policy.num_waypoints=5")):
        config.validate_features()
