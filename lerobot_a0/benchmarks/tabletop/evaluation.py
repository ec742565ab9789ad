"""Measuring a column: ``lerobot-eval`` of one (column, robot, task) cell on held-out seeds, and A0's
first-frame grounding."""

from __future__ import annotations

import json
import shutil

import numpy as np

from lerobot_a0.benchmarks.commands import executable, run_command
from lerobot_a0.benchmarks.tabletop.settings import A0_COLUMNS, Settings


def evaluate_cell(
    settings: Settings,
    column: str,
    robot: str,
    task: str,
    checkpoint: str | None,
    name: str | None = None,
) -> dict:
    """``lerobot-eval`` of one (column, robot, task) cell on seeds eval_seed...; per-episode results.
    ``name`` (default: the column) names its output folder and log, e.g. one training run of A0's."""
    name = name or column
    output = settings.work_dir / "eval" / name / robot / task
    if output.exists():
        shutil.rmtree(output)
    common = [
        f"--env.task={task}",
        f"--env.robot={robot}",
        f"--env.episode_length={settings.episode_length}",
        f"--eval.n_episodes={settings.episodes_of(column)}",
        "--eval.batch_size=1",
        "--eval.use_async_envs=false",
        "--policy.device=cpu",
        f"--seed={settings.eval_seed}",
        f"--output_dir={output}",
    ]
    planner = [f'--policy.planner_kwargs={{"robot": "{robot}", "on_failure": "hold"}}']
    if column == "oracle":
        arguments = [
            "--env.type=a0_tabletop_oracle",
            "--policy.type=a0_oracle",
            "--policy.push_to_hub=false",
            *planner,
        ]
    elif column in A0_COLUMNS:
        arguments = [
            "--env.type=a0_tabletop",
            f"--policy.path={checkpoint}",
            "--policy.planner=action_execution",
            *planner,
        ]
    else:  # LeRobot baselines see the frames at their training size
        arguments = [
            "--env.type=a0_tabletop",
            f"--env.pixels_size={settings.frame_size}",
            f"--policy.path={checkpoint}",
        ]
    run_command(
        [executable("lerobot-eval"), *arguments, *common], settings.log(f"eval_{name}_{robot}_{task}")
    )
    info = json.loads((output / "eval_info.json").read_text())
    # One task, batch size 1: episode i ran on seed eval_seed + i.
    outcomes = info["per_task"][0]["metrics"]["successes"]
    successes = {str(settings.eval_seed + i): bool(s) for i, s in enumerate(outcomes)}
    return {
        "success_rate": float(np.mean(outcomes)),
        "successes": successes,
        "seconds_per_episode": round(info["overall"]["eval_ep_s"], 2),
    }


def measure_grounding(
    settings: Settings, checkpoint: str, robot: str = "panda", wordings: str = "train"
) -> dict:
    """First-frame grounding of an A0 checkpoint: ``grounding_scenes`` held-out scenes per task, with
    ``robot`` in view and instructions from ``wordings``."""
    from lerobot_a0.benchmarks.tabletop.grounding import (
        grounding_report,
        grounding_scenes,
        predict_first_waypoints,
    )
    from lerobot_a0.checkpoints import load_checkpoint

    policy, _ = load_checkpoint(checkpoint)
    start = settings.eval_seed
    scenes = [
        s
        for task in settings.tasks
        for s in grounding_scenes(
            task, range(start, start + settings.grounding_scenes), robot=robot, wordings=wordings
        )
    ]
    return grounding_report(scenes, predict_first_waypoints(policy, scenes))
