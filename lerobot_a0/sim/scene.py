"""The tabletop scene every task starts from: table, floor, lights, the fixed RGB-D camera and the
robot attached at the world origin (world frame = robot base frame; the table top is z = 0).

Collision bits: scene geoms use ``contype=1, conaffinity=3`` so both the gripper (bit 1) and the
arm links (bit 2, see `robots.mjcf`) touch them.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from lerobot_a0.camera import look_at_xyaxes
from lerobot_a0.robots import get_robot_spec
from lerobot_a0.sim.config import CAMERA

TABLE_TOP_Z = 0.0  # the robot base stands on the table top at the world origin
TABLE_CENTER = (0.35, 0.0)
TABLE_HALF_SIZE = (0.55, 0.6)
TABLE_HEIGHT = 0.75
SCENE_CONTYPE, SCENE_CONAFFINITY = 1, 3
PHYSICS_TIMESTEP = 0.002  # s


@dataclass(frozen=True)
class CameraPlacement:
    """A look-at camera; MuJoCo cameras look along their -z axis with y up."""

    # In front of the table and to the robot's right, looking down at the workspace centre: the
    # drawer fronts (turned towards -y) and the gripper above the table are in view.
    position: tuple[float, float, float] = (0.9, -0.6, 0.78)
    target: tuple[float, float, float] = (0.45, 0.0, 0.04)
    fovy: float = 48.0  # degrees, vertical

    def xyaxes(self) -> np.ndarray:
        return look_at_xyaxes(self.position, self.target)


DEFAULT_CAMERA = CameraPlacement()


def scene_spec(
    robot: str = "panda",
    image_size: tuple[int, int] = (224, 224),
    camera: CameraPlacement = DEFAULT_CAMERA,
    source: str = "auto",
) -> mujoco.MjSpec:
    """An editable spec of the empty tabletop with ``robot`` attached at the origin; tasks add
    their objects to it before compiling. ``image_size`` is (height, width); ``source`` picks the
    robot's model (`robots.menagerie`)."""
    spec = mujoco.MjSpec()
    spec.modelname = "a0_tabletop"
    spec.compiler.degree = False
    _set_physics_and_visuals(spec, image_size)
    _add_table(spec)
    _add_camera(spec.worldbody, camera)
    get_robot_spec(robot, source).add_to(spec)
    return spec


def _set_physics_and_visuals(spec: mujoco.MjSpec, image_size: tuple[int, int]) -> None:
    # Timestep 2 ms; implicitfast keeps the stiff servos stable; elliptic cones + impratio hold grasps.
    spec.option.timestep = PHYSICS_TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0
    height, width = image_size
    spec.visual.global_.offwidth = max(640, int(width))
    spec.visual.global_.offheight = max(480, int(height))
    spec.visual.quality.shadowsize = 0
    spec.visual.quality.offsamples = 0
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.45, 0.45, 0.45]
    spec.visual.headlight.specular = [0.0, 0.0, 0.0]
    spec.visual.rgba.haze = [0.8, 0.85, 0.9, 1.0]
    for name, pos, direction, diffuse, specular in (
        ("key", (0.6, 0.6, 1.6), (-0.2, -0.3, -1.0), 0.55, 0.1),
        ("fill", (1.2, -0.6, 1.2), (-0.6, 0.4, -0.7), 0.25, 0.0),
    ):
        spec.worldbody.add_light(
            name=name,
            type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
            pos=list(pos),
            dir=list(direction),
            castshadow=False,
            diffuse=[diffuse] * 3,
            specular=[specular] * 3,
        )


def _add_table(spec: mujoco.MjSpec) -> None:
    """The floor and the table (top at z = 0, legs down to the floor), with their textures."""
    checker, flat = mujoco.mjtBuiltin.mjBUILTIN_CHECKER, mujoco.mjtBuiltin.mjBUILTIN_FLAT
    spec.add_texture(
        name="floor_tex",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=checker,
        rgb1=[0.32, 0.34, 0.36],
        rgb2=[0.28, 0.3, 0.32],
        width=256,
        height=256,
    )
    spec.add_texture(
        name="table_tex",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=flat,
        rgb1=[0.62, 0.5, 0.38],
        width=64,
        height=64,
        mark=mujoco.mjtMark.mjMARK_RANDOM,
        random=0.08,
        markrgb=[0.55, 0.44, 0.33],
    )
    _add_material(spec, "floor_mat", "floor_tex", texrepeat=[6.0, 6.0], reflectance=0.0)
    _add_material(spec, "table_mat", "table_tex", texrepeat=[4.0, 4.0], reflectance=0.0, specular=0.1)
    collides = {"contype": SCENE_CONTYPE, "conaffinity": SCENE_CONAFFINITY}
    spec.worldbody.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[8.0, 8.0, 0.05],
        pos=[0.0, 0.0, -TABLE_HEIGHT],
        material="floor_mat",
        **collides,
    )
    table = spec.worldbody.add_body(name="table")
    (cx, cy), (hx, hy) = TABLE_CENTER, TABLE_HALF_SIZE
    table.add_geom(
        name="table_top",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[hx, hy, 0.025],
        pos=[cx, cy, -0.025],
        material="table_mat",
        friction=[0.8, 0.005, 0.0001],
        solref=[0.005, 1.0],
        **collides,
    )
    half_height = _rounded((TABLE_HEIGHT - 0.05) / 2, 4)
    for i, (sx, sy) in enumerate([(1, 1), (1, -1), (-1, 1), (-1, -1)]):
        pos = (cx + sx * (hx - 0.05), cy + sy * (hy - 0.05), -0.05 - (TABLE_HEIGHT - 0.05) / 2)
        table.add_geom(
            name=f"table_leg{i}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[0.03, 0.03, half_height],
            pos=[_rounded(v, 6) for v in pos],
            material="table_mat",
            contype=0,
            conaffinity=0,
        )


def _add_material(spec: mujoco.MjSpec, name: str, texture: str, **attributes) -> None:
    material = spec.add_material(name=name, **attributes)
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = texture


def _add_camera(world: mujoco.MjsBody, camera: CameraPlacement) -> None:
    """The fixed camera (`config.CAMERA`), oriented by its x and y axes."""
    fixed = world.add_camera(name=CAMERA, pos=[_rounded(v, 6) for v in camera.position], fovy=camera.fovy)
    fixed.alt.type = mujoco.mjtOrientation.mjORIENTATION_XYAXES
    fixed.alt.xyaxes = [_rounded(v, 6) for v in camera.xyaxes()]


def _rounded(value: float, digits: int) -> float:
    """``value`` to ``digits`` significant digits, as the scene was first written as MJCF text (keeps
    the compiled scene, and so the rendered images, exactly as the results were made with)."""
    return float(f"{float(value):.{digits}g}")


def robot_model(robot: str, source: str = "auto") -> mujoco.MjModel:
    """The scene with only the robot on the table (used by tests)."""
    return scene_spec(robot, source=source).compile()
