"""A0's action-execution module (paper section 4): 2-D waypoints + RGB-D -> joint actions.

1. Lift: the contact waypoint x_t becomes X_t = D(x_t) K^-1 x~_t in the camera, then the world.
2. Grasp: candidates are sampled from the depth point cloud around X_t; the one closest to X_t
   wins (G* = argmin ||G - X_t||, X_t taken at the center of the face it lies on). Pressing and
   pushing use a closed-gripper contact instead.
3. Heights: each post-contact waypoint gets a discrete height level from a `HeightChooser` and
   becomes a 3-D point on its camera ray.
4. Keyframes (pre-approach, contact, close, post-contact waypoints, release, retreat; see
   `keyframes`) make an SE(3) trajectory, sampled at the control rate and turned into joint
   targets by mink IK on the robot's MJCF.

`ActionExecutionPlanner` (registered as planner ``"action_execution"``) is the seam the A0 policy
calls; `ActionExecutionPlanner.plan_episode` is the same on numpy inputs, returning everything
it decided (`ExecutionPlan`).
"""

from __future__ import annotations

import logging
import re
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import torch

from lerobot_a0.camera import uv_to_pixels
from lerobot_a0.data.contract import CAMERA_EXTRINSICS, CAMERA_INTRINSICS, DEPTH, STATE

from .base import Planner, as_float64, batch_instructions, register_planner, stack_chunks
from .geometry import (
    DepthLookupError,
    as_extrinsics,
    as_intrinsics,
    lift_pixels,
    pixel_rays,
    point_cloud,
    raised_pixels_near,
    ray_at_height,
)
from .grasp import GraspCandidate, NoGraspFoundError, contact_face_center, rank_grasps, sample_grasps
from .heights import HeightChooser, HeightLevel, HeightQuery, make_height_chooser, resolve_heights
from .ik import ClosingDirectionError, IKSettings, PathFollowingError
from .keyframes import (
    MotionSettings,
    grasp_keyframes,
    merge_repeats,
    motion_settings_for,
    press_keyframes,
)
from .robot import PlannerRobot, load_robot
from .trajectory import Keyframe, sample_path

logger = logging.getLogger(__name__)

DEFAULT_FPS = 10  # the a0_tabletop env's default control rate

# Pressing verbs and what one presses (the tabletop wordings', `sim/wordings.py`, all map here).
_PRESS_WORDS = re.compile(
    r"\b(press|push|button|switch|poke|tap|hit|click|punch|depress|activat)\w*", re.IGNORECASE
)

# What kind of failure a `PlanningError` is: nothing to grasp at the contact point (or no grasp
# there the arm can execute), a pose the IK cannot reach or follow, or no motion at all.
FAILURE_KINDS = ("no_grasp", "ik_infeasible", "no_plan")


class PlanningError(RuntimeError):
    """The waypoints could not be turned into a feasible motion; the message says why and ``kind``
    (one of `FAILURE_KINDS`) which kind of failure it is."""

    def __init__(self, message: str, kind: str):
        if kind not in FAILURE_KINDS:
            raise ValueError(f"kind must be one of {FAILURE_KINDS}, got {kind!r}.")
        super().__init__(message)
        self.kind = kind


@dataclass
class ExecutionPlan:
    """Everything `plan_episode` decided, and the action chunk (n_steps, n joints + 1)."""

    actions: np.ndarray
    interaction: str
    contact: np.ndarray  # (3,) world X_t
    waypoints_3d: np.ndarray  # (K, 3) where the contact point is taken after contact
    levels: list[HeightLevel]
    keyframes: list[Keyframe]
    step_keyframe: np.ndarray  # (n_steps,) keyframe index of each action
    grasp: GraspCandidate | None = None
    rejected: list[str] = field(default_factory=list)  # grasp candidates the IK refused, and why

    def waypoint_steps(self) -> list[int]:
        """Index of the action that completes each waypoint keyframe (post-contact waypoints, or the
        press)."""
        return [
            int(np.nonzero(self.step_keyframe == i)[0][-1])
            for i, key in enumerate(self.keyframes)
            if key.waypoint and (self.step_keyframe == i).any()
        ]

    def keyframe_step(self, name: str) -> int:
        """Index of the last action that belongs to the keyframe ``name``."""
        indices = [i for i, key in enumerate(self.keyframes) if key.name == name]
        if not indices:
            raise KeyError(f"no keyframe named {name!r}; keyframes: {[k.name for k in self.keyframes]}")
        return int(np.nonzero(self.step_keyframe == indices[-1])[0][-1])


