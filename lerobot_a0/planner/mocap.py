"""Action execution for a position-controlled gripper with a fixed top-down hand (Meta-World's Sawyer).

The same first steps as `execution` (lift the contact with depth, give each post-contact waypoint
a height on its camera ray), then no IK: the hand is a mocap body that each action moves by
``action_scale`` (1 cm) per unit on each axis. The planner integrates its own actions, so it knows
where the mocap is without observing it, and drives the mocap along straight segments between
keyframes at ``max_step`` per step, holding ``settle_steps`` at each keyframe for the welded hand
to catch up. The mocap never overshoots, so the hand converges instead of oscillating (a
proportional law on the observed hand position does: it lags the mocap).

Keyframes (hand positions, world): above the contact, at the contact, the grip (``grasp``: the
fingers close there; ``push``: they stay closed from the start), the post-contact waypoints. Then,
with ``replan`` (the default), the fingers open, the hand rises and goes back to ``park``, and the
chunk ends: a policy that finds its queue empty looks at the scene again from the pose its first
picture was taken at, and tries again if the episode is not over. Without it the hand holds until
the chunk is ``episode_steps`` long. Targets outside ``workspace`` are clipped to it, as the env
clips its mocap.
"""

from __future__ import annotations

import logging
import re
from dataclasses import dataclass, field

import numpy as np
import torch

from lerobot_a0 import camera
from lerobot_a0.camera import uv_to_pixels
from lerobot_a0.data.contract import CAMERA_EXTRINSICS, CAMERA_INTRINSICS, DEPTH, STATE

from .base import Planner, as_float64, batch_instructions, register_planner, stack_chunks
from .geometry import (
    DepthLookupError,
    as_extrinsics,
    as_intrinsics,
    depth_at,
    lift_pixels,
    nearer_surface_depth,
    pixel_rays,
    point_cloud,
    project,
    ray_at_height,
)
from .heights import HeightLevel, HeightQuery, make_height_chooser, resolve_heights

logger = logging.getLogger(__name__)

OPEN, CLOSED = -1.0, 1.0  # Meta-World's gripper action: -1 opens, +1 closes
_GRASP_WORDS = re.compile(r"\b(pick|grasp|place|dunk|insert|hammer|unplug|lift|carry)\w*", re.IGNORECASE)
# A small loose object is held even where the instruction pushes it: closed fingers slide off a
# puck or a mug, two fingers around it carry it where the path says.
_HELD_OBJECTS = re.compile(r"\b(puck|mug|cup|ball|soccer|block|cube|nut|peg|stick|bottle)s?\b", re.IGNORECASE)
# A push "from the top", "down" or "up" moves the contact vertically: each post-contact waypoint is
# the point of its camera ray above or below the contact, not a point at the contact's height.
_VERTICAL_WORDS = re.compile(r"\b(top|down|up)\b", re.IGNORECASE)
INTERACTIONS = ("auto", "grasp", "push")
ON_FAILURE = ("raise", "hold")
CARRY_PATHS = ("rule", "axis")
# Where a Sawyer hand waits for the camera: high on the robot's left, clear of every Meta-World task's
# objects (the a0_metaworld env parks it there before its first observation).
SAWYER_PARK = (-0.45, 0.45, 0.30)


