"""Meta-World through LeRobot's own env (`a0_metaworld`, `a0_metaworld_oracle`).

Importing this package registers the two env types; metaworld itself is imported only when an env
is made (`lerobot_a0.metaworld.env`, the ``metaworld`` extra).
"""

from .config import A0MetaworldEnvConfig, A0MetaworldOracleEnvConfig
from .tasks import GROUPS, MT50, all_tasks, instruction, resolve_tasks, task_groups

__all__ = [
    "GROUPS",
    "MT50",
    "A0MetaworldEnvConfig",
    "A0MetaworldOracleEnvConfig",
    "all_tasks",
    "instruction",
    "resolve_tasks",
    "task_groups",
]
