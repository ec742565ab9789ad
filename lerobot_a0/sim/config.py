"""LeRobot `EnvConfig` of the benchmark: ``lerobot-eval --env.type=a0_tabletop --env.task=...``."""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig
from lerobot.utils.constants import ACTION, OBS_IMAGES, OBS_STATE

from lerobot_a0.data.frames import stored_frame_size

GYM_ID = "lerobot_a0/A0Tabletop-v0"
TASK_NAMES = ("place_object", "open_drawer", "press_button", "wipe_board")
ROBOT_NAMES = ("panda", "kinova_gen3")
ROBOT_SOURCES = ("auto", "builtin", "menagerie")  # see lerobot_a0.sim.robots.menagerie
OBS_MODES = ("rgbd", "rgb", "state")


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
    features: dict[str, PolicyFeature] = field(default_factory=dict)
    features_map: dict[str, str] = field(default_factory=dict)

    def __post_init__(self):
        if self.task not in TASK_NAMES:
            raise ValueError(f"Unknown a0_tabletop task {self.task!r}; choose one of {list(TASK_NAMES)} (--env.task).")
        if self.robot not in ROBOT_NAMES:
            raise ValueError(f"Unknown robot {self.robot!r}; choose one of {list(ROBOT_NAMES)} (--env.robot).")
        if self.robot_source not in ROBOT_SOURCES:
            raise ValueError(
                f"Unknown robot_source {self.robot_source!r}; choose one of {list(ROBOT_SOURCES)} (--env.robot_source)."
            )
        if self.obs_mode not in OBS_MODES:
            raise ValueError(f"Unknown obs_mode {self.obs_mode!r}; choose one of {list(OBS_MODES)} (--env.obs_mode).")
        if self.episode_length < 1:
            raise ValueError(f"episode_length must be at least 1 step, got {self.episode_length}.")
        h, w = self.observation_height, self.observation_width
        features = {
            ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(8,)),
            "agent_pos": PolicyFeature(type=FeatureType.STATE, shape=(8,)),
            "camera_intrinsics": PolicyFeature(type=FeatureType.ENV, shape=(9,)),
            "camera_extrinsics": PolicyFeature(type=FeatureType.ENV, shape=(16,)),
        }
        if self.obs_mode in ("rgbd", "rgb"):
            features["pixels/front"] = PolicyFeature(type=FeatureType.VISUAL, shape=(*stored_frame_size(h, w, self.pixels_size), 3))
        if self.obs_mode == "rgbd":
            features["depth"] = PolicyFeature(type=FeatureType.ENV, shape=(h, w))
        self.features = {**features, **self.features}
        self.features_map = {
            ACTION: ACTION,
            "agent_pos": OBS_STATE,
            "pixels/front": f"{OBS_IMAGES}.front",
            "depth": "observation.depth",
            "camera_intrinsics": "observation.camera_intrinsics",
            "camera_extrinsics": "observation.camera_extrinsics",
            **self.features_map,
        }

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
        return kwargs