@dataclass(frozen=True)
class MocapMotion:
    """How the contact is lifted and the hand moves; distances in metres, durations in control steps."""

    # The contact is the TCP, a point in the air between the fingertips: its own pixel may see past the
    # object it touches. A surface within ``contact_window`` (a fraction of the image width: 4 px at
    # 224) and over ``contact_jump`` nearer gives the contact's depth instead, plus ``contact_behind``
    # (the TCP sits inside the gripper, behind the face it touches). 0 turns the window off.
    contact_window: float = 0.018
    contact_jump: float = 0.03
    contact_behind: float = 0.02
    # How a grasped object's path gets its heights. "rule": the height chooser's. "axis": each move
    # from one waypoint to the next is vertical where the next ray passes within
    # ``vertical_tolerance`` of the vertical line through the last point, horizontal otherwise (lift,
    # carry, set down). A push's path keeps the rule: it moves at the contact's level.
    carry_path: str = "axis"
    vertical_tolerance: float = 0.01

    approach_height: float = 0.08  # above the contact before descending onto it
    # A grasp's TCP sits inside the object, behind the face its pixel sees: ``grasp_behind`` deeper on
    # the camera ray (about an object's radius), and ``grasp_depth`` lower.
    grasp_behind: float = 0.025
    grasp_depth: float = 0.0
    clearance: float = 0.08  # of carried waypoints above their target (`resolve_heights`)
    # A push aims this far past its last waypoint: the welded hand stops short of its mocap under load.
    push_through: float = 0.06
    # ... along the path's direction over its last ``push_baseline`` at least: a shorter last move is
    # mostly the waypoints' noise (`_pushed_through`).
    push_baseline: float = 0.02
    # A push's fingers meet the contact from behind: the TCP stands this far back along the push.
    standoff: float = 0.02
    max_step: float = 0.008  # mocap motion per step (Meta-World allows 0.01)
    settle_steps: int = 4
    grip_steps: int = 15
    action_scale: float = 0.01  # metres of mocap motion per unit of action (Meta-World's 1/100)
    episode_steps: int = 500  # Meta-World's max_path_length (the hold without ``replan``)
    replan: bool = True  # end each attempt back at ``park``, so the policy looks again
    park: tuple[float, float, float] = SAWYER_PARK
    tcp_below_hand: float = 0.045  # Sawyer: the fingertips' centre below the hand body (measured)
    workspace_low: tuple[float, float, float] = (-0.5, 0.40, 0.05)  # SawyerXYZEnv's mocap box
    workspace_high: tuple[float, float, float] = (0.5, 1.0, 0.5)


@dataclass
class MocapPlan:
    """What `plan_episode` decided, and the actions (n_steps, 4)."""

    actions: np.ndarray
    interaction: str
    contact: np.ndarray  # (3,) world, the TCP's target at contact
    path: np.ndarray  # (K, 3) world, the TCP's targets after contact
    levels: list[HeightLevel]  # the height chooser's, where it chose the path's heights
    keyframes: np.ndarray  # (M, 3) hand targets
    grips: list[float] = field(default_factory=list)  # gripper action held while moving to each keyframe


