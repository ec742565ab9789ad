"""Randomised looks and poses of the arm in still training scenes, so that A0 learns to look past it.

A0's waypoints are meant not to depend on the arm, but a model trained only on frames of one arm,
always at its home pose, moves its predictions when another arm is in view (the Kinova transfer of
issue 21). `draw_arm_appearance` draws, from the scene's seed, a colour for the links, the joint
housings and the gripper, a thickness for the links and a pose near home; `apply_arm_appearance`
puts them on the env's compiled model before the frame is rendered. Only the rendering changes:
the labels come from the task's ground truth, which the arm does not touch (no physics is stepped).

A pose is kept only where the arm stays above the table and does not hide the contact point (the
rendered depth there is the point's own); after `MAX_POSE_DRAWS` rejected draws the arm stays at
home, with the drawn colours. Every scene's appearance is recorded (`ArmAppearance.record`).
"""

from __future__ import annotations

import colorsys
from dataclasses import asdict, dataclass

import mujoco
import numpy as np

from lerobot_a0.camera import project
from lerobot_a0.data.contract import ENV_DEPTH

MAX_POSE_DRAWS = 10
DEFAULT_POSE_STD = 0.25  # rad per joint around home
RADIUS_SCALE = (0.75, 1.35)  # the Panda's links are 4.5-6.5 cm thick; this spans 3.4-8.8 cm
MIN_CLEARANCE = 0.05  # m above the table for the hand and the TCP
OCCLUSION_TOLERANCE = 0.01  # m: rendered depth this much short of the contact point hides it


@dataclass(frozen=True)
class ArmAppearance:
    """One scene's arm: joint offsets from home (rad), colours (RGB in [0, 1]), link thickness."""

    joint_offsets: tuple[float, ...]
    link_rgb: tuple[float, float, float]
    housing_rgb: tuple[float, float, float]
    gripper_rgb: tuple[float, float, float]
    radius_scale: float

    def record(self) -> dict:
        """JSON-ready, rounded: what the dataset stores per scene."""
        return {k: np.round(np.asarray(v, dtype=float), 4).tolist() for k, v in asdict(self).items()}


def _colour(rng: np.random.Generator, lightness: tuple[float, float]) -> tuple[float, float, float]:
    # Mostly greys and pale tints (what robot arms are painted), sometimes a saturated colour.
    saturation = rng.uniform(0.0, 0.25) if rng.random() < 0.8 else rng.uniform(0.4, 0.9)
    rgb = colorsys.hls_to_rgb(rng.random(), rng.uniform(*lightness), saturation)
    return tuple(float(c) for c in rgb)


def draw_colours(rng: np.random.Generator) -> dict:
    return {
        "link_rgb": _colour(rng, (0.25, 0.95)),
        "housing_rgb": _colour(rng, (0.03, 0.5)),
        "gripper_rgb": _colour(rng, (0.1, 0.9)),
        "radius_scale": float(rng.uniform(*RADIUS_SCALE)),
    }


def draw_joint_offsets(rng: np.random.Generator, robot_spec, pose_std: float) -> tuple[float, ...]:
    """Offsets from home that keep every joint inside its limits."""
    target = np.clip(
        robot_spec.home + rng.normal(0.0, pose_std, size=len(robot_spec.home)),
        robot_spec.joint_limits[:, 0],
        robot_spec.joint_limits[:, 1],
    )
    return tuple(float(v) for v in target - robot_spec.home)


def _robot_geoms(model: mujoco.MjModel, robot: str) -> dict[str, list[int]]:
    """The arm's visible geoms by part: links (and base), joint housings, gripper (hand, fingers)."""
    parts: dict[str, list[int]] = {"link": [], "housing": [], "gripper": []}
    for g in range(model.ngeom):
        body = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.geom_bodyid[g]) or ""
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
        if not body.startswith(f"{robot}_") or model.geom_rgba[g, 3] == 0.0:
            continue
        if body == f"{robot}_hand" or body.endswith("_finger"):
            parts["gripper"].append(g)
        elif name.endswith("_housing"):
            parts["housing"].append(g)
        else:
            parts["link"].append(g)
    return parts


def _set_looks(env, link_rgb, housing_rgb, gripper_rgb, radius_scale: float) -> None:
    """Recolour the arm's parts and scale its links' radii (the fields of `draw_colours`)."""
    model = env.model
    parts = _robot_geoms(model, env.robot)
    for part, rgb in (("link", link_rgb), ("housing", housing_rgb), ("gripper", gripper_rgb)):
        for g in parts[part]:
            model.geom_rgba[g, :3] = rgb
    for g in parts["link"] + parts["housing"]:
        if model.geom_type[g] in (mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_CYLINDER):
            model.geom_size[g, 0] *= radius_scale


def _set_pose(env, joint_offsets) -> None:
    env.data.qpos[env._arm_qpos] = env.robot_spec.home + np.asarray(joint_offsets)
    mujoco.mj_forward(env.model, env.data)


def _contact_in_view(env, contact_point: np.ndarray) -> tuple[np.ndarray | None, float]:
    """The contact point's pixel (column, row; None outside the frame) and its depth along the
    optical axis: the camera does not move with the arm, so one projection serves every pose."""
    pixels, depths = project(contact_point[None], env.camera_intrinsics, env.camera_extrinsics)
    pixel = np.round(pixels[0]).astype(int)
    height, width = env.image_size
    inside = 0 <= pixel[0] < width and 0 <= pixel[1] < height
    return (pixel if inside else None), float(depths[0])


def _pose_is_clear(env, contact_pixel: np.ndarray | None, contact_depth: float) -> bool:
    """The hand and TCP above the table, and the contact point not hidden behind the arm."""
    spec, model, data = env.robot_spec, env.model, env.data
    heights = (data.site_xpos[model.site(spec.tcp_site).id][2], data.xpos[model.body(spec.hand_body).id][2])
    if min(heights) < MIN_CLEARANCE:
        return False
    if contact_pixel is None:
        return True  # outside the frame: nothing to hide (the labels say so themselves)
    depth = env.observe()[ENV_DEPTH]
    return bool(depth[contact_pixel[1], contact_pixel[0]] >= contact_depth - OCCLUSION_TOLERANCE)


def apply_arm_appearance(env, rng: np.random.Generator, pose_std: float = DEFAULT_POSE_STD) -> ArmAppearance:
    """Draw and apply one scene's arm appearance on the freshly reset ``env`` (an `A0TabletopEnv` in
    ``rgbd`` mode); returns what was applied. The next `env.observe()` renders it."""
    env = env.unwrapped
    if env.obs_mode != "rgbd":
        raise ValueError(
            f"arm randomisation checks occlusion with depth: use obs_mode 'rgbd', not {env.obs_mode!r}."
        )
    colours = draw_colours(rng)
    _set_looks(env, **colours)
    contact_pixel, contact_depth = _contact_in_view(
        env, np.asarray(env.task_oracle().contact_point, dtype=float)
    )
    offsets = (0.0,) * len(env.robot_spec.home)
    for _ in range(MAX_POSE_DRAWS if pose_std > 0 else 0):
        candidate = draw_joint_offsets(rng, env.robot_spec, pose_std)
        _set_pose(env, candidate)
        if _pose_is_clear(env, contact_pixel, contact_depth):
            offsets = candidate
            break
    _set_pose(env, offsets)
    return ArmAppearance(joint_offsets=offsets, **colours)
