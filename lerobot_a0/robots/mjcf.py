"""Build an arm + parallel gripper (`robots.description`) into a `mujoco.MjSpec`: the built-in models.

Geometry is primitive on purpose (capsules along the DH offsets, a cylinder per joint housing,
boxes for the hand and fingers): the kinematics, limits and masses are the manufacturer's, the
shapes are only good enough to look like the robot and to collide plausibly.

Collision filtering: arm links use ``contype=2, conaffinity=0`` so they touch the scene (whose
geoms carry conaffinity bit 2) but never each other (adjacent capsules overlap at the joints);
the hand and fingers use the default bit 1 and grasp objects.
"""

from __future__ import annotations

import mujoco
import numpy as np

from .description import (
    HELPER_SITE_GROUP,
    ArmDescription,
    GripperDescription,
    actuator_name,
    joint_name,
    tcp_frame,
)
from .kinematics import matrix_to_quat

ARM_CONTYPE, ARM_CONAFFINITY = 2, 0
VISIBLE_GROUP = 1
HAND_FRICTION = (1.5, 0.01, 0.001)
PAD_FRICTION = (2.0, 0.05, 0.001)
PAD_SOLREF, PAD_SOLIMP = (0.004, 1.0), (0.95, 0.99, 0.001, 0.5, 2.0)
FINGER_DAMPING, FINGER_ARMATURE = 20.0, 0.2


def arm_spec(arm: ArmDescription) -> mujoco.MjSpec:
    """The robot alone, root body ``<name>_base`` at the world origin."""
    spec = mujoco.MjSpec()
    spec.modelname = arm.name
    spec.compiler.degree = False
    add_arm(spec, spec.worldbody, arm)
    return spec


def add_arm(spec: mujoco.MjSpec, parent: mujoco.MjsBody, arm: ArmDescription) -> None:
    """Add ``arm`` to ``spec``: its root body ``<name>_base`` at the origin of ``parent``, the links,
    the flange and TCP sites, the gripper, and the joint servos and gripper actuator."""
    n = arm.name
    base = parent.add_body(name=f"{n}_base")
    half_height = _short(arm.base_height / 2)
    base.add_geom(
        name=f"{n}_base_geom",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[_short(arm.base_radius), half_height, 0.0],
        pos=[0.0, 0.0, half_height],
        rgba=_precise(arm.link_rgba),
        **_arm_geom(),
    )
    body = base
    children = [*arm.bodies[1:], arm.flange]
    for i, (pose, child) in enumerate(zip(arm.bodies, children, strict=True), start=1):
        body = _add_link(body, arm, i, pose, child)
    body.add_site(name=f"{n}_flange", **_pose(arm.flange), group=HELPER_SITE_GROUP)
    for i, (low, high) in enumerate(arm.joint_limits, start=1):
        servo = spec.add_actuator(
            name=actuator_name(n, i),
            target=joint_name(n, i),
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            ctrlrange=_precise([low, high]),
            forcerange=_precise([-arm.torque_limits[i - 1], arm.torque_limits[i - 1]]),
        )
        servo.set_to_position(kp=_precise(arm.kp[i - 1]), kv=_precise(arm.kv[i - 1]))
    add_gripper(spec, body, n, arm.gripper, **_pose(arm.flange @ arm.gripper.mount))


def _add_link(parent: mujoco.MjsBody, arm: ArmDescription, i: int, pose, child) -> mujoco.MjsBody:
    """Link ``i``: its body at ``pose`` in ``parent``, its hinge, a joint housing and, when the next
    joint (``child``, in this link's frame) is away from this one, a capsule to it."""
    n = arm.name
    link = parent.add_body(name=f"{n}_link{i}", **_pose(pose), gravcomp=1.0)
    link.add_joint(
        name=joint_name(n, i),
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=[0.0, 0.0, 1.0],
        range=_precise(arm.joint_limits[i - 1]),
        damping=_precise(arm.joint_damping),
        armature=_precise(arm.joint_armature),
    )
    radius = float(arm.link_radii[i - 1])
    mass = float(arm.link_masses[i - 1])
    segment = child[:3, 3]
    has_segment = np.linalg.norm(segment) > 1e-3
    housing_mass = mass * (0.4 if has_segment else 1.0)
    # Link 1 turns inside the base column, right on the table: visual only.
    collision = {"contype": 0, "conaffinity": 0} if i == 1 else {}
    link.add_geom(
        name=f"{n}_link{i}_housing",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[_short(radius), _short(radius * 0.9), 0.0],
        mass=_short(housing_mass),
        rgba=_precise(arm.joint_rgba),
        **{**_arm_geom(), **collision},
    )
    if has_segment:
        link.add_geom(
            name=f"{n}_link{i}_geom",
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[0.0, 0.0, 0.0, *_precise(segment)],
            size=[_short(radius * 0.85), 0.0, 0.0],
            mass=_short(mass - housing_mass),
            rgba=_precise(arm.link_rgba),
            **{**_arm_geom(), **collision},
        )
    return link


