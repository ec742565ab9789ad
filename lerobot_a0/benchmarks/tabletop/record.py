"""`lerobot-a0-record`: scripted-expert demonstrations of a0_tabletop as a LeRobot v3 dataset.

Each episode is one seed of one task: the expert plans from the first RGB-D frame with the
ground-truth waypoints and plays the plan out; only successful episodes are kept (the others are
listed with why). Frames follow the A0 data contract: ``observation.images.front``,
``observation.waypoints`` / ``observation.waypoints_mask``, ``task``, ``observation.state``,
``action`` (the joint targets sent), ``observation.camera_intrinsics`` and
``observation.camera_extrinsics``.

Waypoint labels are taken from the episode as it actually unfolded: for frame t, the tracked
point (the contact point, fixed on the manipulated body) projected at frame t, then where it was
when the plan completed each of its post-contact waypoints that still lie ahead, padded with the
last point; once all are behind, the current point repeated. A label point that leaves the image
is clipped to its border and masked out.

    lerobot-a0-record --output data/a0_tabletop_panda --tasks all --robot panda --episodes 50
    lerobot-a0-record --output data/a0_tabletop_panda --tasks all --robot panda --episodes 60 --resume
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lerobot_a0.camera import inside_image, pixels_to_uv
from lerobot_a0.data.contract import (
    ACTION,
    CAMERA_EXTRINSICS,
    CAMERA_INTRINSICS,
    DEFAULT_NUM_WAYPOINTS,
    ENV_CAMERA_EXTRINSICS,
    ENV_CAMERA_INTRINSICS,
    ENV_PIXELS,
    ENV_STATE,
    STATE,
    WAYPOINTS,
    WAYPOINTS_MASK,
    image_key,
    previous_frames,
    record_original_image_size,
    waypoint_features,
)
from lerobot_a0.data.repair import DatasetRepairError
from lerobot_a0.data.writer import quiet_episode_progress
from lerobot_a0.sim.config import CAMERA
from lerobot_a0.sim.experts import ScriptedExpert

logger = logging.getLogger(__name__)


def frame_labels(
    points: np.ndarray,
    waypoint_steps: list[int],
    project,
    width: int,
    height: int,
    num_waypoints: int = DEFAULT_NUM_WAYPOINTS,
) -> tuple[np.ndarray, np.ndarray]:
    """Waypoint labels (N, T, 2) and masks (N, T) of every recorded frame.

    Args:
        points: (N + 1, 3) world position of the tracked point before each of the N actions and
            after the last one.
        waypoint_steps: index of the action that completed each post-contact waypoint.
        project: world points (M, 3) -> pixels (M, 2).
    """
    points = np.asarray(points, dtype=np.float64)
    count = len(points) - 1
    after = [min(step + 1, count) for step in waypoint_steps]  # where the point was once that action ran
    labels, masks = [], []
    for t in range(count):
        ahead = [points[t]] + [points[s] for s in after if s > t]
        ahead = (ahead + [ahead[-1]] * num_waypoints)[:num_waypoints]
        pixels = project(np.array(ahead))
        mask = inside_image(pixels, width, height).astype(np.float32)
        mask[0] = 1.0  # the contact point is always supervised (clipped if it left the image)
        labels.append(pixels_to_uv(pixels, width, height, clip=True, dtype=np.float32))
        masks.append(mask)
    return np.array(labels), np.array(masks)


def source_id(task: str, robot: str, seed: int) -> str:
    return f"{task}-{robot}-seed{seed:06d}"


@dataclass
class TaskReport:
    attempted: int = 0
    kept: int = 0
    skipped_existing: int = 0
    frames: int = 0
    failed: dict[int, str] = field(default_factory=dict)
    seconds: float = 0.0


def _episode_frames(rollout, plan_steps, env, num_waypoints, frame_size: int | None = None) -> Iterator[dict]:
    from lerobot_a0.data.frames import shrink_frame

    height, width = env.image_size
    points = np.array([frame["point"] for frame in rollout.frames])
    labels, masks = frame_labels(points, plan_steps, env.project_points, width, height, num_waypoints)
    for t, frame in enumerate(rollout.frames[:-1]):
        observation = frame["observation"]
        yield {
            image_key(CAMERA): shrink_frame(observation[ENV_PIXELS][CAMERA], frame_size),
            WAYPOINTS: labels[t],
            WAYPOINTS_MASK: masks[t],
            STATE: observation[ENV_STATE].astype(np.float32),
            ACTION: np.asarray(frame["action"], dtype=np.float32),
            CAMERA_INTRINSICS: observation[ENV_CAMERA_INTRINSICS].astype(np.float32),
            CAMERA_EXTRINSICS: observation[ENV_CAMERA_EXTRINSICS].astype(np.float32),
        }


def dataset_features(
    robot: str,
    image_size: tuple[int, int],
    num_waypoints: int,
    use_videos: bool,
    frame_size: int | None = None,
    history_stride: int | None = None,
) -> dict:
    """The recorded features; with ``frame_size`` the frames are stored shrunk to fit that model
    input size and the original size is noted (waypoints stay normalised to the rendered frame);
    with ``history_stride`` each frame's previous frame is stored beside it."""
    from lerobot_a0.data.frames import stored_frame_size
    from lerobot_a0.robots import get_robot_spec

    spec = get_robot_spec(robot)
    joints = list(spec.arm_joints)
    features = waypoint_features(
        {CAMERA: stored_frame_size(*image_size, frame_size)},
        num_waypoints,
        use_videos=use_videos,
        state_dim=len(joints) + 1,
        action_dim=len(joints) + 1,
        camera_calibration=True,
        state_names=joints + ["gripper_opening"],
        action_names=joints + ["gripper_command"],
        history_stride=history_stride,
    )
    return record_original_image_size(features, image_size[1], image_size[0]) if frame_size else features