@register_planner("mocap_gripper")
class MocapGripperPlanner(Planner):
    """Waypoints (B, T, 2) + depth, calibration and hand position -> Meta-World actions (B, n, 4).

    Args:
        interaction: "grasp" (close on the contact, carry), "push" (fingers closed, move the contact
            along the path), or "auto" (grasp for pick/place/insert-like instructions, else push).
        height_chooser: as `ActionExecutionPlanner`'s ("rule", a level name or a `HeightChooser`).
        motion: a `MocapMotion` or a dict of its fields.
        on_failure: when a contact points where the depth map has nothing (the sky, a hole): "raise"
            the `DepthLookupError`, or "hold" (log it, keep it in ``last_failures``, hold the hand for
            ``motion.settle_steps`` steps and end the chunk) so that an evaluation scores the episode
            instead of stopping.
    """

    def __init__(
        self,
        interaction: str = "auto",
        height_chooser="rule",
        motion: MocapMotion | dict | None = None,
        on_failure: str = "raise",
    ):
        if interaction not in INTERACTIONS:
            raise ValueError(f"interaction must be one of {INTERACTIONS}, got {interaction!r}.")
        if on_failure not in ON_FAILURE:
            raise ValueError(f"on_failure must be one of {ON_FAILURE}, got {on_failure!r}.")
        self.on_failure = on_failure
        self.interaction = interaction
        self.height_chooser = make_height_chooser(height_chooser)
        self.motion = MocapMotion(**motion) if isinstance(motion, dict) else (motion or MocapMotion())
        if self.motion.carry_path not in CARRY_PATHS:
            raise ValueError(f"carry_path must be one of {CARRY_PATHS}, got {self.motion.carry_path!r}.")
        if not 0 < self.motion.max_step <= self.motion.action_scale:
            raise ValueError(
                f"max_step must be in (0, action_scale = {self.motion.action_scale}] m: an action is clipped "
                f"to [-1, 1], got {self.motion.max_step}."
            )
        self.last_plans: list[MocapPlan | None] = []
        self.last_failures: list[str | None] = []

    def action_dim(self, num_waypoints: int) -> int:
        return 4

    def reset(self) -> None:
        self.last_plans, self.last_failures = [], []

    def interaction_for(self, instruction: str) -> str:
        if self.interaction != "auto":
            return self.interaction
        instruction = instruction or ""
        held = _GRASP_WORDS.search(instruction) or _HELD_OBJECTS.search(instruction)
        return "grasp" if held else "push"

    # ------------------------------------------------------------------ the Planner seam
    def plan(self, waypoints: torch.Tensor, observation: dict) -> torch.Tensor:
        missing = [k for k in (DEPTH, CAMERA_INTRINSICS, CAMERA_EXTRINSICS, STATE) if k not in observation]
        if missing:
            raise KeyError(
                f"the mocap_gripper planner needs {missing} in the observation batch; the a0_metaworld env "
                "gives depth, camera_intrinsics, camera_extrinsics and agent_pos."
            )
        batch = as_float64(waypoints)
        if batch.ndim != 3 or batch.shape[-1] != 2:
            raise ValueError(f"waypoints must have shape (B, T, 2), got {tuple(batch.shape)}.")
        instructions = batch_instructions(observation, len(batch))
        self.last_plans, self.last_failures, chunks = [], [], []
        for b in range(len(batch)):
            try:
                plan = self.plan_episode(
                    batch[b],
                    as_float64(observation[DEPTH][b]).squeeze(),
                    as_float64(observation[CAMERA_INTRINSICS][b]),
                    as_float64(observation[CAMERA_EXTRINSICS][b]),
                    as_float64(observation[STATE][b])[:3],
                    instructions[b],
                )
            except DepthLookupError as err:
                if self.on_failure == "raise":
                    raise
                logger.warning("mocap_gripper: batch element %d holds its pose: %s", b, err)
                plan, failure = None, str(err)
                chunks.append(np.zeros((self.motion.settle_steps, 4)))
            else:
                failure = None
                chunks.append(plan.actions)
            self.last_plans.append(plan)
            self.last_failures.append(failure)
        return stack_chunks(chunks, waypoints, hold_row=_hold)  # replanned chunks differ in length

    # ------------------------------------------------------------------ one episode
    def plan_episode(
        self, waypoints_uv, depth, intrinsics, extrinsics, hand, instruction: str = ""
    ) -> MocapPlan:
        """One attempt: the actions from the hand at ``hand`` (3,) through the waypoints' keyframes."""
        interaction, contact, path, levels = self.lift(
            waypoints_uv, depth, intrinsics, extrinsics, instruction
        )
        return self.plan_points(contact, path, hand, interaction, levels)

    def lift(self, waypoints_uv, depth, intrinsics, extrinsics, instruction: str = "", contact=None):
        """The waypoints in 3-D: (interaction, the TCP's contact target (3,), its path (K, 3), the
        path's height levels). ``contact`` (3,), when given, replaces the lifted contact and the path
        is lifted relative to it (an ablation: how much the contact's depth costs)."""
        waypoints_uv = np.asarray(waypoints_uv, dtype=np.float64)
        if waypoints_uv.ndim != 2 or waypoints_uv.shape[1] != 2 or not np.isfinite(waypoints_uv).all():
            raise ValueError(
                f"waypoints must be finite (T, 2) normalised (u, v), got {waypoints_uv.tolist()}."
            )
        depth = np.asarray(depth, dtype=np.float64)
        intrinsics, extrinsics = as_intrinsics(intrinsics), as_extrinsics(extrinsics)
        height, width = depth.shape
        pixels = np.clip(uv_to_pixels(waypoints_uv, width, height), 0.0, [width - 1, height - 1])
        interaction = self.interaction_for(instruction)
        if contact is None:
            grasp = interaction == "grasp"
            behind = self.motion.grasp_behind if grasp else 0.0
            surface = self._lift_contact(pixels[0], depth, intrinsics, extrinsics, behind)
            contact = surface - [0.0, 0.0, self.motion.grasp_depth if grasp else 0.0]
        contact = np.asarray(contact, dtype=np.float64)
        path, levels = self._post_contact_path(
            pixels[1:], depth, intrinsics, extrinsics, contact, instruction, interaction
        )
        return interaction, contact, path, levels

    def _lift_contact(self, pixel, depth, intrinsics, extrinsics, behind: float = 0.0) -> np.ndarray:
        """(3,) world: the contact pixel lifted with its depth, or the nearest surface's beside it,
        ``behind`` metres deeper than the surface seen."""
        seen = depth_at(depth, pixel)
        if self.motion.contact_window > 0:
            radius = max(1, int(round(self.motion.contact_window * depth.shape[1])))
            nearer = nearer_surface_depth(depth, pixel, seen, radius_px=radius, jump=self.motion.contact_jump)
            seen = seen if nearer is None else nearer + self.motion.contact_behind
        return camera.deproject(pixel[None], np.array([seen + behind]), intrinsics, extrinsics)[0]

    def plan_points(
        self, contact, path, hand, interaction: str, levels: list[HeightLevel] | None = None
    ) -> MocapPlan:
        """One attempt from 3-D targets: the TCP at ``contact`` (3,) and along ``path`` (K, 3), world
        metres, from the hand at ``hand`` (3,). `plan_episode` lifts its waypoints to these; a caller
        that knows them (a 3-D label, an ablation of the lifting) plans from them directly."""
        if interaction not in ("grasp", "push"):
            raise ValueError(f"interaction must be 'grasp' or 'push', got {interaction!r}.")
        contact = np.asarray(contact, dtype=np.float64).reshape(3)
        path = np.asarray(path, dtype=np.float64).reshape(-1, 3)
        keyframes, grips = self._keyframes(contact, path, interaction)
        actions = mocap_actions(
            np.asarray(hand, dtype=np.float64),
            keyframes,
            grips,
            self.motion,
            hold=not self.motion.replan,
        )
        return MocapPlan(actions, interaction, contact, path, list(levels or []), keyframes, grips)

    def _post_contact_path(self, pixels, depth, intrinsics, extrinsics, contact, instruction, interaction):
        if not len(pixels):
            return np.zeros((0, 3)), []
        origin, directions = pixel_rays(pixels, intrinsics, extrinsics)
        if interaction == "grasp" and self.motion.carry_path == "axis":
            return _axis_path(contact, origin, directions, self.motion.vertical_tolerance), []  # no levels
        if interaction == "push" and _VERTICAL_WORDS.search(instruction):
            return _above_or_below(contact, origin, directions), [HeightLevel.AT_CONTACT_LEVEL] * len(pixels)
        # What the contacted object stands on: the low end of the surfaces seen around the contact.
        below_contact = project(contact[None], intrinsics, extrinsics)[0]
        cloud, _ = point_cloud(depth, intrinsics, extrinsics, center=below_contact, radius_px=8)
        support = float(np.percentile(cloud[:, 2], 5)) if len(cloud) else float(contact[2])
        surfaces = []
        for pixel in pixels:
            try:
                surfaces.append(lift_pixels(pixel[None], depth, intrinsics, extrinsics)[0])
            except DepthLookupError:
                surfaces.append(np.array([*contact[:2], support]))
        query = HeightQuery(
            instruction=instruction,
            interaction="press" if interaction == "push" else "grasp",  # push moves at the contact's level
            contact=contact,
            support_height=support,
            surface_points=np.array(surfaces),
        )
        levels = list(self.height_chooser.choose(query))
        return resolve_heights(levels, origin, directions, query, clearance=self.motion.clearance), levels

    def _keyframes(self, contact, path, interaction) -> tuple[np.ndarray, list[float]]:
        """Hand targets and the gripper action while moving to each (the grip: a repeated target)."""
        lift = np.array([0.0, 0.0, self.motion.tcp_below_hand])
        approach = contact + [0.0, 0.0, self.motion.approach_height]
        carry = CLOSED
        first = OPEN if interaction == "grasp" else CLOSED
        if interaction == "push" and len(path):
            back = -self.motion.standoff * _first_direction(contact, path)
            contact, path = (
                contact + back,
                _pushed_through(contact, path, self.motion.push_through, self.motion.push_baseline) + back,
            )
            approach = contact + [0.0, 0.0, self.motion.approach_height]
        targets = [approach + lift, contact + lift, contact + lift, *(p + lift for p in path)]
        grips = [first, first, carry, *([carry] * len(path))]
        if self.motion.replan:  # let go, rise clear of what was moved, and wait at the park pose
            park = np.array(self.motion.park)  # held there like a grip, so the next picture sees it still
            targets += [targets[-1], targets[-1] + [0.0, 0.0, self.motion.approach_height], park, park]
            grips += [OPEN] * 4
        low, high = np.array(self.motion.workspace_low), np.array(self.motion.workspace_high)
        targets = np.array(targets)
        clipped = np.clip(targets, low, high)
        if not np.allclose(clipped, targets):
            logger.debug("mocap_gripper: targets clipped to the workspace %s..%s", low, high)
        return clipped, grips


