"""SO-101 follower arm (TheRobotStudio SO-ARM100 project, LeRobot's ``so101_follower``): 5 joints + jaw.

Sources, written here as numbers:
* joint origins, axes and limits: TheRobotStudio/SO-ARM100 ``Simulation/SO101/so101_new_calib.urdf``
  (commit fda892c). Every joint turns about its child link's z; the URDF's 3.14159 and 1.5708 are
  pi and pi/2 rounded, written as such; its 1e-16 entries as 0. The "new calibration" puts each
  joint's zero at the middle of its range, which is the pose LeRobot's calibration asks for.
* the TCP is the URDF's ``gripper_frame_link`` (the frame LeRobot's SO-101 kinematics targets):
  its z points out between the jaws (the approach) and the moving jaw swings along its x (the
  closing direction), as this package's TCP convention wants.
* link masses from the URDF's inertials; servo gains and torque range from the same repository's
  ``so101_new_calib.xml`` (STS3215 class: kp 998.22, kv 2.731, +-2.94 N m = 30 kg cm at 12 V).
* velocity limit: half the STS3215's no-load speed (0.22 s / 60 deg = 4.76 rad/s at 12 V), as the
  servo slows under load. The URDF's ``velocity="10"`` is a placeholder.

The jaw is a rotary jaw (URDF joint ``gripper``, -10 .. 100 deg); the planner's parallel gripper
stands in for it: pads 6 cm apart when open, which the jaw reaches at ~45 deg of its 110 deg travel,
so the real jaw opens at least that wide. Shapes are primitive (capsules, boxes): the kinematics
are the URDF's, the looks are not. The simulator does not run this arm (planner and drivers only).
"""

from __future__ import annotations

import numpy as np

from .description import ArmDescription, GripperDescription
from .kinematics import UrdfOrigin, chain_from_urdf, rot_y, translate

SO101_JOINT_NAMES = ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll")

# <origin xyz rpy> of each joint in its parent link (base_link, shoulder, upper_arm, lower_arm, wrist).
SO101_JOINTS = [
    UrdfOrigin(xyz=(0.0388353, -8.97657e-09, 0.0624), rpy=(np.pi, 0.0, -np.pi)),
    UrdfOrigin(xyz=(-0.0303992, -0.0182778, -0.0542), rpy=(-np.pi / 2, -np.pi / 2, 0.0)),
    UrdfOrigin(xyz=(-0.11257, -0.028, 0.0), rpy=(0.0, 0.0, np.pi / 2)),
    UrdfOrigin(xyz=(-0.1349, 0.0052, 0.0), rpy=(0.0, 0.0, -np.pi / 2)),
    UrdfOrigin(xyz=(0.0, -0.0611, 0.0181), rpy=(np.pi / 2, 0.0486795, np.pi)),
]
# gripper_frame_joint (fixed): the TCP in the gripper link (the wrist_roll's child).
SO101_TCP = UrdfOrigin(xyz=(-0.0079, -0.000218121, -0.0981274), rpy=(0.0, np.pi, 0.0))
SO101_TCP_OFFSET = 0.0981274  # TCP depth along the approach, from the plane of the wrist_roll output
# The moving jaw's joint ("gripper") in the gripper link and its range (rad); 0 .. 100 on LeRobot's bus.
SO101_JAW = UrdfOrigin(xyz=(0.0202, 0.0188, -0.0234), rpy=(np.pi / 2, 0.0, 0.0))
SO101_JAW_LIMITS = (-0.174533, 1.74533)

SO101_JOINT_LIMITS = np.array(
    [
        [-1.91986, 1.91986],
        [-1.74533, 1.74533],
        [-1.69, 1.69],
        [-1.65806, 1.65806],
        [-2.74385, 2.84121],
    ]
)
SO101_VELOCITY_LIMITS = np.full(5, 2.38)
SO101_TORQUE_LIMITS = np.full(5, 2.94)
SO101_LINK_MASSES = np.array([0.100006, 0.103, 0.104, 0.079, 0.087])
SO101_MAX_OPENING = 0.06

# Top-down pose above the table, solved once with this model's IK and rounded (tests check it):
# TCP at (0.20, 0, 0.07) m, approach straight down. Unlike the 7-joint arms its jaws close along
# world x: that puts wrist_roll mid-range (0.046 rad), so from home the jaws turn 90 deg either way
# without meeting the roll's 40 deg dead zone, and every closing direction of a top-down grasp is
# reachable (the planner orients each grasp within 90 deg of the start). The arm points its jaws
# straight down only up to ~9 cm above the table at 0.2 m out (wrist_flex stops at 95 deg).
SO101_HOME = np.array([-0.0024, -0.2118, 0.2749, 1.5077, 0.0461])
# Reach: the TCP's largest distance from the shoulder_pan axis at the shoulder_lift's height
# (0.4408 m, maximised over the joint limits on this model; rounded up).
SO101_REACH_CENTER = (0.0388353, 0.0, 0.1166)
SO101_REACH = 0.441
# 5 joints cannot hold every 6-D pose: the IK weighs the turn about the approach a tenth of the
# other rotations, so the approach wins; the turn is reached anyway wherever the arm can reach
# the approach, since wrist_roll turns the jaws about an axis parallel to it (offset 7.9 mm).
SO101_APPROACH_YAW_COST = 0.1


def so101_flange() -> np.ndarray:
    """The flange in the gripper link: on the TCP's line, in the plane of the wrist_roll output, with
    the TCP's axes, so the hand frame (and the planner's palm) lines up with the jaws and the TCP
    lands exactly on the URDF's gripper_frame_link ``SO101_TCP_OFFSET`` further along z."""
    x, y, _ = SO101_TCP.xyz
    return translate(x, y, 0.0) @ rot_y(np.pi)


def so101_description() -> ArmDescription:
    bodies, _ = chain_from_urdf(SO101_JOINTS, SO101_TCP)
    return ArmDescription(
        name="so101",
        bodies=bodies,
        flange=so101_flange(),
        joint_limits=SO101_JOINT_LIMITS,
        velocity_limits=SO101_VELOCITY_LIMITS,
        torque_limits=SO101_TORQUE_LIMITS,
        link_masses=SO101_LINK_MASSES,
        link_radii=np.array([0.022, 0.02, 0.018, 0.016, 0.016]),
        base_height=0.06,
        base_radius=0.045,
        kp=np.full(5, 998.22),
        kv=np.full(5, 2.731),
        joint_damping=0.60,
        joint_armature=0.028,
        home=SO101_HOME,
        approach_yaw_cost=SO101_APPROACH_YAW_COST,
        reach_center=SO101_REACH_CENTER,
        reach=SO101_REACH,
        gripper=GripperDescription(
            mount=np.eye(4),
            closing_axis="x",
            max_opening=SO101_MAX_OPENING,
            tcp_offset=SO101_TCP_OFFSET,
            finger_base=0.058,
            finger_tip=0.108,  # the jaw tips reach 1 cm past the TCP
            finger_width=0.02,
            pad_thickness=0.008,
            palm_half_size=(0.024, 0.02, 0.014),
            coupling_radius=0.02,
            mass=0.087,
            finger_mass=0.006,  # the moving jaw is 0.012 kg, split over the two pads
            grip_force=10.0,
            rgba=(1.0, 0.82, 0.12, 1.0),
        ),
        link_rgba=(1.0, 0.82, 0.12, 1.0),
        joint_rgba=(0.1, 0.1, 0.1, 1.0),
    )
