"""Run a test's body in a child process with a hard time limit.

franky's C++ client blocks inside calls that hold the GIL (a gripper future's destructor joins a
thread that waits for a dead peer), so neither pytest-timeout's signal nor its thread method can
interrupt it: such a hang once held a CI run for over an hour. In a child process the parent keeps
its GIL, kills the child at the limit and fails the test with the child's traceback.
"""

import multiprocessing
import os
import sys
import traceback

import pytest


def run_isolated(function, *args, timeout_s: float):
    """``function(*args)`` in a fresh (spawned) process; its return value must pickle.

    ``function`` must be importable by name (a module-level function of a test module)."""
    context = multiprocessing.get_context("spawn")
    receiver, sender = context.Pipe(duplex=False)
    child = context.Process(target=_run_and_exit, args=(sender, function, args), daemon=True)
    child.start()
    sender.close()
    try:
        if not receiver.poll(timeout_s):
            pytest.fail(f"{function.__name__} did not finish in {timeout_s:.0f} s; its process was killed.")
        outcome, payload = receiver.recv()
    except EOFError:
        pytest.fail(f"{function.__name__}'s process died without a result (exit code {child.exitcode}).")
    finally:
        child.kill()
        child.join()
    if outcome == "error":
        pytest.fail(f"in the child process:\n{payload}", pytrace=False)
    return payload


def _run_and_exit(sender, function, args) -> None:
    try:
        result = ("ok", function(*args))
    except BaseException:  # noqa: BLE001 - every failure goes back to the parent as text
        result = ("error", traceback.format_exc())
    sender.send(result)
    sender.close()
    sys.stdout.flush()
    sys.stderr.flush()
    # No interpreter shutdown: the destructors of a lost libfranka connection wait for the dead peer.
    os._exit(0)
