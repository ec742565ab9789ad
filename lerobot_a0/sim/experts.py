"""Scripted experts of the a0_tabletop tasks: ground-truth waypoints through the A0 planner.

An expert does what A0 does at test time, with the simulator's ground truth in place of the
model: it projects the task oracle's contact point and the object's path into the camera image
(T = 5 normalised waypoints, the data contract's), then hands them, with the RGB-D observation,
to the same `ActionExecutionPlanner` the policy uses. Its success rate is therefore the ceiling
of A0 + planner on this benchmark, and its rollouts are the demonstrations `lerobot-a0-record`
writes.

Waypoints from a 3-D path: the contact point, then ``T - 1`` points chosen along the object's
path by greedy corner selection (the vertex farthest from the polyline chosen so far is added
next; the path's end is always kept), so a lift, a carry and a set-down keep their corners.
A wiping tool's waypoints are two strokes over the marks on the board (`wipe_strokes`; the
oracle's zig-zag has more corners than four points hold): getting the tool there (lift, carry,
lower) is the planner's job, as it is when the waypoints come from A0.

`make_oracle_env` builds, for ``lerobot-eval``, the env of ``--env.type=a0_tabletop_oracle``
(`lerobot_a0.sim.config.A0TabletopOracleEnvConfig`: ``a0_tabletop`` + an ``oracle_waypoints``
observation holding these waypoints) that the ``a0_oracle`` policy (`lerobot_a0.modeling_oracle`)
executes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from lerobot_a0.camera import pixels_to_uv
from lerobot_a0.data.contract import (
    DEFAULT_NUM_WAYPOINTS,
    ENV_CAMERA_EXTRINSICS,
    ENV_CAMERA_INTRINSICS,
    ENV_DEPTH,
    ENV_ORACLE_WAYPOINTS,
    ENV_STATE,
)

SETTLE_STEPS = 10  # control steps the last action is held after the plan, so objects come to rest


def _segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    length = float(ab @ ab)
    t = np.zeros(len(points)) if length < 1e-12 else np.clip((points - a) @ ab / length, 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * ab), axis=1)


def select_path_points(path: np.ndarray, count: int) -> np.ndarray:
    """``count`` points of a polyline (N, 3), ending at its last point, keeping its corners.

    The polyline's start is the reference (it is the contact point, not returned). Vertices are
    added greedily by their distance to the polyline chosen so far; when the polyline has fewer
    distinct corners than ``count``, the remaining points are spread by arc length along the
    longest chosen segments; a path with no motion repeats its end (the contract's padding).
    """
    path = np.asarray(path, dtype=np.float64).reshape(-1, 3)
    if count < 1:
        raise ValueError(f"count must be >= 1, got {count}.")
    if len(path) == 1 or np.linalg.norm(np.diff(path, axis=0), axis=1).sum() < 1e-6:
        return np.repeat(path[-1:], count, axis=0)
    chosen = [0, len(path) - 1] if len(path) - 1 > count else list(range(len(path)))
    while len(chosen) - 1 < count:
        best, best_distance = None, 1e-4
        for left, right in zip(chosen[:-1], chosen[1:], strict=True):
            if right - left < 2:
                continue
            inner = np.arange(left + 1, right)
            distances = _segment_distance(path[inner], path[left], path[right])
            k = int(np.argmax(distances))
            if distances[k] > best_distance:
                best, best_distance = int(inner[k]), float(distances[k])
        if best is None:
            break
        chosen = sorted([*chosen, best])
    points = [path[i] for i in chosen]
    while len(points) - 1 < count:  # straight stretches: split the longest chosen segment
        lengths = [np.linalg.norm(b - a) for a, b in zip(points[:-1], points[1:], strict=True)]
        k = int(np.argmax(lengths))
        if lengths[k] < 1e-6:
            points.append(points[-1])
            continue
        points.insert(k + 1, (points[k] + points[k + 1]) / 2)
    return np.array(points[1:])


def on_surface_part(path: np.ndarray, surface_z: float, tolerance: float = 0.01) -> np.ndarray:
    """The stretch of ``path`` from its first to its last point within ``tolerance`` of ``surface_z``."""
    path = np.asarray(path, dtype=np.float64).reshape(-1, 3)
    near = np.nonzero(np.abs(path[:, 2] - surface_z) <= tolerance)[0]
    return path[near[0] : near[-1] + 1] if len(near) else path[-1:]


def wipe_strokes(
    marks_xy: np.ndarray,
    long_axis_xy: np.ndarray,
    reach: tuple[float, float],
    height: float,
    tool_xy: np.ndarray,
    margin: float = 0.005,
) -> np.ndarray:
    """Four tool positions (4, 3): two strokes that sweep the marks with the tool's long side.

    The strokes run across the tool's long axis, so each sweeps a swath as wide as the tool is
    long; the two rows sit ``margin`` inside the marks' extent along that axis (one row, swept
    back and forth, if a single swath covers them). ``reach`` = (along the long axis, across it):
    how far from the tool's centre a mark still counts as under it.

    A box-shaped tool looks the same turned half a turn, so the image does not show which way its
    long axis points: of the sweep's mirror images, the one that starts at the corner nearest the
    tool (at ``tool_xy``) is taken, which makes the waypoints a function of what the camera sees
    (with the axis' sign, the labels of identical-looking scenes were two opposite paths).
    """
    a = np.asarray(long_axis_xy, dtype=np.float64) / np.linalg.norm(long_axis_xy)
    b = np.array([-a[1], a[0]])
    along, across = marks_xy @ a, marks_xy @ b
    # The sweep's rectangle is centred on the marks' extent: mirroring it about that centre so the
    # tool lies on the low side of both axes makes its first corner the one nearest the tool.
    tool = np.asarray(tool_xy, dtype=np.float64)
    if tool @ a > 0.5 * (along.min() + along.max()):
        a, along = -a, -along
    if tool @ b > 0.5 * (across.min() + across.max()):
        b, across = -b, -across
    first, last = along.min() + reach[0] - margin, along.max() - reach[0] + margin
    low, high = across.min(), across.max()
    if last <= first:  # one swath covers them: sweep one row there and back
        row = 0.5 * (along.min() + along.max())
        corners = [(row, low), (row, high), (row, low), (row, high)]
    else:
        corners = [(first, low), (first, high), (last, high), (last, low)]
    return np.array([[*(u * a + v * b), height] for u, v in corners])


def post_contact_path(task: str, oracle, episode=None) -> np.ndarray:
    """The part of the oracle's object path that the waypoints describe (world, (N, 3))."""
    path = np.asarray(oracle.object_path, dtype=np.float64)
    if task == "wipe_board":
        return on_surface_part(path[1:], float(np.min(path[1:, 2])))
    return path[1:] if len(path) > 1 else path


def path_waypoints(
    contact: np.ndarray, path: np.ndarray, num_waypoints: int = DEFAULT_NUM_WAYPOINTS
) -> np.ndarray:
    """World waypoints (T, 3): the contact point and ``T - 1`` corner-preserving points of ``path``."""
    full = np.vstack(
        [np.asarray(contact, dtype=np.float64)[None], np.asarray(path, dtype=np.float64).reshape(-1, 3)]
    )
    return np.vstack([full[:1], select_path_points(full, num_waypoints - 1)])


def _wipe_path(env, oracle) -> np.ndarray:
    """Two strokes over the marks still on the board (the oracle's zig-zag has more corners than
    T - 1 points hold); wiped marks are no longer drawn, so a replan sees only these."""
    from lerobot_a0.sim.tasks import wipe_board

    rotation = env.data.xmat[env.model.body(oracle.target_body).id].reshape(3, 3)
    half = wipe_board.ERASER_HALF
    reach = (half[0] + wipe_board.MARK_RADIUS / 2, half[1] + wipe_board.MARK_RADIUS / 2)
    height = float(np.min(np.asarray(oracle.object_path)[1:, 2]))  # the oracle's on-board level
    marks, wiped = env.episode.marks_world, env.episode.wiped
    remaining = marks[~wiped] if not wiped.all() else marks
    return wipe_strokes(remaining, rotation[:2, 0], reach, height, oracle.grasp_point[:2])


def ground_truth_world_waypoints(env, num_waypoints: int = DEFAULT_NUM_WAYPOINTS) -> np.ndarray:
    """(T, 3) world waypoints of an `A0TabletopEnv`'s current state: the oracle's contact point,
    then ``T - 1`` points of the path the object (or tool) should take."""
    env = env.unwrapped
    oracle = env.task_oracle()
    path = (
        _wipe_path(env, oracle)
        if env.task == "wipe_board"
        else post_contact_path(env.task, oracle, env.episode)
    )
    return path_waypoints(oracle.contact_point, path, num_waypoints)


def ground_truth_waypoints(env, num_waypoints: int = DEFAULT_NUM_WAYPOINTS) -> np.ndarray:
    """(T, 2) the same, projected into the front camera and normalised: the data contract's waypoints."""
    env = env.unwrapped
    height, width = env.image_size
    pixels = env.project_points(ground_truth_world_waypoints(env, num_waypoints))
    return pixels_to_uv(pixels, width, height, clip=True, dtype=np.float32)


@dataclass
class Rollout:
    """One expert episode: did it succeed, and what happened."""

    seed: int
    success: bool
    steps: int
    instruction: str
    waypoints: np.ndarray  # (T, 2) ground-truth waypoints the plan was made from
    failure: str | None = None  # why no plan could be made (the episode then fails)
    frames: list[dict] = field(default_factory=list)  # per step: observation, action, tracked point
    info: dict = field(default_factory=dict)
    plan: object = None  # the ExecutionPlan that was played out


class ScriptedExpert:
    """Ground-truth waypoints of the env's current episode, executed through the planner.

    Args:
        env: an `A0TabletopEnv` (or a wrapper of one).
        planner: the `ActionExecutionPlanner` to use (default: one for the env's robot and fps).
        num_waypoints: T.
    """

    def __init__(self, env, planner=None, num_waypoints: int = DEFAULT_NUM_WAYPOINTS):
        from lerobot_a0.planner.execution import ActionExecutionPlanner

        self.env = env.unwrapped
        self.planner = planner or ActionExecutionPlanner(
            robot=self.env.robot, fps=self.env.fps, robot_source=self.env.robot_source
        )
        if self.planner.robot_name != self.env.robot:
            raise ValueError(
                f"the planner drives {self.planner.robot_name!r} but the env has {self.env.robot!r}."
            )
        if self.planner.robot.spec.source != self.env.robot_source:
            raise ValueError(
                f"the planner's {self.env.robot} model is the {self.planner.robot.spec.source} one but the "
                f"env's is the {self.env.robot_source} one; build both with the same robot_source."
            )
        self.num_waypoints = num_waypoints

    def world_waypoints(self) -> np.ndarray:
        """(T, 3) world points of the current episode's ground truth."""
        return ground_truth_world_waypoints(self.env, self.num_waypoints)

    def waypoints(self) -> np.ndarray:
        """(T, 2) normalised ground-truth waypoints of the current frame."""
        return ground_truth_waypoints(self.env, self.num_waypoints)

    def execution_plan(self, observation: dict):
        """The planner's `ExecutionPlan` for the ground-truth waypoints of the raw env observation
        (raises `PlanningError`)."""
        return self.planner.plan_episode(
            self.waypoints(),
            observation[ENV_DEPTH],
            observation[ENV_CAMERA_INTRINSICS],
            observation[ENV_CAMERA_EXTRINSICS],
            observation[ENV_STATE],
            self.env.task_description,
            interaction=self.env.task_oracle().interaction,
        )

    def rollout(
        self,
        seed: int,
        *,
        record: bool = False,
        settle_steps: int = SETTLE_STEPS,
        max_steps: int | None = None,
    ) -> Rollout:
        """Reset to ``seed``, plan once from the first observation, play the plan out.

        With ``record``, every step's observation, action and the world position of the point the
        waypoints follow are kept in ``Rollout.frames`` (for `lerobot-a0-record`).
        """
        from lerobot_a0.planner.execution import PlanningError

        observation, info = self.env.reset(seed=seed)
        instruction = self.env.task_description
        waypoints = self.waypoints()
        body, offset = self._attachment()
        try:
            plan = self.execution_plan(observation)
        except PlanningError as err:
            return Rollout(seed, False, 0, instruction, waypoints, failure=str(err), info=info)
        actions = np.concatenate([plan.actions, np.repeat(plan.actions[-1:], settle_steps, axis=0)])
        if max_steps is not None:
            actions = actions[:max_steps]
        frames, success, steps = [], False, 0
        obs_mode = self.env.obs_mode
        if not record:
            self.env.obs_mode = "state"  # the plan is made: later frames need no rendering
        try:
            for action in actions:
                if record:
                    frames.append(
                        {"observation": observation, "action": action, "point": self._point(body, offset)}
                    )
                observation, _, terminated, truncated, info = self.env.step(action)
                steps += 1
                success = bool(info["is_success"])
                if terminated or truncated:
                    break
        finally:
            self.env.obs_mode = obs_mode
        if record:  # the point's final position closes its path
            frames.append({"observation": observation, "action": None, "point": self._point(body, offset)})
        return Rollout(seed, success, steps, instruction, waypoints, frames=frames, info=info, plan=plan)

    # The point the waypoints follow is fixed in the target body's frame.
    def _attachment(self) -> tuple[int, np.ndarray]:
        oracle = self.env.task_oracle()
        model, data = self.env.model, self.env.data
        body = model.body(oracle.target_body).id
        rotation = data.xmat[body].reshape(3, 3)
        return body, rotation.T @ (np.asarray(oracle.contact_point) - data.xpos[body])

    def _point(self, body: int, offset: np.ndarray) -> np.ndarray:
        data = self.env.data
        return data.xpos[body] + data.xmat[body].reshape(3, 3) @ offset


# ------------------------------------------------------------------------------------------------
# lerobot-eval with ground-truth waypoints: the a0_tabletop env plus an ``oracle_waypoints``
# observation (-> ``observation.oracle_waypoints``), read by the ``a0_oracle`` policy
# (`lerobot_a0.modeling_oracle`), which sends them through the planner like A0 would.


class OracleWaypoints(gym.ObservationWrapper):
    """Adds ``oracle_waypoints`` (T, 2) float32: the ground-truth waypoints of the current frame."""

    def __init__(self, env: gym.Env, num_waypoints: int = DEFAULT_NUM_WAYPOINTS):
        super().__init__(env)
        self.num_waypoints = num_waypoints
        self.observation_space = spaces.Dict(
            {
                **env.observation_space.spaces,
                ENV_ORACLE_WAYPOINTS: spaces.Box(0.0, 1.0, shape=(num_waypoints, 2), dtype=np.float32),
            }
        )

    def observation(self, observation: dict) -> dict:
        return {**observation, ENV_ORACLE_WAYPOINTS: ground_truth_waypoints(self.env, self.num_waypoints)}


def make_oracle_env(num_waypoints: int = DEFAULT_NUM_WAYPOINTS, **env_kwargs) -> gym.Env:
    """The gym entry point of ``lerobot_a0/A0TabletopOracle-v0``: an `A0TabletopEnv` of
    ``env_kwargs`` wrapped in `OracleWaypoints`."""
    from lerobot_a0.sim.env import A0TabletopEnv

    return OracleWaypoints(A0TabletopEnv(**env_kwargs), num_waypoints)
