"""One deployment episode: observe -> waypoints -> plan -> safety checks -> dry run -> execute -> record."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lerobot_a0.camera import uv_to_pixels
from lerobot_a0.data.writer import Episode, WaypointDatasetWriter
from lerobot_a0.planner.execution import ActionExecutionPlanner, ExecutionPlan, PlanningError

from .errors import DeployError
from .observation import CameraModel, RGBDFrame, check_depth_at, split_observation
from .preview import ask_to_execute, draw_plan, save_png
from .recording import frame_record
from .registration import DepthToColor, depth_to_color_of
from .safety import SafetyLimits, SafetyReport, check_chunk

logger = logging.getLogger(__name__)


@dataclass
class DeploySettings:
    task: str
    camera: str = "front"
    fps: float = 10.0
    joint_keys: list[str] | None = None  # default: "<joint>.pos" of the planner description's joints
    gripper_state_key: str | None = "gripper.width"  # opening in m; None: the robot reports none
    gripper_action_key: str = "gripper.close"  # the planner's command, 0 open .. 1 closed
    settle_s: float = 1.0  # the last target is held this long after the chunk
    yes: bool = False  # skip the confirmation
    dry_run: bool = False  # plan and draw, never move


@dataclass
class EpisodeReport:
    index: int
    waypoints: np.ndarray
    plan: ExecutionPlan
    safety: SafetyReport
    preview: Path
    executed: bool = False
    steps_sent: int = 0
    final_state: np.ndarray | None = None  # measured after the settle time
    notes: list[str] = field(default_factory=list)

    @property
    def planned_final_joints(self) -> np.ndarray:
        return self.plan.actions[-1, : len(self.safety.velocity_ratio)].astype(np.float64)


class Deployment:
    """Runs episodes on a connected LeRobot ``robot``.

    Args:
        robot: a connected LeRobot `Robot` (``get_observation`` / ``send_action``; ``stop()`` if it
            has one, else Ctrl-C holds the measured pose).
        planner: the `ActionExecutionPlanner` of the robot's description.
        camera_model: the calibrated camera (`load_camera_model`).
        waypoints: ``predict(rgb, task) -> (T, 2)`` (`CheckpointWaypoints`, `GivenWaypoints`).
        writer: where executed episodes are recorded (None: not recorded).
        preview_dir: where the dry-run images go.
        read: the confirmation prompt's input function.
    """

    def __init__(
        self,
        robot,
        planner: ActionExecutionPlanner,
        camera_model: CameraModel,
        waypoints,
        settings: DeploySettings,
        safety: SafetyLimits | None = None,
        writer: WaypointDatasetWriter | None = None,
        preview_dir: Path | None = None,
        read: Callable[[str], str] = input,
    ):
        self.robot, self.planner, self.camera_model = robot, planner, camera_model
        self.waypoints, self.settings = waypoints, settings
        self.safety = safety or SafetyLimits()
        self.writer, self.read = writer, read
        self.preview_dir = Path(preview_dir or "outputs/deploy_previews")
        spec = planner.robot.spec
        self.joint_keys = list(settings.joint_keys or [f"{joint}.pos" for joint in spec.arm_joints])
        if len(self.joint_keys) != len(spec.arm_joints):
            raise DeployError(
                f"joint_keys names {len(self.joint_keys)} joints; the {spec.name} description has "
                f"{len(spec.arm_joints)}."
            )
        self._check_features()
        # The tighter of the description's limits and the robot's own, where it tells them.
        self.joint_limits = spec.joint_limits.copy()
        self.velocity_limits = spec.velocity_limits.copy()
        robot_limits = getattr(robot, "joint_limits", None)
        if robot_limits is not None:
            robot_limits = np.asarray(robot_limits)
            self.joint_limits[:, 0] = np.maximum(self.joint_limits[:, 0], robot_limits[:, 0])
            self.joint_limits[:, 1] = np.minimum(self.joint_limits[:, 1], robot_limits[:, 1])
        if getattr(robot, "velocity_limits", None) is not None:
            self.velocity_limits = np.minimum(self.velocity_limits, np.asarray(robot.velocity_limits))
        self._last_state: np.ndarray | None = None
        self._registration: DepthToColor | None = None
        self._registration_read = False  # the camera knows its streams once connected
        self._last_gripper = 0.0  # the last gripper command sent (a hold keeps it)

    def _check_features(self) -> None:
        wanted = [*self.joint_keys, self.settings.gripper_action_key]
        missing = [key for key in wanted if key not in self.robot.action_features]
        if missing:
            raise DeployError(
                f"the robot's actions lack {missing} (it takes {list(self.robot.action_features)}): set "
                "--planner_robot to the robot's description (a0_so101: so101), or --joint_keys / "
                "--gripper_action_key to the robot's names for the planner's joints."
            )

    # ------------------------------------------------------------------ observation
    def observe(self) -> tuple[RGBDFrame, CameraModel]:
        if not self._registration_read:
            device = getattr(self.robot, "cameras", {}).get(self.settings.camera)
            self._registration, self._registration_read = depth_to_color_of(device), True
        frame = split_observation(
            self.robot.get_observation(),
            self.settings.camera,
            self.joint_keys,
            self.settings.gripper_state_key,
            self._registration,
        )
        height, width = frame.depth.shape
        camera = self.camera_model.at_size(width, height)
        frame.rgb, frame.depth = camera.undistort(frame.rgb, frame.depth)
        self._last_state = frame.state
        return frame, camera

    # ------------------------------------------------------------------ one episode
    def predict_motion(
        self, frame: RGBDFrame, camera: CameraModel
    ) -> tuple[np.ndarray, ExecutionPlan, SafetyReport]:
        """The waypoints predicted on ``frame``, the motion planned from them and its safety report;
        raises `DeployError` when no motion can be planned."""
        task = self.settings.task
        waypoints = np.asarray(self.waypoints.predict(frame.rgb, task), dtype=np.float64)
        height, width = frame.depth.shape
        check_depth_at(frame.depth, uv_to_pixels(waypoints[0], width, height))
        try:
            plan = self.planner.plan_episode(
                waypoints, frame.depth, camera.intrinsics, camera.camera_to_base, frame.state, task
            )
        except PlanningError as err:
            raise DeployError(f"no motion planned: {err}") from err
        n_joints = len(self.joint_keys)
        report = check_chunk(
            plan.actions,
            frame.state[:n_joints],
            1.0 / self.settings.fps,
            self.planner.robot.kinematics,
            self.planner.robot.tip_extension,
            self.joint_limits,
            self.velocity_limits,
            self.safety,
        )
        return waypoints, plan, report

    def run_episode(self, index: int = 0) -> EpisodeReport:
        frame, camera = self.observe()
        waypoints, plan, safety = self.predict_motion(frame, camera)
        image = draw_plan(frame.rgb, waypoints, safety.tcp_path, camera.intrinsics, camera.camera_to_base)
        preview = save_png(image, self.preview_dir / f"episode_{index:03d}.png")
        report = EpisodeReport(index, waypoints, plan, safety, preview)
        logger.info(
            "episode %d: %d steps (%.1f s), peak joint speed %.2f of the allowed, lowest fingertip %.3f m",
            index,
            len(plan.actions),
            len(plan.actions) / self.settings.fps,
            float(safety.velocity_ratio.max()),
            safety.lowest_fingertip,
        )
        if self.settings.dry_run:
            report.notes.append("dry run: nothing sent")
            return report
        if not self.settings.yes and not ask_to_execute(preview, self.read):
            report.notes.append("not confirmed: nothing sent")
            return report
        try:
            steps = self._steps(report, frame, camera)
            if self.writer is not None:
                self.writer.add_episode(
                    Episode(f"deploy_{index:03d}_{time.time_ns()}", self.settings.task, steps)
                )
            else:
                for _ in steps:
                    pass
            self._hold(plan.actions[-1], self.settings.settle_s)
        except BaseException:
            self.stop()  # Ctrl-C or an error mid-chunk: the arm must not keep going
            raise
        report.executed = True
        report.final_state = self.observe()[0].state
        return report

    # ------------------------------------------------------------------ execution
    def _action(self, action: np.ndarray) -> dict[str, float]:
        joints = {
            key: float(q) for key, q in zip(self.joint_keys, action[: len(self.joint_keys)], strict=True)
        }
        self._last_gripper = float(action[len(self.joint_keys)])
        return {**joints, self.settings.gripper_action_key: self._last_gripper}

    def _steps(self, report: EpisodeReport, frame: RGBDFrame, camera: CameraModel):
        """Send the chunk at ``fps``; yield one recorded frame per action (observation before it)."""
        period = 1.0 / self.settings.fps
        start = time.perf_counter()
        for step, action in enumerate(report.plan.actions):
            if step:
                frame, camera = self.observe()
            self.robot.send_action(self._action(action))
            report.steps_sent = step + 1
            yield frame_record(
                self.settings.camera,
                frame.rgb,
                frame.depth,
                frame.state,
                action,
                report.waypoints,
                camera.intrinsics,
                camera.camera_to_base,
                self.settings.task,
            )
            time.sleep(max(0.0, start + (step + 1) * period - time.perf_counter()))

    def _hold(self, action: np.ndarray, seconds: float) -> None:
        period = 1.0 / self.settings.fps
        for _ in range(max(int(round(seconds * self.settings.fps)), 0)):
            self.robot.send_action(self._action(action))
            time.sleep(period)

    def stop(self) -> None:
        """Stop the arm: the robot's own ``stop()``, else hold the last measured joints."""
        stop = getattr(self.robot, "stop", None)
        try:
            if callable(stop):
                stop()
            elif self._last_state is not None:
                hold = np.concatenate([self._last_state[: len(self.joint_keys)], [self._last_gripper]])
                self.robot.send_action(self._action(hold))
        except Exception as err:  # noqa: BLE001 - the original error matters more
            logger.error("could not stop the robot: %s", err)
