"""Why A0 episodes fail: each failed episode replayed in process as ``lerobot-eval`` ran it (same env,
policy and planner) and explained in words, and one GIF per task and robot with the predicted
waypoints drawn on every frame."""

from __future__ import annotations

import io
from dataclasses import dataclass, field

import numpy as np

from lerobot_a0.benchmarks.observations import observation_batch
from lerobot_a0.benchmarks.tabletop.settings import Settings
from lerobot_a0.files import write_atomically

# The planner's kind of failure (`PlanningError.kind`) in the words of the report.
PLANNING_FAILURES = {
    "no_grasp": "no grasp at the contact point",
    "ik_infeasible": "IK infeasible",
    "no_plan": "no plan",
}
WAYPOINT_COLOR = (230, 30, 30)


@dataclass
class Replay:
    success: bool
    reason: str
    waypoints: list = field(default_factory=list)
    frames: list = field(default_factory=list)


def load_replay_policy(checkpoint: str, robot: str):
    """An A0 checkpoint with the planner ``lerobot-eval`` gives it in the closed loop on ``robot``."""
    from lerobot_a0.checkpoints import load_checkpoint

    policy, _ = load_checkpoint(
        checkpoint,
        "cpu",
        planner="action_execution",
        planner_kwargs={"robot": robot, "on_failure": "hold"},
    )
    return policy


@dataclass
class Played:
    """Where an episode played by `play_episode` stopped, and the first plan it made."""

    observation: dict
    info: dict
    waypoints: np.ndarray  # (T, 2) of the first plan
    first_error: object  # the planner's error of the first plan (a `PlanningError`), or None
    frames: list = field(default_factory=list)


def play_episode(
    env,
    policy,
    observation: dict,
    episode_length: int,
    first_plan_only: bool = False,
    keep_frames: bool = False,
) -> Played:
    """Step ``policy`` in ``env`` from ``observation`` until the episode ends, or (``first_plan_only``)
    until the first plan's actions have played out."""
    import torch

    frames, waypoints, first_error, info = [], None, None, {}
    for _ in range(episode_length):
        if keep_frames:
            frames.append(env.render().copy())
        with torch.no_grad():
            action = policy.select_action(observation_batch(observation, env.task_description))
        if waypoints is None:
            waypoints = policy.last_waypoints[0].cpu().numpy()
            first_error = policy.planner.last_errors[0]
        observation, _, terminated, truncated, info = env.step(action[0].cpu().numpy())
        if terminated or truncated or (first_plan_only and not policy.queued_actions):
            break
    return Played(observation, info, waypoints, first_error, frames)


def replay_episode(
    policy,
    task: str,
    robot: str,
    seed: int,
    episode_length: int,
    keep_frames: bool = False,
    first_plan_only: bool = False,
) -> Replay:
    """Run one A0 episode of ``policy`` (from `load_replay_policy` for ``robot``) and say what
    happened: the first plan's contact point against the named object's pixels, the planner's
    verdict, then the task's own progress numbers. ``first_plan_only`` stops once the first plan
    has played out (what decides the reason; the later replans repeat it from a moved scene)."""
    from lerobot_a0.benchmarks.tabletop.grounding import target_pixels
    from lerobot_a0.sim.env import A0TabletopEnv

    env = A0TabletopEnv(task=task, robot=robot)
    try:
        observation, _ = env.reset(seed=seed)
        target = target_pixels(env)
        body = env.model.body(env.task_oracle().target_body).id
        start_position = env.data.xpos[body].copy()
        policy.reset()
        played = play_episode(env, policy, observation, episode_length, first_plan_only, keep_frames)
        moved = float(np.linalg.norm(env.data.xpos[body] - start_position))
    finally:
        env.close()
    info, waypoints = played.info, played.waypoints
    success = bool(info["is_success"])
    reason = (
        "success" if success else failure_reason(task, info, waypoints, target, played.first_error, moved)
    )
    return Replay(success, reason, waypoints.tolist(), played.frames)


def failure_reason(task: str, info: dict, waypoints: np.ndarray, target, first_error, moved: float) -> str:
    """A failed episode in words: the first plan's contact point off the named object, the planner's
    error (``first_error``, a `PlanningError` or None), or how far the named object ``moved`` (m)."""
    from lerobot_a0.benchmarks.tabletop.grounding import contact_hits

    progress = ", ".join(
        f"{k}={v:.2f}" for k, v in info.items() if k != "is_success" and isinstance(v, float)
    )
    if not contact_hits(waypoints[0], target):
        return "wrong object: the contact point is off the named object"
    if first_error is not None:
        return f"{PLANNING_FAILURES[first_error.kind]} ({str(first_error)[:80]})"
    if moved < (0.002 if task == "press_button" else 0.01):
        action = "press" if task == "press_button" else "grasp"
        return f"{action} missed: the named object moved {moved * 1000:.0f} mm ({progress})"
    return f"moved, goal not reached: the named object moved {moved * 100:.0f} cm ({progress})"


def explain_failures(settings: Settings, robot: str, task: str, checkpoint: str, successes: dict) -> dict:
    """The reason for every failed episode of an A0 cell (``successes``: seed -> success)."""
    policy = load_replay_policy(checkpoint, robot)
    reasons = {}
    for seed, success in successes.items():
        if not success:
            replay = replay_episode(
                policy, task, robot, int(seed), settings.episode_length, first_plan_only=True
            )
            reasons[str(seed)] = replay.reason if not replay.success else "first plan succeeded on replay"
    return reasons


def write_gif(settings: Settings, checkpoint: str, robot: str, task: str) -> str:
    """One A0 episode (the first held-out seed) with its predicted waypoints drawn on every frame."""
    from PIL import Image, ImageDraw

    from lerobot_a0.visualization import draw_waypoints

    replay = replay_episode(
        load_replay_policy(checkpoint, robot),
        task,
        robot,
        settings.eval_seed,
        settings.episode_length,
        keep_frames=True,
    )
    images = []
    for frame in replay.frames[::2]:
        image = Image.fromarray(frame)
        draw = ImageDraw.Draw(image)
        draw_waypoints(
            draw, [(u * image.width, v * image.height) for u, v in replay.waypoints], WAYPOINT_COLOR
        )
        draw.text((4, 4), ("success" if replay.success else "failure"), fill=(255, 255, 255))
        images.append(image)
    path = settings.work_dir / "gifs" / f"a0_{robot}_{task}.gif"
    path.parent.mkdir(parents=True, exist_ok=True)
    gif = io.BytesIO()
    images[0].save(gif, format="GIF", save_all=True, append_images=images[1:], duration=200, loop=0)
    write_atomically(path, gif.getvalue())
    return str(path)