def add_gripper(
    spec: mujoco.MjSpec,
    parent: mujoco.MjsBody | mujoco.MjsFrame,
    name: str,
    g: GripperDescription,
    *,
    pos,
    quat,
) -> None:
    """Add gripper ``g`` of robot ``name`` to ``spec``: the hand body ``<name>_hand`` at (``pos``,
    ``quat``) in ``parent``, its TCP site, the two sliding fingers, the tendon and equality that
    couple them, and the gripper actuator (ctrl 0 open .. 1 closed)."""
    hand = parent.add_body(name=f"{name}_hand", pos=pos, quat=quat, gravcomp=1.0)
    palm_z = g.finger_base - g.palm_half_size[2]
    coupling_half = max(palm_z - g.palm_half_size[2], 0.0) / 2
    if coupling_half > 1e-3:
        hand.add_geom(
            name=f"{name}_coupling",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[_short(g.coupling_radius), _short(coupling_half), 0.0],
            pos=[0.0, 0.0, _short(coupling_half)],
            mass=_short(g.mass * 0.3),
            **_hand_geom(g),
        )
    hand.add_geom(
        name=f"{name}_palm",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=_precise(g.palm_half_size),
        pos=[0.0, 0.0, _short(palm_z)],
        mass=_short(g.mass * (0.7 if coupling_half > 1e-3 else 1.0)),
        **_hand_geom(g),
    )
    hand.add_site(
        name=f"{name}_tcp",
        **_pose(tcp_frame(g)),
        group=HELPER_SITE_GROUP,
        rgba=[1.0, 0.0, 0.0, 1.0],
    )
    stroke = g.max_opening / 2  # each finger travels half the opening
    closing = tcp_frame(g)[:3, 0]
    length = g.finger_tip - g.finger_base
    across = np.array([0.0, 1.0, 0.0]) if g.closing_axis == "x" else np.array([1.0, 0.0, 0.0])
    half = closing * g.pad_thickness / 2 + across * g.finger_width / 2 + np.array([0, 0, length / 2])
    for side, sign in (("left", 1.0), ("right", -1.0)):
        center = sign * closing * (g.max_opening / 2 + g.pad_thickness / 2)
        center[2] = g.finger_base + length / 2
        finger = hand.add_body(name=f"{name}_{side}_finger", pos=_precise(center), gravcomp=1.0)
        finger.add_joint(
            name=f"{name}_finger_{side}",
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=_precise(-sign * closing),
            range=[0.0, _precise(stroke)],
            damping=FINGER_DAMPING,
            armature=FINGER_ARMATURE,
        )
        finger.add_geom(
            name=f"{name}_{side}_pad",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=_precise(half),
            mass=_short(g.finger_mass),
            group=VISIBLE_GROUP,
            rgba=_precise(g.rgba),
            friction=list(PAD_FRICTION),
            condim=4,
            solref=list(PAD_SOLREF),
            solimp=list(PAD_SOLIMP),
        )
    _add_gripper_drive(spec, name, g)


def _add_gripper_drive(spec: mujoco.MjSpec, name: str, g: GripperDescription) -> None:
    """One position actuator on the mean finger closure; the fingers move together."""
    stroke = g.max_opening / 2
    tendon = spec.add_tendon(name=f"{name}_gripper_tendon")
    for side in ("left", "right"):
        tendon.wrap_joint(f"{name}_finger_{side}", 0.5)
    spec.add_equality(
        type=mujoco.mjtEq.mjEQ_JOINT,
        name1=f"{name}_finger_left",
        name2=f"{name}_finger_right",
        solref=[0.005, 1.0],
    )
    # Tendon length = mean finger closure in [0, stroke]; gear 1/stroke maps it onto ctrl [0, 1].
    # Each finger then feels  0.5/stroke * kp * (ctrl - closure/stroke), so:
    grip_kp = 2.0 * g.grip_stiffness * stroke**2
    grip_force_limit = 2.0 * stroke * g.grip_force
    drive = spec.add_actuator(
        name=f"{name}_gripper",
        target=f"{name}_gripper_tendon",
        trntype=mujoco.mjtTrn.mjTRN_TENDON,
        gear=[_precise(1.0 / stroke), 0.0, 0.0, 0.0, 0.0, 0.0],
        ctrlrange=[0.0, 1.0],
        forcerange=_precise([-grip_force_limit, grip_force_limit]),
    )
    drive.set_to_position(kp=_precise(grip_kp))


def _arm_geom() -> dict:
    return {"contype": ARM_CONTYPE, "conaffinity": ARM_CONAFFINITY, "group": VISIBLE_GROUP}


def _hand_geom(g: GripperDescription) -> dict:
    return {"group": VISIBLE_GROUP, "rgba": _precise(g.rgba), "friction": list(HAND_FRICTION)}


# The built-in models were first written as MJCF text: shapes and masses with 4 significant
# digits, poses, limits and gains with 10. Rounding the same way keeps them, and their physics,
# exactly as they were tuned and evaluated.
def _short(value: float) -> float:
    return float(f"{float(value):.4g}")


def _precise(values):
    if np.ndim(values) == 0:
        return float(f"{float(values):.10g}")
    return [float(f"{float(v):.10g}") for v in values]


def _pose(transform: np.ndarray) -> dict:
    return {"pos": _precise(transform[:3, 3]), "quat": _precise(matrix_to_quat(transform[:3, :3]))}
