"""Pre/post-processors of the A0 policy: LeRobot's standard steps, nothing custom.

Pre: rename observations -> add batch dim -> to device -> normalise; post: unnormalise -> to cpu.
Every feature uses IDENTITY normalisation (see `A0Config.normalization_mapping`): images stay in
[0, 1] (the encoders normalise for themselves), waypoints stay normalised (u, v), state and actions
pass through raw. The resize/pad of frames and the inverse mapping of waypoints live in the model
(`lerobot_a0.letterbox.Letterbox`) so training, ``predict_waypoints`` and ``select_action`` share
them whatever pipeline feeds the policy. Keeping the stock step names matters: lerobot-eval
overrides ``device_processor`` and ``rename_observations_processor`` by name.
"""

from __future__ import annotations

from typing import Any

import torch
from lerobot.processor import PolicyAction, PolicyProcessorPipeline, make_default_pre_post_processors

from .configuration_a0 import A0Config


def make_a0_pre_post_processors(
    config: A0Config,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    return make_default_pre_post_processors(config, dataset_stats)
