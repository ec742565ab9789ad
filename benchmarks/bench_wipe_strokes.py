"""wipe_board: how precise the strokes must be, and how precise a checkpoint's are.

1. The ceiling: closed-loop episodes driven by the ground-truth waypoints plus Gaussian noise of
   sigma pixels (of the env's frame) at every plan, through the same planner A0 uses; the success
   rate per sigma says what waypoint error the task tolerates.
2. A checkpoint's first-frame error per waypoint (pixels of the env's frame) on held-out scenes:
   the pointer's heat-map estimate and the sampled waypoints, median and mean.
3. With ``--replans N``: a checkpoint's first replan in N closed-loop episodes (its first sweep
   played out, the board partly wiped): the wiped share the first sweep left, and how far the
   model's strokes reach from the contact (px) against the ground truth's at the same frame, which
   the planner is also asked to plan. A replan whose strokes stay at the contact repeats itself.

    python benchmarks/bench_wipe_strokes.py --sigmas 0 4 8 --episodes 20 \
        --checkpoint a0=outputs/closed_loop/train/a0_pointing/checkpoints/last/pretrained_model
    python benchmarks/bench_wipe_strokes.py --sigmas --replans 20 --eval-seed 7000 --checkpoint a0=...

Writes benchmarks/results/wipe_strokes.json (or --output).
"""

from __future__ import annotations

import argparse
import json
import logging
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
TASK = "wipe_board"


def noisy_ground_truth_episode(robot: str, seed: int, sigma: float, episode_length: int) -> bool:
    """One episode planned from the ground-truth waypoints + N(0, sigma^2) pixels at every plan."""
    import torch

    from lerobot_a0.benchmarks.observations import observation_batch
    from lerobot_a0.planner import make_planner
    from lerobot_a0.sim.env import A0TabletopEnv
    from lerobot_a0.sim.experts import ground_truth_waypoints

    rng = np.random.default_rng(seed)
    planner = make_planner("action_execution", robot=robot, on_failure="hold")
    env = A0TabletopEnv(task=TASK, robot=robot)
    try:
        observation, info = env.reset(seed=seed)
        height, width = env.image_size
        queue: list = []
        for _ in range(episode_length):
            if not queue:
                truth = ground_truth_waypoints(env)
                noisy = np.clip(truth + rng.normal(0.0, sigma, truth.shape) / [width, height], 0.0, 1.0)
                batch = observation_batch(observation, env.task_description)
                actions = planner.plan(torch.as_tensor(noisy, dtype=torch.float32)[None], batch)
                queue = list(actions[0])
            observation, _, terminated, truncated, info = env.step(queue.pop(0).numpy())
            if terminated or truncated:
                break
    finally:
        env.close()
    return bool(info["is_success"])


def first_frame_errors(checkpoint: str, scenes: int, eval_seed: int) -> dict:
    """Per-waypoint errors (px of the env frame) of the pointer and of the sampled waypoints."""
    import torch

    from lerobot_a0.benchmarks.observations import observation_batch
    from lerobot_a0.checkpoints import load_checkpoint
    from lerobot_a0.sim.env import A0TabletopEnv
    from lerobot_a0.sim.experts import ground_truth_waypoints

    policy, _ = load_checkpoint(checkpoint)
    captured = {}
    sample = policy.sample_waypoints

    def keep_pointer(conditions, noise=None):
        captured["pointer"] = conditions.pointer
        return sample(conditions, noise)

    policy.sample_waypoints = keep_pointer
    env = A0TabletopEnv(task=TASK, robot="panda")
    pointer_errors, sample_errors = [], []
    try:
        for seed in range(eval_seed, eval_seed + scenes):
            observation, _ = env.reset(seed=seed)
            height, width = env.image_size
            truth = ground_truth_waypoints(env)
            batch = observation_batch(observation, env.task_description)
            torch.manual_seed(seed)
            sampled = policy.predict_waypoints(batch)[0].numpy()
            sample_errors.append(np.linalg.norm((sampled - truth) * [width, height], axis=1))
            if captured["pointer"] is not None:
                pointer = policy.letterbox.from_square(captured["pointer"])[0].numpy()
                pointer_errors.append(np.linalg.norm((pointer - truth) * [width, height], axis=1))
    finally:
        env.close()

    def summary(errors):
        errors = np.asarray(errors)
        return {
            "median_px": np.median(errors, 0).round(1).tolist(),
            "mean_px": errors.mean(0).round(1).tolist(),
        }

    return {
        "scenes": scenes,
        "sampled": summary(sample_errors),
        **({"pointer": summary(pointer_errors)} if pointer_errors else {}),
    }


