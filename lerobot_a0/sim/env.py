"""`A0TabletopEnv`: the gymnasium environment of the a0_tabletop benchmark.

Observation (a dict, LeRobot's raw conventions; ``obs_mode`` picks which keys):

* ``pixels``: ``{"front": uint8 (H, W, 3)}`` -> ``observation.images.front``  ("rgbd", "rgb")
* ``depth``: float32 (H, W), metres along the optical axis -> ``observation.depth``  ("rgbd")
* ``agent_pos``: float32 (n + 1,), n joint angles (rad; 7, or 6 for the UR5e) + gripper opening (m)
  -> ``observation.state``
* ``camera_intrinsics``: float32 (9,), K row-major -> ``observation.camera_intrinsics``
* ``camera_extrinsics``: float32 (16,), camera-to-world 4x4 row-major, OpenCV axes (x right,
  y down, z forward) -> ``observation.camera_extrinsics``

Action: float32 (n + 1,) = absolute joint position targets (rad, clipped to the joint limits) and a
gripper command in [0, 1] (0 open, 1 closed; mapped onto the gripper actuator's ctrl range). Each
env step lasts 1/fps s; the arm targets are interpolated linearly from the previous targets over
the physics substeps (2 ms each), so a planner's joint path at the control rate is followed
smoothly.

``robot_source`` ("auto", "builtin", "menagerie") picks the robot's model, see `robots.menagerie`.
``pixels_size`` shrinks the RGB observation to fit that model input size, exactly as datasets
recorded with ``--frame-size`` store it (depth, calibration and ``render()`` stay full-size): for
policies such as LeRobot's diffusion and ACT that need the training frames' own size.

World frame = robot base frame (the robot stands at the origin; the table top is z = 0).
``info["is_success"]`` is the task's success detector; reward is 1.0 on success steps, else 0.
"""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from lerobot_a0.camera import intrinsics_from_fovy, mujoco_camera_to_world, project
from lerobot_a0.data.contract import (
    CAMERA_EXTRINSICS_SHAPE,
    CAMERA_INTRINSICS_SHAPE,
    ENV_CAMERA_EXTRINSICS,
    ENV_CAMERA_INTRINSICS,
    ENV_DEPTH,
    ENV_PIXELS,
    ENV_STATE,
)
from lerobot_a0.data.frames import shrink_frame, stored_frame_size
from lerobot_a0.robots import available_robots, get_robot_spec

from .config import CAMERA
from .rendering import RgbdRenderer
from .scene import DEFAULT_CAMERA, PHYSICS_TIMESTEP, CameraPlacement, scene_spec
from .tasks import TabletopTask, TaskOracle, available_tasks, make_task
from .wordings import WORDING_SPLITS

OBS_MODES = ("rgbd", "rgb", "state")
SETTLE_TIME = 0.1  # s of physics after building a scene, so everything rests before the first frame


