"""Real-robot drivers as LeRobot robot types; each imports only robots, camera and calibration.

`franka`: the ``a0_franka`` robot (FR3 / Panda through franky-control, imported on connect).
`so101`: the planner's SO-101 radians <-> LeRobot's own ``so101_follower`` positions;
`so101_robot`: the ``a0_so101`` robot (LeRobot's ``SO101Follower`` in the planner's radians).
"""

from .franka import FrankaFranky, FrankaFrankyConfig
from .so101 import SO101JointMap
from .so101_robot import A0SO101, A0SO101Config
