"""`A0OraclePolicy`: given waypoints -> planner -> an action chunk played out step by step."""

from __future__ import annotations

from collections import deque

import torch
from lerobot.policies.pretrained import PreTrainedPolicy
from torch import Tensor

from .configuration_oracle import A0OracleConfig
from .planner import make_planner


class A0OraclePolicy(PreTrainedPolicy):
    config_class = A0OracleConfig
    name = "a0_oracle"

    def __init__(self, config: A0OracleConfig, dataset_stats=None, dataset_meta=None, **kwargs):
        super().__init__(config)
        config.validate_features()
        self.config = config
        self.planner = make_planner(config.planner, **config.planner_kwargs)
        # No weights; a buffer gives the module a device for LeRobot's bookkeeping.
        self.register_buffer("_device_anchor", torch.zeros(1), persistent=False)
        self.reset()

    def get_optim_params(self) -> dict:
        return {}

    def reset(self) -> None:
        self._queue: deque[Tensor] = deque()
        self.planner.reset()

    def forward(self, batch: dict[str, Tensor]) -> tuple[Tensor, dict]:
        raise NotImplementedError("a0_oracle has nothing to train; use it with lerobot-eval.")

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        if self.config.waypoints_key not in batch:
            raise KeyError(
                f"{self.config.waypoints_key} is missing from the observation; the a0_oracle policy needs "
                "the a0_tabletop_oracle env (--env.type=a0_tabletop_oracle)."
            )
        return self.planner.plan(batch[self.config.waypoints_key], batch)

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        if not self._queue:
            self._queue.extend(self.predict_action_chunk(batch).transpose(0, 1))
        return self._queue.popleft()
