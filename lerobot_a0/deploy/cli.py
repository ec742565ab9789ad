"""``lerobot-a0-deploy``: A0 on a real robot, through LeRobot's robot and camera classes.

    lerobot-a0-deploy --robot.type=a0_franka --robot.robot_ip=172.16.0.2 \\
        --robot.cameras='{front: {type: intelrealsense, serial_number_or_name: "123622270136",
                          width: 640, height: 480, fps: 30, use_depth: true}}' \\
        --calibration=calib/cam_front.json --checkpoint=outputs/train/a0/checkpoints/last/pretrained_model \\
        --task="pick up the red cube" --output=data/deploy_run1

LeRobot's ``lerobot-rollout`` drives a policy from the robot's observation alone; A0's planner also
needs the depth in metres and the camera's calibration file, which it cannot carry, hence this CLI.
Exit status: 0 done, 1 refused (the message says why; the arm did not move), 130 Ctrl-C (arm stopped).
"""

from __future__ import annotations

import logging
import sys
from dataclasses import dataclass, field
from pathlib import Path

import draccus
from lerobot.robots import RobotConfig

from lerobot_a0.calibration import CalibrationError
from lerobot_a0.planner.execution import ActionExecutionPlanner
from lerobot_a0.planner.keyframes import MotionSettings
from lerobot_a0.robots import get_robot_spec

from .errors import DeployError
from .loop import Deployment, DeploySettings
from .observation import camera_serial, load_camera_model
from .recording import deployment_features, open_recording
from .safety import SafetyError, SafetyLimits
from .waypoints import CheckpointWaypoints, GivenWaypoints

logger = logging.getLogger(__name__)


@dataclass
class DeployConfig:
    robot: RobotConfig
    calibration: Path
    task: str
    output: Path  # the LeRobot dataset of the run (must not exist); previews in <output>_previews
    checkpoint: Path | None = None  # an A0 pretrained_model folder ...
    waypoints: list[list[float]] | None = None  # ... or given (u, v) waypoints, e.g. [[0.6,0.45],[0.4,0.4]]
    camera: str = "front"
    camera_serial: str | None = None  # when the camera class cannot tell its serial
    planner_robot: str = "panda"
    fps: float = 10.0
    episodes: int = 1
    speed_scale: float = 1.0  # scales the planner's TCP speeds
    settle_s: float = 1.0
    yes: bool = False
    dry_run: bool = False
    device: str = "cpu"
    repo_id: str = "local/a0_deploy"
    joint_keys: list[str] | None = None
    gripper_state_key: str | None = "gripper.width"
    gripper_action_key: str = "gripper.close"
    safety: SafetyLimits = field(default_factory=SafetyLimits)


def make_planner(config: DeployConfig) -> ActionExecutionPlanner:
    if not 0.0 < config.speed_scale <= 1.0:
        raise DeployError(f"--speed_scale must be in (0, 1], got {config.speed_scale}.")
    base = MotionSettings()
    motion = {
        name: getattr(base, name) * config.speed_scale
        for name in ("free_speed", "approach_speed", "carry_speed")
    }
    # Plan inside the joint-speed limit the safety check enforces (with a margin for the IK's
    # rounding), so that the check is a guard rather than the usual refusal.
    return ActionExecutionPlanner(
        robot=config.planner_robot,
        fps=config.fps,
        motion=motion,
        velocity_fraction=0.95 * config.safety.velocity_fraction,
    )


def make_waypoint_source(config: DeployConfig):
    if (config.checkpoint is None) == (config.waypoints is None):
        raise DeployError("pass exactly one of --checkpoint (an A0 model) and --waypoints (given (u, v)).")
    if config.waypoints is not None:
        return GivenWaypoints(config.waypoints)
    return CheckpointWaypoints(config.checkpoint, device=config.device)


def run(config: DeployConfig, robot=None, waypoint_source=None, read=input) -> int:
    """The deployment; ``robot`` (a LeRobot `Robot`, not connected) overrides ``config.robot``."""
    output = Path(config.output)
    writer = None
    try:
        if output.exists():
            raise DeployError(f"output folder {output} already exists: choose another --output.")
        load_camera_model(config.calibration, None)  # a malformed file is refused before connecting
        source = waypoint_source or make_waypoint_source(config)
        planner = make_planner(config)
        if robot is None:
            from lerobot.robots.utils import make_robot_from_config

            robot = make_robot_from_config(config.robot)
        robot.connect()
    except (DeployError, CalibrationError) as err:
        print(f"lerobot-a0-deploy: {err}", file=sys.stderr)
        return 1
    try:
        serial = config.camera_serial or camera_serial(robot, config.camera)
        if serial is None:
            raise DeployError(
                f"cannot tell the serial of camera {config.camera!r}, so the calibration cannot be "
                "checked against it: pass --camera_serial."
            )
        camera_model = load_camera_model(config.calibration, serial)
        settings = DeploySettings(
            task=config.task,
            camera=config.camera,
            fps=config.fps,
            joint_keys=config.joint_keys,
            gripper_state_key=config.gripper_state_key,
            gripper_action_key=config.gripper_action_key,
            settle_s=config.settle_s,
            yes=config.yes,
            dry_run=config.dry_run,
        )
        deployment = Deployment(
            robot,
            planner,
            camera_model,
            source,
            settings,
            config.safety,
            preview_dir=output.with_name(f"{output.name}_previews"),
            read=read,
        )
        if not config.dry_run:
            frame, _ = deployment.observe()
            height, width = frame.depth.shape
            state_names = list(deployment.joint_keys) + (
                [config.gripper_state_key] if config.gripper_state_key else []
            )
            action_names = [*deployment.joint_keys, config.gripper_action_key]
            features = deployment_features(
                config.camera, height, width, source.num_waypoints, state_names, action_names
            )
            writer = open_recording(
                output, config.repo_id, config.fps, features, getattr(robot, "name", None)
            )
            deployment.writer = writer
        for index in range(config.episodes):
            report = deployment.run_episode(index)
            status = "executed" if report.executed else "; ".join(report.notes)
            print(
                f"episode {index}: {len(report.plan.actions)} steps, {status}; preview {report.preview}; "
                f"peak joint speed {report.safety.velocity_ratio.max():.2f} of the allowed"
            )
        return 0
    except (DeployError, SafetyError) as err:
        print(f"lerobot-a0-deploy: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("lerobot-a0-deploy: interrupted, arm stopped", file=sys.stderr)
        return 130
    finally:
        if writer is not None:
            writer.close()
        _stop_and_disconnect(robot)


def _stop_and_disconnect(robot) -> None:
    stop = getattr(robot, "stop", None)
    for step in (stop, robot.disconnect):
        if not callable(step):
            continue
        try:
            step()
        except Exception as err:  # noqa: BLE001 - both steps are tried whatever happens
            logger.error("%s failed: %s", getattr(step, "__name__", step), err)


def main(argv: list[str] | None = None) -> int:
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(message)s")
    config = draccus.parse(config_class=DeployConfig, args=argv)
    get_robot_spec(config.planner_robot)  # an unknown description fails before anything connects
    return run(config)


if __name__ == "__main__":
    sys.exit(main())
