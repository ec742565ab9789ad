"""A Meta-World env's full state (physics and the env's own bookkeeping), to look ahead and come back."""

from __future__ import annotations

import mujoco
import numpy as np

_STATE = mujoco.mjtState.mjSTATE_INTEGRATION


class SavedState:
    """The physics state and the env's own bookkeeping, to put back after a look-ahead."""

    def __init__(self, sawyer):
        model, data = sawyer.model, sawyer.data
        self.physics = np.empty(mujoco.mj_stateSize(model, _STATE))
        mujoco.mj_getState(model, data, self.physics, _STATE)
        self.qpos, self.mocap_pos, self.mocap_quat = (
            data.qpos.copy(),
            data.mocap_pos.copy(),
            data.mocap_quat.copy(),
        )
        self.attributes = {
            name: value.copy() if isinstance(value, np.ndarray) else value
            for name, value in vars(sawyer).items()
            if isinstance(value, np.ndarray | bool | int | float)
        }

    def restore(self, sawyer) -> None:
        mujoco.mj_setState(sawyer.model, sawyer.data, self.physics, _STATE)
        mujoco.mj_forward(sawyer.model, sawyer.data)
        for name, value in self.attributes.items():
            setattr(sawyer, name, value.copy() if isinstance(value, np.ndarray) else value)


def robot_joints(model) -> tuple[np.ndarray, np.ndarray]:
    """The qpos and qvel addresses of the robot's joints (the arm and the fingers: every joint of the
    bodies under the hand's root body)."""
    root = int(model.body_rootid[model.body("hand").id])
    joints = [j for j in range(model.njnt) if model.body_rootid[model.jnt_bodyid[j]] == root]
    return np.array([model.jnt_qposadr[j] for j in joints]), np.array([model.jnt_dofadr[j] for j in joints])


def put_robot_back(sawyer, start: SavedState) -> None:
    """Teleport the robot (joints, fingers and mocap) to its pose in ``start``, at rest, leaving every
    object where it is now: a look-ahead from the pose Meta-World's experts were written for."""
    model, data = sawyer.model, sawyer.data
    qpos, qvel = robot_joints(model)
    data.qpos[qpos] = start.qpos[qpos]
    data.qvel[qvel] = 0.0
    data.mocap_pos[:], data.mocap_quat[:] = start.mocap_pos, start.mocap_quat
    mujoco.mj_forward(model, data)
