"""The arms from a local mujoco_menagerie checkout (``MENAGERIE_ROOT``) instead of the built-in models.

``robot_source`` picks the model of a robot:

* ``"builtin"``: the project's models (`robots.mjcf`, with the numbers of `robots.panda` and
  `robots.kinova_gen3`); needs nothing.
* ``"menagerie"``: ``$MENAGERIE_ROOT/franka_emika_panda/panda.xml`` (arm + Franka Hand) or
  ``$MENAGERIE_ROOT/kinova_gen3/gen3.xml`` (arm only); an error when it is not there.
* ``"auto"`` (default): menagerie when ``MENAGERIE_ROOT`` is set and holds the robot's file, else
  builtin (with a warning when the variable is set but that robot's file is missing).

The menagerie model is loaded as is (bodies, meshes, inertias, joints, actuators, the Panda's
tendon-driven fingers) and attached at the world origin with MjSpec, names prefixed ``<robot>_``
(``panda_joint1``, ``kinova_gen3_joint_1``). On top of it the project adds, with MjSpec:

* the helper sites of the frame conventions (`robots.__init__`): ``<robot>_tcp`` midway between the
  pads, z = approach, x = finger-closing direction, and ``<robot>_flange``;
* gravity compensation on every robot body, as the built-in models (and the real controllers) do,
  so the position servos hold a pose instead of sagging under gravity;
* Panda: a hidden, collision-free box ``panda_palm`` of the Franka Hand's palm, which the planner
  measures (the menagerie hand is a mesh);
* Gen3: bounds of +-2 pi on the continuous joints 1, 3, 5, 7 (as the built-in model, so IK never
  winds up) and, since menagerie's gen3.xml has no gripper, the project's built-in 2F-85-like
  gripper on the tool interface (``pinch_site``), with the built-in gripper's names.

The home pose keeps the benchmark's convention (TCP at (0.45, 0, 0.40) m pointing down, fingers
closing along world y): it is solved by IK on the loaded model, starting at the built-in home.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .description import HELPER_SITE_GROUP, tcp_frame
from .kinematics import matrix_to_quat
from .kinova_gen3 import GEN3_HOME, GEN3_VELOCITY_LIMITS, kinova_gen3_description
from .panda import PANDA_HOME, PANDA_VELOCITY_LIMITS, panda_description

ENV_VAR = "MENAGERIE_ROOT"
ROBOT_SOURCES = ("auto", "builtin", "menagerie")
HOME_TCP = np.array([0.45, 0.0, 0.40])  # the benchmark's home: TCP here, pointing straight down
CONTINUOUS_LIMIT = 2 * np.pi


@dataclass(frozen=True)
class MenagerieArm:
    """Where a robot lives in mujoco_menagerie and what its elements are called there."""

    file: str  # relative to MENAGERIE_ROOT
    root_body: str
    joints: tuple[str, ...]  # 7 arm joints, base to wrist
    actuators: tuple[str, ...]  # their position actuators


MENAGERIE_ARMS = {
    "panda": MenagerieArm(
        file="franka_emika_panda/panda.xml",
        root_body="link0",
        joints=tuple(f"joint{i}" for i in range(1, 8)),
        actuators=tuple(f"actuator{i}" for i in range(1, 8)),
    ),
    "kinova_gen3": MenagerieArm(
        file="kinova_gen3/gen3.xml",
        root_body="base_link",
        joints=tuple(f"joint_{i}" for i in range(1, 8)),
        actuators=tuple(f"joint_{i}" for i in range(1, 8)),  # gen3.xml names each actuator after its joint
    ),
}
# menagerie's Franka Hand (panda.xml): fingers on slide joints finger_joint1/2 (0 closed .. 0.04 m
# open each), coupled by an equality, driven by actuator8 on their mean through the tendon "split"
# with ctrl 0 .. 255, 255 = open.
PANDA_HAND = {"hand": "hand", "fingers": ("finger_joint1", "finger_joint2"), "actuator": "actuator8"}
GEN3_TOOL_SITE = "pinch_site"  # gen3.xml: the tool interface, z out of the arm

if TYPE_CHECKING:
    import mujoco


def resolve_source(name: str, source: str = "auto") -> tuple[str, Path | None]:
    """``("builtin", None)`` or ``("menagerie", path of the robot's menagerie file)``."""
    if source not in ROBOT_SOURCES:
        raise ValueError(f"Unknown robot_source {source!r}; choose one of {list(ROBOT_SOURCES)}.")
    if source == "builtin":
        return "builtin", None
    relative = MENAGERIE_ARMS[name].file
    root = os.environ.get(ENV_VAR, "").strip()
    if not root:
        if source == "menagerie":
            raise ValueError(
                f"robot_source='menagerie' needs {ENV_VAR} pointing at a mujoco_menagerie checkout (one that "
                f"holds {relative}); set it, or use robot_source='builtin' for the built-in model."
            )
        return "builtin", None
    path = Path(root).expanduser() / relative
    if path.is_file():
        return "menagerie", path
    fix = f"point {ENV_VAR} at a mujoco_menagerie checkout, or unset it to use the built-in models"
    if source == "menagerie" or not path.parents[1].is_dir():  # a mistyped root is an error in "auto" too
        raise FileNotFoundError(f"{ENV_VAR}={root!r} has no {relative} (looked for {path}); {fix}.")
    warnings.warn(f"{ENV_VAR}={root!r} has no {relative}; using the built-in {name} model.", stacklevel=3)
    return "builtin", None


def _load(path: Path) -> mujoco.MjSpec:
    import mujoco  # here, not at import time: the package stays importable without MuJoCo

    try:
        return mujoco.MjSpec.from_file(str(path))
    except Exception as error:  # mujoco raises ValueError with the parser's message
        raise ValueError(
            f"Cannot load the mujoco_menagerie model {path}: {error}\nFix the checkout, or unset {ENV_VAR} "
            "(or use robot_source='builtin') to use the built-in model."
        ) from error


def _check_names(child: mujoco.MjSpec, name: str, path: Path) -> None:
    arm = MENAGERIE_ARMS[name]
    bodies, joints, actuators, sites = [arm.root_body], list(arm.joints), list(arm.actuators), []
    if name == "panda":
        bodies.append(PANDA_HAND["hand"])
        joints += PANDA_HAND["fingers"]
        actuators.append(PANDA_HAND["actuator"])
    else:
        sites.append(GEN3_TOOL_SITE)
    missing = [n for n in bodies if child.body(n) is None] + [n for n in joints if child.joint(n) is None]
    missing += [n for n in actuators if child.actuator(n) is None] + [
        n for n in sites if child.site(n) is None
    ]
    if missing:
        raise ValueError(
            f"{path} does not name {missing} as mujoco_menagerie's {arm.file} does; point {ENV_VAR} at an "
            "unmodified checkout, or unset it to use the built-in models."
        )


def _quat(rotation: np.ndarray) -> list[float]:
    return matrix_to_quat(rotation).tolist()


def attach_robot(scene: mujoco.MjSpec, name: str, path: Path) -> None:
    """Attach robot ``name`` from the menagerie file ``path`` to ``scene`` at the world origin, with
    the helper sites, gravity compensation and (Gen3) the built-in gripper."""
    import mujoco

    child = _load(path)
    _check_names(child, name, path)
    for key in list(child.keys):  # menagerie's keyframes know only the robot's qpos, not the scene's objects
        child.delete(key)
    for field in (f for f in dir(child.option) if not f.startswith("_")):
        setattr(
            child.option, field, getattr(scene.option, field)
        )  # the scene's options win; no conflict warnings
    for body in child.bodies:
        body.gravcomp = 1.0
    for joint in child.joints:
        unlimited = joint.limited == mujoco.mjtLimited.mjLIMITED_FALSE or (
            joint.limited == mujoco.mjtLimited.mjLIMITED_AUTO and joint.range[0] == joint.range[1] == 0.0
        )
        if joint.type == mujoco.mjtJoint.mjJNT_HINGE and unlimited:
            joint.range = [-CONTINUOUS_LIMIT, CONTINUOUS_LIMIT]
            joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE

    if name == "panda":
        gripper = panda_description().gripper
        hand = child.body(PANDA_HAND["hand"])
        # Franka's flange frame: the hand's origin, turned back by the hand's -pi/4 mount.
        hand.add_site(name="flange", quat=_quat(gripper.mount[:3, :3].T), group=HELPER_SITE_GROUP)
        tcp = tcp_frame(gripper)
        hand.add_site(
            name="tcp",
            pos=tcp[:3, 3],
            quat=_quat(tcp[:3, :3]),
            size=[0.005, 0, 0],
            group=HELPER_SITE_GROUP,
            rgba=[1, 0, 0, 1],
        )
        half = np.array(gripper.palm_half_size)
        hand.add_geom(
            name="palm",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=half,
            pos=[0.0, 0.0, gripper.finger_base - half[2]],
            contype=0,
            conaffinity=0,
            group=HELPER_SITE_GROUP,
            mass=0.0,
        )  # for the planner only: hidden, no contacts
    else:
        tool = child.site(GEN3_TOOL_SITE)
        tool.parent.add_site(name="flange", pos=tool.pos, quat=tool.quat, group=HELPER_SITE_GROUP)
        # Read before attaching: attaching renames the child's elements in place.
        tool_body, tool_pos, tool_quat = f"{name}_{tool.parent.name}", tool.pos.copy(), tool.quat.copy()

    scene.worldbody.add_frame().attach_body(child.body(MENAGERIE_ARMS[name].root_body), f"{name}_", "")
    if name == "kinova_gen3":
        _attach_builtin_gripper(scene, name, tool_body, tool_pos, tool_quat)


def _attach_builtin_gripper(scene: mujoco.MjSpec, name: str, body: str, pos, quat) -> None:
    """The built-in gripper of ``name`` on ``body`` at (pos, quat), with the built-in names."""
    from .mjcf import add_gripper

    gripper = kinova_gen3_description().gripper
    frame = scene.body(body).add_frame(pos=pos, quat=quat)
    add_gripper(scene, frame, name, gripper, pos=[0.0, 0.0, 0.0], quat=_quat(gripper.mount[:3, :3]))


def robot_alone(name: str, path: Path) -> mujoco.MjSpec:
    """The menagerie robot alone in an empty world (for IK and the planner)."""
    import mujoco

    spec = mujoco.MjSpec()
    spec.compiler.autolimits = True
    attach_robot(spec, name, path)
    return spec


def _solve_home(
    name: str,
    model: mujoco.MjModel,
    qpos_ids: np.ndarray,
    dof_ids: np.ndarray,
    tcp: int,
    seed: np.ndarray,
    limits: np.ndarray,
) -> np.ndarray:
    """Damped least squares to the home TCP pose (pointing down, fingers closing along world y)."""
    import mujoco

    data = mujoco.MjData(model)
    q = np.clip(seed, limits[:, 0], limits[:, 1])
    data.qpos[qpos_ids] = q
    mujoco.mj_forward(model, data)
    closing = np.sign(data.site_xmat[tcp].reshape(3, 3)[1, 0]) or 1.0  # keep the seed's side of +-y
    target = np.column_stack([[0.0, closing, 0.0], [closing, 0.0, 0.0], [0.0, 0.0, -1.0]])
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    for _ in range(200):
        rotation = data.site_xmat[tcp].reshape(3, 3)
        error = np.concatenate(
            [HOME_TCP - data.site_xpos[tcp], 0.5 * np.cross(rotation, target, axis=0).sum(axis=1)]
        )
        if np.linalg.norm(error[:3]) < 1e-5 and np.linalg.norm(error[3:]) < 1e-5:
            return q
        mujoco.mj_jacSite(model, data, jacp, jacr, tcp)
        jacobian = np.vstack([jacp, jacr])[:, dof_ids]
        step = jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + 1e-6 * np.eye(6), error)
        q = np.clip(q + step, limits[:, 0], limits[:, 1])
        data.qpos[qpos_ids] = q
        mujoco.mj_forward(model, data)
    raise ValueError(
        f"No home pose on the menagerie model of {name!r}: IK cannot put the TCP at {HOME_TCP.tolist()} "
        f"pointing down (residual {np.linalg.norm(error[:3]) * 1000:.1f} mm). Unset {ENV_VAR} to use the "
        "built-in model."
    )


