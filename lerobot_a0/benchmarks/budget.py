"""A baseline's training steps for a wall-clock budget: a short probe run of ``lerobot-train``
measures its step time the way a benchmark measures A0's (the median logged step time, startup not
counted), and the budget is divided by it."""

from __future__ import annotations

import shutil
from pathlib import Path

from lerobot_a0.benchmarks.commands import run_command
from lerobot_a0.benchmarks.training import lerobot_train, metrics_path, training_seconds

PROBE_STEPS = 30  # three logged windows of 10 steps


def probe_step_seconds(
    name: str, dataset: Path, arguments: list[str], *, batch_size: int, work_dir: Path
) -> float:
    """Median seconds per ``lerobot-train`` step of a short run on ``dataset`` with ``arguments``
    (the policy and its settings); the probe's log is ``<work_dir>/logs/speed_<name>.log``."""
    probe = work_dir / "train" / f"_speed_{name}"
    if probe.exists():
        shutil.rmtree(probe)
    log = work_dir / "logs" / f"speed_{name}.log"
    metrics = metrics_path(log)
    metrics.unlink(missing_ok=True)  # this probe's windows only
    run_command(
        [
            *lerobot_train(metrics),
            f"--dataset.repo_id=lerobot_a0/{dataset.name}",
            f"--dataset.root={dataset}",
            f"--output_dir={probe}",
            f"--batch_size={batch_size}",
            "--policy.push_to_hub=false",
            "--policy.device=cpu",
            f"--steps={PROBE_STEPS}",
            f"--log_freq={PROBE_STEPS // 3}",
            "--save_checkpoint=false",
            "--wandb.enable=false",
            *arguments,
        ],
        log,
    )
    shutil.rmtree(probe, ignore_errors=True)
    per_step = training_seconds(metrics, batch_size, 1)
    if per_step <= 0:
        raise RuntimeError(f"No samples/s logged by the {name} speed probe; see {log}.")
    return per_step


def steps_in_budget(
    name: str, dataset: Path, arguments: list[str], seconds: float, *, batch_size: int, work_dir: Path
) -> int:
    """Steps that fit ``seconds`` of training at the probe's step time (at least one)."""
    per_step = probe_step_seconds(name, dataset, arguments, batch_size=batch_size, work_dir=work_dir)
    return max(1, int(seconds / per_step))


def budget_schedule(policy_type: str, steps: int) -> list[str]:
    """The learning-rate schedule fitted to the budget's steps: LeRobot's diffusion warms up over
    500 steps, which would keep its learning rate under a fifth of the peak for the whole run."""
    return [f"--policy.scheduler_warmup_steps={max(1, steps // 10)}"] if policy_type == "diffusion" else []
