"""``lerobot-train`` for a benchmark: resumed from its last checkpoint, with its speed and loss read
from the metrics `logged_train` writes (one JSON line per log step), not from its log text."""

from __future__ import annotations

import json
import logging
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from lerobot_a0.benchmarks.commands import run_command

logger = logging.getLogger(__name__)

LOGGED_TRAIN = "lerobot_a0.benchmarks.logged_train"
# lerobot-train's checkpoint layout (lerobot.utils.constants), named here to keep LeRobot's import
# out of the benchmarks' start-up.
LAST_CHECKPOINT = "last"
TRAIN_CONFIG = "pretrained_model/train_config.json"
TRAINING_STEP = "training_state/training_step.json"


def metrics_path(log: Path) -> Path:
    """Where a training run logged to ``log`` writes its metrics: beside the log."""
    return log.with_suffix(".metrics.jsonl")


def lerobot_train(metrics: Path) -> list[str]:
    """The ``lerobot-train`` command (arguments follow) that also appends its metrics to ``metrics``."""
    return [sys.executable, "-m", LOGGED_TRAIN, str(metrics)]


def read_metrics(path: Path) -> list[dict]:
    """Every logged step of a metrics file (``[]`` where none was written)."""
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def step_seconds(metrics: list[dict], batch_size: int) -> list[float]:
    """Seconds per step of each logged window (a window's samples/s at ``batch_size``)."""
    return [batch_size / row["samples_per_s"] for row in metrics if row.get("samples_per_s", 0) > 0]


def training_seconds(metrics: Path, batch_size: int, steps: int) -> float:
    """Seconds ``steps`` training steps take at the median logged step time: robust to a window
    slowed by another job or a resumed run's repeats; startup is not counted (0.0: nothing logged)."""
    seconds = step_seconds(read_metrics(metrics), batch_size)
    return steps * float(np.median(seconds)) if seconds else 0.0


def _is_complete(checkpoint: Path) -> bool:
    return (checkpoint / TRAIN_CONFIG).is_file() and (checkpoint / TRAINING_STEP).is_file()


def resume_checkpoint(output: Path) -> Path | None:
    """The checkpoint a rerun of the training into ``output`` resumes from, None: start from nothing.

    lerobot-train writes a checkpoint in full before it points ``checkpoints/last`` at it, so a kill
    while saving leaves ``last`` on the checkpoint before. It moves the link by deleting and
    creating it again: a kill between the two leaves no link, and then the newest numbered
    checkpoint is complete. The first checkpoint is linked without a deletion, so a lone numbered
    folder without a link is one whose saving was killed.
    """
    checkpoints = output / "checkpoints"
    last = checkpoints / LAST_CHECKPOINT
    if last.exists():
        return last if _is_complete(last) else None
    numbered = sorted((p for p in checkpoints.glob("[0-9]*") if p.name.isdigit()), key=lambda p: int(p.name))
    return numbered[-1] if len(numbered) > 1 and _is_complete(numbered[-1]) else None


def checkpoint_step(checkpoint: Path) -> int:
    """The training step a lerobot-train checkpoint holds."""
    return int(json.loads((checkpoint / TRAINING_STEP).read_text())["step"])


def train(
    output: Path,
    dataset: Path,
    arguments: list[str],
    steps: int,
    *,
    batch_size: int,
    save_freq: int,
    log: Path,
) -> dict:
    """``lerobot-train`` of ``dataset`` into ``output`` for ``steps`` steps, resuming from its last
    checkpoint (see `resume_checkpoint`); ``arguments`` choose the policy. Returns the checkpoint, the
    step it resumed from (0: started from nothing), the wall-clock seconds, the median samples/s and
    the loss curve ([step, loss] per logged window)."""
    link = output / "checkpoints" / LAST_CHECKPOINT
    metrics = metrics_path(log)
    common = [f"--steps={steps}", f"--save_freq={min(save_freq, steps)}", "--wandb.enable=false"]
    resume_from = resume_checkpoint(output)
    resumed_step = checkpoint_step(resume_from) if resume_from is not None else 0
    if resume_from is not None:
        logger.info(
            "%s/%s: resuming from step %d of %d (%s)",
            output.parent.name,
            output.name,
            resumed_step,
            steps,
            resume_from.relative_to(output),
        )
        if resume_from != link:  # finish the link update the kill interrupted
            link.unlink(missing_ok=True)
            link.symlink_to(resume_from.name)
        command = [f"--config_path={link / TRAIN_CONFIG}", "--resume=true", *common]
    else:
        if output.exists():  # interrupted before its first checkpoint: lerobot-train refuses the folder
            shutil.rmtree(output)
        metrics.unlink(missing_ok=True)  # the steps of a run started again from nothing
        command = [
            f"--dataset.repo_id=lerobot_a0/{dataset.name}",
            f"--dataset.root={dataset}",
            f"--output_dir={output}",
            f"--batch_size={batch_size}",
            "--policy.push_to_hub=false",
            "--policy.device=cpu",
            *arguments,
            *common,
        ]
    start = time.perf_counter()
    run_command([*lerobot_train(metrics), *command], log)
    logged = read_metrics(metrics)
    rates = [row["samples_per_s"] for row in logged if row.get("samples_per_s", 0) > 0]
    return {
        "checkpoint": str(link / "pretrained_model"),
        "steps": steps,
        "resumed_from_step": resumed_step,
        "seconds": round(time.perf_counter() - start, 1),
        "samples_per_s": round(float(np.median(rates)), 1) if rates else None,
        "loss_curve": loss_curve(logged),
    }


def loss_curve(metrics: list[dict]) -> list[list[float]]:
    """[step, loss] per logged window, by step; a step logged again by a resumed run (the steps
    after its last checkpoint are trained twice) keeps its latest value."""
    by_step = {row["steps"]: round(row["loss"], 5) for row in metrics if "loss" in row}
    return [[step, loss] for step, loss in sorted(by_step.items())]
