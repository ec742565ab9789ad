"""Universal Robots UR5e (6-DoF) with a parallel gripper: the arm no A0 training scene shows.

Sources: Universal Robots' published classic DH parameters of the UR5e (a2 = -0.425, a3 = -0.3922,
d1 = 0.1625, d4 = 0.1333, d5 = 0.0997, d6 = 0.0996 m; alpha = pi/2, 0, 0, pi/2, -pi/2, 0), the
UR5e technical specifications (850 mm reach; every joint +-360 deg and 180 deg/s; size-3 joints
(base, shoulder, elbow) 150 N m, size-1 wrist joints 28 N m) and the link masses of UR's own
description. UR's base frame has x pointing away from the arm's zero pose; here it is turned by pi
about z so that, as for every robot of the package, x points forward over the table. The elbow is
bounded at +-pi (the arm folds onto itself beyond) and the other joints at +-2 pi, so IK never winds
up. The gripper is generic (not a published model): 80 mm stroke, TCP 0.16 m from the flange,
black, boxier than the other arms' hands. Shapes are primitive: the kinematics are the UR5e's, the
looks (silver links, blue joint caps) only recall it.
"""

from __future__ import annotations

import numpy as np

from .description import ArmDescription, GripperDescription
from .kinematics import ClassicDH, chain_from_classic_dh, rot_z

UR5E_BASE = rot_z(np.pi)
UR5E_DH = [
    ClassicDH(a=0.0, d=0.1625, alpha=np.pi / 2),
    ClassicDH(a=-0.425, d=0.0, alpha=0.0),
    ClassicDH(a=-0.3922, d=0.0, alpha=0.0),
    ClassicDH(a=0.0, d=0.1333, alpha=np.pi / 2),
    ClassicDH(a=0.0, d=0.0997, alpha=-np.pi / 2),
    ClassicDH(a=0.0, d=0.0996, alpha=0.0),
]
_FULL_TURN = [-2 * np.pi, 2 * np.pi]
UR5E_JOINT_LIMITS = np.array([_FULL_TURN, _FULL_TURN, [-np.pi, np.pi], _FULL_TURN, _FULL_TURN, _FULL_TURN])
UR5E_VELOCITY_LIMITS = np.full(6, np.pi)
UR5E_TORQUE_LIMITS = np.array([150.0, 150.0, 150.0, 28.0, 28.0, 28.0])
UR5E_LINK_MASSES = np.array([3.761, 8.058, 2.846, 1.37, 1.3, 0.365])
UR5E_REACH = 0.85

# Top-down pose above the table, solved once with this model's IK and rounded (a test checks it):
# TCP at (0.45, 0, 0.40) m, approach straight down, fingers closing along world y.
UR5E_HOME = np.array([-0.3008, -1.6999, 1.5059, -1.3767, -1.5708, 2.8408])


def ur5e_description() -> ArmDescription:
    bodies, flange = chain_from_classic_dh(UR5E_BASE, UR5E_DH)
    return ArmDescription(
        name="ur5e",
        bodies=bodies,
        flange=flange,
        joint_limits=UR5E_JOINT_LIMITS,
        velocity_limits=UR5E_VELOCITY_LIMITS,
        torque_limits=UR5E_TORQUE_LIMITS,
        link_masses=UR5E_LINK_MASSES,
        link_radii=np.array([0.06, 0.055, 0.045, 0.04, 0.04, 0.04]),
        base_height=0.09,
        base_radius=0.075,
        kp=np.array([3000.0, 3000.0, 2000.0, 500.0, 500.0, 500.0]),
        kv=np.array([120.0, 120.0, 80.0, 20.0, 20.0, 20.0]),  # ~0.04 kp, as the Gen3's
        joint_damping=0.5,
        joint_armature=0.1,
        home=UR5E_HOME,
        reach_center=(0.0, 0.0, 0.1625),
        reach=UR5E_REACH,
        gripper=GripperDescription(
            mount=np.eye(4),
            closing_axis="x",
            max_opening=0.08,
            tcp_offset=0.16,
            finger_base=0.11,
            finger_tip=0.17,
            finger_width=0.024,
            pad_thickness=0.012,
            palm_half_size=(0.055, 0.035, 0.03),
            coupling_radius=0.035,
            mass=0.9,
            finger_mass=0.03,
            grip_force=100.0,
            rgba=(0.08, 0.08, 0.09, 1.0),
        ),
        link_rgba=(0.78, 0.8, 0.82, 1.0),
        joint_rgba=(0.33, 0.55, 0.8, 1.0),
    )
