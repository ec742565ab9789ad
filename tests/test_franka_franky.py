"""The a0_franka robot type through franky-control against franky-sim (a MuJoCo FR3 that speaks the
libfranka protocol), served on 127.0.0.1 inside the test: connection, limits, a full deployment
whose measured end pose must match the plan, and a lost connection. franky's client runs in a child
process with a hard limit (tests/isolated.py): its C++ calls can block while holding the GIL."""

import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

franky = pytest.importorskip("franky", reason="franky-control is not installed (pip install -e '.[franka]')")
franky_sim = pytest.importorskip(
    "franky_sim", reason="franky-sim is not installed (pip install -e '.[franka]')"
)

from isolated import run_isolated  # noqa: E402

from lerobot_a0.deploy import Deployment  # noqa: E402
from lerobot_a0.deploy.loop import DeploySettings  # noqa: E402
from lerobot_a0.deploy.observation import load_camera_model  # noqa: E402
from lerobot_a0.deploy.recording import deployment_features, open_recording  # noqa: E402
from lerobot_a0.deploy.waypoints import GivenWaypoints  # noqa: E402
from lerobot_a0.fixtures.rgbd_camera import pick_and_place_scene, scene_camera, write_calibration  # noqa: E402
from lerobot_a0.hardware.franka import FrankaError, FrankaFranky, FrankaFrankyConfig  # noqa: E402
from lerobot_a0.planner.execution import ActionExecutionPlanner  # noqa: E402

HOST = "127.0.0.1"
SERVER_START_TIMEOUT_S = 60
CLIENT_TIMEOUT_S = 150
pytestmark = pytest.mark.timeout(240)


@pytest.fixture
def sim_server():
    """A franky-sim FR3 in a process of its own, bound to 127.0.0.1 only, stopped at the end even when
    the test fails. Its own process, not a thread of this one: the 1 kHz control loop then never
    waits for the GIL that franky's client holds, which hung a CI run for an hour."""
    server = subprocess.Popen(
        [sys.executable, "-m", "franky_sim.run_server", "--simulator", "mujoco", "--hostname", HOST],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    ready = threading.Event()
    lines: list[str] = []

    def read_output():
        for line in server.stdout:
            lines.append(line)
            if f"'{HOST}'" in line:
                ready.set()

    threading.Thread(target=read_output, daemon=True).start()

    def stop():
        if server.poll() is None:
            server.terminate()
            try:
                server.wait(timeout=10)
            except subprocess.TimeoutExpired:
                server.kill()
                server.wait()

    try:
        if not ready.wait(SERVER_START_TIMEOUT_S):
            pytest.fail(f"franky-sim did not start in {SERVER_START_TIMEOUT_S} s: {''.join(lines)[-2000:]}")
        yield server
    finally:
        stop()


def _robot(tmp_path, cameras=None, **config):
    config = {"robot_ip": HOST, **config}
    return FrankaFranky(FrankaFrankyConfig(calibration_dir=tmp_path, **config), cameras=cameras)


def _action(robot, q, close=0.0):
    return {
        **{f"{j}.pos": float(v) for j, v in zip(robot.joint_names, q, strict=True)},
        "gripper.close": close,
    }


@pytest.mark.slow
def test_connect_observe_move_and_refuse_fr3_limits(tmp_path, sim_server):
    run_isolated(_connect_observe_move_and_refuse, tmp_path, timeout_s=CLIENT_TIMEOUT_S)


def _connect_observe_move_and_refuse(tmp_path):
    robot = _robot(tmp_path)
    robot.connect()
    try:
        observation = robot.get_observation()
        assert set(observation) == set(robot.observation_features)
        start = np.array([observation[f"{j}.pos"] for j in robot.joint_names])
        target = start + np.array([0.2, -0.1, 0.0, 0.15, 0.0, 0.1, -0.2])
        robot.send_action(_action(robot, target))
        robot.wait_until_still(timeout=15)
        reached = np.array([robot.get_observation()[f"{j}.pos"] for j in robot.joint_names])
        np.testing.assert_allclose(reached, target, atol=2e-3)
        # Within the Panda's joint-1 range (2.8973) but beyond the FR3's (2.7437): refused, not sent.
        with pytest.raises(ValueError, match="outside the fr3 limits"):
            robot.send_action(_action(robot, np.concatenate([[2.8], target[1:]])))
        with pytest.raises(ValueError, match="max_joint_step"):
            robot.send_action(_action(robot, target + np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.6])))
        np.testing.assert_allclose(
            [robot.get_observation()[f"{j}.pos"] for j in robot.joint_names], target, atol=2e-3
        )
    finally:
        robot.disconnect()
    assert not robot.is_connected


