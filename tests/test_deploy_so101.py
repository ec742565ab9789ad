"""The ``a0_so101`` robot: the deployment loop driving LeRobot's own ``SO101Follower`` on a Python double
of its Feetech bus (no serial port). The key mapping, the refusals, ``lerobot-a0-deploy
--robot.type=a0_so101 --planner_robot=so101``, and a full recorded deployment whose measured end
pose must match the plan."""

import types
from unittest import mock

import draccus
import numpy as np
import pytest
from lerobot.robots import RobotConfig
from so101_double import (
    SO101ArmDouble,
    SO101BusDouble,
    calibration_for,
    follower_on_double,
)

from lerobot_a0.deploy import DeployError, Deployment, SafetyLimits, loop as deploy_loop
from lerobot_a0.deploy.cli import DeployConfig, make_planner, run
from lerobot_a0.deploy.loop import DeploySettings
from lerobot_a0.deploy.observation import load_camera_model
from lerobot_a0.deploy.recording import deployment_features, open_recording
from lerobot_a0.deploy.waypoints import GivenWaypoints
from lerobot_a0.fixtures.planner_scenes import Box, render_box_scene
from lerobot_a0.fixtures.rgbd_camera import scene_camera, write_calibration
from lerobot_a0.hardware import A0SO101, A0SO101Config
from lerobot_a0.hardware.so101 import SO101JointMap
from lerobot_a0.planner import geometry as g
from lerobot_a0.planner.execution import ActionExecutionPlanner
from lerobot_a0.robots import get_robot_spec
from lerobot_a0.robots.so101 import SO101_HOME, SO101_JAW_LIMITS

SPEC = get_robot_spec("so101", "builtin")
JOINT_KEYS = [f"{j}.pos" for j in SPEC.arm_joints]
TICK = 2 * np.pi / 4096  # one STS3215 encoder step, rad
SIZE = 160
TASK = "put the red cube on the plate"
# Cube top center (the contact), above it, the plate: 0.18-0.2 m in front of the base.
PATH = np.array([[0.2, 0.05, 0.03], [0.2, 0.0, 0.07], [0.18, -0.08, 0.04]])


@pytest.fixture(scope="module")
def scene():
    """A 3 cm cube and a plate in the SO-101's workspace, seen from 0.55 m away; the (u, v) of PATH."""
    cube = Box((0.2, 0.05, 0.015), (0.015, 0.015, 0.015), rgba=(0.8, 0.1, 0.1, 1))
    plate = Box((0.18, -0.08, 0.004), (0.04, 0.04, 0.004), rgba=(0.95, 0.95, 0.95, 1))
    view = render_box_scene(
        [cube, plate], size=SIZE, camera_position=(0.55, 0.0, 0.45), camera_target=(0.2, 0.0, 0.0)
    )
    uv = g.project(PATH, view.intrinsics, view.extrinsics) / SIZE
    assert ((uv > 0.05) & (uv < 0.95)).all()  # the whole path is in view
    return view, uv


def _save_calibration(folder, arm: SO101ArmDouble, robot_id: str = "a0") -> None:
    """The file `lerobot-calibrate` leaves behind, so the arm may start away from its middle pose."""
    with open(folder / f"{robot_id}.json", "w") as f, draccus.config_type("json"):
        draccus.dump(calibration_for(arm), f, indent=4)


@pytest.fixture
def make_robot(tmp_path, monkeypatch, scene):
    """An unconnected a0_so101 over LeRobot's follower on a double of the arm, at the ready pose with
    its jaws open and the scene camera; LeRobot's "use the calibration file?" answered yes."""
    monkeypatch.setattr("builtins.input", lambda *args: "")
    robots = []

    def make(use_degrees: bool = True, **config):
        arm = SO101ArmDouble(joints=SO101_HOME, jaw=SO101_JAW_LIMITS[1])
        _save_calibration(tmp_path, arm)
        config = A0SO101Config(
            port="double", id="a0", calibration_dir=tmp_path, use_degrees=use_degrees, **config
        )
        camera = scene_camera(scene[0], serial="scene-0001")
        robot = A0SO101(config, follower=follower_on_double(config, arm), cameras={"front": camera})
        robots.append(robot)
        return robot, arm

    yield make
    for robot in robots:
        if robot.is_connected:
            robot.disconnect()


@pytest.fixture
def no_wait(monkeypatch):
    """The loop's pacing sleeps skipped: the double reaches each target at once."""
    clock = types.SimpleNamespace(
        perf_counter=deploy_loop.time.perf_counter, time_ns=deploy_loop.time.time_ns, sleep=lambda s: None
    )
    monkeypatch.setattr(deploy_loop, "time", clock)


