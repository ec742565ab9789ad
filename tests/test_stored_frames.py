"""Frames stored at the model's input size and previous frames stored beside each frame: the model
sees the same input as on the env's full-size frames, and training reads one row per sample."""

from types import SimpleNamespace

import numpy as np
import pytest
import torch

from lerobot_a0.configuration_a0 import A0Config
from lerobot_a0.data.contract import (
    previous_frames,
    previous_image_key,
    stored_history_stride,
    waypoint_features,
)
from lerobot_a0.data.frames import shrink_frame, stored_frame_size
from lerobot_a0.fixtures.policies import random_batch, tiny_config
from lerobot_a0.letterbox import Letterbox
from lerobot_a0.modeling_a0 import A0Policy, _check_stored_history


def test_a_stored_small_frame_is_what_the_letterbox_makes_of_the_full_frame():
    frame = np.random.default_rng(0).integers(0, 256, (224, 224, 3), dtype=np.uint8)
    small = shrink_frame(frame, 64)
    assert small.shape == (64, 64, 3) and small.dtype == np.uint8
    full = torch.from_numpy(frame).permute(2, 0, 1)[None].float() / 255
    at_inference = Letterbox(224, 224, 64).images(full)[0].permute(1, 2, 0).numpy()
    np.testing.assert_allclose(small / 255.0, at_inference, atol=0.5 / 255 + 1e-6)  # uint8 rounding only


def test_non_square_frames_keep_their_aspect_ratio_when_shrunk():
    assert stored_frame_size(180, 320, 64) == (36, 64)
    assert stored_frame_size(180, 320, None) == (180, 320)
    assert shrink_frame(np.zeros((180, 320, 3), np.uint8), 64).shape == (36, 64, 3)
    with pytest.raises(ValueError, match="Expected a uint8 \\(H, W, 3\\) frame"):
        shrink_frame(np.zeros((180, 320), np.uint8), 64)


def test_previous_frames_look_back_the_stride_and_stand_in_at_the_start():
    frames = [{"observation.images.front": np.full((2, 2, 3), t, np.uint8)} for t in range(5)]
    out = list(previous_frames(iter(frames), 2, ["front"]))
    previous = [int(f["observation.previous_images.front"][0, 0, 0]) for f in out]
    assert previous == [0, 1, 0, 1, 2]  # frames 0 and 1 are their own previous, then t - 2


def test_stored_previous_frames_are_declared_with_their_stride():
    features = waypoint_features({"front": (64, 64)}, history_stride=3)
    assert features[previous_image_key("front")]["shape"] == (64, 64, 3)
    assert stored_history_stride(features, "observation.images.front") == 3
    assert stored_history_stride(waypoint_features({"front": (64, 64)}), "observation.images.front") is None
    with pytest.raises(ValueError, match="history_stride must be >= 1"):
        waypoint_features({"front": (64, 64)}, history_stride=0)


def _stored_policy():
    from lerobot.configs import FeatureType, PolicyFeature

    config = tiny_config(previous_frame_source="stored")
    config.input_features[previous_image_key("front")] = PolicyFeature(FeatureType.VISUAL, (3, 64, 64))
    return A0Policy(config)


def test_stored_source_asks_lerobot_for_no_delta_indices_and_reads_the_stored_frame():
    assert tiny_config().observation_delta_indices == [-2, 0]
    policy = _stored_policy()
    assert policy.config.image_key == "observation.images.front"  # the stored previous frame is no camera
    assert policy.config.observation_delta_indices is None
    batch = random_batch(2)
    current = batch["observation.images.front"]
    batch[previous_image_key("front")] = torch.rand_like(current)
    pair = policy._images(batch, training=True)
    assert pair.shape == (2, 2, 3, 64, 64)
    torch.testing.assert_close(pair[:, 0], batch[previous_image_key("front")])
    torch.testing.assert_close(pair[:, 1], current)
    loss, _ = policy.forward(batch)
    assert torch.isfinite(loss)


def test_stored_source_without_the_stored_frame_is_a_clear_error():
    with pytest.raises(ValueError, match="Record it with `--history-stride 2`"):
        A0Policy(tiny_config(previous_frame_source="stored"))
    policy = _stored_policy()
    with pytest.raises(KeyError, match="the batch has no 'observation.previous_images.front'"):
        policy.forward(random_batch(2))
    policy.predict_waypoints(random_batch(1))  # inference needs no stored frame (a still frame)


def test_stride_of_the_dataset_must_match_the_policy():
    config = _stored_policy().config
    meta = SimpleNamespace(features=waypoint_features({"front": (64, 64)}, history_stride=4))
    with pytest.raises(ValueError, match="stores previous frames 4 steps back but history_stride=2"):
        _check_stored_history(config, meta)


def test_unknown_previous_frame_source_is_refused():
    with pytest.raises(ValueError, match="previous_frame_source must be one of"):
        A0Config(previous_frame_source="cache")


def test_env_shrinks_only_the_rgb_observation():
    from lerobot_a0.sim.env import A0TabletopEnv

    env = A0TabletopEnv(task="press_button", pixels_size=64)
    try:
        observation, _ = env.reset(seed=3)
        assert observation["pixels"]["front"].shape == (64, 64, 3)
        assert env.observation_space["pixels"]["front"].shape == (64, 64, 3)
        assert observation["depth"].shape == (224, 224)  # the planner's depth stays full-size
        assert env.render().shape == (224, 224, 3)
        np.testing.assert_array_equal(observation["pixels"]["front"], shrink_frame(env.render(), 64))
    finally:
        env.close()


def test_recorder_stores_small_frames_and_their_previous_frames(tmp_path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_a0.benchmarks.tabletop.record import record

    reports = record(
        tmp_path / "demos", ["press_button"], "panda", 1, frame_size=64, history_stride=2, progress=False
    )
    assert reports["press_button"].kept == 1
    dataset = LeRobotDataset("lerobot_a0/demos", root=tmp_path / "demos")
    features = dataset.meta.features
    assert tuple(features["observation.images.front"]["shape"]) == (64, 64, 3)
    assert features["observation.waypoints"]["info"]["original_image_size"] == {"width": 224, "height": 224}
    assert stored_history_stride(features, "observation.images.front") == 2
    first, third = dataset[0], dataset[2]
    torch.testing.assert_close(first["observation.previous_images.front"], first["observation.images.front"])
    torch.testing.assert_close(third["observation.previous_images.front"], first["observation.images.front"])
