"""Every observation key the package reads or writes is defined once, in `lerobot_a0.data.contract`."""

import re
from pathlib import Path

import lerobot_a0
from lerobot_a0.data.contract import (
    CAMERA_EXTRINSICS,
    CAMERA_INTRINSICS,
    DEPTH,
    ENV_ORACLE_WAYPOINTS,
    ORACLE_WAYPOINTS,
    STATE,
    env_features_map,
)

PACKAGE = Path(lerobot_a0.__file__).parent
CONTRACT = PACKAGE / "data" / "contract.py"
# A string literal that starts with a key, e.g. "observation.depth" or f"observation.{name}".
KEY_LITERAL = re.compile(r"""(?<![\w`])[rRbBfF]{0,2}["']observation\.""")
# A raw a0_tabletop observation read or written by its literal name, e.g. observation["agent_pos"].
RAW_KEY_LITERAL = re.compile(
    r"""\[\s*["'](pixels|depth|agent_pos|camera_intrinsics|camera_extrinsics|oracle_waypoints)["']\s*\]"""
)


def _package_sources():
    return [path for path in sorted(PACKAGE.rglob("*.py")) if path != CONTRACT]


def test_no_module_spells_out_an_observation_key():
    found = [
        f"{path.relative_to(PACKAGE.parent)}:{number}: {line.strip()}"
        for path in _package_sources()
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
        if KEY_LITERAL.search(line) or RAW_KEY_LITERAL.search(line)
    ]
    assert found == [], "use the constants of lerobot_a0.data.contract instead:\n" + "\n".join(found)


def test_the_env_gives_every_key_the_planner_reads():
    from lerobot_a0.sim.config import A0TabletopEnvConfig

    config = A0TabletopEnvConfig()
    assert config.features_map == env_features_map(["front"])
    assert {DEPTH, CAMERA_INTRINSICS, CAMERA_EXTRINSICS, STATE} <= set(config.features_map.values())
    assert set(config.features) <= set(config.features_map)


def test_the_oracle_env_gives_what_the_oracle_policy_reads():
    from lerobot_a0.configuration_oracle import A0OracleConfig
    from lerobot_a0.sim.config import A0TabletopOracleEnvConfig

    config = A0TabletopOracleEnvConfig()
    assert config.features_map[ENV_ORACLE_WAYPOINTS] == ORACLE_WAYPOINTS == A0OracleConfig().waypoints_key
