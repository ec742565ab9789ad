"""Meta-World scenes labelled with waypoints, in the A0 data contract, without a single action.

Each scene is the first frame of an episode of one task (``A0MetaworldEnv`` reset with a seed the
evaluation never uses), labelled by `lerobot_a0.metaworld.labels` from the scripted expert's
rollout (contact point and post-contact path), and written as a one-frame episode. Its
instruction is LeRobot's description of the task or one of a few rewordings, chosen by the seed,
so that the model reads words rather than one fixed string per task.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from lerobot_a0.data.contract import (
    CAMERA_EXTRINSICS,
    CAMERA_INTRINSICS,
    DEFAULT_NUM_WAYPOINTS,
    ENV_CAMERA_EXTRINSICS,
    ENV_CAMERA_INTRINSICS,
    ENV_PIXELS,
    WAYPOINTS,
    WAYPOINTS_MASK,
    image_key,
    previous_frames,
    record_original_image_size,
    waypoint_features,
)
from lerobot_a0.data.writer import Episode, WaypointDatasetWriter
from lerobot_a0.metaworld.config import CAMERA
from lerobot_a0.metaworld.tasks import instruction

FPS = 80  # Meta-World's control rate (LeRobot's metaworld env)
# Ways a person would put the same request; "{}" is LeRobot's description, first letter lowered.
REWORDINGS = ("{}", "Please {}.", "Can you {}?", "I need you to {}.", "Robot, {}.")


def scene_instruction(task: str, seed: int) -> str:
    """LeRobot's description of ``task`` (seed % 5 == 0) or one of `REWORDINGS` of it."""
    description = instruction(task)
    template = REWORDINGS[seed % len(REWORDINGS)]
    if template == "{}":
        return description
    return template.format(description[0].lower() + description[1:].rstrip("."))


def scene_features(size: int, num_waypoints: int, history_stride: int | None) -> dict:
    features = waypoint_features(
        {CAMERA: (size, size)}, num_waypoints, camera_calibration=True, history_stride=history_stride
    )
    return record_original_image_size(features, size, size)


def write_scenes(
    output: str | Path,
    tasks: list[str],
    scenes: int,
    *,
    seed_start: int,
    observation_size: int = 224,
    num_waypoints: int = DEFAULT_NUM_WAYPOINTS,
    history_stride: int | None = 2,
    resume: bool = False,
    progress: bool = True,
):
    """``scenes`` labelled scenes per task (seeds ``seed_start`` ...); returns the `WriteSummary`.
    Resumable: with ``resume`` the scenes already written are skipped (their ids name task and seed)."""
    from lerobot_a0.metaworld.env import A0MetaworldEnv
    from lerobot_a0.metaworld.labels import expert_waypoints

    features = scene_features(observation_size, num_waypoints, history_stride)
    bar = tqdm(total=scenes * len(tasks), desc="Meta-World scenes", unit="scene", disable=not progress)
    mask = np.ones(num_waypoints, dtype=np.float32)
    with WaypointDatasetWriter(output, "lerobot_a0/metaworld_scenes", FPS, features, resume=resume) as writer:
        for task in tasks:
            env = A0MetaworldEnv(task, observation_size=observation_size)
            try:
                seeds = range(seed_start, seed_start + scenes)
                for seed, source_id in writer.pending(seeds, f"{task}-seed{{seed:07d}}", bar):
                    observation, _ = env.reset(seed=seed)
                    waypoints, _ = expert_waypoints(env, num_waypoints)
                    frames = [
                        {
                            image_key(CAMERA): observation[ENV_PIXELS][CAMERA],
                            WAYPOINTS: waypoints,
                            WAYPOINTS_MASK: mask,
                            CAMERA_INTRINSICS: observation[ENV_CAMERA_INTRINSICS],
                            CAMERA_EXTRINSICS: observation[ENV_CAMERA_EXTRINSICS],
                        }
                    ]
                    if history_stride is not None:  # a still scene: the previous frame is the frame
                        frames = previous_frames(frames, history_stride, [CAMERA])
                    writer.add_episode(Episode(source_id, scene_instruction(task, seed), frames))
            finally:
                env.close()
    bar.close()
    return writer.summary
