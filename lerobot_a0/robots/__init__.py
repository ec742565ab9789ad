"""The arms of A0's planner, as MuJoCo models built from the manufacturers' published kinematics.

The arms the simulator runs (``ROBOT_NAMES``: the A0 benchmark's Panda and Kinova Gen3,
``BENCHMARK_ROBOTS``, and the UR5e that no training scene shows) and the planner-only
SO-101 (``PLANNER_ONLY_ROBOTS``: the planner and real-robot drivers read it, the simulator does not
run it). The planner, the simulator and real-robot drivers all read a robot from here; this package
imports none of them. Frame conventions (shared by every robot, relied on by the planner):

* The robot base frame is the world frame: every scene attaches the robot at the world origin,
  x pointing forward over the table, z up.
* The TCP site (``RobotSpec.tcp_site``) lies midway between the finger pads. Its z axis is the
  approach direction, pointing out of the gripper (towards the object); its x axis is the
  finger-closing direction; y = z cross x. A top-down grasp therefore has TCP z = -world z.
* ``agent_pos`` / ``observation.state`` = the arm joint angles (rad; 7, or 5 for the SO-101)
  followed by the gripper opening (m, distance between the pads, 0 .. ``max_opening``).
* The gripper takes a command in [0, 1] (the env's action): 0 fully open, 1 fully closed; on an
  object it squeezes with the force limit. ``gripper_open`` / ``gripper_closed`` are the gripper
  actuator's ctrl values at those ends (0.0 / 1.0 for the built-in models, 255 / 0 for
  menagerie's Franka Hand); the env maps the command onto them.
* Helper sites (TCP, flange) are in group 4, hidden in renders and depth.

``MENAGERIE_ROOT``: with ``robot_source="auto"`` (the default) or ``"menagerie"``, a local
mujoco_menagerie checkout named by this variable supplies the arm instead of the built-in model
(`robots.menagerie`: names are prefixed ``<robot>_``, the helper sites, palm box and, for the Gen3,
the built-in gripper are added with MjSpec). Unset, the built-in models load, offline, as always.
Tested against a stand-in with menagerie's layout and names (primitive shapes), not against a
real checkout with its meshes (see docs/robots.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from .description import ArmDescription, actuator_name, joint_name
from .kinova_gen3 import kinova_gen3_description
from .menagerie import (
    MENAGERIE_ARMS,
    ROBOT_SOURCES,
    attach_robot,
    menagerie_spec_fields,
    resolve_source,
    robot_alone,
)
from .panda import panda_description
from .so101 import so101_description
from .ur5e import ur5e_description

_DESCRIPTIONS = {
    "panda": "Franka Emika Panda + Franka Hand",
    "kinova_gen3": "Kinova Gen3 7-DoF + 2F-85-like gripper",
    "ur5e": "Universal Robots UR5e 6-DoF + generic parallel gripper",
}
# Arms the planner and drivers know but the a0_tabletop simulator does not run: kept out of
# ROBOT_NAMES / available_robots(), which the env validates its robot against.
_PLANNER_ONLY = {"so101": "SO-101 follower (5-DoF + rotary jaw, TheRobotStudio / LeRobot)"}
ROBOT_NAMES = tuple(_DESCRIPTIONS)  # the reference arm (the one A0's benchmark trains on) first
# The closed-loop benchmark's two arms; the UR5e is the arm no training scene shows (issue 21's
# embodiment benchmark evaluates on it).
BENCHMARK_ROBOTS = ("panda", "kinova_gen3")
PLANNER_ONLY_ROBOTS = tuple(_PLANNER_ONLY)


@dataclass(frozen=True)
class RobotSpec:
    """What a planner or scene needs to know about one robot (names refer to the compiled model)."""

    name: str
    description: str
    arm_joints: tuple[str, ...]  # n hinge joints, base to wrist (7; 5 for the SO-101)
    arm_actuators: tuple[str, ...]  # n position servos, same order; ctrl = joint angle target (rad)
    gripper_actuator: str  # ctrl in [gripper_open, gripper_closed]
    gripper_joints: tuple[str, str]  # left/right finger slide joints (closure from open, m)
    gripper_open: float
    gripper_closed: float
    max_opening: float  # m between the pads when open
    tcp_site: str
    flange_site: str
    hand_body: str
    base_body: str
    home: np.ndarray  # (n,) rad
    joint_limits: np.ndarray  # (n, 2) rad
    velocity_limits: np.ndarray  # (n,) rad/s
    tcp_offset: float  # TCP distance from the flange along the approach axis, m
    finger_length: float  # pad length along the approach axis, m
    # Finger joint position when open, and +1 where the joint measures closure (built-in) or -1
    # where it measures opening (menagerie's Franka Hand): closure = sign * (q - open position).
    finger_open_position: float = 0.0
    finger_closing_sign: float = 1.0
    source: str = "builtin"  # "builtin" or "menagerie"
    model_file: str | None = None  # the menagerie XML, for source "menagerie"
    # IK weight of the turn about the approach axis (1: the full pose; < 1 for an arm with fewer
    # than 6 joints, which trades it against the approach axis) and the arm's reach (m) from
    # ``reach_center`` (base frame), for error messages; see `description.ArmDescription`.
    approach_yaw_cost: float = 1.0
    reach_center: tuple[float, float, float] | None = None
    reach: float | None = None

    @property
    def simulated(self) -> bool:
        """Whether the a0_tabletop simulator runs this robot (else planner and drivers only)."""
        return self.name in ROBOT_NAMES

    def mjcf(self) -> str:
        """Self-contained MJCF of the built-in robot (root body at the origin)."""
        self._require_builtin("mjcf()")
        return self.model_spec().to_xml()

    def model_spec(self):
        """The robot alone as an editable `mujoco.MjSpec` (root body at the origin), for either source."""
        if self.source == "menagerie":
            return robot_alone(self.name, Path(self.model_file))
        from .mjcf import arm_spec  # here, not at import time: the package stays importable without MuJoCo

        return arm_spec(_arm_description(self.name))

    def model(self):
        """The robot alone, compiled (a `mujoco.MjModel`; root body at the origin), for either source."""
        return self.model_spec().compile()

    def add_to(self, scene) -> None:
        """Add the robot to the `mujoco.MjSpec` ``scene`` at the world origin, for either source."""
        if self.source == "menagerie":
            attach_robot(scene, self.name, Path(self.model_file))
        else:
            from .mjcf import add_arm

            add_arm(scene, scene.worldbody, _arm_description(self.name))

    def gripper_opening(self, finger_positions: np.ndarray) -> float:
        """Opening between the pads given the two finger joint positions, within [0, max_opening]
        (the finger joints overshoot their limits by solver tolerance, ~1e-7 m)."""
        closure = self.finger_closing_sign * (np.asarray(finger_positions) - self.finger_open_position)
        return float(np.clip(self.max_opening - np.sum(closure), 0.0, self.max_opening))

    def gripper_ctrl(self, command: float) -> float:
        """The gripper actuator's ctrl for a command in [0, 1] (0 open, 1 closed)."""
        return float(self.gripper_open + command * (self.gripper_closed - self.gripper_open))

    def _require_builtin(self, what: str) -> None:
        if self.source != "builtin":
            raise ValueError(
                f"{what} exists for the built-in {self.name} model only; this one comes from "
                f"mujoco_menagerie ({self.model_file}): use model(), or scene.scene_spec(), which attach it "
                "with MjSpec."
            )


