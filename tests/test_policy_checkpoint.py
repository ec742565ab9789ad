"""save_pretrained / from_pretrained (+ processors) give identical predictions; checkpoints hold
only what A0 trains."""

import json

import torch
from lerobot.policies.factory import make_pre_post_processors
from safetensors.torch import load_file

from lerobot_a0.fixtures.policies import random_batch, tiny_policy
from lerobot_a0.modeling_a0 import A0Policy


def test_round_trip_gives_identical_predictions(tmp_path):
    policy = tiny_policy(seed=3)
    torch.manual_seed(0)
    for parameter in policy.model.decoder.parameters():  # make predictions depend on the weights
        torch.nn.init.normal_(parameter, std=0.2)
    preprocessor, postprocessor = make_pre_post_processors(policy.config, dataset_stats=None)
    policy.save_pretrained(tmp_path)
    preprocessor.save_pretrained(tmp_path)
    postprocessor.save_pretrained(tmp_path)

    loaded = A0Policy.from_pretrained(tmp_path)
    loaded_pre, _ = make_pre_post_processors(loaded.config, pretrained_path=str(tmp_path))
    batch = random_batch(3)
    policy.eval()
    torch.manual_seed(7)
    expected = policy.predict_waypoints(preprocessor(dict(batch)))
    torch.manual_seed(7)
    got = loaded.predict_waypoints(loaded_pre(dict(batch)))
    assert torch.equal(got, expected)
    assert not torch.allclose(expected, torch.full_like(expected, 0.5))  # not the untrained centre


def test_checkpoint_holds_network_and_trainable_encoder_only(tmp_path):
    policy = tiny_policy()
    policy.save_pretrained(tmp_path)
    tensors = load_file(tmp_path / "model.safetensors")
    prefixes = {name.split(".")[0] for name in tensors}
    assert prefixes == {"model", "image_encoder"}  # the frozen MiniLM is not saved
    assert {"model.image_pos_embed", "model.text_pos_embed", "model.sequence_pos_embed"} <= set(tensors)
    config = json.loads((tmp_path / "config.json").read_text())
    assert config["type"] == "a0" and config["planner"] == "waypoints"


def test_pretrained_config_keeps_the_preset(tmp_path):
    policy = tiny_policy(num_inference_steps=3, use_spatial_aggregation_layer=False, contact_point_weight=0.6)
    policy.save_pretrained(tmp_path)
    loaded = A0Policy.from_pretrained(tmp_path)
    assert loaded.config.num_inference_steps == 3
    assert loaded.config.use_spatial_aggregation_layer is False
    assert loaded.config.contact_point_weight == 0.6
    assert loaded.config.conv_channels == policy.config.conv_channels