@dataclass(frozen=True)
class _DepthView:
    """One depth map (H, W) in meters and its calibration: what pixels are lifted against."""

    depth: np.ndarray
    intrinsics: np.ndarray  # (3, 3)
    camera_to_world: np.ndarray  # (4, 4)

    def lift(self, pixels: np.ndarray) -> np.ndarray:
        return lift_pixels(pixels, self.depth, self.intrinsics, self.camera_to_world)


@dataclass(frozen=True)
class _Episode:
    """What an episode's motion is built from, decided before its keyframes."""

    interaction: str
    contact: np.ndarray  # (3,) world X_t
    path: np.ndarray  # (K, 3) post-contact waypoints
    levels: list[HeightLevel]
    start_q: np.ndarray
    start_pose: np.ndarray  # (4, 4) TCP pose at start_q


def _depth_map(value) -> np.ndarray:
    depth = as_float64(value)
    if depth.ndim == 3 and 1 in (depth.shape[0], depth.shape[-1]):
        depth = depth.reshape(depth.shape[1:] if depth.shape[0] == 1 else depth.shape[:2])
    if depth.ndim != 2:
        raise ValueError(f"{DEPTH} must be one (H, W) depth map per batch element, got shape {depth.shape}.")
    return depth


class ActionExecutionPlanner(Planner):
    """Waypoints (B, T, 2) + depth, calibration and joint state -> joint actions (B, n_steps, n joints + 1).

    Args:
        robot: "panda", "kinova_gen3" (the simulator's arms) or the planner-only "so101" (`RobotSpec` names).
        interaction: "grasp", "press", or "auto" (press/push/button instructions press, others grasp).
        fps: control rate of the actions (the env's ``fps``).
        height_chooser: "rule" (default), a fixed level name, or a `HeightChooser`.
        on_failure: what `plan` does when no feasible motion exists: "raise" a `PlanningError`, or
            "hold" (log the reason, return a one-second chunk holding the current pose, keep the
            reason in ``last_failures`` and the `PlanningError` in ``last_errors``) so that a
            closed-loop evaluation scores the episode as failed instead of stopping.
        max_grasp_attempts: how many of the best-ranked grasps to try before giving up.
        contact_snap_radius: when nothing is graspable around the lifted contact point, the
            nearest pixels within this radius (a fraction of the image width) where a surface
            stands above it are tried instead (0: off). A contact predicted a pixel or two past an
            object's silhouette lifts to the table behind it, centimetres away at a grazing view.
        velocity_fraction: the share of each joint's velocity limit a control step may use; the
            motion slows down where the path would need more (a deployment's safety limit).
        motion: a `MotionSettings` or a dict of its fields.
        robot_source: the robot's model, as the env's ``robot_source`` ("auto", "builtin",
            "menagerie"; see `lerobot_a0.robots.menagerie`).
    """

    def __init__(
        self,
        robot: str = "panda",
        interaction: str = "auto",
        fps: float = DEFAULT_FPS,
        height_chooser: str | HeightChooser | None = "rule",
        on_failure: str = "raise",
        max_grasp_attempts: int = 8,
        contact_snap_radius: float = 0.035,
        velocity_fraction: float = 1.0,
        motion: MotionSettings | dict | None = None,
        robot_source: str = "auto",
    ):
        if interaction not in ("auto", "grasp", "press"):
            raise ValueError(f"interaction must be 'auto', 'grasp' or 'press', got {interaction!r}.")
        if on_failure not in ("raise", "hold"):
            raise ValueError(f"on_failure must be 'raise' or 'hold', got {on_failure!r}.")
        if fps <= 0:
            raise ValueError(f"fps must be positive, got {fps}.")
        if not 0.0 <= contact_snap_radius < 0.5:
            raise ValueError(
                "contact_snap_radius is a fraction of the image width in [0, 0.5), got "
                f"{contact_snap_radius}."
            )
        self.robot_name = robot
        self.interaction = interaction
        self.fps = float(fps)
        self.height_chooser = make_height_chooser(height_chooser)
        self.on_failure = on_failure
        self.max_grasp_attempts = max_grasp_attempts
        self.contact_snap_radius = float(contact_snap_radius)
        self.motion = motion_settings_for(robot, motion)
        if not 0.0 < velocity_fraction <= 1.0:
            raise ValueError(f"velocity_fraction must be in (0, 1], got {velocity_fraction}.")
        ik_settings = IKSettings(velocity_margin=velocity_fraction)
        self.robot: PlannerRobot = load_robot(robot, ik_settings, source=robot_source)
        self.last_plans: list[ExecutionPlan | None] = []
        self.last_failures: list[str | None] = []
        self.last_errors: list[PlanningError | None] = []

    def action_dim(self, num_waypoints: int) -> int:
        return self.robot.action_dim

    def reset(self) -> None:
        self.last_plans, self.last_failures, self.last_errors = [], [], []

    # ------------------------------------------------------------------ the Planner seam
    def plan(self, waypoints: torch.Tensor, observation: dict) -> torch.Tensor:
        missing = [k for k in (DEPTH, CAMERA_INTRINSICS, CAMERA_EXTRINSICS, STATE) if k not in observation]
        if missing:
            raise KeyError(
                f"the action_execution planner needs {missing} in the observation batch. With the "
                "a0_tabletop env they come from its depth, camera_intrinsics, camera_extrinsics and "
                "agent_pos observations; keep them in the policy's input (identity-normalized for state)."
            )
        batch = as_float64(waypoints)
        if batch.ndim != 3 or batch.shape[-1] != 2:
            raise ValueError(f"waypoints must have shape (B, T, 2), got {tuple(batch.shape)}.")
        instructions = batch_instructions(observation, len(batch))
        chunks = []
        self.last_plans, self.last_failures, self.last_errors = [], [], []
        for b in range(len(batch)):
            state = as_float64(observation[STATE][b])
            try:
                plan = self.plan_episode(
                    batch[b],
                    _depth_map(observation[DEPTH][b]),
                    as_float64(observation[CAMERA_INTRINSICS][b]),
                    as_float64(observation[CAMERA_EXTRINSICS][b]),
                    state,
                    instructions[b],
                )
            except PlanningError as err:
                if self.on_failure == "raise":
                    raise
                logger.warning("action_execution: batch element %d holds its pose: %s", b, err)
                self.last_plans.append(None)
                self.last_failures.append(str(err))
                self.last_errors.append(err)
                chunks.append(self.hold_actions(state))
                continue
            self.last_plans.append(plan)
            self.last_failures.append(None)
            self.last_errors.append(None)
            chunks.append(plan.actions)
        return stack_chunks(chunks, waypoints)

    def hold_actions(self, state: np.ndarray, seconds: float = 1.0) -> np.ndarray:
        """Actions that keep the arm where ``state`` says it is (gripper as it is)."""
        joints = np.asarray(state[: len(self.robot.spec.arm_joints)], dtype=np.float64)
        closed = (
            1.0 - float(np.clip(state[len(joints)] / self.robot.spec.max_opening, 0.0, 1.0))
            if len(state) > len(joints)
            else 0.0
        )
        action = np.concatenate([joints, [self.robot.gripper_command(closed)]])
        return np.repeat(action[None], max(int(round(seconds * self.fps)), 1), axis=0)

    # ------------------------------------------------------------------ one episode
    def interaction_for(self, instruction: str) -> str:
        if self.interaction != "auto":
            return self.interaction
        return "press" if _PRESS_WORDS.search(instruction or "") else "grasp"

    def plan_episode(
        self,
        waypoints_uv: np.ndarray,
        depth: np.ndarray,
        intrinsics: np.ndarray,
        extrinsics: np.ndarray,
        state: np.ndarray,
        instruction: str = "",
        interaction: str | None = None,
    ) -> ExecutionPlan:
        """Plan one episode; raises `PlanningError` with the reason if no feasible motion exists."""
        waypoints_uv = _checked_waypoints(waypoints_uv)
        view = _DepthView(
            np.asarray(depth, dtype=np.float64), as_intrinsics(intrinsics), as_extrinsics(extrinsics)
        )
        start_q = self._start_joints(state)
        height, width = view.depth.shape
        # The contract's (u, v) in [0, 1] span the image's outer edges; keep pixels on the image.
        pixels = np.clip(uv_to_pixels(waypoints_uv, width, height), 0.0, [width - 1, height - 1])
        try:
            contact = view.lift(pixels[:1])[0]
        except DepthLookupError as err:
            raise PlanningError(
                f"waypoint 0 (the contact point, uv {waypoints_uv[0].round(4).tolist()}): {err}", "no_plan"
            ) from err
        interaction = interaction or self.interaction_for(instruction)
        contact, cloud, candidates = self._contact_and_grasps(interaction, view, pixels[0], contact)
        path, levels = self._post_contact_path(interaction, instruction, view, pixels[1:], contact, cloud)
        start_pose = self.robot.kinematics.forward(start_q)
        episode = _Episode(interaction, contact, path, levels, start_q, start_pose)
        if interaction == "press":
            keyframes = press_keyframes(
                contact, path, start_pose[:3, :3], self.robot.tip_extension, self.motion
            )
            return self._execute(episode, keyframes)
        # G* = argmin ||G - X_t||, X_t taken at the center of the face it lies on (see grasp.py).
        ranked = rank_grasps(candidates, contact_face_center(cloud, contact), start_pose[:3, :3])
        if not ranked:
            raise PlanningError(
                str(
                    NoGraspFoundError(
                        f"no feasible grasp around the contact point {np.round(contact, 3).tolist()} (uv "
                        f"{waypoints_uv[0].round(4).tolist()}): nothing there fits between the open jaws "
                        "with room for the fingers. Check that the contact waypoint lies on the object to "
                        "grasp, or use interaction='press'."
                    )
                ),
                "no_grasp",
            )
        return self._execute_best_grasp(episode, ranked)

    # ------------------------------------------------------------------ its steps
    def _start_joints(self, state) -> np.ndarray:
        n_joints = len(self.robot.spec.arm_joints)
        state = np.asarray(state, dtype=np.float64)
        if state.shape[0] < n_joints:
            raise ValueError(
                f"{STATE} must hold the {n_joints} arm joint angles first, got shape {state.shape}."
            )
        return state[:n_joints]

    def _contact_and_grasps(self, interaction: str, view: _DepthView, pixel, contact):
        """(contact, its point-cloud neighborhood, grasp candidates there). A grasp with nothing to
        grasp at the contact snaps to a nearby raised pixel that offers one, if any."""
        cloud = self._neighborhood(view, pixel, contact)
        if interaction == "press":
            return contact, cloud, []
        candidates = sample_grasps(cloud, contact, view.camera_to_world[:3, 3], self.robot.gripper)
        snapped = None if candidates else self._snap_contact(view, pixel, contact)
        if snapped is not None:
            _, contact, cloud, candidates = snapped
        return contact, cloud, candidates

    def _post_contact_path(self, interaction, instruction, view: _DepthView, pixels, contact, cloud):
        """World points (K, 3) of the post-contact waypoints at ``pixels`` and their height levels,
        padded repeats merged."""
        support = float(np.percentile(cloud[:, 2], 5)) if len(cloud) else float(contact[2])
        origin, directions = (
            pixel_rays(pixels, view.intrinsics, view.camera_to_world)
            if len(pixels)
            else (view.camera_to_world[:3, 3], np.zeros((0, 3)))
        )
        surfaces = []
        for pixel, direction in zip(pixels, directions, strict=True):
            try:
                surfaces.append(view.lift(pixel[None])[0])
            except DepthLookupError:  # no depth there: assume the contact's support surface continues
                point = ray_at_height(origin, direction, support)
                surfaces.append(point if point is not None else np.array([*contact[:2], support]))
        query = HeightQuery(
            instruction=instruction or "",
            interaction=interaction,
            contact=contact,
            support_height=support,
            surface_points=np.array(surfaces).reshape(-1, 3),
        )
        levels = list(self.height_chooser.choose(query))
        path = resolve_heights(levels, origin, directions, query, clearance=self.motion.clearance)
        return merge_repeats(contact, path, levels, self.motion.min_waypoint_spacing)

    def _execute_best_grasp(self, episode: _Episode, ranked: list[GraspCandidate]) -> ExecutionPlan:
        """The plan of the best-ranked grasp the arm can execute, of the first ``max_grasp_attempts``."""
        rejected = []
        for grasp in ranked[: self.max_grasp_attempts]:
            # Parallel jaws hold the same way turned half a turn: a 5-joint wrist stopped at its roll
            # limit may reach the other (only its IK raises ClosingDirectionError).
            for variant in (grasp, replace(grasp, closing=-grasp.closing)):
                keyframes = grasp_keyframes(
                    variant, episode.contact, episode.path, episode.levels, self.motion
                )
                try:
                    return self._execute(episode, keyframes, variant, rejected)
                except PlanningError as err:
                    rejected.append(str(err))
                    if not isinstance(err.__cause__, ClosingDirectionError):
                        break
        raise PlanningError(
            f"none of the {min(len(ranked), self.max_grasp_attempts)} best grasps of {len(ranked)} "
            f"candidates can be executed by {self.robot_name}; first reason: {rejected[0]}",
            "no_grasp",
        )

    def _execute(
        self,
        episode: _Episode,
        keyframes: list[Keyframe],
        grasp: GraspCandidate | None = None,
        rejected: Sequence[str] = (),
    ) -> ExecutionPlan:
        """The `ExecutionPlan` that follows ``keyframes`` (raises `PlanningError` if the IK cannot)."""
        actions, step_keyframe, keyframes = self._follow(keyframes, episode.start_q, episode.start_pose)
        return ExecutionPlan(
            actions=actions,
            interaction=episode.interaction,
            contact=episode.contact,
            waypoints_3d=episode.path,
            levels=episode.levels,
            keyframes=keyframes,
            step_keyframe=step_keyframe,
            grasp=grasp,
            rejected=list(rejected),
        )

    def _follow(self, keyframes: list[Keyframe], start_q, start_pose):
        """Actions (n_steps, n joints + 1) along ``keyframes`` sampled at the control rate, the
        keyframe index of each, and the keyframes followed (an unreachable final retreat dropped)."""
        dt = 1.0 / self.fps
        sampled = sample_path(start_pose[:3, 3], start_pose[:3, :3], keyframes, dt)
        poses = np.tile(np.eye(4), (len(sampled.positions), 1, 1))
        poses[:, :3, :3] = sampled.rotations
        poses[:, :3, 3] = sampled.positions
        labels = [f"keyframe {keyframes[i].name!r}" for i in sampled.keyframe_index]
        try:
            joints, owner = self.robot.kinematics.follow(start_q, poses, dt, labels)
        except PathFollowingError as err:
            failed = keyframes[sampled.keyframe_index[err.pose_index]]
            if failed is keyframes[-1] and failed.name == "retreat" and len(keyframes) > 1:
                # Backing off is a courtesy: at the edge of the workspace the plan ends where it released.
                logger.info("action_execution: %s; ending the plan without the retreat", err)
                return self._follow(keyframes[:-1], start_q, start_pose)
            raise PlanningError(str(err), "ik_infeasible") from err
        gripper = np.array([self.robot.gripper_command(sampled.gripper[i]) for i in owner])
        actions = np.concatenate([joints, gripper[:, None]], axis=1).astype(np.float32)
        return actions, sampled.keyframe_index[owner], keyframes

    def _neighborhood(self, view: _DepthView, pixel, contact, radius: float = 0.10) -> np.ndarray:
        """World points of the depth map within ``radius`` of the contact point."""
        distance = np.linalg.norm(view.camera_to_world[:3, 3] - contact)
        radius_px = int(np.ceil(radius * view.intrinsics[0, 0] / max(distance, 1e-3))) + 1
        points, _ = point_cloud(
            view.depth, view.intrinsics, view.camera_to_world, center=pixel, radius_px=radius_px
        )
        return points[np.linalg.norm(points - contact, axis=1) < radius]

    def _snap_contact(self, view: _DepthView, pixel, contact, tries: int = 3):
        """(pixel, contact, cloud, grasp candidates) at the nearest raised pixel that offers a grasp,
        or None. Up to ``tries`` pixels at least 2 px apart are tried, nearest first."""
        if self.contact_snap_radius == 0.0:
            return None
        pixels, points = raised_pixels_near(
            view.depth,
            view.intrinsics,
            view.camera_to_world,
            pixel,
            radius_px=self.contact_snap_radius * view.depth.shape[1],
            above=float(contact[2]),
        )
        tried: list[np.ndarray] = []
        for candidate_pixel, point in zip(pixels, points, strict=True):
            if len(tried) == tries:
                break
            if any(np.linalg.norm(candidate_pixel - other) < 2.0 for other in tried):
                continue
            tried.append(candidate_pixel)
            cloud = self._neighborhood(view, candidate_pixel, point)
            candidates = sample_grasps(cloud, point, view.camera_to_world[:3, 3], self.robot.gripper)
            if candidates:
                logger.info(
                    "action_execution: nothing to grasp at the contact pixel %s; snapped %.1f px to %s",
                    np.round(pixel, 1).tolist(),
                    float(np.linalg.norm(candidate_pixel - pixel)),
                    candidate_pixel.tolist(),
                )
                return candidate_pixel, point, cloud, candidates
        return None


def _checked_waypoints(waypoints_uv) -> np.ndarray:
    waypoints_uv = np.asarray(waypoints_uv, dtype=np.float64)
    if waypoints_uv.ndim != 2 or waypoints_uv.shape[1] != 2 or len(waypoints_uv) < 1:
        raise ValueError(f"waypoints must have shape (T, 2) with T >= 1, got {waypoints_uv.shape}.")
    if not np.isfinite(waypoints_uv).all():
        raise PlanningError(f"waypoints contain NaN or inf: {waypoints_uv.tolist()}.", "no_plan")
    return waypoints_uv


register_planner("action_execution")(ActionExecutionPlanner)
