"""Franka Emika Panda (FR3-compatible kinematics) with the Franka Hand.

Sources (Franka's published robot parameters, "Denavit-Hartenberg parameters" and "Limits for
Panda" in the FCI documentation):
* modified DH table below (a, d, alpha), flange 0.107 m after joint 7;
* the Franka Hand is mounted at -pi/4 about the flange z axis; fingers move along the hand's y
  axis, 0.08 m maximum opening, TCP 0.1034 m from the flange;
* joint position, velocity and torque limits as published.
Link masses follow franka_description's URDF; shapes are primitive capsules.
"""

from __future__ import annotations

import numpy as np

from .description import ArmDescription, GripperDescription
from .kinematics import ModifiedDH, chain_from_modified_dh, rot_z

PANDA_DH = [
    ModifiedDH(a=0.0, d=0.333, alpha=0.0),
    ModifiedDH(a=0.0, d=0.0, alpha=-np.pi / 2),
    ModifiedDH(a=0.0, d=0.316, alpha=np.pi / 2),
    ModifiedDH(a=0.0825, d=0.0, alpha=np.pi / 2),
    ModifiedDH(a=-0.0825, d=0.384, alpha=-np.pi / 2),
    ModifiedDH(a=0.0, d=0.0, alpha=np.pi / 2),
    ModifiedDH(a=0.088, d=0.0, alpha=np.pi / 2),
]
PANDA_FLANGE = ModifiedDH(a=0.0, d=0.107, alpha=0.0)

PANDA_JOINT_LIMITS = np.array(
    [
        [-2.8973, 2.8973],
        [-1.7628, 1.7628],
        [-2.8973, 2.8973],
        [-3.0718, -0.0698],
        [-2.8973, 2.8973],
        [-0.0175, 3.7525],
        [-2.8973, 2.8973],
    ]
)
PANDA_VELOCITY_LIMITS = np.array([2.1750, 2.1750, 2.1750, 2.1750, 2.6100, 2.6100, 2.6100])
PANDA_TORQUE_LIMITS = np.array([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0])
PANDA_LINK_MASSES = np.array([2.74, 2.74, 2.38, 2.43, 3.5, 1.47, 0.45])

# Top-down "ready" pose above the table:
# TCP at (0.45, 0, 0.40) m, approach straight down, fingers closing along world y.
PANDA_HOME = np.array([0.0, -0.3407, 0.0, -2.2456, 0.0, 1.9050, np.pi / 4])


def panda_description() -> ArmDescription:
    bodies, flange = chain_from_modified_dh(PANDA_DH, PANDA_FLANGE)
    return ArmDescription(
        name="panda",
        bodies=bodies,
        flange=flange,
        joint_limits=PANDA_JOINT_LIMITS,
        velocity_limits=PANDA_VELOCITY_LIMITS,
        torque_limits=PANDA_TORQUE_LIMITS,
        link_masses=PANDA_LINK_MASSES,
        link_radii=np.array([0.065, 0.065, 0.06, 0.06, 0.055, 0.05, 0.045]),
        base_height=0.25,
        base_radius=0.07,
        kp=np.array([4500.0, 4500.0, 3500.0, 3500.0, 2000.0, 2000.0, 2000.0]),
        kv=np.array([180.0, 180.0, 140.0, 140.0, 80.0, 80.0, 80.0]),  # ~0.04 kp: no overshoot, little lag
        joint_damping=1.0,
        joint_armature=0.1,
        home=PANDA_HOME,
        gripper=GripperDescription(
            mount=rot_z(-np.pi / 4),
            closing_axis="y",
            max_opening=0.08,
            tcp_offset=0.1034,
            finger_base=0.0584,
            finger_tip=0.1094,
            finger_width=0.02,
            pad_thickness=0.012,
            palm_half_size=(0.025, 0.095, 0.028),
            coupling_radius=0.04,
            mass=0.73,
            finger_mass=0.015,
            grip_force=70.0,
            rgba=(0.92, 0.92, 0.92, 1.0),
        ),
        link_rgba=(0.95, 0.95, 0.95, 1.0),
        joint_rgba=(0.2, 0.2, 0.22, 1.0),
    )
