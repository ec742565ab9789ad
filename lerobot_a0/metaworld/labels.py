"""Waypoint labels of a Meta-World scene from its scripted expert, without keeping a single action.

From the current state the task's expert (``metaworld.policies``, as LeRobot maps them) is rolled
out on the physics alone (no rendering); the state is then put back. The contact point is the
gripper's TCP at the first step a finger or the hand touches something that is neither the robot
nor the table (MuJoCo's contact list: an object's first motion is a poorer cue, as doors and
drawers settle by themselves after a reset); the post-contact path is the TCP's path from there to
the expert's success (or its last step). A task where nothing is touched (reach) contacts its end
point and stays there. The T
world points (`lerobot_a0.sim.experts.path_waypoints`: the contact, then T - 1 corner-keeping
points of the path) are projected into the observation's image: the data contract's waypoints.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from lerobot_a0.camera import pixels_to_uv, project
from lerobot_a0.data.contract import DEFAULT_NUM_WAYPOINTS, ENV_ORACLE_WAYPOINTS
from lerobot_a0.sim.experts import path_waypoints

from .state import SavedState, put_robot_back

MAX_EXPERT_STEPS = 300  # the experts succeed in 82 steps on average (FACTS), 300 leaves room
STEPS_AFTER_SUCCESS = 5  # the object settles a little after the success check first passes


@dataclass
class ExpertTrack:
    """What the expert's rollout from one state did: the TCP and object positions per step."""

    tcp: np.ndarray  # (N + 1, 3), the first row before any step
    touching: np.ndarray  # (N + 1,) bool: the gripper touches something besides the robot and table
    success: bool
    steps_to_success: int | None

    def contact_index(self) -> int | None:
        """The first step at which the gripper touches the scene."""
        return int(np.argmax(self.touching)) if self.touching.any() else None

    def world_waypoints(self, num_waypoints: int = DEFAULT_NUM_WAYPOINTS) -> np.ndarray:
        """(T, 3): the TCP at contact, then T - 1 points of its path to the end of the rollout."""
        contact = self.contact_index()
        if contact is None:  # nothing moved: the task is where the TCP ends
            return np.repeat(self.tcp[-1:], num_waypoints, axis=0)
        return path_waypoints(self.tcp[contact], self.tcp[contact + 1 :], num_waypoints)


def _subtree(model, root: int) -> set[int]:
    bodies = {root}
    for body in range(model.nbody):  # MuJoCo numbers a body after its parent
        if model.body_parentid[body] in bodies and body != 0:
            bodies.add(body)
    return bodies


class _GripperContacts:
    """Whether a geom of the gripper (the wrist's ``right_hand`` body: the hand, its fingers, the
    flange that pushes doors shut) touches a geom outside the robot and the table."""

    def __init__(self, model):
        hand = model.body("hand").id
        gripper = _subtree(model, int(model.body_parentid[hand]))
        robot = _subtree(model, int(model.body_rootid[hand]))
        ignored = robot | {0} | {b for b in range(model.nbody) if "table" in model.body(b).name.lower()}
        self.gripper_geom = np.isin(model.geom_bodyid, list(gripper))
        self.scene_geom = ~np.isin(model.geom_bodyid, list(ignored))

    def touching(self, data) -> bool:
        geom1, geom2 = data.contact.geom1[: data.ncon], data.contact.geom2[: data.ncon]
        return bool(
            (self.gripper_geom[geom1] & self.scene_geom[geom2]).any()
            or (self.gripper_geom[geom2] & self.scene_geom[geom1]).any()
        )


def expert_track(env, max_steps: int = MAX_EXPERT_STEPS, from_start: bool = True) -> ExpertTrack:
    """Roll the task's expert out and put the current state back; nothing is rendered.

    ``from_start``: from the episode's start (``env.start_state``: LeRobot's reset, before the hand
    was parked, the pose the experts were written for); the camera does not move, so the track
    projects into any frame taken before the objects were touched. Otherwise from the objects as they
    are now, with the robot put back at its start pose (from the park pose some experts fail)."""
    sawyer = env.sawyer
    saved = SavedState(sawyer)
    if env.start_state is not None:
        if from_start:
            env.start_state.restore(sawyer)
        else:
            put_robot_back(sawyer, env.start_state)
    mujoco.mj_forward(sawyer.model, sawyer.data)  # a reset leaves body positions stale until then
    observation = sawyer._get_obs()
    contacts = _GripperContacts(sawyer.model)
    tcp, touching = [np.array(sawyer.tcp_center)], [contacts.touching(sawyer.data)]
    success_step = None
    try:
        for step in range(1, min(max_steps, sawyer.max_path_length - sawyer.curr_path_length) + 1):
            action = np.clip(env.expert_policy.get_action(observation), -1.0, 1.0)
            observation, _, _, truncated, info = sawyer.step(action)
            tcp.append(np.array(sawyer.tcp_center))
            touching.append(contacts.touching(sawyer.data))
            if success_step is None and info.get("success"):
                success_step = step
            if truncated or (success_step is not None and step >= success_step + STEPS_AFTER_SUCCESS):
                break
    finally:
        saved.restore(sawyer)
    return ExpertTrack(np.array(tcp), np.array(touching), success_step is not None, success_step)


def expert_waypoints(
    env, num_waypoints: int = DEFAULT_NUM_WAYPOINTS, from_start: bool = True
) -> tuple[np.ndarray, ExpertTrack]:
    """(T, 2) float32 normalised waypoints of ``env``'s current frame and the track they came from
    (``from_start``: see `expert_track`)."""
    track = expert_track(env, from_start=from_start)
    intrinsics, camera_to_world = env.calibration()
    pixels, _ = project(track.world_waypoints(num_waypoints), intrinsics, camera_to_world)
    size = env.observation_size
    return pixels_to_uv(pixels, size, size, clip=True, dtype=np.float32), track


class ExpertWaypoints(gym.Wrapper):
    """Adds ``oracle_waypoints`` (T, 2): the expert's waypoints of the episode's first frame, and again
    of the frame at which the hand comes back to the park pose (where a replanning planner looks
    again), from the state there: the waypoints A0 predicts from those frames."""

    def __init__(self, env: gym.Env, num_waypoints: int = DEFAULT_NUM_WAYPOINTS):
        super().__init__(env)
        self.num_waypoints = num_waypoints
        self.observation_space = spaces.Dict(
            {
                **env.observation_space.spaces,
                ENV_ORACLE_WAYPOINTS: spaces.Box(0.0, 1.0, shape=(num_waypoints, 2), dtype=np.float32),
            }
        )
        self._waypoints: np.ndarray | None = None
        self._parked = False
        self.last_track: ExpertTrack | None = None

    def reset(self, **kwargs):
        observation, info = self.env.reset(**kwargs)
        self._waypoints, self.last_track = expert_waypoints(self.env.unwrapped, self.num_waypoints)
        self._parked = self.env.unwrapped.hand_parked()
        info["expert_success"] = self.last_track.success
        return {**observation, ENV_ORACLE_WAYPOINTS: self._waypoints}, info

    def step(self, action):
        observation, reward, terminated, truncated, info = self.env.step(action)
        parked = self.env.unwrapped.hand_parked()
        if parked and not self._parked and not (terminated or truncated):  # back to look again
            self._waypoints, self.last_track = expert_waypoints(
                self.env.unwrapped, self.num_waypoints, from_start=False
            )
        self._parked = parked
        return {**observation, ENV_ORACLE_WAYPOINTS: self._waypoints}, reward, terminated, truncated, info