def mocap_actions(
    start: np.ndarray,
    keyframes: np.ndarray,
    grips: list[float],
    motion: MocapMotion,
    hold: bool = True,
) -> np.ndarray:
    """Actions (n, 4) that move a mocap from ``start`` through ``keyframes`` (M, 3) in straight segments
    of at most ``motion.max_step`` per step, then (``hold``) hold to ``motion.episode_steps``.

    The gripper action of a segment is its ``grips`` entry. After each segment the hand gets
    ``settle_steps`` to catch up; a keyframe that repeats the one before is a grip: the hand holds
    still for ``grip_steps`` while the fingers close or open."""
    rows, mocap = [], np.asarray(start, dtype=np.float64).copy()
    for index, (target, grip) in enumerate(zip(keyframes, grips, strict=True)):
        distance = float(np.linalg.norm(target - mocap))
        steps = int(np.ceil(distance / motion.max_step)) if distance > 1e-9 else 0
        if steps:
            rows += [[*((target - mocap) / steps / motion.action_scale), grip]] * steps
        mocap = np.asarray(target, dtype=np.float64).copy()
        if index and not steps:  # the fingers close (or open) with the hand still
            rows += [[0.0, 0.0, 0.0, grip]] * motion.grip_steps
        elif steps:
            rows += [[0.0, 0.0, 0.0, grip]] * motion.settle_steps
    if hold:
        rows += [[0.0, 0.0, 0.0, grips[-1]]] * max(motion.episode_steps - len(rows), 0)
    return np.array(rows, dtype=np.float64).reshape(-1, 4)


