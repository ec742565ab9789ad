"""An env observation as a policy's batch, in process, as ``lerobot-eval`` gives it (replays, reasons)."""

from __future__ import annotations

import numpy as np


def observation_batch(observation: dict, task_description: str) -> dict:
    """An env observation as a policy's batch of one, as ``lerobot-eval`` gives it from a vector env."""
    from lerobot.envs.utils import preprocess_observation

    batch = preprocess_observation(_batch_of_one(observation))
    batch["task"] = [task_description]
    return batch


def _batch_of_one(observation: dict) -> dict:
    return {
        k: _batch_of_one(v) if isinstance(v, dict) else np.asarray(v)[None] for k, v in observation.items()
    }
