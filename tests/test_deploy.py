"""lerobot-a0-deploy on a fake robot (no franky, no hardware): a full run recorded as a dataset, the
safety checks, Ctrl-C, and the refusals (calibration serial, output folder, missing depth)."""

import sys
import types

import numpy as np
import pytest

from lerobot_a0.deploy import DeployError, SafetyError, SafetyLimits, loop as deploy_loop
from lerobot_a0.deploy.cli import DeployConfig, run
from lerobot_a0.deploy.observation import load_camera_model
from lerobot_a0.deploy.safety import check_chunk
from lerobot_a0.deploy.waypoints import CheckpointWaypoints, GivenWaypoints
from lerobot_a0.fixtures.rgbd_camera import pick_and_place_scene, scene_camera, write_calibration
from lerobot_a0.hardware.franka import (
    FR3_JOINT_LIMITS,
    FrankaFranky,
    FrankaFrankyConfig,
    hardware_joint_limits,
)
from lerobot_a0.planner.execution import ActionExecutionPlanner
from lerobot_a0.robots import get_robot_spec

SPEC = get_robot_spec("panda", "builtin")
START_Q = np.array([0.0, 0.0, 0.0, -1.57, 0.0, 1.57, 0.785])  # franky-sim's start pose
TASK = "pick up the red cube"


class FakeRobot:
    """A LeRobot-shaped robot that reaches every joint target at once; Ctrl-C at ``interrupt_at``."""

    name = "fake_panda"

    def __init__(self, camera, interrupt_at=None):
        self.cameras = {"front": camera}
        self.q = START_Q.copy()
        self.sent, self.stops, self.disconnects, self.connected = [], 0, 0, False
        self.interrupt_at = interrupt_at

    @property
    def action_features(self):
        return {**{f"{j}.pos": float for j in SPEC.arm_joints}, "gripper.close": float}

    def connect(self):
        self.connected = True
        self.cameras["front"].connect()

    def get_observation(self):
        camera = self.cameras["front"]
        return {
            **{f"{j}.pos": float(q) for j, q in zip(SPEC.arm_joints, self.q, strict=True)},
            "gripper.width": 0.08,
            "front": camera.read_latest(),
            "front_depth": camera.read_latest_depth(),
        }

    def send_action(self, action):
        if self.interrupt_at is not None and len(self.sent) == self.interrupt_at:
            raise KeyboardInterrupt
        self.sent.append(dict(action))
        self.q = np.array([action[f"{j}.pos"] for j in SPEC.arm_joints])
        return action

    def stop(self):
        self.stops += 1

    def disconnect(self):
        self.disconnects += 1
        self.connected = False


@pytest.fixture(scope="module")
def scene():
    return pick_and_place_scene(size=160)


@pytest.fixture(scope="module")
def planner():
    return ActionExecutionPlanner(robot="panda", fps=10)


@pytest.fixture
def no_wait(monkeypatch):
    """The loop's pacing sleeps skipped: the fake robot needs no time to move."""
    clock = types.SimpleNamespace(
        perf_counter=deploy_loop.time.perf_counter, time_ns=deploy_loop.time.time_ns
    )
    clock.sleep = lambda seconds: None
    monkeypatch.setattr(deploy_loop, "time", clock)


def _config(tmp_path, scene, **overrides):
    view, waypoints = scene
    calibration = tmp_path / "calib.json"
    if not calibration.exists():
        write_calibration(view, calibration, serial=overrides.pop("calibration_serial", "scene-0001"))
    fields = {
        "robot": FrankaFrankyConfig(robot_ip="127.0.0.1"),  # unused: the tests pass their robot
        "calibration": calibration,
        "task": TASK,
        "output": tmp_path / "run",
        "waypoints": waypoints.tolist(),
        "yes": True,
        "settle_s": 0.0,
    }
    fields.update(overrides)
    return DeployConfig(**fields)


def test_a_run_executes_the_plan_and_records_it(tmp_path, scene, no_wait, capsys):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    robot = FakeRobot(scene_camera(scene[0]))
    assert run(_config(tmp_path, scene), robot=robot) == 0
    assert robot.stops >= 1 and robot.disconnects == 1  # stopped and disconnected at the end too
    assert "executed" in capsys.readouterr().out
    dataset = LeRobotDataset("local/a0_deploy", root=tmp_path / "run")
    assert dataset.meta.total_episodes == 1 and len(dataset) == len(robot.sent) > 20
    frame = dataset[len(dataset) - 1]
    assert tuple(frame["observation.depth"].shape) == (160, 160)
    assert frame["observation.depth"].max() > 0.5  # metres (uint16 mm converted)
    np.testing.assert_allclose(frame["observation.waypoints"].numpy(), scene[1], atol=1e-6)
    recorded = dataset.hf_dataset["action"]
    sent = np.array([[a[f"{j}.pos"] for j in SPEC.arm_joints] + [a["gripper.close"]] for a in robot.sent])
    np.testing.assert_allclose(np.stack([np.asarray(r) for r in recorded]), sent, atol=1e-6)
    assert sent[:, 7].max() == 1.0 and sent[-1, 7] == 0.0  # closed on the cube, released at the end
    assert (tmp_path / "run_previews" / "episode_000.png").is_file()