class A0TabletopEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        task: str = "place_object",
        robot: str = "panda",
        fps: int = 10,
        observation_height: int = 224,
        observation_width: int = 224,
        obs_mode: str = "rgbd",
        render_mode: str | None = "rgb_array",
        terminate_on_success: bool = True,
        camera: CameraPlacement = DEFAULT_CAMERA,
        robot_source: str = "auto",
        pixels_size: int | None = None,
        wordings: str = "train",
    ):
        if task not in available_tasks():
            raise ValueError(f"Unknown a0_tabletop task {task!r}; choose one of {available_tasks()}.")
        if robot not in available_robots():
            raise ValueError(f"Unknown robot {robot!r}; choose one of {available_robots()}.")
        if obs_mode not in OBS_MODES:
            raise ValueError(f"Unknown obs_mode {obs_mode!r}; choose one of {list(OBS_MODES)}.")
        if wordings not in WORDING_SPLITS:
            raise ValueError(f"Unknown wordings {wordings!r}; choose one of {list(WORDING_SPLITS)}.")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(
                f"Unsupported render_mode {render_mode!r}; only 'rgb_array' (or None) is available."
            )
        if observation_height < 16 or observation_width < 16:
            raise ValueError(
                f"Image size {observation_height}x{observation_width} is too small; use at least 16x16 "
                "pixels."
            )
        self.task = task
        self.robot = robot
        self.pixels_size = pixels_size
        self.wordings = wordings  # which split of `sim.wordings` instructions come from
        self.robot_spec = get_robot_spec(robot, robot_source)  # "auto" is resolved once, here
        self.robot_source = self.robot_spec.source
        self.fps = int(fps)
        self.image_size = (int(observation_height), int(observation_width))
        self.obs_mode = obs_mode
        self.render_mode = render_mode
        self.terminate_on_success = terminate_on_success
        self.camera = camera
        self.metadata = {**self.metadata, "render_fps": self.fps}

        substeps = 1.0 / (self.fps * PHYSICS_TIMESTEP) if self.fps > 0 else 0.5
        if abs(substeps - round(substeps)) > 1e-6:
            raise ValueError(
                f"fps={fps} does not divide the physics rate ({1 / PHYSICS_TIMESTEP:.0f} Hz); use e.g. 5, "
                "10, 20, 25 or 50."
            )
        self.substeps = int(round(substeps))

        self.action_space = spaces.Box(
            low=np.append(self.robot_spec.joint_limits[:, 0], 0.0).astype(np.float32),
            high=np.append(self.robot_spec.joint_limits[:, 1], 1.0).astype(np.float32),
            dtype=np.float32,
        )
        self.observation_space = self._observation_space()
        self._renderer: RgbdRenderer | None = None
        self._frame: np.ndarray | None = None
        self.model: mujoco.MjModel | None = None
        self.data: mujoco.MjData | None = None
        self.episode: TabletopTask | None = None

    # ----------------------------------------------------------------------------------- spaces
    def _observation_space(self) -> spaces.Dict:
        height, width = self.image_size
        low, high = self.robot_spec.joint_limits[:, 0], self.robot_spec.joint_limits[:, 1]
        entries: dict[str, spaces.Space] = {
            ENV_STATE: spaces.Box(
                low=np.append(low, 0.0).astype(np.float32),
                high=np.append(high, self.robot_spec.max_opening).astype(np.float32),
                dtype=np.float32,
            ),
            ENV_CAMERA_INTRINSICS: spaces.Box(-np.inf, np.inf, CAMERA_INTRINSICS_SHAPE, dtype=np.float32),
            ENV_CAMERA_EXTRINSICS: spaces.Box(-np.inf, np.inf, CAMERA_EXTRINSICS_SHAPE, dtype=np.float32),
        }
        if self.obs_mode in ("rgbd", "rgb"):
            pixels_hw = stored_frame_size(height, width, self.pixels_size)
            entries[ENV_PIXELS] = spaces.Dict(
                {CAMERA: spaces.Box(0, 255, shape=(*pixels_hw, 3), dtype=np.uint8)}
            )
        if self.obs_mode == "rgbd":
            entries[ENV_DEPTH] = spaces.Box(0.0, np.inf, shape=(height, width), dtype=np.float32)
        return spaces.Dict(entries)

    # ------------------------------------------------------------------------------ gym API
    @property
    def task_description(self) -> str:
        """The episode's language instruction (LeRobot passes it to the policy as ``task``)."""
        return self.episode.instruction if self.episode is not None else ""

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.episode = make_task(self.task, self.np_random, self.robot_spec)
        if self.wordings != "train":
            self.episode.reword(self.wordings)
        spec = scene_spec(self.robot, self.image_size, self.camera, source=self.robot_source)
        self.episode.build(spec)
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self._bind_robot()
        self._reset_robot()
        mujoco.mj_forward(self.model, self.data)
        self.episode.bind(self.model, self.data)
        for _ in range(int(round(SETTLE_TIME / self.model.opt.timestep))):
            mujoco.mj_step(self.model, self.data)
            self.episode.after_substep(self.model, self.data)
        if self._renderer is not None:
            self._renderer.bind(self.model)
        return self._observation(), self._info()

    def step(self, action):
        if self.data is None:
            raise RuntimeError("Call reset() before step().")
        action = np.asarray(action, dtype=np.float64).reshape(-1)
        if action.shape != self.action_space.shape:
            raise ValueError(
                f"Expected an action of shape {self.action_space.shape} ({len(self.robot_spec.home)} joint "
                f"targets + 1 gripper command for the {self.robot}), got {action.shape}."
            )
        if not np.all(np.isfinite(action)):
            raise ValueError(f"The action contains non-finite values: {action.tolist()}.")
        action = np.clip(action, self.action_space.low, self.action_space.high)
        start = self.data.ctrl[self._arm_actuators].copy()
        self.data.ctrl[self._gripper_actuator] = self.robot_spec.gripper_ctrl(action[-1])
        for k in range(1, self.substeps + 1):
            self.data.ctrl[self._arm_actuators] = start + (action[:-1] - start) * (k / self.substeps)
            mujoco.mj_step(self.model, self.data)
            self.episode.after_substep(self.model, self.data)
        info = self._info()
        success = info["is_success"]
        terminated = bool(success and self.terminate_on_success)
        return self._observation(), float(success), terminated, False, info

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            return None
        if self._frame is None:
            self._frame, _ = self._ensure_renderer().render(self.data, CAMERA, depth=False)
        return self._frame

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # ------------------------------------------------------------------------- for experts
    def task_oracle(self) -> TaskOracle:
        """Ground truth of the current episode (contact point, object path, ...), see `TaskOracle`."""
        if self.episode is None:
            raise RuntimeError("Call reset() before task_oracle().")
        return self.episode.oracle(self.model, self.data)

    @property
    def camera_intrinsics(self) -> np.ndarray:
        height, width = self.image_size
        return intrinsics_from_fovy(float(self.model.cam_fovy[self._camera_id]), height, width)

    @property
    def camera_extrinsics(self) -> np.ndarray:
        """Camera-to-world 4x4, OpenCV axes."""
        return mujoco_camera_to_world(
            self.data.cam_xpos[self._camera_id], self.data.cam_xmat[self._camera_id]
        )

    def project_points(self, world_points: np.ndarray) -> np.ndarray:
        """World points (N, 3) -> pixel coordinates (N, 2) as (u, v) = (column, row) of the front
        image; divide by (W, H) for the data contract's normalised waypoints."""
        pixels, _ = project(world_points, self.camera_intrinsics, self.camera_extrinsics)
        return pixels

    def joint_positions(self) -> np.ndarray:
        return self.data.qpos[self._arm_qpos].copy()

    def gripper_opening(self) -> float:
        return self.robot_spec.gripper_opening(self.data.qpos[self._finger_qpos])

    def observe(self) -> dict:
        """The observation of the current state, as the next `step` would return it (for experts that
        play part of an episode without rendering it)."""
        if self.data is None:
            raise RuntimeError("Call reset() before observe().")
        return self._observation()

    def evaluate(self) -> dict:
        """Recompute derived quantities (contacts, latches) after the state was edited by hand and
        return the ``info`` a step would report."""
        mujoco.mj_forward(self.model, self.data)
        self.episode.after_substep(self.model, self.data)
        return self._info()

    # ----------------------------------------------------------------------------- internals
    def _bind_robot(self) -> None:
        model, spec = self.model, self.robot_spec
        self._arm_qpos = np.array([model.joint(j).qposadr[0] for j in spec.arm_joints])
        self._arm_actuators = np.array([model.actuator(a).id for a in spec.arm_actuators])
        self._gripper_actuator = model.actuator(spec.gripper_actuator).id
        self._finger_qpos = np.array([model.joint(j).qposadr[0] for j in spec.gripper_joints])
        self._camera_id = model.camera(CAMERA).id

    def _reset_robot(self) -> None:
        self.data.qpos[self._arm_qpos] = self.robot_spec.home
        self.data.qpos[self._finger_qpos] = self.robot_spec.finger_open_position
        self.data.ctrl[self._arm_actuators] = self.robot_spec.home
        self.data.ctrl[self._gripper_actuator] = self.robot_spec.gripper_open

    def _ensure_renderer(self) -> RgbdRenderer:
        if self._renderer is None:
            self._renderer = RgbdRenderer(*self.image_size)
            self._renderer.bind(self.model)
        return self._renderer

    def _observation(self) -> dict:
        self._frame = None
        observation = {
            ENV_STATE: np.append(self.joint_positions(), self.gripper_opening()).astype(np.float32),
            ENV_CAMERA_INTRINSICS: self.camera_intrinsics.reshape(CAMERA_INTRINSICS_SHAPE).astype(np.float32),
            ENV_CAMERA_EXTRINSICS: self.camera_extrinsics.reshape(CAMERA_EXTRINSICS_SHAPE).astype(np.float32),
        }
        if self.obs_mode in ("rgbd", "rgb"):
            rgb, depth = self._ensure_renderer().render(self.data, CAMERA, depth=self.obs_mode == "rgbd")
            self._frame = rgb
            observation[ENV_PIXELS] = {CAMERA: shrink_frame(rgb, self.pixels_size)}
            if depth is not None:
                observation[ENV_DEPTH] = depth
        return observation

    def _info(self) -> dict:
        return {
            "is_success": bool(self.episode.is_success(self.model, self.data)),
            **self.episode.metrics(self.model, self.data),
        }
