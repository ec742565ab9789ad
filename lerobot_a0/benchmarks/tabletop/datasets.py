"""The closed loop's datasets: the recorded demonstrations, the pointing sets, and the copies each
column trains on (both robots' data for A0, the baselines' keys only for diffusion and ACT)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from lerobot_a0.benchmarks.commands import executable, run_command
from lerobot_a0.benchmarks.tabletop.settings import HISTORY_STRIDE, Settings
from lerobot_a0.data.contract import ACTION, OBSERVATION_PREFIX, STATE, image_key
from lerobot_a0.sim.config import CAMERA

BASELINE_KEYS = (image_key(CAMERA), STATE, ACTION)


def _info(dataset: Path) -> dict:
    return json.loads((dataset / "meta" / "info.json").read_text())


def record_demos(settings: Settings, robot: str, output: Path) -> dict:
    """``lerobot-a0-record``: ``demo_seeds`` demonstrations per task by ``robot`` (resumed)."""
    run_command(
        [
            executable("lerobot-a0-record"),
            "--output",
            str(output),
            "--tasks",
            *settings.tasks,
            "--robot",
            robot,
            "--episodes",
            str(settings.demo_seeds),
            "--frame-size",
            str(settings.frame_size),
            "--history-stride",
            str(HISTORY_STRIDE),
            "--no-progress",
            *(["--resume"] if output.exists() else []),
        ],
        settings.log(f"record_{robot}"),
    )
    info = _info(output)
    return {"episodes": info["total_episodes"], "frames": info["total_frames"]}


def copy_once(source: Path, output: Path) -> None:
    """``source`` copied to ``output`` unless it is there: copied beside it and renamed into place,
    so a copy killed half-way is never taken for a finished one (the rerun copies again)."""
    if output.exists():
        return
    partial = output.with_name(f".{output.name}.partial")
    shutil.rmtree(partial, ignore_errors=True)
    shutil.copytree(source, partial)
    partial.rename(output)


def merge_demos(settings: Settings, robots: tuple[str, ...], output: Path) -> dict:
    """One dataset of several robots' demonstrations (for the both-robots A0 column): the first
    robot's recording copied, the others recorded into it (A0 reads frames and waypoints only)."""
    copy_once(settings.work_dir / "data" / f"demos_{robots[0]}", output)
    for robot in robots[1:]:
        record_demos(settings, robot, output)
    info = _info(output)
    return {"episodes": info["total_episodes"], "frames": info["total_frames"]}


def write_pointing(
    settings: Settings, output: Path, robot: str = "panda", arm_pose_std: float | None = None
) -> dict:
    """``lerobot-a0-pointing``: ``pointing_scenes`` still scenes per task with their waypoints;
    ``arm_pose_std`` (rad; None: off) randomises the arm in each scene (``--randomize-arm``)."""
    randomize = [] if arm_pose_std is None else ["--randomize-arm", f"--arm-pose-std={arm_pose_std}"]
    run_command(
        [
            executable("lerobot-a0-pointing"),
            "--output",
            str(output),
            "--robot",
            robot,
            "--tasks",
            *settings.tasks,
            "--labels",
            "waypoints",
            "--scenes",
            str(settings.pointing_scenes),
            "--frame-size",
            str(settings.frame_size),
            "--history-stride",
            str(HISTORY_STRIDE),
            "--replan-scenes",
            str(settings.replan_scenes),
            *randomize,
            "--no-progress",
            *(["--resume"] if output.exists() else []),
        ],
        settings.log(f"pointing_{robot}"),
    )
    return {"episodes": _info(output)["total_episodes"]}


def pointing_both_robots(settings: Settings, first: Path, output: Path) -> dict:
    """The pointing set of the first robot copied, the same scenes rendered with the others added
    (their source ids name the robot, so nothing collides). Every robot's writer runs, resuming: a
    copy from an earlier, smaller run gets the first robot's new scenes too."""
    copy_once(first, output)
    result = {}
    for robot in settings.robots:
        result = write_pointing(settings, output, robot)
    return result


def baseline_dataset(source: Path, output: Path) -> dict:
    """The demonstrations with what LeRobot's diffusion and ACT read (frames, state, actions): their
    observation delta indices query every ``observation.*`` key per sample, so the A0-only keys
    (waypoints, stored previous frames, calibration) would only slow their training down."""
    _, extra = only_keys(source, BASELINE_KEYS, output)
    shutil.copy(
        source / "meta" / "a0_episodes.json", output / "meta" / "a0_episodes.json"
    )  # episode -> source id
    return {"removed": extra}


def only_keys(source: Path, keep: tuple[str, ...], output: Path):
    """A copy of a dataset with only the ``keep`` observation / action features (LeRobot's tools)."""
    from lerobot.datasets.dataset_tools import remove_feature
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    if output.exists():
        shutil.rmtree(output)
    dataset = LeRobotDataset(f"lerobot_a0/{source.name}", root=source)
    extra = [k for k in dataset.meta.features if k not in keep and k.startswith((OBSERVATION_PREFIX, ACTION))]
    return remove_feature(dataset, extra, output_dir=output, repo_id=f"lerobot_a0/{output.name}"), extra


def task_episodes(dataset: Path, task: str) -> list[int]:
    """Episode indices of one task in a recorded dataset (source ids are ``<task>-<robot>-seed...``)."""
    from lerobot_a0.data.writer import load_bookkeeping

    return [
        i for i, source in enumerate(load_bookkeeping(dataset)["source_ids"]) if source.startswith(f"{task}-")
    ]