def test_dry_run_and_no_confirmation_send_nothing(tmp_path, scene, no_wait):
    from PIL import Image

    robot = FakeRobot(scene_camera(scene[0]))
    assert run(_config(tmp_path, scene, yes=False), robot=robot, read=lambda prompt: "n") == 0
    assert robot.sent == []
    preview = np.asarray(Image.open(tmp_path / "run_previews" / "episode_000.png"))
    assert (np.abs(preview.astype(int) - scene[0].rgb.astype(int)).sum(axis=2) > 60).sum() > 50  # drawn on
    robot = FakeRobot(scene_camera(scene[0]))
    assert run(_config(tmp_path, scene, output=tmp_path / "dry", dry_run=True), robot=robot) == 0
    assert robot.sent == [] and not (tmp_path / "dry").exists()


def test_ctrl_c_stops_the_arm_and_disconnects(tmp_path, scene, no_wait, capsys):
    import json

    robot = FakeRobot(scene_camera(scene[0]), interrupt_at=5)
    assert run(_config(tmp_path, scene), robot=robot) == 130
    assert len(robot.sent) == 5 and robot.stops >= 1 and robot.disconnects == 1
    assert "interrupted, arm stopped" in capsys.readouterr().err
    # The interrupted episode is discarded; the dataset is finalised.
    assert json.loads((tmp_path / "run" / "meta" / "info.json").read_text())["total_episodes"] == 0


def test_a_calibration_of_another_camera_is_refused(tmp_path, scene, capsys):
    robot = FakeRobot(scene_camera(scene[0], serial="scene-0001"))
    assert run(_config(tmp_path, scene, calibration_serial="other-9"), robot=robot) == 1
    err = capsys.readouterr().err
    assert "'other-9'" in err and "'scene-0001'" in err and robot.sent == []


def test_an_existing_output_folder_is_refused_before_connecting(tmp_path, scene, capsys):
    (tmp_path / "run").mkdir()
    robot = FakeRobot(scene_camera(scene[0]))
    assert run(_config(tmp_path, scene), robot=robot) == 1
    assert "already exists" in capsys.readouterr().err and not robot.connected and robot.sent == []


def test_missing_depth_at_the_contact_point_is_refused(tmp_path, scene, capsys):
    view, waypoints = scene
    camera = scene_camera(view)
    x, y = np.round(waypoints[0] * 160).astype(int)
    camera.depth_counts[y - 6 : y + 7, x - 6 : x + 7] = 0  # a hole in the depth map (a shiny surface)
    robot = FakeRobot(camera)
    assert run(_config(tmp_path, scene), robot=robot) == 1
    assert "no depth at the contact point" in capsys.readouterr().err and robot.sent == []


# ---------------------------------------------------------------------------- the safety checks
def _straight_chunk(planner, end_q, steps=20):
    joints = np.linspace(START_Q, end_q, steps + 1)[1:]
    return np.concatenate([joints, np.zeros((steps, 1))], axis=1)


def _check(planner, actions, **limits):
    return check_chunk(
        actions,
        START_Q,
        0.1,
        planner.robot.kinematics,
        planner.robot.tip_extension,
        SPEC.joint_limits,
        SPEC.velocity_limits,
        SafetyLimits(**limits),
    )


def test_safety_passes_a_slow_chunk_inside_the_box(planner):
    report = _check(planner, _straight_chunk(planner, START_Q + [0.2, 0.1, 0, 0.1, 0, 0, 0]))
    assert report.velocity_ratio.max() < 0.1 and report.lowest_fingertip > 0.3
    np.testing.assert_allclose(
        report.tcp_path[-1], planner.robot.kinematics.forward(START_Q + [0.2, 0.1, 0, 0.1, 0, 0, 0])[:3, 3]
    )


def test_safety_refuses_the_workspace_box_and_the_floor(planner):
    chunk = _straight_chunk(planner, START_Q + [0.0, 0.0, 0, 0.1, 0, 0, 0])
    with pytest.raises(SafetyError, match="outside the workspace box"):
        _check(planner, chunk, workspace_max=[0.85, 0.6, 0.45])  # the start TCP is at z = 0.52 m
    with pytest.raises(SafetyError, match="below the table floor"):
        _check(planner, chunk, table_height=0.6)  # a table above the arm


def test_safety_refuses_fast_joints_and_joint_limits(planner):
    fast = _straight_chunk(planner, START_Q + [0.0, 0.0, 0, 0.0, 0, 0, 1.0], steps=4)  # 2.5 rad/s on joint 7
    with pytest.raises(SafetyError, match="joint 7 would move at 2.500 rad/s"):
        _check(planner, fast)
    assert _check(planner, fast, velocity_fraction=1.0).velocity_ratio[6] == pytest.approx(2.5 / 2.61)
    beyond = _straight_chunk(planner, START_Q + [0, 0, 0, 0, 0, 0, 2.2], steps=60)  # joint 7 past 2.8973
    with pytest.raises(SafetyError, match="joint 7 target"):
        _check(planner, beyond)


