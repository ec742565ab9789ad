"""MuJoCo tabletop benchmark of A0's four tasks (`a0_tabletop`).

Importing this package is cheap (neither MuJoCo nor the experts are imported): it registers the
gymnasium ids ``lerobot_a0/A0Tabletop-v0`` (entry point `lerobot_a0.sim.env.A0TabletopEnv`) and
``lerobot_a0/A0TabletopOracle-v0`` (`lerobot_a0.sim.experts.make_oracle_env`), and the LeRobot
``EnvConfig`` subclasses ``a0_tabletop`` and ``a0_tabletop_oracle``. Without a display it defaults
``MUJOCO_GL`` to ``egl`` (headless rendering) unless the variable is already set.
"""

import os

if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
    os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym  # noqa: E402

from .config import (  # noqa: E402
    GYM_ID,
    ORACLE_GYM_ID,
    ROBOT_NAMES,
    TASK_NAMES,
    A0TabletopEnvConfig,
    A0TabletopOracleEnvConfig,
)

if GYM_ID not in gym.registry:
    gym.register(id=GYM_ID, entry_point="lerobot_a0.sim.env:A0TabletopEnv", max_episode_steps=300)
if ORACLE_GYM_ID not in gym.registry:
    gym.register(
        id=ORACLE_GYM_ID, entry_point="lerobot_a0.sim.experts:make_oracle_env", max_episode_steps=300
    )

__all__ = [
    "GYM_ID",
    "ORACLE_GYM_ID",
    "ROBOT_NAMES",
    "TASK_NAMES",
    "A0TabletopEnvConfig",
    "A0TabletopOracleEnvConfig",
]
