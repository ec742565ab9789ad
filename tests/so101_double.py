"""A stand-in for the SO-101's serial bus, so LeRobot's own ``SOFollower`` runs without hardware.

`SO101BusDouble` is LeRobot's ``FeetechMotorsBus`` with only the wire replaced: its register reads
and writes (``_read``, ``_write``, ``_sync_read``, ``_sync_write``) go to a register file per
motor instead of a serial port, so LeRobot's calibration, sign encoding and normalization run
unchanged. The registers are backed by `SO101ArmDouble`, the physical arm: joint angles in the
URDF's convention, each STS3215 encoder mounted at an arbitrary tick (as a horn is), with
``Present_Position = encoder - Homing_Offset`` (Feetech) and a ``Goal_Position`` that moves the
joint at once while torque is on, clamped to the position limit registers as the servo does.
`SO101ArmDouble.tcp_pose` is the forward kinematics of the planner's SO-101 description.

`follower_on_double` builds LeRobot's ``SO101Follower`` on it; `SO101BusDouble.record_ranges_of_motion`
plays the operator who sweeps every joint through its range during ``calibrate()``.
"""

from __future__ import annotations

import contextlib
from unittest import mock

import numpy as np
from lerobot.motors import MotorCalibration
from lerobot.motors.feetech import FeetechMotorsBus
from lerobot.motors.motors_bus import MotorsBusBase, get_address

from lerobot_a0.hardware.so101 import ARM_MOTORS, GRIPPER_MOTOR, MOTORS, TICKS_PER_TURN
from lerobot_a0.robots import get_robot_spec
from lerobot_a0.robots.kinematics import forward_kinematics, translate
from lerobot_a0.robots.so101 import SO101_JAW_LIMITS, SO101_TCP_OFFSET, so101_description

# Encoder reading of each motor at the URDF's zero pose (jaw: at 0 rad): arbitrary, as assembled.
DEFAULT_ENCODER_AT_ZERO = {
    "shoulder_pan": 1930,
    "shoulder_lift": 2210,
    "elbow_flex": 1785,
    "wrist_flex": 2302,
    "wrist_roll": 2051,
    "gripper": 1500,
}
TICKS_PER_RADIAN = TICKS_PER_TURN / (2 * np.pi)


