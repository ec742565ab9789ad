"""Entry point for LeRobot's plugin discovery: importing it registers the A0 and oracle policies and envs."""

import lerobot_a0  # noqa: F401