def menagerie_spec_fields(name: str, path: Path) -> dict:
    """The `RobotSpec` fields of the menagerie model of ``name`` (names after prefixing)."""
    model = robot_alone(name, path).compile()
    arm = MENAGERIE_ARMS[name]
    joints = tuple(f"{name}_{j}" for j in arm.joints)
    qpos_ids = np.array([model.joint(j).qposadr[0] for j in joints])
    dof_ids = np.array([model.joint(j).dofadr[0] for j in joints])
    limits = np.array([model.joint(j).range for j in joints], dtype=float)
    if name == "panda":
        builtin, seed, velocity = panda_description(), PANDA_HOME, PANDA_VELOCITY_LIMITS
        fingers = tuple(f"{name}_{j}" for j in PANDA_HAND["fingers"])
        finger_open = float(model.joint(fingers[0]).range[1])  # each finger's travel, open end
        low, high = model.actuator(f"{name}_{PANDA_HAND['actuator']}").ctrlrange
        gripper = {
            "gripper_actuator": f"{name}_{PANDA_HAND['actuator']}",
            "gripper_joints": fingers,
            "gripper_open": float(high),  # 255: the fingers' mean position target scales with ctrl
            "gripper_closed": float(low),
            "max_opening": 2 * finger_open,
            "finger_open_position": finger_open,
            "finger_closing_sign": -1.0,  # menagerie's finger joints measure opening, not closure
            "hand_body": f"{name}_{PANDA_HAND['hand']}",
            "description": "Franka Emika Panda + Franka Hand (mujoco_menagerie)",
        }
    else:
        builtin, seed, velocity = kinova_gen3_description(), GEN3_HOME, GEN3_VELOCITY_LIMITS
        gripper = {
            "gripper_actuator": f"{name}_gripper",
            "gripper_joints": (f"{name}_finger_left", f"{name}_finger_right"),
            "gripper_open": 0.0,
            "gripper_closed": 1.0,
            "max_opening": builtin.gripper.max_opening,
            "hand_body": f"{name}_hand",
            "description": "Kinova Gen3 7-DoF (mujoco_menagerie) + the built-in 2F-85-like gripper",
        }
    home = _solve_home(name, model, qpos_ids, dof_ids, model.site(f"{name}_tcp").id, seed, limits)
    return dict(
        name=name,
        arm_joints=joints,
        arm_actuators=tuple(f"{name}_{a}" for a in arm.actuators),
        tcp_site=f"{name}_tcp",
        flange_site=f"{name}_flange",
        base_body=f"{name}_{arm.root_body}",
        home=home,
        joint_limits=limits,
        velocity_limits=velocity.copy(),
        tcp_offset=builtin.gripper.tcp_offset,
        finger_length=builtin.gripper.finger_tip - builtin.gripper.finger_base,
        source="menagerie",
        model_file=str(path),
        **gripper,
    )
