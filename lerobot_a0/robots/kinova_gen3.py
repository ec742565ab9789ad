"""Kinova Gen3 7-DoF with a Robotiq 2F-85-like parallel gripper.

Sources: Kinova Gen3 user guide, classic DH table of the 7-DoF arm (base frame flipped by pi
about x, then the rows below; d in metres as the guide writes them, e.g. -(0.1564 + 0.1284)),
actuator limits (joints 2, 4, 6 limited to +-128.9, +-147.8, +-120.3 deg; joints 1, 3, 5, 7 are
continuous in hardware and bounded at +-2 pi here so IK never winds up; 80 deg/s large and
70 deg/s small actuators) and link masses of Kinova's URDF. The gripper is a simplified 2F-85:
0.085 m stroke, fingers along the interface x axis, TCP 0.15 m from the interface (our model's
pad centre, not a published number).
"""

from __future__ import annotations

import numpy as np

from .description import ArmDescription, GripperDescription
from .kinematics import ClassicDH, chain_from_classic_dh, rot_x

GEN3_BASE = rot_x(np.pi)
GEN3_DH = [
    ClassicDH(a=0.0, d=-(0.1564 + 0.1284), alpha=np.pi / 2, theta_offset=0.0),
    ClassicDH(a=0.0, d=-(0.0054 + 0.0064), alpha=np.pi / 2, theta_offset=np.pi),
    ClassicDH(a=0.0, d=-(0.2104 + 0.2104), alpha=np.pi / 2, theta_offset=np.pi),
    ClassicDH(a=0.0, d=-(0.0064 + 0.0064), alpha=np.pi / 2, theta_offset=np.pi),
    ClassicDH(a=0.0, d=-(0.2084 + 0.1059), alpha=np.pi / 2, theta_offset=np.pi),
    ClassicDH(a=0.0, d=0.0, alpha=np.pi / 2, theta_offset=np.pi),
    ClassicDH(a=0.0, d=-(0.1059 + 0.0615), alpha=np.pi, theta_offset=np.pi),
]

_CONTINUOUS = [-2 * np.pi, 2 * np.pi]
GEN3_JOINT_LIMITS = np.array(
    [
        _CONTINUOUS,
        np.deg2rad([-128.9, 128.9]),
        _CONTINUOUS,
        np.deg2rad([-147.8, 147.8]),
        _CONTINUOUS,
        np.deg2rad([-120.3, 120.3]),
        _CONTINUOUS,
    ]
)
GEN3_VELOCITY_LIMITS = np.deg2rad([80.0, 80.0, 80.0, 80.0, 70.0, 70.0, 70.0])
GEN3_TORQUE_LIMITS = np.array([39.0, 39.0, 39.0, 39.0, 9.0, 9.0, 9.0])
GEN3_LINK_MASSES = np.array([1.3773, 1.1636, 1.1636, 0.9302, 0.6781, 0.6781, 0.5006])

# Top-down pose above the table:
# TCP at (0.45, 0, 0.40) m, approach straight down, fingers closing along world y.
GEN3_HOME = np.array([0.0018, 0.3332, 3.1422, -1.1261, -0.0002, -1.6822, -1.5684])


def kinova_gen3_description() -> ArmDescription:
    bodies, flange = chain_from_classic_dh(GEN3_BASE, GEN3_DH)
    return ArmDescription(
        name="kinova_gen3",
        bodies=bodies,
        flange=flange,
        joint_limits=GEN3_JOINT_LIMITS,
        velocity_limits=GEN3_VELOCITY_LIMITS,
        torque_limits=GEN3_TORQUE_LIMITS,
        link_masses=GEN3_LINK_MASSES,
        link_radii=np.array([0.055, 0.055, 0.05, 0.05, 0.045, 0.045, 0.045]),
        base_height=0.15,
        base_radius=0.06,
        kp=np.array([2000.0, 2000.0, 2000.0, 2000.0, 500.0, 500.0, 500.0]),
        kv=np.array([80.0, 80.0, 80.0, 80.0, 20.0, 20.0, 20.0]),  # ~0.04 kp: no overshoot, little lag
        joint_damping=0.5,
        joint_armature=0.1,
        home=GEN3_HOME,
        gripper=GripperDescription(
            mount=np.eye(4),
            closing_axis="x",
            max_opening=0.085,
            tcp_offset=0.15,
            finger_base=0.105,
            finger_tip=0.16,
            finger_width=0.022,
            pad_thickness=0.01,
            palm_half_size=(0.05, 0.025, 0.02),
            coupling_radius=0.04,
            mass=0.925,
            finger_mass=0.02,
            grip_force=100.0,
        ),
        link_rgba=(0.55, 0.57, 0.6, 1.0),
        joint_rgba=(0.1, 0.1, 0.1, 1.0),
    )
