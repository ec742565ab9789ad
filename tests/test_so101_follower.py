"""The planner's SO-101 radians <-> LeRobot 0.6.1's ``so101_follower``: the mapping, and LeRobot's own
``SO101Follower`` (calibration, send_action, get_observation) on a Python double of its Feetech bus."""

import numpy as np
import pytest
from lerobot.motors import MotorCalibration
from lerobot.robots.so_follower import SO101FollowerConfig
from so101_double import SO101ArmDouble, calibration_for, follower_on_double

from lerobot_a0.fixtures.planner_scenes import Box, render_box_scene
from lerobot_a0.hardware.so101 import ARM_MOTORS, SO101JointMap
from lerobot_a0.planner import geometry as g
from lerobot_a0.planner.execution import ActionExecutionPlanner
from lerobot_a0.robots import get_robot_spec
from lerobot_a0.robots.so101 import SO101_JAW_LIMITS, SO101_JOINT_LIMITS

TICK = 2 * np.pi / 4096  # one STS3215 encoder step, rad


@pytest.fixture
def connect(tmp_path, monkeypatch):
    """A connected follower on a double of the arm; LeRobot's calibration dialogue answered."""
    monkeypatch.setattr("builtins.input", lambda *args: "")
    followers = []

    def make(arm: SO101ArmDouble, use_degrees: bool = True):
        config = SO101FollowerConfig(
            port="double", id="a0", calibration_dir=tmp_path, use_degrees=use_degrees
        )
        follower = follower_on_double(config, arm)
        follower.connect()
        followers.append(follower)
        return follower

    yield make
    for follower in followers:
        if follower.is_connected:
            follower.disconnect()


# ---------------------------------------------------------------- the mapping alone
def test_radians_and_lerobot_degrees_round_trip_with_lerobots_4095_tick_degree():
    mapping = SO101JointMap()
    rng = np.random.default_rng(0)
    for q in rng.uniform(SO101_JOINT_LIMITS[:, 0], SO101_JOINT_LIMITS[:, 1], size=(50, 5)):
        positions = mapping.joint_positions(q)
        assert list(positions) == [f"{m}.pos" for m in ARM_MOTORS]
        np.testing.assert_allclose(mapping.joint_angles(positions), q, atol=1e-12)
    # LeRobot's "degree" is 1/4095 of its 4096-tick turn: 90 true degrees read 90.022.
    assert mapping.joint_positions(np.deg2rad([90.0, 0, 0, 0, 0]))["shoulder_pan.pos"] == pytest.approx(
        90.0 * 4096 / 4095
    )
    with pytest.raises(ValueError, match=r"\['elbow_flex'\].*outside the SO-101's limits"):
        mapping.joint_positions([0.0, 0.0, 2.0, 0.0, 0.0])


def test_the_range_mode_scales_by_each_calibrated_range():
    calibration = calibration_for(SO101ArmDouble())
    mapping = SO101JointMap(use_degrees=False, calibration=calibration)
    q = np.array([0.5, -0.4, 1.0, -1.2, 2.0])
    np.testing.assert_allclose(mapping.joint_angles(mapping.joint_positions(q)), q, atol=1e-12)
    # shoulder_pan's calibrated range is its +-1.91986 rad: the limit reads 100.
    pan = calibration["shoulder_pan"]
    half_range = (pan.range_max - pan.range_min) / 2 * TICK
    assert half_range == pytest.approx(1.91986, abs=TICK)
    full_left = {f"{m}.pos": 100.0 if m == "shoulder_pan" else 0.0 for m in ARM_MOTORS}
    assert mapping.joint_angles(full_left)[0] == pytest.approx(half_range)
    with pytest.raises(ValueError, match="calibration lacks"):
        SO101JointMap(use_degrees=False)


def test_gripper_commands_map_to_lerobots_0_closed_100_open():
    mapping, spec = SO101JointMap(), get_robot_spec("so101")
    assert mapping.gripper_position(0.0) == 100.0 and mapping.gripper_position(1.0) == 0.0
    action = mapping.action(np.array([*spec.home, 0.25]))
    assert action["gripper.pos"] == 75.0
    state = mapping.state(action)
    np.testing.assert_allclose(state[:5], spec.home, atol=1e-12)
    assert state[5] == pytest.approx(0.75 * spec.max_opening)


