"""How each trained column is trained: A0's two-stage recipe (pointing pretraining, then optional
fine-tuning on the demonstrations) and LeRobot's diffusion and ACT at A0's training time."""

from __future__ import annotations

from pathlib import Path

from lerobot_a0.benchmarks.baselines import diffusion_arguments
from lerobot_a0.benchmarks.budget import budget_schedule, steps_in_budget
from lerobot_a0.benchmarks.tabletop.datasets import task_episodes
from lerobot_a0.benchmarks.tabletop.settings import A0_PRESET, Settings
from lerobot_a0.benchmarks.training import metrics_path, train, training_seconds

CONFIGS = Path(__file__).resolve().parents[3] / "configs"
A0_LOG_FREQ = 100
BASELINE_LOG_FREQ = 20

BASELINE_ARGUMENTS = {
    "diffusion": diffusion_arguments(64),  # the recorded 64 px frames
    "act": [
        "--policy.type=act",
        "--policy.pretrained_backbone_weights=null",
        "--policy.dim_model=256",
        "--policy.dim_feedforward=1024",
        # LeRobot's 1e-5 suits its 100k-step runs; over this budget's ~100 steps it barely moves.
        "--policy.optimizer_lr=1e-4",
        "--policy.optimizer_lr_backbone=1e-4",
        "--num_workers=0",
    ],
}


def a0_arguments() -> list[str]:
    return [
        f"--config_path={CONFIGS / f'{A0_PRESET}.json'}",
        "--policy.previous_frame_source=stored",
        f"--log_freq={A0_LOG_FREQ}",
    ]


def finetune_arguments(pretrained: str) -> list[str]:
    # The pointing stage's settings and weights; the fine-tuning schedule restarts from warm-up. The
    # image encoder (where the still-scene grounding lives) stays fixed: fine-tuned on the few
    # demonstrations it drifts to tracking held objects and first-frame hits fall (docs/closed_loop.md).
    return [
        f"--policy.path={pretrained}",
        "--policy.freeze_image_encoder=true",
        "--num_workers=0",
        f"--log_freq={A0_LOG_FREQ}",
    ]


def baseline_arguments(kind: str, steps: int, dataset: Path, task: str) -> list[str]:
    """A baseline's ``lerobot-train`` arguments for one task's demonstrations and its budget's steps."""
    return [
        *BASELINE_ARGUMENTS[kind],
        *budget_schedule(kind, steps),
        f"--log_freq={BASELINE_LOG_FREQ}",
        f"--dataset.episodes={task_episodes(dataset, task)}",
    ]


def train_run(settings: Settings, name: str, dataset: Path, arguments: list[str], steps: int) -> dict:
    """``lerobot-train`` into ``<work-dir>/train/<name>``, resuming from its last checkpoint."""
    return train(
        settings.work_dir / "train" / name,
        dataset,
        arguments,
        steps,
        batch_size=settings.batch_size,
        save_freq=settings.save_freq,
        log=settings.log(f"train_{name}"),
    )


def a0_training_seconds(settings: Settings) -> float:
    """The A0 column's training time (pointing, plus fine-tuning where on) at its median logged step
    time, startup not counted: the baselines' default budget."""
    seconds = training_seconds(
        metrics_path(settings.log("train_a0_pointing")), settings.batch_size, settings.pointing_steps
    )
    if settings.finetune_steps:
        seconds += training_seconds(
            metrics_path(settings.log("train_a0")), settings.batch_size, settings.finetune_steps
        )
    return seconds


def baseline_steps(settings: Settings, kind: str, dataset: Path, task: str, seconds: float) -> int:
    """Steps that fit ``seconds`` of ``lerobot-train`` steps for this baseline: a short run's median
    logged step time on one task's demonstrations, startup not counted, the same measure as A0's."""
    arguments = [f"--dataset.episodes={task_episodes(dataset, task)}", *BASELINE_ARGUMENTS[kind]]
    return steps_in_budget(
        kind, dataset, arguments, seconds, batch_size=settings.batch_size, work_dir=settings.work_dir
    )