@pytest.mark.slow
def test_deployment_on_the_simulated_arm_ends_at_the_planned_pose(tmp_path, sim_server):
    run_isolated(_deploy_and_compare_the_end_pose, tmp_path, timeout_s=CLIENT_TIMEOUT_S)


def _deploy_and_compare_the_end_pose(tmp_path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    view, waypoints = pick_and_place_scene(size=160)
    write_calibration(view, tmp_path / "calib.json", serial="scene-0001")
    robot = _robot(tmp_path, cameras={"front": scene_camera(view, serial="scene-0001")})
    planner = ActionExecutionPlanner(robot="panda", fps=10)
    robot.connect()
    writer = None
    try:
        settings = DeploySettings(task="pick up the red cube", yes=True, settle_s=1.0)
        deployment = Deployment(
            robot,
            planner,
            load_camera_model(tmp_path / "calib.json", robot.cameras["front"].serial_number),
            GivenWaypoints(waypoints),
            settings,
            preview_dir=tmp_path / "previews",
        )
        names = list(robot.action_features)
        writer = open_recording(
            tmp_path / "run",
            "local/franka_sim",
            10,
            deployment_features("front", 160, 160, 5, [*names[:7], "gripper.width"], names),
            robot.name,
        )
        deployment.writer = writer
        report = deployment.run_episode(0)
        robot.wait_until_still(timeout=15)
        measured_q = np.array([robot.get_observation()[f"{j}.pos"] for j in robot.joint_names])
        franky_pose = robot.end_effector_pose()
    finally:
        if writer is not None:
            writer.close()
        robot.disconnect()
    assert report.executed and report.steps_sent == len(report.plan.actions) > 40
    planned = planner.robot.kinematics.forward(report.planned_final_joints)
    fk_error = np.linalg.norm(planner.robot.kinematics.forward(measured_q)[:3, 3] - planned[:3, 3])
    franky_error = np.linalg.norm(franky_pose[:3, 3] - planned[:3, 3])
    print(
        f"end pose error: FK of measured joints {fk_error * 1e3:.2f} mm, "
        f"franky O_T_EE {franky_error * 1e3:.2f} mm"
    )
    assert fk_error < 0.005 and franky_error < 0.005
    # Same approach axis: the FR3's EE frame and the planner's TCP share z (they differ about z only).
    assert franky_pose[:3, 2] @ planned[:3, 2] > np.cos(np.radians(1.0))
    assert LeRobotDataset("local/franka_sim", root=tmp_path / "run").meta.total_frames == report.steps_sent


def test_a_lost_connection_is_a_clear_error(tmp_path, sim_server):
    run_isolated(_lose_the_connection, tmp_path, sim_server.pid, timeout_s=CLIENT_TIMEOUT_S)


def _lose_the_connection(tmp_path, server_pid):
    robot = _robot(tmp_path)
    robot.connect()
    start = np.array([robot.get_observation()[f"{j}.pos"] for j in robot.joint_names])
    robot.send_action(_action(robot, start + 0.05))  # lost mid-motion, as when a cable is pulled
    time.sleep(0.2)
    os.kill(server_pid, signal.SIGTERM)  # the arm's controller goes away
    with pytest.raises(FrankaError, match="lost the connection to the Franka arm at 127.0.0.1"):
        for _ in range(40):  # libfranka notices within its 1 s receive timeout
            robot.send_action(_action(robot, start))
            time.sleep(0.1)
    robot.disconnect()  # does not raise: stopping a lost arm is best effort
    assert not robot.is_connected


def test_connecting_to_nothing_names_the_address(tmp_path):
    run_isolated(_connect_to_nothing, tmp_path, timeout_s=CLIENT_TIMEOUT_S)


def _connect_to_nothing(tmp_path):
    robot = _robot(tmp_path, robot_ip="127.0.0.9")  # no server there
    with pytest.raises(FrankaError, match="cannot connect to the Franka arm at 127.0.0.9"):
        robot.connect()
    assert not robot.is_connected
