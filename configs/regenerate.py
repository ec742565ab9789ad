"""Rewrite configs/<preset>.json from `A0_PRESETS` in lerobot_a0/configuration_a0.py, their one source.

python configs/regenerate.py
"""

from pathlib import Path

from lerobot_a0.configuration_a0 import write_preset_configs

if __name__ == "__main__":
    for path in write_preset_configs(Path(__file__).parent):
        print(f"wrote {path}")