def record(
    output: str | Path,
    tasks: list[str],
    robot: str = "panda",
    episodes: int = 50,
    *,
    seed_start: int = 0,
    repo_id: str | None = None,
    fps: int = 10,
    image_size: tuple[int, int] = (224, 224),
    num_waypoints: int = DEFAULT_NUM_WAYPOINTS,
    use_videos: bool = False,
    frame_size: int | None = None,
    history_stride: int | None = None,
    resume: bool = False,
    progress: bool = True,
) -> dict[str, TaskReport]:
    """Record ``episodes`` seeds of each task; return a per-task report. ``frame_size`` stores
    frames shrunk to that model input size (e.g. 64 for a0_tiny: training reads 12x fewer pixels);
    ``history_stride`` stores each frame's previous frame beside it (``previous_frame_source=stored``)."""
    from tqdm.auto import tqdm

    from lerobot_a0.data.writer import Episode, WaypointDatasetWriter
    from lerobot_a0.sim.env import A0TabletopEnv

    features = dataset_features(robot, image_size, num_waypoints, use_videos, frame_size, history_stride)
    repo_id = repo_id or f"lerobot_a0/a0_tabletop_{robot}"
    reports = {task: TaskReport() for task in tasks}
    bar = tqdm(
        total=episodes * len(tasks),
        desc=f"recording {Path(output).name}",
        unit="episode",
        disable=not progress,
    )
    with WaypointDatasetWriter(
        output, repo_id, fps, features, resume=resume, robot_type=robot, strict=True
    ) as writer:
        for task in tasks:
            report, start = reports[task], time.perf_counter()
            # Demonstrations play the whole plan (release and retreat included) and must end in success.
            env = A0TabletopEnv(
                task=task,
                robot=robot,
                fps=fps,
                observation_height=image_size[0],
                observation_width=image_size[1],
                terminate_on_success=False,
            )
            expert = ScriptedExpert(env, num_waypoints=num_waypoints)
            try:
                for seed in range(seed_start, seed_start + episodes):
                    bar.update(1)
                    sid = source_id(task, robot, seed)
                    if writer.has_episode(sid):
                        report.skipped_existing += 1
                        continue
                    report.attempted += 1
                    rollout = expert.rollout(seed, record=True)
                    if not rollout.success:
                        report.failed[seed] = rollout.failure or "not successful: " + ", ".join(
                            f"{k}={v:.3g}" for k, v in rollout.info.items() if k != "is_success"
                        )
                        continue
                    steps = rollout.plan.waypoint_steps()
                    frames = _episode_frames(rollout, steps, env, num_waypoints, frame_size)
                    if history_stride is not None:
                        frames = previous_frames(frames, history_stride, [CAMERA])
                    writer.add_episode(Episode(sid, rollout.instruction, frames))
                    report.kept += 1
                    report.frames += len(rollout.frames) - 1
                    bar.set_postfix(task=task, kept=report.kept, failed=len(report.failed))
            finally:
                env.close()
                report.seconds = time.perf_counter() - start
    bar.close()
    return reports