# ---------------------------------------------------------------- the mapping of keys
@pytest.mark.parametrize("use_degrees", [True, False])
def test_observation_and_action_keys_are_the_planners_in_radians(make_robot, use_degrees):
    robot, arm = make_robot(use_degrees)
    assert list(robot.action_features) == [*JOINT_KEYS, "gripper.close"]
    assert robot.observation_features == {
        **dict.fromkeys(JOINT_KEYS, float),
        "gripper.width": float,
        "front": (SIZE, SIZE, 3),
        "front_depth": (SIZE, SIZE, 1),
    }
    robot.connect()
    assert robot.is_connected and robot.follower.calibration == calibration_for(arm)
    observation = robot.get_observation()
    assert set(observation) == set(robot.observation_features)
    np.testing.assert_allclose([observation[k] for k in JOINT_KEYS], SO101_HOME, atol=1.5 * TICK)
    assert observation["gripper.width"] == pytest.approx(SPEC.max_opening, abs=1e-3)  # jaws open
    assert observation["front"].shape == (SIZE, SIZE, 3) and observation["front_depth"].dtype == np.uint16

    q = np.array([0.4, -0.6, 0.9, 1.2, -1.5])
    sent = robot.send_action({**dict(zip(JOINT_KEYS, q, strict=True)), "gripper.close": 1.0})
    assert list(sent) == list(robot.action_features)
    np.testing.assert_allclose([sent[k] for k in JOINT_KEYS], q, atol=1e-9)
    assert sent["gripper.close"] == pytest.approx(1.0)
    np.testing.assert_allclose(arm.joints(), q, atol=1.5 * TICK)  # the double's joints went there
    raw = robot.follower.get_observation()
    assert raw["gripper.pos"] == pytest.approx(0.0, abs=0.1)  # LeRobot's 0 = closed
    mapping = SO101JointMap(use_degrees=use_degrees, calibration=robot.follower.calibration)
    np.testing.assert_allclose(
        [robot.get_observation()[k] for k in JOINT_KEYS], mapping.joint_angles(raw), atol=1e-12
    )


def test_bad_actions_and_a_follower_of_another_robot_are_refused(make_robot):
    robot, arm = make_robot()
    robot.connect()
    home = dict(zip(JOINT_KEYS, SO101_HOME, strict=True))
    writes = robot.follower.bus.goal_writes
    with pytest.raises(KeyError, match=r"lacks \['gripper.close'\]"):
        robot.send_action(home)
    with pytest.raises(ValueError, match=r"\['elbow_flex'\].*outside the SO-101's limits"):
        robot.send_action({**home, JOINT_KEYS[2]: 2.0, "gripper.close": 0.0})
    with pytest.raises(ValueError, match="NaN"):
        robot.send_action({**home, JOINT_KEYS[0]: float("nan"), "gripper.close": 0.0})
    assert robot.follower.bus.goal_writes == writes  # nothing reached the motors

    other = types.SimpleNamespace(action_features={"joint_1.pos": float, "gripper.pos": float})
    with pytest.raises(ValueError, match=r"not an SO-101 follower: its actions lack \['shoulder_pan.pos'"):
        A0SO101(A0SO101Config(port="double", calibration_dir=robot.calibration_dir), follower=other)


def test_a_planner_for_another_robot_is_refused_before_anything_moves(make_robot, scene, tmp_path):
    robot, _ = make_robot()
    write_calibration(scene[0], tmp_path / "calib.json")
    with pytest.raises(DeployError, match=r"lack \['panda_joint1.pos'.*--planner_robot"):
        Deployment(
            robot,
            ActionExecutionPlanner(robot="panda"),
            load_camera_model(tmp_path / "calib.json", "scene-0001"),
            GivenWaypoints(scene[1]),
            DeploySettings(task=TASK),
        )