def _arm_description(name: str) -> ArmDescription:
    builders = {
        "panda": panda_description,
        "kinova_gen3": kinova_gen3_description,
        "so101": so101_description,
        "ur5e": ur5e_description,
    }
    if name not in builders:
        raise ValueError(
            f"Unknown robot {name!r}; choose one of {available_robots()} (simulated) or the planner-only "
            f"{sorted(_PLANNER_ONLY)}."
        )
    return builders[name]()


def available_robots() -> list[str]:
    """The robots the a0_tabletop simulator runs (the planner knows `planner_robots()`)."""
    return sorted(_DESCRIPTIONS)


def planner_robots() -> list[str]:
    """Every robot with a description: the simulated ones and the planner-only ones (SO-101)."""
    return sorted([*_DESCRIPTIONS, *_PLANNER_ONLY])


def get_robot_spec(name: str, source: str = "auto") -> RobotSpec:
    """The `RobotSpec` of ``"panda"``, ``"kinova_gen3"``, ``"ur5e"`` or ``"so101"``; ``source`` is
    ``"builtin"``, ``"menagerie"`` or ``"auto"`` (menagerie when ``MENAGERIE_ROOT`` holds the robot's
    model), see `robots.menagerie`. The arms its loader does not know (UR5e, SO-101) are built-in only."""
    _arm_description(name)  # unknown names fail here, whatever the source
    if name not in MENAGERIE_ARMS:  # the SO-101 and the UR5e: built-in models only
        if source not in ROBOT_SOURCES:
            raise ValueError(f"Unknown robot_source {source!r}; choose one of {list(ROBOT_SOURCES)}.")
        if source == "menagerie":
            raise ValueError(
                f"robot {name!r} has only the built-in model; use robot_source 'builtin'/'auto'."
            )
        return _builtin_spec(name)
    kind, path = resolve_source(name, source)
    if kind == "menagerie":
        return _menagerie_spec(name, str(path), path.stat().st_mtime_ns)
    return _builtin_spec(name)


@cache
def _menagerie_spec(name: str, path: str, mtime_ns: int) -> RobotSpec:
    return RobotSpec(**menagerie_spec_fields(name, Path(path)))


@cache
def _builtin_spec(name: str) -> RobotSpec:
    arm = _arm_description(name)
    g = arm.gripper
    joints = range(1, len(arm.bodies) + 1)
    return RobotSpec(
        name=name,
        description={**_DESCRIPTIONS, **_PLANNER_ONLY}[name],
        arm_joints=tuple(joint_name(name, i) for i in joints),
        arm_actuators=tuple(actuator_name(name, i) for i in joints),
        gripper_actuator=f"{name}_gripper",
        gripper_joints=(f"{name}_finger_left", f"{name}_finger_right"),
        gripper_open=0.0,
        gripper_closed=1.0,
        max_opening=g.max_opening,
        tcp_site=f"{name}_tcp",
        flange_site=f"{name}_flange",
        hand_body=f"{name}_hand",
        base_body=f"{name}_base",
        home=arm.home.copy(),
        joint_limits=arm.joint_limits.copy(),
        velocity_limits=arm.velocity_limits.copy(),
        tcp_offset=g.tcp_offset,
        finger_length=g.finger_tip - g.finger_base,
        approach_yaw_cost=arm.approach_yaw_cost,
        reach_center=arm.reach_center,
        reach=arm.reach,
    )


__all__ = [
    "BENCHMARK_ROBOTS",
    "PLANNER_ONLY_ROBOTS",
    "ROBOT_NAMES",
    "ROBOT_SOURCES",
    "RobotSpec",
    "available_robots",
    "get_robot_spec",
    "planner_robots",
]
