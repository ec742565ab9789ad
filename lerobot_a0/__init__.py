"""lerobot-a0: A0, the affordance-aware hierarchical manipulation model, as a LeRobot plugin.

Importing the package registers with LeRobot the ``a0`` policy type, the ``a0_oracle`` policy type
(the planner fed ground-truth waypoints), the ``a0_tabletop`` / ``a0_tabletop_oracle`` and
``a0_metaworld`` / ``a0_metaworld_oracle`` envs and the ``a0_franka`` / ``a0_so101`` robot types
(franky-control is imported only when it connects).
"""

__version__ = "0.1.0"
from . import (
    configuration_a0,  # registers policy type "a0"
    configuration_oracle,  # registers policy type "a0_oracle"
    hardware,  # registers robot types "a0_franka" and "a0_so101"
    metaworld,  # registers env types "a0_metaworld" / "a0_metaworld_oracle"
    sim,  # registers env types "a0_tabletop" / "a0_tabletop_oracle" and their gym ids
)
