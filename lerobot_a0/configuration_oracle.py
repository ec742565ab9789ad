"""`a0_oracle`: a LeRobot policy that executes given waypoints through a planner, no model.

It stands where `A0Policy` stands, with the model's prediction replaced by the waypoints the
observation carries (``observation.oracle_waypoints``, from the ``a0_tabletop_oracle`` env, which
adds the scripted expert's ground truth to ``a0_tabletop``). ``lerobot-eval`` then measures what
the planner achieves with perfect waypoints: the ceiling of A0 + planner on the benchmark.

    lerobot-eval --env.type=a0_tabletop_oracle --env.task=open_drawer --env.robot=kinova_gen3 \\
        --policy.type=a0_oracle --policy.planner_kwargs='{"robot": "kinova_gen3"}' \\
        --eval.n_episodes=10 --eval.batch_size=1 --eval.use_async_envs=false --policy.device=cpu
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs.policies import PreTrainedConfig
from lerobot.configs.types import NormalizationMode
from lerobot.optim.optimizers import AdamWConfig

from .configuration_a0 import identity_normalization
from .data.contract import ORACLE_WAYPOINTS


@PreTrainedConfig.register_subclass("a0_oracle")
@dataclass
class A0OracleConfig(PreTrainedConfig):
    """planner / planner_kwargs: as `A0Config`'s (default: the action-execution planner)."""

    planner: str = "action_execution"
    planner_kwargs: dict = field(default_factory=dict)
    waypoints_key: str = ORACLE_WAYPOINTS
    # Everything raw: the planner reads joint states and calibration as the env gives them.
    normalization_mapping: dict[str, NormalizationMode] = field(default_factory=identity_normalization)

    @property
    def observation_delta_indices(self) -> None:
        return None

    @property
    def action_delta_indices(self) -> None:
        return None

    @property
    def reward_delta_indices(self) -> None:
        return None

    def get_optimizer_preset(self) -> AdamWConfig:
        return AdamWConfig(lr=0.0)  # nothing to train

    def get_scheduler_preset(self) -> None:
        return None

    def validate_features(self) -> None:
        if self.input_features and self.waypoints_key not in self.input_features:
            raise ValueError(
                f"The a0_oracle policy reads {self.waypoints_key} but the inputs are "
                f"{sorted(self.input_features)}. Evaluate it on --env.type=a0_tabletop_oracle, which adds "
                "the ground-truth waypoints."
            )
