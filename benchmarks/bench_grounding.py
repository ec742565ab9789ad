"""Still-frame grounding of a0_tiny variants: with and without FiLM and the waypoint pointer.

Trains each variant for the same number of steps on a pointing set (`lerobot-a0-pointing`), in
process with the policy's own `forward` (LeRobot's optimiser and scheduler presets of the config),
then measures on the first frames of held-out seeds of every task whether the predicted contact
point lies on the named object's pixels (MuJoCo segmentation, within 2 px).

    python benchmarks/bench_grounding.py --dataset outputs/closed_loop/data/pointing --steps 1500
    python benchmarks/bench_grounding.py --checkpoint pointing=outputs/a0_pointing/.../pretrained_model \
        --checkpoint finetuned=outputs/a0/.../pretrained_model \
        --output benchmarks/results/grounding_checkpoints.json
Writes benchmarks/results/grounding_ablation.json (or --output); with --checkpoint, measures trained
checkpoints instead of training variants.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
VARIANTS = {
    "cross-attention only (a0_tiny before)": {"conv_text_film": False, "contact_pointer": False},
    "+ FiLM": {"conv_text_film": True, "contact_pointer": False},
    "+ FiLM + contact pointer": {"conv_text_film": True, "contact_pointer": True, "pointer_waypoints": 1},
    "+ FiLM + a pointer per waypoint (a0_tiny)": {"conv_text_film": True, "contact_pointer": True},
}


def load_samples(root: Path) -> dict:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    dataset = LeRobotDataset("lerobot_a0/pointing", root=root)
    items = [dataset[i] for i in range(len(dataset))]
    return {
        "observation.images.front": torch.stack([item["observation.images.front"] for item in items]),
        "observation.waypoints": torch.stack([item["observation.waypoints"] for item in items]),
        "observation.waypoints_mask": torch.stack([item["observation.waypoints_mask"] for item in items]),
        "task": [item["task"] for item in items],
    }


def train_variant(samples: dict, overrides: dict, steps: int, batch_size: int, seed: int):
    from lerobot.configs import FeatureType, PolicyFeature

    from lerobot_a0.configuration_a0 import A0Config
    from lerobot_a0.modeling_a0 import A0Policy

    torch.manual_seed(seed)
    images = samples["observation.images.front"]
    features = {
        "observation.images.front": PolicyFeature(FeatureType.VISUAL, tuple(images.shape[1:])),
        "observation.waypoints": PolicyFeature(
            FeatureType.STATE, tuple(samples["observation.waypoints"].shape[1:])
        ),
        "observation.waypoints_mask": PolicyFeature(
            FeatureType.STATE, (samples["observation.waypoints_mask"].shape[1],)
        ),
    }
    config = A0Config.from_preset("a0_tiny", input_features=features, output_features={}, **overrides)
    policy = A0Policy(config)
    optimizer = config.get_optimizer_preset().build(policy.get_optim_params())
    scheduler = config.get_scheduler_preset().build(optimizer, steps)
    policy.train()
    start = time.perf_counter()
    for _ in range(steps):
        index = torch.randint(0, len(images), (batch_size,))
        batch = {k: (v[index] if torch.is_tensor(v) else [v[i] for i in index]) for k, v in samples.items()}
        loss, _ = policy.forward(batch)
        optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(policy.parameters(), config.optimizer_grad_clip_norm)
        optimizer.step()
        scheduler.step()
    policy.eval()
    return policy, time.perf_counter() - start


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--dataset", type=Path, help="a pointing set (lerobot-a0-pointing) to train variants on"
    )
    parser.add_argument(
        "--checkpoint",
        action="append",
        default=[],
        metavar="LABEL=DIR",
        help="measure this trained checkpoint instead of training variants",
    )
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--batch-size", type=int, default=64)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--held-out-seeds", type=int, nargs=2, default=[1000, 1050], metavar=("START", "STOP")
    )
    parser.add_argument(
        "--robot",
        nargs="+",
        default=["panda"],
        help="render the held-out scenes with these arms (one report each)",
    )
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    parser.add_argument(
        "--output", type=Path, default=ROOT / "benchmarks" / "results" / "grounding_ablation.json"
    )
    args = parser.parse_args(argv)

    from lerobot_a0.benchmarks.tabletop.grounding import (
        grounding_report,
        grounding_scenes,
        predict_first_waypoints,
    )
    from lerobot_a0.sim.config import TASK_NAMES

    if not args.checkpoint and args.dataset is None:
        parser.error("give --dataset (train variants) or --checkpoint LABEL=DIR (measure checkpoints)")
    held_out = range(*args.held_out_seeds)
    scenes_by_robot = {
        robot: [s for task in TASK_NAMES for s in grounding_scenes(task, held_out, robot=robot)]
        for robot in args.robot
    }
    scenes = scenes_by_robot[args.robot[0]]
    if args.checkpoint:
        from lerobot_a0.checkpoints import load_checkpoint

        results = {"held_out_seeds": args.held_out_seeds, "robots": args.robot, "checkpoints": {}}
        for spec in args.checkpoint:
            label, _, folder = spec.partition("=")
            policy, _ = load_checkpoint(folder)
            for robot, robot_scenes in scenes_by_robot.items():
                report = grounding_report(robot_scenes, predict_first_waypoints(policy, robot_scenes))
                name = label if len(args.robot) == 1 else f"{label} ({robot})"
                results["checkpoints"][name] = {"path": folder, "robot": robot, "grounding": report}
                print(
                    f"{name}: " + ", ".join(f"{t} {r['hit_rate']:.0%}" for t, r in report.items()), flush=True
                )
        return _write(results, args.output)
    samples = load_samples(args.dataset)
    results = {
        "dataset": str(args.dataset),
        "scenes": len(samples["task"]),
        "steps": args.steps,
        "batch_size": args.batch_size,
        "held_out_seeds": args.held_out_seeds,
        "variants": {},
    }
    for name in args.variants:
        policy, seconds = train_variant(samples, VARIANTS[name], args.steps, args.batch_size, args.seed)
        report = grounding_report(scenes, predict_first_waypoints(policy, scenes))
        results["variants"][name] = {"train_seconds": round(seconds, 1), "grounding": report}
        rates = ", ".join(f"{task} {row['hit_rate']:.0%}" for task, row in report.items())
        print(f"{name}: {rates} ({seconds:.0f} s)", flush=True)
    return _write(results, args.output)


def _write(results: dict, output: Path) -> int:
    output.parent.mkdir(parents=True, exist_ok=True)
    output.write_text(json.dumps(results, indent=1))
    print(f"wrote {output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