def _hold(chunk: np.ndarray) -> np.ndarray:
    """(1, 4): no motion, the gripper as the chunk leaves it."""
    return np.array([[0.0, 0.0, 0.0, chunk[-1, 3]]])


def _first_direction(contact: np.ndarray, path: np.ndarray) -> np.ndarray:
    """The unit direction from ``contact`` to the first point of ``path`` that moved (0 if none)."""
    for point in path:
        step = point - contact
        if np.linalg.norm(step) > 1e-3:
            return step / np.linalg.norm(step)
    return np.zeros(3)


def _pushed_through(contact: np.ndarray, path: np.ndarray, distance: float, baseline: float) -> np.ndarray:
    """``path`` with its last point moved ``distance`` further along the path's final direction: from
    the last point at least ``baseline`` before its end (else the contact) to the end. A short last
    segment's direction is mostly the waypoints' noise: a press's last 2 mm may point back up."""
    points = np.vstack([contact[None], path])
    end = points[-1]
    reach = np.linalg.norm(points[:-1] - end, axis=1)
    far = np.nonzero(reach >= baseline)[0]
    start = points[far[-1]] if len(far) else points[0]
    segment = end - start
    if np.linalg.norm(segment) < 1e-6:
        return path
    pushed = path.copy()
    pushed[-1] = end + distance * segment / np.linalg.norm(segment)
    return pushed


def _above_or_below(contact: np.ndarray, origin: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Points (K, 3) on the vertical line through ``contact``, each where its ray passes closest."""
    points = []
    for direction in directions:
        horizontal = float(direction[:2] @ direction[:2])
        t = float((contact[:2] - origin[:2]) @ direction[:2]) / horizontal if horizontal > 1e-12 else 0.0
        points.append([contact[0], contact[1], float(origin[2] + t * direction[2])])
    return np.array(points).reshape(-1, 3)


def _axis_path(contact: np.ndarray, origin: np.ndarray, directions: np.ndarray, tolerance: float):
    """Points (K, 3), one per ray: each straight above or below the last point where the ray passes
    within ``tolerance`` of that vertical line, otherwise where the ray meets the last point's height."""
    points, last = [], np.asarray(contact, dtype=np.float64)
    for direction in directions:
        vertical = _above_or_below(last, origin, direction[None])[0]
        along = vertical - origin
        miss = np.linalg.norm(along - (along @ direction) * direction)
        level = ray_at_height(origin, direction, float(last[2]))
        last = vertical if miss < tolerance or level is None else level
        points.append(last)
    return np.array(points).reshape(-1, 3)
