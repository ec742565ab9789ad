"""`A0MetaworldEnv`: LeRobot's Meta-World env with what A0's planner reads.

LeRobot's `MetaworldEnv` stays the source of tasks, resets, rewards and ``is_success``; this
subclass only changes the observation. Every step it renders, from the same ``corner2`` camera and
in the same image convention as LeRobot's frames (the renderer's image turned by 180 degrees):

* ``pixels/top``: uint8 (S, S, 3) -> ``observation.images.top``
* ``depth``: float32 (S, S), metres along the optical axis -> ``observation.depth``
* ``agent_pos``: float32 (4,), the hand's xyz (m, world) and the finger opening in [0, 1]
* ``camera_intrinsics`` (9,) and ``camera_extrinsics`` (16,, camera-to-world, OpenCV axes of
  the turned image) -> ``observation.camera_intrinsics`` / ``observation.camera_extrinsics``

with one reusable offscreen renderer at S x S (default 224), shadows and reflections off: LeRobot's
own observation renders 480 x 480 with shadows, and rendering is what a Meta-World episode costs.

``park_hand``: after LeRobot's reset the hand first moves to `PARK` (high on the robot's left, out
of the way of every task's objects) and the episode's first observation is taken there, as a user
parks an arm before taking the planning picture. Meta-World's start pose hangs the gripper in front
of the coffee machine, the handle and the faucet, so their contact points are hidden in the first
frame. The parking steps are real env steps: they count against the episode's 500.
"""

from __future__ import annotations

import mujoco
import numpy as np
from gymnasium import spaces

from lerobot_a0.camera import mujoco_camera_calibration
from lerobot_a0.data.contract import (
    CAMERA_EXTRINSICS_SHAPE,
    CAMERA_INTRINSICS_SHAPE,
    ENV_CAMERA_EXTRINSICS,
    ENV_CAMERA_INTRINSICS,
    ENV_DEPTH,
    ENV_PIXELS,
    ENV_STATE,
)
from lerobot_a0.planner.mocap import SAWYER_PARK
from lerobot_a0.sim.rendering import RgbdRenderer

from .config import CAMERA, MUJOCO_CAMERA, STATE_DIM
from .state import SavedState

try:
    from lerobot.envs.metaworld import MetaworldEnv
except ImportError as err:  # metaworld is an extra
    raise ImportError(
        "The a0_metaworld env needs Meta-World: pip install -e '.[metaworld]' (lerobot[metaworld]==0.6.1 "
        "with MuJoCo < 3.17)."
    ) from err

PARK = np.array(SAWYER_PARK)  # hand position (m, world), inside the mocap box
PARK_TOLERANCE = 0.01  # metres: parking ends once the hand is this close
SETTLED = 2e-4  # metres per step: the hand counts as still
MAX_PARK_STEPS = 100  # from any start pose Meta-World uses (a straight 1 cm-per-step move is <= 60)

# The 180-degree turn of LeRobot's frames, as a change of camera axes: x and y flip, z stays.
_TURN = np.diag([-1.0, -1.0, 1.0, 1.0])


def turned_camera_to_world(camera_to_world: np.ndarray) -> np.ndarray:
    """Camera-to-world of the image turned by 180 degrees about the optical axis (pixel (x, y) ->
    (W - 1 - x, H - 1 - y)); with the principal point at the image centre K stays the same."""
    return np.asarray(camera_to_world, dtype=np.float64) @ _TURN