def _parse_args(argv: list[str] | None) -> argparse.Namespace:
    from lerobot_a0.robots import available_robots
    from lerobot_a0.sim.tasks import available_tasks, resolve_tasks

    parser = argparse.ArgumentParser(
        prog="lerobot-a0-record",
        description="Record scripted-expert demonstrations of the a0_tabletop tasks as a LeRobot v3 dataset "
        "in the A0 data contract (successful episodes only).",
    )
    parser.add_argument("--output", required=True, help="dataset folder (must not exist unless --resume)")
    parser.add_argument("--tasks", nargs="+", default=["all"], help=f"'all' or any of {available_tasks()}")
    parser.add_argument("--robot", default="panda", choices=available_robots())
    parser.add_argument("--episodes", type=int, default=50, help="seeds per task (failed ones are not kept)")
    parser.add_argument("--seed-start", type=int, default=0)
    parser.add_argument("--repo-id", default=None, help="dataset id (default lerobot_a0/a0_tabletop_<robot>)")
    parser.add_argument("--fps", type=int, default=10)
    parser.add_argument("--image-size", type=int, nargs=2, default=[224, 224], metavar=("HEIGHT", "WIDTH"))
    parser.add_argument("--num-waypoints", type=int, default=DEFAULT_NUM_WAYPOINTS)
    parser.add_argument(
        "--frame-size",
        type=int,
        default=None,
        help="store frames shrunk to this model input size (64 for a0_tiny: faster training); "
        "waypoints stay normalised to the rendered --image-size frame",
    )
    parser.add_argument(
        "--history-stride",
        type=int,
        default=None,
        help="also store each frame's previous frame this many steps back, for training with "
        "--policy.previous_frame_source=stored (no observation delta indices: faster loading)",
    )
    parser.add_argument(
        "--video", action="store_true", help="store frames as AV1 video instead of PNG images"
    )
    parser.add_argument(
        "--resume", action="store_true", help="continue a dataset; recorded seeds are skipped"
    )
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    try:
        tasks = resolve_tasks(args.tasks)
    except ValueError as err:
        parser.error(str(err))
    if args.episodes < 1:
        parser.error("--episodes must be >= 1.")
    args.tasks = tasks
    return args


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    args = _parse_args(argv)
    quiet_episode_progress()
    start = time.perf_counter()
    try:
        reports = record(
            args.output,
            args.tasks,
            args.robot,
            args.episodes,
            seed_start=args.seed_start,
            repo_id=args.repo_id,
            fps=args.fps,
            image_size=tuple(args.image_size),
            num_waypoints=args.num_waypoints,
            use_videos=args.video,
            frame_size=args.frame_size,
            history_stride=args.history_stride,
            resume=args.resume,
            progress=not args.no_progress,
        )
    except (FileExistsError, DatasetRepairError) as err:  # a folder that cannot be resumed
        print(f"lerobot-a0-record: {err}", file=sys.stderr)
        return 1
    print(f"\n{args.output}: {args.robot}, {time.perf_counter() - start:.0f} s")
    print("| task | kept | failed | already present | frames | seconds |\n|---|---|---|---|---|---|")
    for task, r in reports.items():
        print(
            f"| {task} | {r.kept}/{r.attempted} | {len(r.failed)} | {r.skipped_existing} | {r.frames} | "
            f"{r.seconds:.0f} |"
        )
    for task, r in reports.items():
        for seed, reason in r.failed.items():
            print(f"  not kept: {task} seed {seed}: {reason}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
