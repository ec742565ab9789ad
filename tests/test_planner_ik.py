"""mink IK on both robots' MJCF: reachable targets within 2 mm, clear failures, no joint jumps."""

import numpy as np
import pytest
from robot_checks import assert_reaches_nearby_targets

from lerobot_a0.planner.ik import JointJumpError, UnreachablePoseError
from lerobot_a0.planner.robot import load_robot

ROBOTS = ["panda", "kinova_gen3"]


@pytest.fixture(scope="module", params=ROBOTS)
def robot(request):
    return load_robot(request.param)


def test_reachable_targets_are_reached_within_2mm(robot):
    assert_reaches_nearby_targets(robot, count=20)


def test_following_a_path_stays_within_limits_and_velocity(robot):
    kin = robot.kinematics
    start = kin.forward(robot.spec.home)
    dt = 0.1
    poses = []
    for s in np.linspace(0, 1, 30)[1:]:
        pose = start.copy()
        pose[:3, 3] = start[:3, 3] + s * np.array([0.15, 0.2, -0.15])
        poses.append(pose)
    joints, owner = kin.follow(robot.spec.home, np.array(poses), dt)
    assert len(joints) >= len(poses) and owner[-1] == len(poses) - 1
    steps = np.abs(np.diff(np.vstack([robot.spec.home, joints]), axis=0))
    assert np.all(steps <= robot.spec.velocity_limits * dt + 1e-9)
    assert np.all(joints >= kin.lower - 1e-6) and np.all(joints <= kin.upper + 1e-6)
    np.testing.assert_allclose(kin.forward(joints[-1])[:3, 3], poses[-1][:3, 3], atol=0.002)


def test_a_fast_step_is_slowed_down_not_jumped(robot):
    kin = robot.kinematics
    start = kin.forward(robot.spec.home)
    far = start.copy()
    far[:3, 3] += [0.1, -0.15, -0.1]  # reachable, but far too fast for one 0.05 s step
    joints, owner = kin.follow(robot.spec.home, far[None], 0.05)
    assert len(joints) > 1 and set(owner) == {0}
    steps = np.abs(np.diff(np.vstack([robot.spec.home, joints]), axis=0))
    assert np.all(steps <= robot.spec.velocity_limits * 0.05 + 1e-9)


def test_an_unreachable_pose_names_the_keyframe_and_the_residual(robot):
    kin = robot.kinematics
    target = kin.forward(robot.spec.home)
    target[:3, 3] = [1.6, 0.0, 0.3]  # beyond either arm's reach
    with pytest.raises(
        UnreachablePoseError,
        match=r"keyframe 'grasp': the TCP cannot reach \[1\.6, 0\.0, 0\.3\] \(residual \d+\.\d mm",
    ):
        kin.follow(robot.spec.home, target[None], 0.1, labels=["keyframe 'grasp'"])


def test_a_branch_switch_is_refused():
    robot = load_robot("panda")
    kin = robot.kinematics
    kin.settings.max_subdivisions = 1  # no slowing down allowed: the step must be refused
    try:
        target = kin.forward(robot.spec.home)
        target[:3, 3] += [0.2, 0.2, -0.2]
        with pytest.raises(
            JointJumpError, match=r"pose 0: joint panda_joint\d would move .* rad in one 0\.050 s step"
        ):
            kin.follow(robot.spec.home, target[None], 0.05)
    finally:
        kin.settings.max_subdivisions = 16


def test_start_state_outside_the_joint_limits_is_reported(robot):
    q = robot.spec.home.copy()
    q[3] = 10.0
    with pytest.raises(ValueError, match="outside their limits.*raw joint positions in action order"):
        robot.kinematics.follow(q, robot.kinematics.forward(robot.spec.home)[None], 0.1)