class A0MetaworldEnv(MetaworldEnv):
    """One Meta-World task (``task``, e.g. ``push-v3``) observed as RGB-D with its calibration."""

    def __init__(self, task: str, observation_size: int = 224, park_hand: bool = True, **kwargs):
        super().__init__(task=task, obs_type="pixels_agent_pos", camera_name=MUJOCO_CAMERA, **kwargs)
        if observation_size < 16:
            raise ValueError(f"observation_size must be at least 16 px, got {observation_size}.")
        self.observation_size = int(observation_size)
        self.park_hand = bool(park_hand)
        self.park_steps = 0  # the env steps the last reset spent parking
        self.start_state: SavedState | None = None  # the state LeRobot's reset left, before parking
        size = self.observation_size
        self.observation_space = spaces.Dict(
            {
                ENV_PIXELS: spaces.Dict({CAMERA: spaces.Box(0, 255, (size, size, 3), dtype=np.uint8)}),
                ENV_DEPTH: spaces.Box(0.0, np.inf, (size, size), dtype=np.float32),
                ENV_STATE: spaces.Box(-np.inf, np.inf, (STATE_DIM,), dtype=np.float32),
                ENV_CAMERA_INTRINSICS: spaces.Box(-np.inf, np.inf, CAMERA_INTRINSICS_SHAPE, dtype=np.float32),
                ENV_CAMERA_EXTRINSICS: spaces.Box(-np.inf, np.inf, CAMERA_EXTRINSICS_SHAPE, dtype=np.float32),
            }
        )
        self._renderer: RgbdRenderer | None = None
        self._last_rgb: np.ndarray | None = None

    # ------------------------------------------------------------------ geometry
    @property
    def sawyer(self):
        """The metaworld env inside (created on first reset)."""
        self._ensure_env()
        return self._env

    def calibration(self) -> tuple[np.ndarray, np.ndarray]:
        """(K (3, 3), camera-to-world (4, 4)) of the observation's image (LeRobot's convention)."""
        env = self.sawyer
        size = self.observation_size
        intrinsics, camera_to_world = mujoco_camera_calibration(
            env.model, env.data, MUJOCO_CAMERA, size, size
        )
        return intrinsics, turned_camera_to_world(camera_to_world)

    def render_rgbd(self) -> tuple[np.ndarray, np.ndarray]:
        """RGB (S, S, 3) uint8 and depth (S, S) float32 of the current state, as LeRobot shows it."""
        env = self.sawyer
        if self._renderer is None:
            env.model.vis.quality.offsamples = 0  # no multisampling: invisible at 224 px, ~2x faster
            self._renderer = RgbdRenderer(self.observation_size, self.observation_size)
            self._renderer.bind(env.model)
        rgb, depth = self._renderer.render(env.data, MUJOCO_CAMERA, depth=True)
        return np.ascontiguousarray(rgb[::-1, ::-1]), np.ascontiguousarray(depth[::-1, ::-1])

    def park(self) -> int:
        """Move the hand to `PARK` with the gripper open and let it settle; returns the steps it took."""
        env = self.sawyer
        hand = env.data.body("hand").xpos.copy()
        for step in range(1, MAX_PARK_STEPS + 1):
            # The mocap moves at most 1 cm a step toward PARK and stops there, so the hand converges;
            # the first picture waits for it to be still (a moving hand would start the plan off).
            offset = PARK - env.data.mocap_pos[0]
            env.step(np.r_[offset / max(0.01, float(np.abs(offset).max())), -1.0])
            moved = float(np.linalg.norm(env.data.body("hand").xpos - hand))
            hand = env.data.body("hand").xpos.copy()
            if self.hand_parked() and np.abs(offset).max() < 1e-9 and moved < SETTLED:
                return step
        return MAX_PARK_STEPS

    def hand_parked(self) -> bool:
        """Whether the hand is at `PARK` (within `PARK_TOLERANCE`)."""
        return bool(np.linalg.norm(self.sawyer.data.body("hand").xpos - PARK) < PARK_TOLERANCE)

    def reset(self, seed: int | None = None, **kwargs):
        observation, info = super().reset(seed=seed, **kwargs)
        mujoco.mj_forward(self._env.model, self._env.data)
        self.start_state = SavedState(self._env)
        self.park_steps = self.park() if self.park_hand else 0
        if self.park_steps:
            observation = self._format_raw_obs(self._env._get_obs())
        info["park_steps"] = self.park_steps
        return observation, info

    # ------------------------------------------------------------------ LeRobot's hooks
    def _format_raw_obs(self, raw_obs: np.ndarray) -> dict:
        if self._env is None:
            raise RuntimeError("A0MetaworldEnv observed before its first reset().")
        # Meta-World's reset moves bodies without a forward pass: positions, cameras and the rendered
        # scene would show the previous episode's drawer or door until the first step.
        mujoco.mj_forward(self._env.model, self._env.data)
        rgb, depth = self.render_rgbd()
        self._last_rgb = rgb
        intrinsics, camera_to_world = self.calibration()
        return {
            ENV_PIXELS: {CAMERA: rgb},
            ENV_DEPTH: depth,
            ENV_STATE: np.asarray(raw_obs[:STATE_DIM], dtype=np.float32),
            ENV_CAMERA_INTRINSICS: intrinsics.reshape(CAMERA_INTRINSICS_SHAPE).astype(np.float32),
            ENV_CAMERA_EXTRINSICS: camera_to_world.reshape(CAMERA_EXTRINSICS_SHAPE).astype(np.float32),
        }

    def render(self) -> np.ndarray:
        """The last observed frame (what ``lerobot-eval`` writes into its videos)."""
        if self._last_rgb is None:
            self._ensure_env()
            self._last_rgb = self.render_rgbd()[0]
        return self._last_rgb

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        super().close()