# ---------------------------------------------------------------------------- the a0_franka type
def test_a0_franka_is_registered_and_names_the_planner_joints():
    from lerobot.robots import RobotConfig

    import lerobot_a0  # noqa: F401  (registers the robot type)

    assert RobotConfig.get_choice_class("a0_franka") is FrankaFrankyConfig
    robot = FrankaFranky(FrankaFrankyConfig(robot_ip="127.0.0.1"))
    assert list(robot.action_features) == [f"{j}.pos" for j in SPEC.arm_joints] + ["gripper.close"]
    assert list(robot.observation_features) == [f"{j}.pos" for j in SPEC.arm_joints] + ["gripper.width"]
    assert not robot.is_connected


def test_fr3_limits_are_the_tighter_ones():
    limits, velocities = hardware_joint_limits("panda", "fr3")
    assert (limits[:, 0] >= SPEC.joint_limits[:, 0]).all() and (limits[:, 1] <= SPEC.joint_limits[:, 1]).all()
    assert not np.allclose(limits, SPEC.joint_limits)  # FR3 and Panda limits differ (joints 1, 2, 4-6)
    np.testing.assert_allclose(limits[0], FR3_JOINT_LIMITS[0]) and np.testing.assert_allclose(
        limits[5], [0.5445, 3.7525]
    )
    np.testing.assert_allclose(velocities, SPEC.velocity_limits)  # the Panda's are the lower ones
    np.testing.assert_allclose(hardware_joint_limits("panda", "panda")[0], SPEC.joint_limits)


def test_connect_without_franky_names_the_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "franky", None)  # makes `import franky` fail
    robot = FrankaFranky(FrankaFrankyConfig(robot_ip="127.0.0.1"))
    with pytest.raises(ImportError, match=r'pip install -e "\.\[franka\]"'):
        robot.connect()
    assert not robot.is_connected


# ---------------------------------------------------------------------------- unaligned RealSense depth
@pytest.fixture(scope="module")
def unaligned_camera(scene):
    """LeRobot's RealSense camera as it streams: the depth imager's own view (wider, 5 cm aside),
    in 0.1 mm counts (a D405's depth unit), at the color stream's resolution."""
    from lerobot_a0.fixtures.planner_scenes import render_box_scene

    view = scene[0]
    depth_view = render_box_scene(
        view.boxes, size=160, camera_position=(1.2, -0.05, 0.72), camera_target=(0.5, -0.04, 0.0), fovy=60
    )
    return scene_camera(view, depth_view=depth_view, depth_scale=1e-4)


def test_unaligned_depth_is_registered_to_the_color_frame(scene, unaligned_camera):
    from lerobot_a0.deploy.observation import depth_in_metres
    from lerobot_a0.deploy.registration import register_depth

    truth = scene[0].depth
    unaligned_camera.connect()
    counts = unaligned_camera.read_latest_depth()
    registered = register_depth(counts, unaligned_camera.depth_to_color)
    assert registered.shape == truth.shape and registered.dtype == np.float32
    near = truth < 3.0  # the table and the cube (beyond it: the horizon, past the depth range)
    seen = near & (registered > 0)
    assert seen.sum() > 0.9 * near.sum()
    error = np.abs(registered[seen] - truth[seen])
    # Within the sampling of a 160 px depth view of a slanted table (rs.align has the same limit).
    assert np.median(error) < 0.004 and np.percentile(error, 90) < 0.01
    # Read as aligned millimetres, the same frame is 10x too far and misplaced.
    assert np.median(np.abs(depth_in_metres(counts) - truth)[near]) > 1.0


def test_the_loop_plans_on_registered_depth(tmp_path, scene, unaligned_camera):
    view, waypoints = scene
    write_calibration(view, tmp_path / "calib.json")
    robot = FakeRobot(unaligned_camera)
    robot.connect()
    deployment = deploy_loop.Deployment(
        robot,
        ActionExecutionPlanner(robot="panda", fps=10),
        load_camera_model(tmp_path / "calib.json", "scene-0001"),
        GivenWaypoints(waypoints),
        deploy_loop.DeploySettings(task=TASK),
    )
    frame, camera = deployment.observe()
    seen = (frame.depth > 0) & (view.depth < 3.0)
    assert np.median(np.abs(frame.depth[seen] - view.depth[seen])) < 0.004  # registered, in metres
    _, plan, _ = deployment.predict_motion(frame, camera)
    np.testing.assert_allclose(plan.contact, [0.5, 0.1, 0.05], atol=0.004)  # the cube's top center


def test_a_folder_without_a_checkpoint_is_refused(tmp_path):
    with pytest.raises(DeployError, match=rf"{tmp_path} is not an A0 checkpoint \(no config.json\): pass"):
        CheckpointWaypoints(tmp_path)