def stroke_reach(waypoints: np.ndarray, size: tuple[int, int]) -> float:
    """How far (px) the post-contact waypoints get from the contact point, at most."""
    height, width = size
    return float(np.linalg.norm((waypoints[1:] - waypoints[0]) * [width, height], axis=1).max())


def first_replans(checkpoint: str, robot: str, seeds, episode_length: int) -> dict:
    """Per seed: the wiped share after the model's first sweep and, where the task is not yet done,
    the reach of the model's and the ground truth's strokes at the first replan."""
    import torch

    from lerobot_a0.benchmarks.observations import observation_batch
    from lerobot_a0.benchmarks.tabletop.failures import load_replay_policy, play_episode
    from lerobot_a0.sim.env import A0TabletopEnv
    from lerobot_a0.sim.experts import ground_truth_waypoints

    policy = load_replay_policy(checkpoint, robot)
    episodes = {}
    for seed in seeds:
        env = A0TabletopEnv(task=TASK, robot=robot)
        try:
            observation, _ = env.reset(seed=seed)
            policy.reset()
            torch.manual_seed(seed)
            played = play_episode(env, policy, observation, episode_length, first_plan_only=True)
            observation, info = played.observation, played.info
            entry = {"wiped_after_first_sweep": round(env.episode.wiped_share(), 3)}
            if not info["is_success"]:
                batch = observation_batch(observation, env.task_description)
                with torch.no_grad():
                    policy.select_action(batch)
                predicted = policy.last_waypoints[0].cpu().numpy()
                truth = ground_truth_waypoints(env)
                policy.planner.reset()
                policy.planner.plan(torch.as_tensor(truth, dtype=torch.float32)[None], batch)
                entry.update(
                    model_reach_px=round(stroke_reach(predicted, env.image_size), 1),
                    truth_reach_px=round(stroke_reach(truth, env.image_size), 1),
                    truth_plans=policy.planner.last_errors[0] is None,
                )
            episodes[str(seed)] = entry
        finally:
            env.close()
    replans = [e for e in episodes.values() if "model_reach_px" in e]
    summary = {"episodes": len(episodes), "done_after_first_sweep": len(episodes) - len(replans)}
    if replans:
        summary.update(
            median_model_reach_px=float(np.median([e["model_reach_px"] for e in replans])),
            median_truth_reach_px=float(np.median([e["truth_reach_px"] for e in replans])),
            truth_plans=sum(e["truth_plans"] for e in replans),
        )
    return {**summary, "per_seed": episodes}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sigmas", type=float, nargs="*", default=[0.0, 4.0, 8.0])
    parser.add_argument("--episodes", type=int, default=20, help="ceiling episodes per sigma")
    parser.add_argument("--robot", default="panda")
    parser.add_argument("--checkpoint", action="append", default=[], help="name=path, repeatable")
    parser.add_argument("--scenes", type=int, default=40, help="held-out first frames per checkpoint")
    parser.add_argument("--replans", type=int, default=0, help="closed-loop episodes per checkpoint (3.)")
    parser.add_argument("--eval-seed", type=int, default=1000)
    parser.add_argument("--episode-length", type=int, default=300)
    parser.add_argument("--output", type=Path, default=ROOT / "benchmarks" / "results" / "wipe_strokes.json")
    args = parser.parse_args()
    logging.disable(logging.WARNING)

    results = {"task": TASK, "robot": args.robot, "eval_seed": args.eval_seed}
    results.update(ceiling={}, checkpoints={})
    for sigma in args.sigmas:
        start = time.perf_counter()
        seeds = range(args.eval_seed, args.eval_seed + args.episodes)
        wins = sum(noisy_ground_truth_episode(args.robot, s, sigma, args.episode_length) for s in seeds)
        results["ceiling"][f"{sigma:g}"] = {"success_rate": wins / args.episodes, "episodes": args.episodes}
        seconds = time.perf_counter() - start
        print(f"ground truth + {sigma:g} px noise: {wins}/{args.episodes} ({seconds:.0f} s)")
    for entry in args.checkpoint:
        name, _, path = entry.partition("=")
        if not path:
            parser.error(f"--checkpoint takes name=path, got {entry!r}")
        results["checkpoints"][name] = first_frame_errors(path, args.scenes, args.eval_seed)
        if args.replans:
            seeds = range(args.eval_seed, args.eval_seed + args.replans)
            results["checkpoints"][name]["replans"] = first_replans(
                path, args.robot, seeds, args.episode_length
            )
        print(name, json.dumps(results["checkpoints"][name]))
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(results, indent=1))
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
