"""The tabletop scene every task starts from: table, floor, lights, the fixed RGB-D camera and the
robot attached at the world origin (world frame = robot base frame; the table top is z = 0).

Collision bits: scene geoms use ``contype=1, conaffinity=3`` so both the gripper (bit 1) and the
arm links (bit 2, see `robots.mjcf`) touch them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from lerobot_a0.camera import look_at_xyaxes
from lerobot_a0.robots import get_robot_spec
from lerobot_a0.robots.menagerie import attach_robot
from lerobot_a0.sim.config import CAMERA

CAMERA_NAME = CAMERA  # the one name, in the light config module
TABLE_TOP_Z = 0.0  # the robot base stands on the table top at the world origin
TABLE_CENTER = (0.35, 0.0)
TABLE_HALF_SIZE = (0.55, 0.6)
TABLE_HEIGHT = 0.75
SCENE_CONTYPE, SCENE_CONAFFINITY = 1, 3
PHYSICS_TIMESTEP = 0.002  # s

# Timestep 2 ms; implicitfast keeps the stiff servos stable; elliptic cones + impratio hold grasps.
_SCENE_XML = """
<mujoco model="a0_tabletop">
    <compiler angle="radian" autolimits="true"/>
    <default>{robot_default}
    </default>
    <option timestep="{timestep}" integrator="implicitfast" cone="elliptic" impratio="10"/>
    <visual>
        <global offwidth="{offwidth}" offheight="{offheight}"/>
        <quality shadowsize="0" offsamples="0"/>
        <headlight ambient="0.35 0.35 0.35" diffuse="0.45 0.45 0.45" specular="0 0 0"/>
        <rgba haze="0.8 0.85 0.9 1"/>
    </visual>
    <asset>
        <texture name="floor_tex" type="2d" builtin="checker" rgb1="0.32 0.34 0.36" rgb2="0.28 0.3 0.32"
                 width="256" height="256"/>
        <material name="floor_mat" texture="floor_tex" texrepeat="6 6" reflectance="0"/>
        <texture name="table_tex" type="2d" builtin="flat" rgb1="0.62 0.5 0.38" width="64" height="64"
                 mark="random" random="0.08" markrgb="0.55 0.44 0.33"/>
        <material name="table_mat" texture="table_tex" texrepeat="4 4" reflectance="0" specular="0.1"/>
    </asset>
    <worldbody>
        <light name="key" pos="0.6 0.6 1.6" dir="-0.2 -0.3 -1" directional="true" castshadow="false"
               diffuse="0.55 0.55 0.55" specular="0.1 0.1 0.1"/>
        <light name="fill" pos="1.2 -0.6 1.2" dir="-0.6 0.4 -0.7" directional="true" castshadow="false"
               diffuse="0.25 0.25 0.25" specular="0 0 0"/>
        <geom name="floor" type="plane" size="8 8 0.05" pos="0 0 {floor_z}" material="floor_mat"
              contype="{contype}" conaffinity="{conaffinity}"/>
        <body name="table">
            <geom name="table_top" type="box" size="{table_hx} {table_hy} 0.025"
                  pos="{table_cx} {table_cy} -0.025" material="table_mat" friction="0.8 0.005 0.0001"
                  solref="0.005 1" contype="{contype}" conaffinity="{conaffinity}"/>
            {legs}
        </body>
        <camera name="{camera}" pos="{cam_pos}" xyaxes="{cam_xyaxes}" fovy="{fovy}"/>
{robot_worldbody}
    </worldbody>
    <tendon>{robot_tendon}
    </tendon>
    <equality>{robot_equality}
    </equality>
    <actuator>{robot_actuator}
    </actuator>
</mujoco>
"""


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


def _fmt(values) -> str:
    return " ".join(f"{float(v):.6g}" for v in values)


def _legs_xml() -> str:
    cx, cy = TABLE_CENTER
    hx, hy = TABLE_HALF_SIZE
    half_height = (TABLE_HEIGHT - 0.05) / 2
    legs = []
    for i, (sx, sy) in enumerate([(1, 1), (1, -1), (-1, 1), (-1, -1)]):
        pos = (cx + sx * (hx - 0.05), cy + sy * (hy - 0.05), -0.05 - half_height)
        legs.append(
            f'<geom name="table_leg{i}" type="box" size="0.03 0.03 {half_height:.4g}" pos="{_fmt(pos)}" '
            f'material="table_mat" contype="0" conaffinity="0"/>'
        )
    return "\n            ".join(legs)


def scene_spec(
    robot: str = "panda",
    image_size: tuple[int, int] = (224, 224),
    camera: CameraPlacement = DEFAULT_CAMERA,
    source: str = "auto",
) -> mujoco.MjSpec:
    """An editable spec of the empty tabletop with ``robot`` attached at the origin; tasks add
    their objects to it before compiling. ``image_size`` is (height, width); ``source`` picks the
    robot's model (`robots.menagerie`)."""
    height, width = image_size
    robot_spec = get_robot_spec(robot, source)
    if robot_spec.source == "builtin":
        robot_parts = robot_spec.mjcf_sections()
    else:  # the menagerie arm is attached with MjSpec once the scene is parsed
        robot_parts = dict.fromkeys(("default", "worldbody", "tendon", "equality", "actuator"), "")
    xml = _SCENE_XML.format(
        **{f"robot_{section}": text for section, text in robot_parts.items()},
        timestep=PHYSICS_TIMESTEP,
        offwidth=max(640, int(width)),
        offheight=max(480, int(height)),
        floor_z=-TABLE_HEIGHT,
        contype=SCENE_CONTYPE,
        conaffinity=SCENE_CONAFFINITY,
        table_hx=TABLE_HALF_SIZE[0],
        table_hy=TABLE_HALF_SIZE[1],
        table_cx=TABLE_CENTER[0],
        table_cy=TABLE_CENTER[1],
        legs=_legs_xml(),
        camera=CAMERA_NAME,
        cam_pos=_fmt(camera.position),
        cam_xyaxes=_fmt(camera.xyaxes()),
        fovy=camera.fovy,
    )
    spec = mujoco.MjSpec.from_string(xml)
    if robot_spec.source == "menagerie":
        attach_robot(spec, robot, Path(robot_spec.model_file))
    return spec


def robot_model(robot: str, source: str = "auto") -> mujoco.MjModel:
    """The scene with only the robot on the table (used by tests)."""
    return scene_spec(robot, source=source).compile()
