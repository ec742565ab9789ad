"""Meta-World demonstrations with actions, for the baselines that learn from them (LeRobot's diffusion).

Each episode is one seed of one task, played by the task's scripted expert (``metaworld.policies``,
as LeRobot maps them) through `A0MetaworldEnv` from LeRobot's own reset (the hand is not parked:
the experts, the published rows and LeRobot's ``metaworld`` env all start there). Every step keeps
what a policy sees and does: ``observation.images.top`` (the env's frame), ``observation.state``
(``agent_pos``: hand xyz and finger opening) and ``action`` (the expert's 4-D command, clipped to
the action space as the env clips it). The episode ends where LeRobot's env ends it, at success;
an expert that does not succeed is left out and listed with why.

The seeds are the A0 scenes' seeds, so both columns learn from the same scenes: A0 from one still
frame of each with its waypoints, the baseline from the whole demonstration.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from lerobot_a0.data.contract import ACTION, ENV_PIXELS, ENV_STATE, STATE, image_key
from lerobot_a0.data.writer import Episode, WaypointDatasetWriter
from lerobot_a0.metaworld.config import ACTION_DIM, CAMERA, STATE_DIM
from lerobot_a0.metaworld.tasks import instruction

from .scenes import FPS

STATE_NAMES = ["hand_x", "hand_y", "hand_z", "gripper_opening"]
ACTION_NAMES = ["delta_x", "delta_y", "delta_z", "gripper"]


def demonstration_features(size: int) -> dict:
    """A frame, the hand's state and the expert's action: what LeRobot's diffusion reads."""
    return {
        image_key(CAMERA): {
            "dtype": "image",
            "shape": (size, size, 3),
            "names": ["height", "width", "channels"],
        },
        STATE: {"dtype": "float32", "shape": (STATE_DIM,), "names": STATE_NAMES},
        ACTION: {"dtype": "float32", "shape": (ACTION_DIM,), "names": ACTION_NAMES},
    }


def expert_episode(env, seed: int) -> tuple[list[dict], bool]:
    """The frames of the expert's episode on ``seed`` and whether it succeeded (LeRobot's
    ``is_success``) before the env's 500 steps ran out."""
    observation, _ = env.reset(seed=seed)
    sawyer = env.sawyer
    raw = sawyer._get_obs()  # the reset's 39-D state again: nothing has moved since
    frames = []
    while True:
        action = np.clip(env.expert_policy.get_action(raw), -1.0, 1.0).astype(np.float32)
        frames.append(
            {
                image_key(CAMERA): observation[ENV_PIXELS][CAMERA],
                STATE: observation[ENV_STATE],
                ACTION: action,
            }
        )
        observation, _, terminated, truncated, info = env.step(action)
        raw = sawyer._last_stable_obs  # what the inner step returned: the expert's next input
        if terminated or truncated:
            return frames, bool(info.get("is_success"))


def write_demonstrations(
    output: str | Path,
    tasks: list[str],
    episodes: int,
    *,
    seed_start: int,
    observation_size: int = 96,
    resume: bool = False,
    progress: bool = True,
):
    """``episodes`` expert demonstrations per task (seeds ``seed_start`` ...) at ``observation_size``
    px; returns the `WriteSummary`. Resumable: with ``resume`` the episodes already written are
    skipped (their ids name task and seed); an expert's failure is listed in ``summary.failed``."""
    from lerobot_a0.metaworld.env import A0MetaworldEnv

    features = demonstration_features(observation_size)
    bar = tqdm(
        total=episodes * len(tasks), desc="Meta-World demonstrations", unit="episode", disable=not progress
    )
    with WaypointDatasetWriter(
        output, "lerobot_a0/metaworld_demonstrations", FPS, features, resume=resume, robot_type="sawyer"
    ) as writer:
        for task in tasks:
            env = A0MetaworldEnv(task, observation_size=observation_size, park_hand=False)
            try:
                seeds = range(seed_start, seed_start + episodes)
                for seed, source_id in writer.pending(seeds, f"{task}-seed{{seed:07d}}", bar):
                    frames, success = expert_episode(env, seed)
                    if not success:
                        writer.summary.failed[source_id] = (
                            f"the expert did not succeed in {len(frames)} steps"
                        )
                        continue
                    writer.add_episode(Episode(source_id, instruction(task), frames))
            finally:
                env.close()
    bar.close()
    return writer.summary
