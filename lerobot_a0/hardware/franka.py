"""A Franka arm (FR3 or Panda) with the Franka Hand as a LeRobot robot, driven by franky-control.

Observations and actions use the joint names of the planner's Panda description
(``lerobot_a0.robots.get_robot_spec("panda").arm_joints``): ``<joint>.pos`` in radians for the 7 arm
joints; the observation adds ``gripper.width`` (m between the fingers) and the cameras (``<cam>``,
and ``<cam>_depth`` for a depth camera), the action adds ``gripper.close`` (the planner's gripper
command: 0 open, 1 closed; >= 0.5 grasps with ``gripper_force``).

Each ``send_action`` hands franky one joint target (a `JointWaypointMotion` that takes over from the
running one), and Ruckig moves there within ``velocity_fraction`` of the joint velocity limits.
The FR3 and the Panda share Franka's DH parameters (so the planner's Panda kinematics hold for
both) but not their joint limits: targets are checked against the tighter of the description's
limits and those of ``robot_model`` (`hardware_joint_limits`).

franky is imported in `FrankaFranky.connect` only, so the config registers (and the CLI parses)
without it installed.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from lerobot.cameras import CameraConfig, make_cameras_from_configs
from lerobot.robots import Robot, RobotConfig

from lerobot_a0.robots import get_robot_spec

logger = logging.getLogger(__name__)

ROBOT_TYPE = "a0_franka"
GRIPPER_WIDTH = "gripper.width"
GRIPPER_CLOSE = "gripper.close"
INSTALL_HINT = 'pip install -e ".[franka]"  (franky-control, Python bindings of libfranka)'
NETWORK_ERROR_TEXT = "Net Exception"  # what franky's control thread rethrows a lost socket as

# FR3 joint position and velocity limits (Franka's published FR3 datasheet values, as in the
# franky-sim FR3 model): tighter than the Panda's on joints 1, 2, 4, 5 and 6.
FR3_JOINT_LIMITS = np.array(
    [
        [-2.7437, 2.7437],
        [-1.7837, 1.7837],
        [-2.9007, 2.9007],
        [-3.0421, -0.1518],
        [-2.8065, 2.8065],
        [0.5445, 4.5169],
        [-3.0159, 3.0159],
    ]
)
FR3_VELOCITY_LIMITS = np.array([2.62, 2.62, 2.62, 2.62, 5.26, 4.18, 5.26])


_UNREACHABLE: list = []  # franky objects whose connection dropped (see _drop_connection)


class FrankaError(RuntimeError):
    """The arm refused or lost the connection; the message names the problem and the fix."""


@RobotConfig.register_subclass(ROBOT_TYPE)
@dataclass
class FrankaFrankyConfig(RobotConfig):
    robot_ip: str = "172.16.0.2"
    # "fr3" or "panda": whose joint limits bound the targets (the kinematics are the same).
    robot_model: str = "fr3"
    # The planner's robot description the joint names and limits come from.
    description: str = "panda"
    # Fraction of the joint velocity limits Ruckig may use (and of acceleration / jerk below).
    # Keep it above the deployment's --safety.velocity_fraction, so the arm keeps up with the plan
    # (a lagging arm would close the gripper before it reached the grasp).
    velocity_fraction: float = 0.7
    acceleration_fraction: float = 0.5
    jerk_fraction: float = 0.5
    # A target farther than this (rad, any joint) from the measured position is refused.
    max_joint_step: float = 0.5
    gripper_speed: float = 0.05  # m/s
    gripper_force: float = 20.0  # N
    # Call franky's automatic error recovery when the arm is found in reflex (else refuse).
    recover_from_errors: bool = False
    # Require a real-time kernel (libfranka's RealtimeConfig.Enforce); False: ignore.
    realtime: bool = False
    cameras: dict[str, CameraConfig] = field(default_factory=dict)

    def __post_init__(self):
        super().__post_init__()
        if self.robot_model not in ("fr3", "panda"):
            raise ValueError(f"robot_model must be 'fr3' or 'panda', got {self.robot_model!r}.")
        for name in ("velocity_fraction", "acceleration_fraction", "jerk_fraction"):
            if not 0.0 < getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in (0, 1], got {getattr(self, name)}.")


def hardware_joint_limits(description: str, robot_model: str) -> tuple[np.ndarray, np.ndarray]:
    """(joint limits (7, 2), velocity limits (7,)): the tighter of the description's and the arm's."""
    spec = get_robot_spec(description, "builtin")
    if robot_model == "panda":
        return spec.joint_limits.copy(), spec.velocity_limits.copy()
    limits = np.stack(
        [
            np.maximum(spec.joint_limits[:, 0], FR3_JOINT_LIMITS[:, 0]),
            np.minimum(spec.joint_limits[:, 1], FR3_JOINT_LIMITS[:, 1]),
        ],
        axis=1,
    )
    return limits, np.minimum(spec.velocity_limits, FR3_VELOCITY_LIMITS)


def _import_franky():
    try:
        import franky
    except ImportError as err:
        raise ImportError(f"The a0_franka robot needs franky-control: {INSTALL_HINT}. ({err})") from err
    return franky


class FrankaFranky(Robot):
    config_class = FrankaFrankyConfig
    name = ROBOT_TYPE

    def __init__(self, config: FrankaFrankyConfig, cameras: dict | None = None):
        """``cameras``: LeRobot cameras already built, used instead of ``config.cameras``."""
        super().__init__(config)
        self.config = config
        spec = get_robot_spec(config.description, "builtin")
        self.joint_names = tuple(spec.arm_joints)
        self.max_opening = float(spec.max_opening)
        self.joint_limits, self.velocity_limits = hardware_joint_limits(
            config.description, config.robot_model
        )
        self.cameras = dict(cameras) if cameras is not None else make_cameras_from_configs(config.cameras)
        self._franky = None
        self._robot = None
        self._gripper = None
        self._gripper_closed: bool | None = None
        self._lost = False  # the connection dropped: no more commands can reach the arm

    # ------------------------------------------------------------------ features
    @cached_property
    def _joint_features(self) -> dict[str, type]:
        return {f"{joint}.pos": float for joint in self.joint_names}

    @cached_property
    def observation_features(self) -> dict[str, type | tuple]:
        features: dict[str, type | tuple] = {**self._joint_features, GRIPPER_WIDTH: float}
        for key, camera in self.cameras.items():
            if getattr(camera, "use_rgb", True):
                features[key] = (camera.height, camera.width, 3)
            if getattr(camera, "use_depth", False):
                features[f"{key}_depth"] = (camera.height, camera.width, 1)
        return features

    @cached_property
    def action_features(self) -> dict[str, type]:
        return {**self._joint_features, GRIPPER_CLOSE: float}

    @property
    def is_connected(self) -> bool:
        return self._robot is not None and all(camera.is_connected for camera in self.cameras.values())

    @property
    def is_calibrated(self) -> bool:
        return True  # Franka arms carry their own joint calibration

    def calibrate(self) -> None:
        """Nothing to calibrate: the arm's encoders are absolute (the camera: lerobot-a0-calibrate)."""

    # ------------------------------------------------------------------ connection
    def connect(self, calibrate: bool = True) -> None:
        if self._robot is not None:
            raise FrankaError(f"{self} is already connected to {self.config.robot_ip}.")
        franky = _import_franky()
        self._franky = franky
        realtime = franky.RealtimeConfig.Enforce if self.config.realtime else franky.RealtimeConfig.Ignore
        try:
            robot = franky.Robot(self.config.robot_ip, realtime_config=realtime)
        except Exception as err:  # noqa: BLE001 - every failure to connect gets the same advice
            raise FrankaError(
                f"cannot connect to the Franka arm at {self.config.robot_ip}: {err}. Check that the arm "
                "is powered and reachable (ping it), that FCI is activated in Desk and the brakes are "
                "open, that no other program holds the control connection, and robot_ip."
            ) from err
        self._robot = robot
        try:
            self._check_mode()
            factor = self.config.velocity_fraction * min(
                1.0, float(np.min(self.velocity_limits / np.asarray(robot.joint_velocity_limit.max)))
            )
            robot.relative_dynamics_factor = franky.RelativeDynamicsFactor(
                factor, self.config.acceleration_fraction, self.config.jerk_fraction
            )
            self._gripper = franky.Gripper(self.config.robot_ip)
            self._gripper_closed = None
            for camera in self.cameras.values():
                camera.connect()
        except BaseException:
            self._drop_connection()
            raise
        logger.info("%s connected to %s", self, self.config.robot_ip)

    def _check_mode(self) -> None:
        mode = self._call("read the robot state", lambda: self._robot.state.robot_mode)
        modes = self._franky.RobotMode
        if mode in (modes.Reflex, modes.AutomaticErrorRecovery) or self._robot.has_errors:
            errors = self._robot.state.current_errors
            if not self.config.recover_from_errors:
                raise FrankaError(
                    f"the Franka arm at {self.config.robot_ip} is in {mode.name} with errors {errors}: "
                    "it stopped on a reflex (collision, limit, discontinuity). Make sure the arm is free "
                    "to move, then recover (Desk, or recover_from_errors=true to call franky's automatic "
                    "error recovery)."
                )
            logger.warning("recovering the arm from %s (errors %s)", mode.name, errors)
            if not self._call("recover from errors", self._robot.recover_from_errors):
                raise FrankaError(
                    f"automatic error recovery of the arm at {self.config.robot_ip} failed (errors "
                    f"{self._robot.state.current_errors}): recover it in Desk."
                )
        elif mode in (modes.UserStopped, modes.Guiding, modes.Other):
            raise FrankaError(
                f"the Franka arm at {self.config.robot_ip} is in mode {mode.name}, not ready to move: "
                "release the external activation (user stop) button, leave guiding mode and open the "
                "brakes in Desk."
            )

    def configure(self) -> None:
        """The dynamics limits are set on connect, from the config."""

    def disconnect(self) -> None:
        if self._robot is None:
            return
        try:
            self.stop()
        finally:
            for camera in self.cameras.values():
                if camera.is_connected:
                    camera.disconnect()
            self._drop_connection()
        logger.info("%s disconnected", self)

    def _drop_connection(self) -> None:
        # libfranka closes its sockets when the objects go; after a lost connection its destructor
        # waits for the dead peer (it hung in franky-sim), so those objects are parked, not destroyed.
        if self._lost:
            _UNREACHABLE.append((self._robot, self._gripper))
        self._robot, self._gripper, self._gripper_closed, self._lost = None, None, None, False

    # ------------------------------------------------------------------ motion
    def stop(self) -> None:
        """Stop the arm's motion and the gripper (best effort: a lost connection cannot be told)."""
        if self._robot is None or self._lost:
            return
        for what, call in (("arm", self._robot.stop), ("gripper", getattr(self._gripper, "stop", None))):
            if call is None:
                continue
            try:
                call()
            except Exception as err:  # noqa: BLE001 - stopping must not raise over the original error
                logger.warning("could not stop the %s: %s", what, err)

    def get_observation(self) -> dict:
        self._require_connection()
        joints = self._call(
            "read the joint positions", lambda: np.asarray(self._robot.current_joint_positions)
        )
        width = self._call("read the gripper width", lambda: float(self._gripper.width))
        observation = {f"{joint}.pos": float(q) for joint, q in zip(self.joint_names, joints, strict=True)}
        observation[GRIPPER_WIDTH] = width
        for key, camera in self.cameras.items():
            if getattr(camera, "use_rgb", True):
                observation[key] = camera.read_latest()
            if getattr(camera, "use_depth", False):
                observation[f"{key}_depth"] = camera.read_latest_depth()
        return observation

    def send_action(self, action: dict) -> dict:
        self._require_connection()
        missing = [key for key in self.action_features if key not in action]
        if missing:
            raise KeyError(f"the a0_franka action lacks {missing}; it needs {list(self.action_features)}.")
        target = np.array([float(action[f"{joint}.pos"]) for joint in self.joint_names])
        self._check_target(target)
        franky = self._franky
        # Surface an error of the previous motion (a reflex) before queueing the next one.
        self._call("run the previous motion", self._robot.poll_motion)
        motion = franky.JointWaypointMotion([franky.JointWaypoint(target)])
        self._call("send the joint target", lambda: self._robot.move(motion, asynchronous=True))
        self._command_gripper(float(action[GRIPPER_CLOSE]) >= 0.5)
        return {
            **{f"{j}.pos": float(q) for j, q in zip(self.joint_names, target, strict=True)},
            GRIPPER_CLOSE: float(action[GRIPPER_CLOSE]),
        }

    def _check_target(self, target: np.ndarray) -> None:
        if not np.isfinite(target).all():
            raise ValueError(f"joint target contains NaN or inf: {target.tolist()}; nothing was sent.")
        low, high = self.joint_limits[:, 0], self.joint_limits[:, 1]
        outside = np.nonzero((target < low) | (target > high))[0]
        if len(outside):
            joint = int(outside[0])
            raise ValueError(
                f"joint target {self.joint_names[joint]} = {target[joint]:.4f} rad lies outside the "
                f"{self.config.robot_model} limits [{low[joint]:.4f}, {high[joint]:.4f}]; nothing was sent."
            )
        current = self._call(
            "read the joint positions", lambda: np.asarray(self._robot.current_joint_positions)
        )
        step = np.abs(target - current)
        if step.max() > self.config.max_joint_step:
            joint = int(step.argmax())
            raise ValueError(
                f"joint target {self.joint_names[joint]} is {step[joint]:.3f} rad from the measured "
                f"position (max_joint_step {self.config.max_joint_step}); nothing was sent. Start the "
                "chunk from the arm's current pose."
            )

    def _command_gripper(self, close: bool) -> None:
        if close == self._gripper_closed:
            return
        # Asynchronous: a grasp takes ~1 s and must not stall the control loop.
        if close:  # any object between fully closed and fully open counts as grasped
            self._call(
                "close the gripper",
                lambda: self._gripper.grasp_async(
                    0.0, self.config.gripper_speed, self.config.gripper_force, 0.005, self.max_opening
                ),
            )
        else:
            self._call(
                "open the gripper",
                lambda: self._gripper.move_async(self.max_opening, self.config.gripper_speed),
            )
        self._gripper_closed = close

    def end_effector_pose(self) -> np.ndarray:
        """franky's measured end-effector pose O_T_EE (4, 4): the Franka Hand's TCP in the base frame."""
        self._require_connection()
        return self._call(
            "read the end-effector pose",
            lambda: np.asarray(self._robot.current_cartesian_state.pose.end_effector_pose.matrix),
        )

    def wait_until_still(self, timeout: float = 10.0) -> None:
        """Block until the last queued target is reached (or ``timeout`` s pass)."""
        self._require_connection()
        deadline = time.monotonic() + timeout
        self._call("finish the motion", lambda: self._robot.join_motion(timeout=timeout))
        while time.monotonic() < deadline:
            speeds = self._call(
                "read the joint velocities", lambda: np.asarray(self._robot.current_joint_velocities)
            )
            if np.abs(speeds).max() < 1e-3:
                return
            time.sleep(0.01)

    # ------------------------------------------------------------------ errors
    def _require_connection(self) -> None:
        if self._robot is None:
            raise FrankaError(f"{self} is not connected: call connect() first.")

    def _call(self, what: str, call):
        """Run one franky call; turn franky's failures into a `FrankaError` and leave the arm stopped."""
        franky = self._franky
        try:
            return call()
        except (franky.NetworkException, RuntimeError) as err:
            # When the arm's end of the socket dies mid-motion, franky rethrows libfranka's network
            # error from its control thread as a bare RuntimeError("Net Exception").
            if not isinstance(err, franky.NetworkException) and NETWORK_ERROR_TEXT not in str(err):
                raise
            # No stop command: libfranka's stop waits for an answer that never comes (it hung in
            # franky-sim), and the arm stops on its own when its 1 kHz commands stop arriving.
            self._lost = True
            raise FrankaError(
                f"lost the connection to the Franka arm at {self.config.robot_ip} while trying to {what} "
                f"({err}). The arm stops by itself without commands; check the network cable and the "
                "arm's state in Desk, then reconnect."
            ) from err
        except franky.ControlException as err:
            self.stop()
            state = self._safe_state()
            raise FrankaError(
                f"the Franka arm at {self.config.robot_ip} aborted the motion while trying to {what} "
                f"({err}); mode {state}. A reflex stopped it (collision, joint or velocity limit, "
                "discontinuity): clear the cause, then recover in Desk or reconnect with "
                "recover_from_errors=true."
            ) from err
        except (franky.CommandException, franky.InvalidOperationException, franky.GripperException) as err:
            self.stop()
            raise FrankaError(f"the Franka arm at {self.config.robot_ip} refused to {what}: {err}.") from err

    def _safe_state(self) -> str:
        try:
            state = self._robot.state
            return f"{state.robot_mode.name}, errors {state.last_motion_errors}"
        except Exception:  # noqa: BLE001 - the state is only for the message
            return "unknown (no state)"
