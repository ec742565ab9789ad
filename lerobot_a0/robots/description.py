"""What the built-in robot models are made of: an arm (DH-derived link poses, limits, masses, servo
gains) and a parallel gripper, in numbers; `robots.mjcf` builds the MuJoCo model from them.

The helper sites' group and the TCP frame are conventions every robot model shares (`robots`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

HELPER_SITE_GROUP = 4  # groups >= 3 are hidden from renders (and from depth) by default


@dataclass(frozen=True)
class GripperDescription:
    """A parallel gripper mounted on the flange; lengths in meters along the hand's z (approach)."""

    mount: np.ndarray  # hand frame relative to the flange (4x4)
    closing_axis: str  # "x" or "y": the hand axis along which the fingers move
    max_opening: float  # distance between the finger pads when fully open
    tcp_offset: float  # TCP (center between the pads) along hand z
    finger_base: float  # where the fingers leave the palm, along hand z
    finger_tip: float  # end of the fingers, along hand z
    finger_width: float  # finger extent across the closing axis
    pad_thickness: float  # finger extent along the closing axis
    palm_half_size: tuple[float, float, float]  # palm box half extents (hand x, y, z); sits below finger_base
    coupling_radius: float  # cylinder between flange and palm
    mass: float  # palm + coupling
    finger_mass: float
    grip_force: float  # N each finger pushes with when closed on an object
    grip_stiffness: float = 2.0e4  # N/m per finger before the force limit is reached
    rgba: tuple[float, float, float, float] = (0.15, 0.15, 0.15, 1.0)


@dataclass(frozen=True)
class ArmDescription:
    """Everything `mjcf.add_arm` needs; see `robots.panda` / `robots.kinova_gen3` / `robots.so101` for
    the sources."""

    name: str
    bodies: list[np.ndarray]  # n body poses (n joints: 7, or 5 for the SO-101), each relative to its parent
    flange: np.ndarray  # flange pose relative to body n
    joint_limits: np.ndarray  # (n, 2) rad
    velocity_limits: np.ndarray  # (n,) rad/s (not enforced by the simulator; for planners)
    torque_limits: np.ndarray  # (n,) N m, the servo force range
    link_masses: np.ndarray  # (n,) kg
    link_radii: np.ndarray  # (n,) m, capsule radius of each link
    base_height: float  # height of the static base column
    base_radius: float
    kp: np.ndarray  # (n,) servo stiffness N m/rad
    kv: np.ndarray  # (n,) servo damping N m s/rad
    joint_damping: float
    joint_armature: float
    home: np.ndarray  # (n,) rad
    gripper: GripperDescription
    # The IK's weight on the turn about the approach axis (1: the full pose). An arm with fewer than
    # 6 joints cannot hold every pose; below 1 the approach axis wins when both cannot be met.
    approach_yaw_cost: float = 1.0
    # Where the arm's reach is measured from (a point on the first joint's axis, base frame) and the
    # farthest the TCP gets from it (m): named in "cannot reach" errors. None: not stated.
    reach_center: tuple[float, float, float] | None = None
    reach: float | None = None
    link_rgba: tuple[float, float, float, float] = (0.9, 0.9, 0.9, 1.0)
    joint_rgba: tuple[float, float, float, float] = (0.25, 0.25, 0.25, 1.0)
    names: dict[str, str] = field(default_factory=dict)


def joint_name(arm: str, index: int) -> str:
    return f"{arm}_joint{index}"


def actuator_name(arm: str, index: int) -> str:
    return f"{arm}_actuator{index}"


def tcp_frame(g: GripperDescription) -> np.ndarray:
    """The TCP in the hand frame (4x4): x = finger-closing direction, z = approach (out of the hand)."""
    closing = np.array([1.0, 0.0, 0.0]) if g.closing_axis == "x" else np.array([0.0, 1.0, 0.0])
    tcp = np.eye(4)
    tcp[:3, :3] = np.column_stack([closing, np.cross([0.0, 0.0, 1.0], closing), [0.0, 0.0, 1.0]])
    tcp[2, 3] = g.tcp_offset
    return tcp