# ---------------------------------------------------------------- LeRobot's follower on the double
def test_lerobots_calibration_on_the_double_puts_the_urdf_zero_at_zero_degrees(connect, tmp_path):
    arm = SO101ArmDouble()  # posed at the URDF's zero: the "middle of the range" LeRobot asks for
    follower = connect(arm)
    assert follower.is_calibrated and (tmp_path / "a0.json").is_file()
    assert follower.calibration == calibration_for(arm)
    observation = follower.get_observation()
    # wrist_roll's range is the full turn 0..4095, whose middle is half a tick past the homing.
    for motor in ARM_MOTORS:
        assert observation[f"{motor}.pos"] == pytest.approx(0.0, abs=0.05), motor
    # Signs: turning each URDF joint by +0.3 rad reads +0.3 rad through the mapping.
    mapping = SO101JointMap()
    q = np.array([0.3, -0.3, 0.3, 0.3, -0.3])
    arm.set_joints(q)
    np.testing.assert_allclose(mapping.joint_angles(follower.get_observation()), q, atol=1.5 * TICK)
    # The jaw: LeRobot's 0..100 spans the jaw's -10..100 deg range, 0 closed.
    arm.set_joints(q, jaw=SO101_JAW_LIMITS[0])
    assert follower.get_observation()["gripper.pos"] == pytest.approx(0.0, abs=0.1)
    arm.set_joints(q, jaw=SO101_JAW_LIMITS[1])
    assert follower.get_observation()["gripper.pos"] == pytest.approx(100.0, abs=0.1)


@pytest.mark.parametrize("use_degrees", [True, False])
def test_send_action_reaches_the_double_and_get_observation_reads_it_back(connect, use_degrees):
    arm = SO101ArmDouble()
    follower = connect(arm, use_degrees)
    mapping = SO101JointMap(use_degrees=use_degrees, calibration=follower.calibration)
    q = np.array([0.4, -0.6, 0.9, 1.2, -1.5])
    sent = follower.send_action(mapping.action(np.array([*q, 1.0])))
    assert follower.bus.goal_writes == 6
    np.testing.assert_allclose(arm.joints(), q, atol=1.5 * TICK)  # the double's joints moved there
    observation = follower.get_observation()
    for key, value in sent.items():
        unit = 360 / 4095 if use_degrees or key == "gripper.pos" else 200 / 2000
        assert observation[key] == pytest.approx(value, abs=1.5 * unit), key
    np.testing.assert_allclose(mapping.joint_angles(observation), q, atol=1.5 * TICK)
    assert observation["gripper.pos"] == pytest.approx(0.0, abs=0.1)


@pytest.fixture(scope="module")
def box_scene():
    """A 3 cm cube and a plate 0.15-0.25 m in front of the SO-101, seen from 0.55 m away."""
    cube = Box((0.2, 0.05, 0.015), (0.015, 0.015, 0.015), rgba=(0.8, 0.1, 0.1, 1))
    plate = Box((0.18, -0.08, 0.004), (0.04, 0.04, 0.004), rgba=(0.95, 0.95, 0.95, 1))
    return render_box_scene([cube, plate], camera_position=(0.55, 0.0, 0.45), camera_target=(0.2, 0.0, 0.0))


# The SO-101 points its jaws straight down only below ~9 cm: shorter stand-offs than the defaults.
SO101_MOTION = {"approach_distance": 0.04, "retreat_distance": 0.04, "lift_height": 0.03, "clearance": 0.04}


def test_a_planned_pick_and_place_runs_through_the_follower_to_the_plans_final_pose(connect, box_scene):
    spec = get_robot_spec("so101")
    arm = SO101ArmDouble()
    follower = connect(arm)
    mapping = SO101JointMap()
    follower.send_action(mapping.action(np.array([*spec.home, 0.0])))  # to the ready pose, jaws open
    state = mapping.state(follower.get_observation())
    planner = ActionExecutionPlanner(robot="so101", fps=10, motion=SO101_MOTION)
    path = np.array([[0.2, 0.05, 0.03], [0.2, 0.0, 0.07], [0.18, -0.08, 0.04]])
    uv = g.project(path, box_scene.intrinsics, box_scene.extrinsics) / 224.0
    plan = planner.plan_episode(
        uv,
        box_scene.depth,
        box_scene.intrinsics,
        box_scene.extrinsics,
        state,
        "put the red cube on the plate",
    )
    assert plan.actions.shape[1] == 6
    np.testing.assert_allclose(plan.contact, [0.2, 0.05, 0.03], atol=0.003)
    assert plan.grasp.width == pytest.approx(0.03, abs=0.006)
    for step, action in enumerate(plan.actions):
        follower.send_action(mapping.action(action.astype(np.float64)))
        if step == plan.keyframe_step("close"):
            assert follower.get_observation()["gripper.pos"] == pytest.approx(0.0, abs=0.1)
    final = planner.robot.kinematics.forward(plan.actions[-1, :5].astype(np.float64))
    error = np.linalg.norm(arm.tcp_pose()[:3, 3] - final[:3, 3])
    assert error < 0.005, f"FK of the double's final joints is {error * 1e3:.2f} mm from the plan's"
    np.testing.assert_allclose(final[:3, 3], plan.keyframes[-1].position, atol=0.002)
    assert follower.get_observation()["gripper.pos"] == pytest.approx(100.0, abs=0.1)  # released


def test_a_calibration_file_from_an_earlier_session_is_reused(connect, tmp_path):
    first = connect(SO101ArmDouble())
    saved = dict(first.calibration)
    first.disconnect()
    again = connect(SO101ArmDouble())  # "Press ENTER to use provided calibration file"
    assert again.calibration == saved and again.is_calibrated
    assert isinstance(saved["gripper"], MotorCalibration)