class SO101ArmDouble:
    """The physical arm behind the bus: URDF joint angles (rad) and the encoders that read them."""

    def __init__(self, joints=None, jaw: float = 0.0, encoder_at_zero: dict[str, int] | None = None):
        spec = get_robot_spec("so101", "builtin")
        self.limits = {m: tuple(spec.joint_limits[i]) for i, m in enumerate(ARM_MOTORS)}
        self.limits[GRIPPER_MOTOR] = SO101_JAW_LIMITS
        self.angles = dict.fromkeys(MOTORS, 0.0)
        self.encoder_at_zero = dict(encoder_at_zero or DEFAULT_ENCODER_AT_ZERO)
        self.set_joints(np.zeros(len(ARM_MOTORS)) if joints is None else joints, jaw)
        description = so101_description()
        self._bodies = description.bodies
        self._tcp = description.flange @ translate(z=SO101_TCP_OFFSET)

    def set_joints(self, joints, jaw: float | None = None) -> None:
        """Move the arm by hand (torque off, or a test posing it)."""
        for motor, angle in zip(ARM_MOTORS, np.asarray(joints, dtype=np.float64), strict=True):
            self.angles[motor] = float(angle)
        if jaw is not None:
            self.angles[GRIPPER_MOTOR] = float(jaw)

    def joints(self) -> np.ndarray:
        return np.array([self.angles[m] for m in ARM_MOTORS])

    def encoder(self, motor: str) -> int:
        ticks = self.encoder_at_zero[motor] + self.angles[motor] * TICKS_PER_RADIAN
        return int(round(ticks)) % TICKS_PER_TURN

    def drive_to(self, motor: str, encoder: int) -> None:
        """The servo turns its joint until the encoder reads ``encoder`` (the nearer way round)."""
        delta = (encoder - self.encoder(motor) + TICKS_PER_TURN // 2) % TICKS_PER_TURN - TICKS_PER_TURN // 2
        self.angles[motor] += delta / TICKS_PER_RADIAN

    def tcp_pose(self) -> np.ndarray:
        """World 4x4 pose of the planner's TCP (the URDF's gripper_frame_link) at the current joints."""
        return forward_kinematics(self._bodies, self._tcp, self.joints())


class SO101BusDouble(FeetechMotorsBus):
    """``FeetechMotorsBus`` whose serial port is a register file backed by an `SO101ArmDouble`."""

    def __init__(self, port, motors, calibration=None, protocol_version: int = 0, arm=None):
        # FeetechMotorsBus.__init__ opens the Feetech SDK's port handlers (and needs the SDK and
        # pyserial); set what the rest of the class reads instead.
        MotorsBusBase.__init__(self, port, motors, calibration)
        self.protocol_version = protocol_version
        self._id_to_model_dict = {m.id: m.model for m in self.motors.values()}
        self._id_to_name_dict = {m.id: motor for motor, m in self.motors.items()}
        self._model_nb_to_model_dict = {v: k for k, v in self.model_number_table.items()}
        self._comm_success, self._no_error = 0, 0
        self._validate_motors()
        self.arm = arm or SO101ArmDouble()
        self._open = False
        self.registers: dict[int, dict[int, int]] = {
            m.id: self._factory_registers(m.model) for m in motors.values()
        }
        self.goal_writes = 0  # Goal_Position writes received, for tests

    def _factory_registers(self, model: str) -> dict[int, int]:
        table = self.model_ctrl_table[model]
        registers = {addr: 0 for addr, _ in table.values()}
        registers[table["Max_Position_Limit"][0]] = self.model_resolution_table[model] - 1
        registers[table["Model_Number"][0]] = self.model_number_table[model]
        return registers

    @property
    def _has_different_ctrl_tables(self) -> bool:
        # LeRobot compares the tables with deepdiff (an optional extra); plain equality does here.
        first = self.model_ctrl_table[self.models[0]]
        return any(self.model_ctrl_table[model] != first for model in self.models[1:])

    # ------------------------------------------------------------------ the port
    @property
    def is_connected(self) -> bool:
        return self._open

    def _connect(self, handshake: bool = True) -> None:
        self._open = True

    def set_timeout(self, timeout_ms: int | None = None) -> None:
        pass

    def disconnect(self, disable_torque: bool = True) -> None:
        if disable_torque:
            self.disable_torque(num_retry=5)
        self._open = False

    # ------------------------------------------------------------------ registers
    def _address(self, motor_id: int, name: str) -> int:
        return get_address(self.model_ctrl_table, self._id_to_model(motor_id), name)[0]

    def _register(self, motor_id: int, name: str) -> int:
        return self.registers[motor_id][self._address(motor_id, name)]

    def _signed(self, motor_id: int, name: str) -> int:
        return self._decode_sign(name, {motor_id: self._register(motor_id, name)})[motor_id]

    def _present_position(self, motor_id: int) -> int:
        motor = self._id_to_name(motor_id)
        return (self.arm.encoder(motor) - self._signed(motor_id, "Homing_Offset")) % TICKS_PER_TURN

    def _value(self, address: int, motor_id: int) -> int:
        if address == self._address(motor_id, "Present_Position"):
            return self._encode_sign("Present_Position", {motor_id: self._present_position(motor_id)})[
                motor_id
            ]
        return self.registers[motor_id][address]

    def _store(self, address: int, motor_id: int, value: int) -> None:
        self.registers[motor_id][address] = int(value)
        if address == self._address(motor_id, "Goal_Position") and self._register(motor_id, "Torque_Enable"):
            goal = self._signed(motor_id, "Goal_Position")
            goal = min(
                max(goal, self._register(motor_id, "Min_Position_Limit")),
                self._register(motor_id, "Max_Position_Limit"),
            )
            motor = self._id_to_name(motor_id)
            self.arm.drive_to(motor, (goal + self._signed(motor_id, "Homing_Offset")) % TICKS_PER_TURN)
            self.goal_writes += 1

    def _read(self, address, length, motor_id, *, num_retry=0, raise_on_error=True, err_msg=""):
        return self._value(address, motor_id), self._comm_success, self._no_error

    def _write(self, addr, length, motor_id, value, *, num_retry=0, raise_on_error=True, err_msg=""):
        self._store(addr, motor_id, value)
        return self._comm_success, self._no_error

    def _sync_read(self, addr, length, motor_ids, *, num_retry=0, raise_on_error=True, err_msg=""):
        return {id_: self._value(addr, id_) for id_ in motor_ids}, self._comm_success

    def _sync_write(self, addr, length, ids_values, num_retry=0, raise_on_error=True, err_msg=""):
        for id_, value in ids_values.items():
            self._store(addr, id_, value)
        return self._comm_success

    # ------------------------------------------------------------------ the operator
    def record_ranges_of_motion(self, motors=None, display_values: bool = True):
        """What ``SOFollower.calibrate`` records while the operator sweeps each joint from limit to
        limit: the raw positions at both ends, the arm put back where it was."""
        names = self._get_motors_list(motors)
        start = dict(self.arm.angles)
        mins, maxes = {}, {}
        for motor in names:
            ends = []
            for angle in self.arm.limits[motor]:
                self.arm.angles[motor] = float(angle)
                ends.append(self.sync_read("Present_Position", [motor], normalize=False)[motor])
            mins[motor], maxes[motor] = min(ends), max(ends)
        self.arm.angles.update(start)
        return mins, maxes


def calibration_for(arm: SO101ArmDouble) -> dict[str, MotorCalibration]:
    """The calibration LeRobot's ``SOFollower.calibrate`` writes for ``arm`` (homed at the URDF zero,
    joints swept to their limits, wrist_roll over the full turn), for tests that skip the dialogue."""
    calibration = {}
    for index, motor in enumerate(MOTORS, start=1):
        homing = arm.encoder_at_zero[motor] - (TICKS_PER_TURN - 1) // 2
        if motor == "wrist_roll":
            low, high = 0, TICKS_PER_TURN - 1
        else:
            ends = [
                (arm.encoder_at_zero[motor] + round(a * TICKS_PER_RADIAN) - homing) % TICKS_PER_TURN
                for a in arm.limits[motor]
            ]
            low, high = min(ends), max(ends)
        calibration[motor] = MotorCalibration(
            id=index, drive_mode=0, homing_offset=homing, range_min=low, range_max=high
        )
    return calibration


@contextlib.contextmanager
def _bus_class(arm: SO101ArmDouble):
    def make(port, motors, calibration=None, protocol_version=0):
        return SO101BusDouble(port, motors, calibration, protocol_version, arm=arm)

    with mock.patch("lerobot.robots.so_follower.so_follower.FeetechMotorsBus", make):
        yield


def follower_on_double(config, arm: SO101ArmDouble | None = None):
    """LeRobot's ``SO101Follower`` for ``config`` (an ``SO101FollowerConfig``) with its bus replaced by
    an `SO101BusDouble` over ``arm``; connect and calibrate it as usual."""
    from lerobot.robots.so_follower import SO101Follower

    with _bus_class(arm or SO101ArmDouble()):
        return SO101Follower(config)
