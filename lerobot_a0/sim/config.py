"""LeRobot `EnvConfig`s of the benchmark: ``lerobot-eval --env.type=a0_tabletop --env.task=...``, and
``a0_tabletop_oracle``, the same env with the scripted expert's ground-truth waypoints as an extra
observation. Light to import (no MuJoCo, no experts): `lerobot_a0.sim` registers both at import."""

from __future__ import annotations

from dataclasses import dataclass, field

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
from lerobot_a0.data.frames import stored_frame_size
from lerobot_a0.robots import ROBOT_NAMES, ROBOT_SOURCES, get_robot_spec
from lerobot_a0.sim.wordings import WORDING_SPLITS

GYM_ID = "lerobot_a0/A0Tabletop-v0"
ORACLE_GYM_ID = "lerobot_a0/A0TabletopOracle-v0"
TASK_NAMES = ("place_object", "open_drawer", "press_button", "wipe_board")
OBS_MODES = ("rgbd", "rgb", "state")
CAMERA = "front"  # the scene's one camera: the name every other module reads


@EnvConfig.register_subclass("a0_tabletop")
@dataclass
class A0TabletopEnvConfig(EnvConfig):
    """One task of the a0_tabletop benchmark with one robot.

    ``features`` use the raw observation keys (``pixels/front``, ``depth``, ``agent_pos``,
    ``camera_intrinsics``, ``camera_extrinsics``); ``features_map`` says where LeRobot's
    ``preprocess_observation`` puts them (``observation.images.front``, ``observation.depth``,
    ``observation.state``, ...).

    ``pixels_size``: shrink the RGB observation to fit this model input size (as ``lerobot-a0-record
    --frame-size`` stores it); depth stays full-size. For policies trained on such frames that need
    their training size (LeRobot's diffusion, ACT); A0 letterboxes any size itself.

    ``robot_source``: ``auto`` (default; the local mujoco_menagerie model when ``MENAGERIE_ROOT``
    holds it, else the built-in one), ``builtin`` or ``menagerie`` (an error without the file).

    ``wordings``: ``train`` (default) or ``heldout``, the instructions no training scene is worded
    with (`lerobot_a0.sim.wordings`); the scenes are the same either way.
    """

    task: str | None = "place_object"
    robot: str = "panda"
    robot_source: str = "auto"
    fps: int = 10
    episode_length: int = 300
    observation_height: int = 224
    observation_width: int = 224
    obs_mode: str = "rgbd"
    render_mode: str = "rgb_array"
    terminate_on_success: bool = True
    pixels_size: int | None = None
    wordings: str = "train"
    features: dict[str, PolicyFeature] = field(default_factory=dict)
    features_map: dict[str, str] = field(default_factory=dict)

    def __post_init__(self):
        if self.task not in TASK_NAMES:
            raise ValueError(
                f"Unknown a0_tabletop task {self.task!r}; choose one of {list(TASK_NAMES)} (--env.task)."
            )
        if self.robot not in ROBOT_NAMES:
            raise ValueError(
                f"Unknown robot {self.robot!r}; choose one of {list(ROBOT_NAMES)} (--env.robot)."
            )
        if self.robot_source not in ROBOT_SOURCES:
            raise ValueError(
                f"Unknown robot_source {self.robot_source!r}; choose one of {list(ROBOT_SOURCES)} "
                "(--env.robot_source)."
            )
        if self.wordings not in WORDING_SPLITS:
            raise ValueError(
                f"Unknown wordings {self.wordings!r}; choose one of {list(WORDING_SPLITS)} (--env.wordings)."
            )
        if self.obs_mode not in OBS_MODES:
            raise ValueError(
                f"Unknown obs_mode {self.obs_mode!r}; choose one of {list(OBS_MODES)} (--env.obs_mode)."
            )
        if self.episode_length < 1:
            raise ValueError(f"episode_length must be at least 1 step, got {self.episode_length}.")
        h, w = self.observation_height, self.observation_width
        joints_and_gripper = (len(get_robot_spec(self.robot, "builtin").arm_joints) + 1,)
        features = {
            ACTION: PolicyFeature(type=FeatureType.ACTION, shape=joints_and_gripper),
            ENV_STATE: PolicyFeature(type=FeatureType.STATE, shape=joints_and_gripper),
            ENV_CAMERA_INTRINSICS: PolicyFeature(type=FeatureType.ENV, shape=CAMERA_INTRINSICS_SHAPE),
            ENV_CAMERA_EXTRINSICS: PolicyFeature(type=FeatureType.ENV, shape=CAMERA_EXTRINSICS_SHAPE),
        }
        if self.obs_mode in ("rgbd", "rgb"):
            pixels_hw = stored_frame_size(h, w, self.pixels_size)
            features[env_pixels_key(CAMERA)] = PolicyFeature(type=FeatureType.VISUAL, shape=(*pixels_hw, 3))
        if self.obs_mode == "rgbd":
            features[ENV_DEPTH] = PolicyFeature(type=FeatureType.ENV, shape=(h, w))
        self.features = {**features, **self.features}
        self.features_map = {**env_features_map([CAMERA]), **self.features_map}

    @property
    def package_name(self) -> str:
        return "lerobot_a0.sim"

    @property
    def gym_id(self) -> str:
        return GYM_ID

    @property
    def gym_kwargs(self) -> dict:
        kwargs = {
            "task": self.task,
            "robot": self.robot,
            "fps": self.fps,
            "observation_height": self.observation_height,
            "observation_width": self.observation_width,
            "obs_mode": self.obs_mode,
            "render_mode": self.render_mode,
            "terminate_on_success": self.terminate_on_success,
            "max_episode_steps": self.episode_length,
        }
        if self.robot_source != "auto":  # the env's own default
            kwargs["robot_source"] = self.robot_source
        if self.pixels_size is not None:
            kwargs["pixels_size"] = self.pixels_size
        if self.wordings != "train":
            kwargs["wordings"] = self.wordings
        return kwargs


@EnvConfig.register_subclass("a0_tabletop_oracle")
@dataclass
class A0TabletopOracleEnvConfig(A0TabletopEnvConfig):
    """``a0_tabletop`` with the scripted expert's ground-truth waypoints as an extra observation
    (``observation.oracle_waypoints``): ``lerobot-eval --env.type=a0_tabletop_oracle
    --policy.type=a0_oracle`` measures the planner's success with perfect waypoints. Its gym id's
    entry point is `lerobot_a0.sim.experts.make_oracle_env`, imported only when the env is made."""

    num_waypoints: int = DEFAULT_NUM_WAYPOINTS

    def __post_init__(self):
        super().__post_init__()
        waypoints_shape = (self.num_waypoints, 2)
        self.features[ENV_ORACLE_WAYPOINTS] = PolicyFeature(type=FeatureType.ENV, shape=waypoints_shape)
        self.features_map[ENV_ORACLE_WAYPOINTS] = ORACLE_WAYPOINTS

    @property
    def gym_id(self) -> str:
        return ORACLE_GYM_ID

    @property
    def gym_kwargs(self) -> dict:
        return {**super().gym_kwargs, "num_waypoints": self.num_waypoints}
