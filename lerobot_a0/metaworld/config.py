"""LeRobot `EnvConfig`s ``a0_metaworld`` and ``a0_metaworld_oracle``: Meta-World through LeRobot's own
env, observed as A0 and its planner read it.

    lerobot-eval --env.type=a0_metaworld --env.task=easy --policy.path=... --eval.n_episodes=10

``task``: a task (``push-v3``), a group (``easy``, ``medium``, ``hard``, ``very_hard``), ``mt50``,
or a comma-separated list, as LeRobot's ``metaworld`` env takes them. Light to import: metaworld
itself is imported only when the envs are made (a clear error names the ``metaworld`` extra).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import gymnasium as gym
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig

from lerobot_a0.data.contract import (
    ACTION,
    CAMERA_EXTRINSICS_SHAPE,
    CAMERA_INTRINSICS_SHAPE,
    DEFAULT_NUM_WAYPOINTS,
    ENV_CAMERA_EXTRINSICS,
    ENV_CAMERA_INTRINSICS,
    ENV_DEPTH,
    ENV_ORACLE_WAYPOINTS,
    ENV_STATE,
    ORACLE_WAYPOINTS,
    env_features_map,
    env_pixels_key,
)

from .tasks import resolve_tasks

CAMERA = "top"  # LeRobot's name for the frames of Meta-World's corner2 camera
MUJOCO_CAMERA = "corner2"
ACTION_DIM = 4
STATE_DIM = 4


@EnvConfig.register_subclass("a0_metaworld")
@dataclass
class A0MetaworldEnvConfig(EnvConfig):
    """Meta-World tasks (LeRobot's ``metaworld`` env) with depth and camera calibration.

    ``observation_size``: the side of the square RGB-D observation (LeRobot's own is 480; 224 costs
    a quarter of the rendering and is what A0 reads). ``park_hand``: the first observation is taken
    with the hand parked out of the objects' way (`A0MetaworldEnv`; its steps count against the 500)."""

    task: str | None = "push-v3"
    fps: int = 80
    episode_length: int = 500  # Meta-World's max_path_length (LeRobot's env ends episodes there)
    observation_size: int = 224
    park_hand: bool = True
    render_mode: str = "rgb_array"
    features: dict[str, PolicyFeature] = field(default_factory=dict)
    features_map: dict[str, str] = field(default_factory=dict)

    def __post_init__(self):
        if self.task is None:
            raise ValueError("a0_metaworld needs --env.task (a task such as push-v3, a group, or mt50).")
        resolve_tasks(self.task)  # a clear error now rather than in the env worker
        size = self.observation_size
        features = {
            ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(ACTION_DIM,)),
            ENV_STATE: PolicyFeature(type=FeatureType.STATE, shape=(STATE_DIM,)),
            env_pixels_key(CAMERA): PolicyFeature(type=FeatureType.VISUAL, shape=(size, size, 3)),
            ENV_DEPTH: PolicyFeature(type=FeatureType.ENV, shape=(size, size)),
            ENV_CAMERA_INTRINSICS: PolicyFeature(type=FeatureType.ENV, shape=CAMERA_INTRINSICS_SHAPE),
            ENV_CAMERA_EXTRINSICS: PolicyFeature(type=FeatureType.ENV, shape=CAMERA_EXTRINSICS_SHAPE),
        }
        self.features = {**features, **self.features}
        self.features_map = {**env_features_map([CAMERA]), **self.features_map}

    @property
    def gym_kwargs(self) -> dict:
        return {
            "observation_size": self.observation_size,
            "park_hand": self.park_hand,
            "render_mode": self.render_mode,
        }

    def make_env(self, task: str) -> gym.Env:
        from .env import A0MetaworldEnv

        return A0MetaworldEnv(task=task, **self.gym_kwargs)

    def create_envs(
        self, n_envs: int, use_async_envs: bool = False
    ) -> dict[str, dict[int, gym.vector.VectorEnv]]:
        """{group: {task index: vector env of ``n_envs`` copies}}, the shape of LeRobot's metaworld env."""
        vector_env = gym.vector.AsyncVectorEnv if use_async_envs and n_envs > 1 else gym.vector.SyncVectorEnv
        envs: dict[str, dict[int, gym.vector.VectorEnv]] = {}
        for group, task in resolve_tasks(self.task):
            tasks = envs.setdefault(group, {})
            tasks[len(tasks)] = vector_env([lambda task=task: self.make_env(task)] * n_envs)
        return envs


@EnvConfig.register_subclass("a0_metaworld_oracle")
@dataclass
class A0MetaworldOracleEnvConfig(A0MetaworldEnvConfig):
    """``a0_metaworld`` plus ``observation.oracle_waypoints``: the scripted expert's contact point and
    post-contact path of the episode's first frame (`lerobot_a0.metaworld.labels`), for
    ``--policy.type=a0_oracle --policy.planner=mocap_gripper``: the ceiling of the waypoints."""

    num_waypoints: int = DEFAULT_NUM_WAYPOINTS

    def __post_init__(self):
        super().__post_init__()
        self.features[ENV_ORACLE_WAYPOINTS] = PolicyFeature(
            type=FeatureType.ENV, shape=(self.num_waypoints, 2)
        )
        self.features_map[ENV_ORACLE_WAYPOINTS] = ORACLE_WAYPOINTS

    def make_env(self, task: str) -> gym.Env:
        from .labels import ExpertWaypoints

        return ExpertWaypoints(super().make_env(task), self.num_waypoints)
