"""LeRobot's and this package's command-line tools, run by a benchmark with their output in a log."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path


def executable(name: str) -> str:
    """A console script of this environment (beside the running interpreter), e.g. ``lerobot-eval``."""
    return str(Path(sys.executable).parent / name)


def run_command(command: list[str], log: Path) -> None:
    """Run a CLI with its output appended to ``log``; raise with the log's tail if it fails.

    Nothing is downloaded (``HF_HUB_OFFLINE=1``) and MuJoCo renders headless unless the caller's
    environment names another backend."""
    log.parent.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    with log.open("a") as handle:
        handle.write(f"\n$ {' '.join(command)}\n")
        handle.flush()
        result = subprocess.run(command, stdout=handle, stderr=subprocess.STDOUT, env=env)
    if result.returncode != 0:
        tool = command[2] if command[1:2] == ["-m"] else Path(command[0]).name  # python -m <module>
        raise RuntimeError(
            f"{tool} failed (exit {result.returncode}); see {log}:\n" + log.read_text()[-3000:]
        )
