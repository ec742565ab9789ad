"""A recording's ``observation.state`` in its driver's units -> the planner's joint angles and gripper.

A LeRobot dataset names each state value (``info.json``: the state feature's ``names``). The names
tell which driver wrote it, and so its units:

* ``so101_follower`` (``lerobot-record --robot.type=so101_follower``): ``shoulder_pan.pos`` ..
  ``wrist_roll.pos``, ``gripper.pos``; the arm in LeRobot degrees (``use_degrees=True``) or in
  -100..100 of each joint's calibrated range, the gripper 0 (closed) .. 100 (open). The mapping is
  `lerobot_a0.hardware.so101.SO101JointMap`'s, the one deployment uses.
* the planner's own names in radians, gripper opening in metres: this package's robot types
  (``a0_franka``, ``a0_so101``: ``<joint>.pos`` + ``gripper.width``), `lerobot-a0-deploy`'s recordings
  and `lerobot-a0-record`'s simulator episodes (``<joint>`` + ``gripper_opening``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..data.contract import STATE
from ..hardware.so101 import ARM_MOTORS, GRIPPER_MOTOR, MOTORS, SO101JointMap
from ..robots import RobotSpec, get_robot_spec

SO101_UNITS = ("degrees", "range")
OPENING_NAMES = ("gripper.width", "gripper_opening")  # metres between the pads


@dataclass(frozen=True)
class JointTrack:
    """One episode's arm joint angles (N, n) in radians and gripper closure (N,): 0 open .. 1 closed."""

    angles: np.ndarray
    closure: np.ndarray


@dataclass(frozen=True)
class StateLayout:
    """Where in ``observation.state`` the arm joints and the gripper are, and in what units."""

    joint_columns: tuple[int, ...]
    gripper_column: int
    spec: RobotSpec
    so101_map: SO101JointMap | None = None  # set for so101_follower states

    def track(self, state: np.ndarray) -> JointTrack:
        state = np.asarray(state, dtype=np.float64)
        if not np.isfinite(state).all():
            rows = np.flatnonzero(~np.isfinite(state).all(axis=1))
            raise ValueError(f"{STATE} holds NaN or inf at frames {rows[:10].tolist()}")
        raw = state[:, list(self.joint_columns)]
        gripper = state[:, self.gripper_column]
        if self.so101_map is None:
            angles, opening = raw, gripper
        else:
            keys = [f"{motor}.pos" for motor in ARM_MOTORS]
            angles = np.array([self.so101_map.joint_angles(dict(zip(keys, row, strict=True))) for row in raw])
            opening = np.array([self.so101_map.gripper_opening(value) for value in gripper])
        closure = 1.0 - np.clip(opening / self.spec.max_opening, 0.0, 1.0)
        return JointTrack(angles, closure)


def state_layout(
    names: Sequence[str] | None,
    robot: str,
    *,
    so101_units: str = "degrees",
    so101_calibration: Path | None = None,
) -> StateLayout:
    """The layout of a dataset's state names for ``robot``; a clear error when they match none."""
    spec = get_robot_spec(robot, "builtin")
    names = list(names or [])
    index = {name: i for i, name in enumerate(names)}
    planner = [[joint, f"{joint}.pos"] for joint in spec.arm_joints]
    columns = [next((index[n] for n in options if n in index), None) for options in planner]
    gripper = next((index[n] for n in OPENING_NAMES if n in index), None)
    if None not in columns and gripper is not None:
        return StateLayout(tuple(columns), gripper, spec)
    if robot == "so101" and all(f"{motor}.pos" in index for motor in MOTORS):
        return StateLayout(
            tuple(index[f"{motor}.pos"] for motor in ARM_MOTORS),
            index[f"{GRIPPER_MOTOR}.pos"],
            spec,
            _so101_map(so101_units, so101_calibration),
        )
    expected = [f"{joint}[.pos]" for joint in spec.arm_joints] + [" | ".join(OPENING_NAMES)]
    if robot == "so101":
        expected = [*expected, "or so101_follower's " + ", ".join(f"{m}.pos" for m in MOTORS)]
    raise ValueError(
        f"{STATE} names {names} do not match the {robot} description: expected {expected}. "
        "Pass the --robot that recorded the dataset."
    )


def _so101_map(units: str, calibration: Path | None) -> SO101JointMap:
    if units not in SO101_UNITS:
        raise ValueError(f"--so101-units must be one of {SO101_UNITS}, got {units!r}")
    if units == "degrees":
        return SO101JointMap(use_degrees=True)
    if calibration is None:
        raise ValueError(
            "so101_follower positions in -100..100 (use_degrees=False) are fractions of each joint's "
            "calibrated range: pass --so101-calibration with the follower's calibration JSON (LeRobot "
            "writes it to ~/.cache/huggingface/lerobot/calibration/robots/so101_follower/<id>.json)"
        )
    return SO101JointMap(use_degrees=False, calibration=load_follower_calibration(calibration))


@dataclass(frozen=True)
class MotorRange:
    range_min: int
    range_max: int


def load_follower_calibration(path: Path) -> dict[str, MotorRange]:
    """LeRobot's motor calibration JSON ({motor: {"range_min", "range_max", ...}}) -> ranges by motor."""
    import json

    path = Path(path)
    try:
        record = json.loads(path.read_text())
        return {motor: MotorRange(int(v["range_min"]), int(v["range_max"])) for motor, v in record.items()}
    except FileNotFoundError as err:
        raise FileNotFoundError(f"follower calibration {path} not found") from err
    except (json.JSONDecodeError, KeyError, TypeError, AttributeError) as err:
        raise ValueError(
            f"{path} is not a LeRobot motor calibration ({{motor: {{range_min, range_max, ...}}}}): {err}"
        ) from err
