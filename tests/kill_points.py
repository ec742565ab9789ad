"""Run a lerobot_a0 command in a process of its own and SIGKILL it at a chosen point, as a power cut,
the OOM killer or a service manager would: the launcher of tests/test_hard_kill.py.

The kill point is injected from outside the product code: the child process replaces one function
(``LeRobotDataset.add_frame``, ``ParquetWriter.write_table``, ...) by a wrapper that kills the
process at its k-th call, on entry or once the call returned, then calls the command's
``main(argv)``. Children are forked from a `multiprocessing` fork server that imported the
commands once, so a run starts in milliseconds instead of paying LeRobot's import (~20 s here).
"""

from __future__ import annotations

import importlib
import inspect
import multiprocessing
import os
import signal
import sys
from dataclasses import dataclass
from pathlib import Path

COMMANDS = {
    "pointing": "lerobot_a0.benchmarks.tabletop.pointing",
    "record": "lerobot_a0.benchmarks.tabletop.record",
    "convert": "lerobot_a0.convert.cli",
}
RUN_TIMEOUT_S = 300

_CONTEXT = multiprocessing.get_context("forkserver")
_CONTEXT.set_forkserver_preload([__name__, "lerobot.datasets.lerobot_dataset", *COMMANDS.values()])


@dataclass(frozen=True)
class KillPoint:
    """SIGKILL the process at the ``call``-th call of ``target`` ("module:function" or
    "module:Class.method"), on entry, or with ``after`` once that call returned."""

    target: str
    call: int = 1
    after: bool = False


def _owner_and_name(target: str) -> tuple[object, str]:
    module_name, _, path = target.partition(":")
    owner = importlib.import_module(module_name)
    *parents, name = path.split(".")
    for parent in parents:
        owner = getattr(owner, parent)
    return owner, name


def _arm(kill: KillPoint) -> None:
    owner, name = _owner_and_name(kill.target)
    static = inspect.getattr_static(owner, name)
    original = static.__func__ if isinstance(static, (staticmethod, classmethod)) else static
    calls = 0

    def killing(*args, **kwargs):
        nonlocal calls
        calls += 1
        if calls == kill.call and not kill.after:
            os.kill(os.getpid(), signal.SIGKILL)
        result = original(*args, **kwargs)
        if calls == kill.call:
            os.kill(os.getpid(), signal.SIGKILL)
        return result

    setattr(
        owner, name, type(static)(killing) if isinstance(static, (staticmethod, classmethod)) else killing
    )


def _child(command: str, argv: list[str], kill: KillPoint | None, log: str) -> None:
    descriptor = os.open(log, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    os.dup2(descriptor, 1)
    os.dup2(descriptor, 2)
    if kill is not None:
        _arm(kill)
    sys.exit(importlib.import_module(COMMANDS[command]).main(argv))


def run(command: str, argv: list[str], log: Path, kill: KillPoint | None = None) -> int:
    """Run ``command`` ("pointing", "record" or "convert") with ``argv`` in a child process, its
    output appended to ``log``; return its exit code, negative for the signal that ended it (-9)."""
    process = _CONTEXT.Process(target=_child, args=(command, list(argv), kill, str(log)))
    process.start()
    process.join(RUN_TIMEOUT_S)
    if process.is_alive():
        process.kill()
        process.join()
        raise TimeoutError(f"{command} {' '.join(argv)} ran over {RUN_TIMEOUT_S} s; see {log}")
    return process.exitcode
