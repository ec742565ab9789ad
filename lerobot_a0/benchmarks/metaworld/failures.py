"""Why A0's Meta-World episodes fail, in words.

Each failed episode's first frame is rebuilt in process (the same task, seed and env as
``lerobot-eval``'s), A0 predicts its waypoints there, and they are set against the scripted
expert's labels of that frame (`lerobot_a0.metaworld.labels`): a contact or a path far from the
expert's is the model's failure; waypoints close to the expert's that still fail are the planner's
or the representation's, and the oracle column on the same seed says which of the two.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from lerobot_a0.benchmarks.observations import observation_batch
from lerobot_a0.data.contract import ENV_ORACLE_WAYPOINTS

# Pixels of the observation frame (224 px: about 3.7 mm a pixel at the table, corner2's distance).
CONTACT_TOLERANCE_PX = 8.0
PATH_TOLERANCE_PX = 12.0


def failure_reason(
    predicted: np.ndarray,
    expert: np.ndarray,
    size: int,
    planner_failure: str | None = None,
    oracle_success: bool | None = None,
) -> str:
    """A failed episode in words, from A0's first waypoints ``predicted`` and the expert's ``expert``
    ((T, 2) normalised, of a ``size`` px frame), the planner's failure message and the oracle's
    result on the same seed (None: not measured)."""
    if planner_failure is not None:
        return f"no plan: {planner_failure[:100]}"
    errors = np.linalg.norm((np.asarray(predicted) - np.asarray(expert)) * size, axis=1)
    contact, path = float(errors[0]), float(errors[1:].mean()) if len(errors) > 1 else 0.0
    if contact > CONTACT_TOLERANCE_PX:
        return f"contact off: {contact:.0f} px from the expert's"
    if path > PATH_TOLERANCE_PX:
        return f"path off: {path:.0f} px from the expert's on average (contact {contact:.0f} px)"
    close = f"waypoints near the expert's (contact {contact:.0f} px, path {path:.0f} px)"
    if oracle_success is None:
        return f"not solved: {close}"
    verdict = "the oracle solves this seed" if oracle_success else "the oracle fails this seed too"
    return f"not solved, {verdict}: {close}"


def reason_kind(reason: str) -> str:
    """The reason's kind, for counting: the words before its first colon (no numbers)."""
    return reason.split(":")[0]


def failure_kinds(reasons: dict[str, dict[str, str]]) -> dict[str, int]:
    """How many failed episodes ({task: {seed: reason}}) each kind of reason explains, most first."""
    counts = Counter(reason_kind(reason) for seeds in reasons.values() for reason in seeds.values())
    return dict(counts.most_common())


def explain_failures(
    checkpoint: str,
    episodes: dict[str, dict[str, bool]],
    oracle: dict[str, dict[str, bool]] | None,
    observation_size: int,
) -> dict[str, dict[str, str]]:
    """{task: {seed: reason}} for every failed episode in ``episodes`` ({task: {seed: success}})."""
    import torch

    from lerobot_a0.checkpoints import load_checkpoint
    from lerobot_a0.metaworld.env import A0MetaworldEnv
    from lerobot_a0.metaworld.labels import ExpertWaypoints
    from lerobot_a0.metaworld.tasks import instruction

    policy, _ = load_checkpoint(
        checkpoint, "cpu", planner="mocap_gripper", planner_kwargs={"on_failure": "hold"}
    )
    reasons: dict[str, dict[str, str]] = {}
    for task, seeds in episodes.items():
        failed = [seed for seed, success in seeds.items() if not success]
        if not failed:
            continue
        env = ExpertWaypoints(A0MetaworldEnv(task, observation_size=observation_size))
        try:
            for seed in failed:
                observation, _ = env.reset(seed=int(seed))
                expert = observation.pop(ENV_ORACLE_WAYPOINTS)
                policy.reset()
                with torch.no_grad():
                    policy.select_action(observation_batch(observation, instruction(task)))
                reasons.setdefault(task, {})[seed] = failure_reason(
                    policy.last_waypoints[0].cpu().numpy(),
                    expert,
                    observation_size,
                    policy.planner.last_failures[0],
                    None if oracle is None else oracle.get(task, {}).get(seed),
                )
        finally:
            env.close()
    return reasons