# ---------------------------------------------------------------- the command line
def test_the_cli_builds_a0_so101_with_the_so101_planner_and_dry_runs(tmp_path, scene, monkeypatch):
    from lerobot.robots.utils import make_robot_from_config

    view, uv = scene
    write_calibration(view, tmp_path / "calib.json")
    args = [
        "--robot.type=a0_so101",
        "--robot.port=/dev/ttyACM0",
        "--robot.id=a0",
        f"--robot.calibration_dir={tmp_path}",
        "--planner_robot=so101",
        f"--calibration={tmp_path / 'calib.json'}",
        f"--waypoints={uv.tolist()}",
        f"--task={TASK}",
        f"--output={tmp_path / 'run'}",
        "--camera_serial=scene-0001",
        "--dry_run=true",
    ]
    config = draccus.parse(config_class=DeployConfig, args=args)
    assert type(config.robot) is A0SO101Config and RobotConfig.get_choice_class("a0_so101") is A0SO101Config
    planner = make_planner(config)
    assert planner.robot.spec.name == "so101" and planner.motion.approach_distance == 0.04  # short stand-offs

    monkeypatch.setattr("builtins.input", lambda *args: "")
    arm = SO101ArmDouble(joints=SO101_HOME, jaw=SO101_JAW_LIMITS[1])
    _save_calibration(tmp_path, arm)
    buses = []

    def bus(port, motors, calibration=None, protocol_version=0):
        buses.append(SO101BusDouble(port, motors, calibration, protocol_version, arm=arm))
        return buses[-1]

    # LeRobot's own factory builds the robot from the parsed config; only the bus is the double.
    with mock.patch("lerobot.robots.so_follower.so_follower.FeetechMotorsBus", bus):
        robot = make_robot_from_config(config.robot)
    assert isinstance(robot, A0SO101)
    robot.follower.cameras = {"front": scene_camera(view, serial="scene-0001")}
    assert run(config, robot=robot) == 0
    assert (tmp_path / "run_previews" / "episode_000.png").is_file() and not (tmp_path / "run").exists()
    assert buses[0].goal_writes == 0 and not robot.is_connected  # planned, drawn, never moved
    np.testing.assert_allclose(arm.joints(), SO101_HOME, atol=1e-12)


# ---------------------------------------------------------------- the full deployment
def test_a_deployment_through_lerobots_follower_ends_at_the_planned_pose(
    make_robot, scene, tmp_path, no_wait
):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    view, uv = scene
    write_calibration(view, tmp_path / "calib.json")
    robot, arm = make_robot()
    # As lerobot-a0-deploy builds it: planned within the safety check's joint-speed limit.
    planner = ActionExecutionPlanner(
        robot="so101", fps=10, velocity_fraction=0.95 * SafetyLimits().velocity_fraction
    )
    robot.connect()
    writer = None
    try:
        deployment = Deployment(
            robot,
            planner,
            load_camera_model(tmp_path / "calib.json", robot.cameras["front"].serial_number),
            GivenWaypoints(uv),
            DeploySettings(task=TASK, yes=True, settle_s=0.5),
            SafetyLimits(),
            preview_dir=tmp_path / "previews",
        )
        names = list(robot.action_features)
        writer = open_recording(
            tmp_path / "run",
            "local/so101_double",
            10,
            deployment_features("front", SIZE, SIZE, len(uv), [*JOINT_KEYS, "gripper.width"], names),
            robot.name,
        )
        deployment.writer = writer
        report = deployment.run_episode(0)
        raw = robot.follower.get_observation()  # LeRobot's own reading of the double's encoders
        measured_q = robot.mapping.joint_angles(raw)
    finally:
        if writer is not None:
            writer.close()
        robot.disconnect()
    assert report.executed and report.steps_sent == len(report.plan.actions) > 30
    np.testing.assert_allclose(report.plan.contact, PATH[0], atol=0.003)

    kinematics = planner.robot.kinematics
    planned = kinematics.forward(report.planned_final_joints)
    error = np.linalg.norm(kinematics.forward(measured_q)[:3, 3] - planned[:3, 3])
    print(f"end pose error: FK of the follower's measured joints {error * 1e3:.2f} mm")
    assert error < 0.005
    assert np.linalg.norm(arm.tcp_pose()[:3, 3] - planned[:3, 3]) < 0.005  # the double's true TCP
    np.testing.assert_allclose(planned[:3, 3], report.plan.keyframes[-1].position, atol=0.002)

    dataset = LeRobotDataset("local/so101_double", root=tmp_path / "run")
    assert dataset.meta.total_frames == report.steps_sent
    # The measured jaw, frame by frame: open, closed on the cube's spot (no object: fully), reopened.
    width = np.asarray(dataset.hf_dataset["observation.state"])[:, -1]
    closed = np.nonzero(width < 1e-3)[0]
    assert width[0] == pytest.approx(SPEC.max_opening, abs=1e-3) and closed.size > 0
    assert width[closed[-1] + 1 :].max() == pytest.approx(SPEC.max_opening, abs=1e-3)
    assert raw["gripper.pos"] == pytest.approx(100.0, abs=0.1)  # released, LeRobot's 100 = open
