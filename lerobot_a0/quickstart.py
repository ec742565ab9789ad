"""``lerobot-a0-quickstart``: A0 end to end on this machine in a few minutes.

1. writes a synthetic waypoint dataset (coloured shapes pushed along known paths, instructions that
   name the object) in the A0 data contract;
2. trains the ``a0_tiny`` preset on its train split with LeRobot's own training loop
   (``lerobot.scripts.lerobot_train.train``, what ``lerobot-train`` runs);
3. loads the checkpoint back, predicts waypoints on held-out frames and reports their MAE in pixels
   next to the untrained model's;
4. draws predicted (red) and true (green) waypoints on those frames into ``predictions.png``.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import time
from pathlib import Path

import numpy as np
import torch

from .data import load_split
from .data.contract import TASK, WAYPOINTS, WAYPOINTS_MASK, image_key
from .fixtures.synthetic_dataset import CAMERA, LEARNABLE_EPISODES, make_synthetic_dataset
from .model.metrics import waypoint_mae_px
from .visualization import GridSample, draw_waypoint_grid, frame_to_image

logger = logging.getLogger("lerobot_a0.quickstart")

REPO_ID = "lerobot_a0/synthetic"
FRAMES = image_key(CAMERA)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="lerobot-a0-quickstart", description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--output",
        type=Path,
        default=Path("outputs/a0_quickstart"),
        help="working folder (dataset, checkpoints, predictions.png); must not exist",
    )
    parser.add_argument("--episodes", type=int, default=500, help="synthetic episodes to write")
    parser.add_argument(
        "--steps", type=int, default=None, help="training steps (default: the a0_tiny preset's)"
    )
    parser.add_argument("--batch-size", type=int, default=None, help="batch size (default: the preset's)")
    parser.add_argument("--num-images", type=int, default=8, help="held-out frames drawn in predictions.png")
    parser.add_argument("--seed", type=int, default=0)
    return parser.parse_args(argv)


def build_dataset(root: Path, episodes: int, seed: int) -> tuple[list[int], list[int]]:
    # Hugging Face libraries are imported only once main() has set HF_HUB_OFFLINE (`datasets` reads
    # it on import); so are LeRobot's training loop and A0's policy, which import them.
    from datasets.utils.logging import disable_progress_bar

    disable_progress_bar()  # one bar per saved episode otherwise; the writer shows its own
    summary = make_synthetic_dataset(
        root, num_episodes=episodes, repo_id=REPO_ID, seed=seed, progress=True, **LEARNABLE_EPISODES
    )
    logger.info("dataset: %s", summary)
    return load_split(root, "train"), load_split(root, "test")


def train_tiny(
    dataset_root: Path, train_episodes: list[int], output_dir: Path, steps, batch_size, seed
) -> Path:
    """Train a0_tiny through LeRobot's training pipeline; returns the last checkpoint's model folder."""
    from lerobot.configs.default import DatasetConfig
    from lerobot.configs.train import TrainPipelineConfig
    from lerobot.scripts.lerobot_train import train

    from .configuration_a0 import A0Config, preset_training

    training = preset_training("a0_tiny")
    cfg = TrainPipelineConfig(
        dataset=DatasetConfig(repo_id=REPO_ID, root=str(dataset_root), episodes=train_episodes),
        policy=A0Config.from_preset("a0_tiny", push_to_hub=False, device="cpu"),
        output_dir=output_dir,
        seed=seed,
        steps=steps or training["steps"],
        batch_size=batch_size or training["batch_size"],
        num_workers=training["num_workers"],
        log_freq=training["log_freq"],
        save_freq=0,  # only the final checkpoint
    )
    argv, sys.argv = sys.argv, sys.argv[:1]  # LeRobot re-reads CLI flags while validating its config
    try:
        train(cfg)
    finally:
        sys.argv = argv
    return output_dir / "checkpoints" / "last" / "pretrained_model"


def held_out_frames(dataset_root: Path, episodes: list[int], history_stride: int) -> dict:
    """Every held-out frame with its previous frame, as one preprocessed batch."""
    from lerobot.datasets import LeRobotDataset

    fps = LeRobotDataset(REPO_ID, root=dataset_root, episodes=episodes[:1]).fps
    keys = [FRAMES, WAYPOINTS, WAYPOINTS_MASK]
    dataset = LeRobotDataset(
        REPO_ID,
        root=dataset_root,
        episodes=episodes,
        delta_timestamps={key: [-history_stride / fps, 0.0] for key in keys},
    )
    parts = list(torch.utils.data.DataLoader(dataset, batch_size=64))
    batch = {}
    for key, value in parts[0].items():
        batch[key] = (
            torch.cat([p[key] for p in parts]) if torch.is_tensor(value) else sum((p[key] for p in parts), [])
        )
    return batch


def evaluate(policy, batch: dict, seed: int) -> tuple[torch.Tensor, float, float]:
    generator = torch.Generator().manual_seed(seed)
    noise = torch.randn(len(batch[TASK]), policy.config.num_waypoints, 2, generator=generator)
    predicted = policy.predict_waypoints(batch, noise=noise)
    _, height, width = policy.config.image_shape
    target, mask = batch[WAYPOINTS][:, -1], batch[WAYPOINTS_MASK][:, -1]
    mae, first = waypoint_mae_px(predicted, target, mask, width, height)
    return predicted, float(mae), float(first)


def draw_predictions(batch: dict, predicted: torch.Tensor, path: Path, count: int, scale: int = 4) -> None:
    """``count`` held-out frames, evenly spread, with their true and predicted waypoints, ``scale`` x."""
    images = batch[FRAMES][:, -1]
    indices = np.linspace(0, len(images) - 1, num=min(count, len(images))).round().astype(int)
    samples = [
        GridSample(
            frame_to_image(images[i]),
            predicted[i].numpy(),
            batch[WAYPOINTS][i, -1].numpy(),
            batch[WAYPOINTS_MASK][i, -1].numpy(),
            batch[TASK][i],
        )
        for i in indices
    ]
    draw_waypoint_grid(samples, path, tile=scale * max(images.shape[-2:]))


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    logging.getLogger("lerobot.utils.import_utils").setLevel(logging.ERROR)
    if args.output.exists():
        print(f"error: {args.output} already exists; pass a new --output folder.", file=sys.stderr)
        return 2
    start = time.perf_counter()
    dataset_root = args.output / "dataset"
    train_episodes, test_episodes = build_dataset(dataset_root, args.episodes, args.seed)
    print(
        f"[1/4] wrote {args.episodes} synthetic episodes to {dataset_root} ({len(train_episodes)} train / "
        f"{len(test_episodes)} held out)"
    )

    checkpoint = train_tiny(
        dataset_root, train_episodes, args.output / "train", args.steps, args.batch_size, args.seed
    )
    print(f"[2/4] trained a0_tiny with LeRobot's training loop -> {checkpoint}")

    from .modeling_a0 import A0Policy

    policy = A0Policy.from_pretrained(checkpoint)
    batch = held_out_frames(dataset_root, test_episodes, policy.config.history_stride)
    predicted, mae, first = evaluate(policy, batch, args.seed)
    torch.manual_seed(args.seed)
    untrained = A0Policy(policy.config)
    untrained.eval()
    _, untrained_mae, _ = evaluate(untrained, batch, args.seed)
    print(
        f"[3/4] held-out waypoint MAE {mae:.2f} px (contact point {first:.2f} px) on {len(predicted)} "
        f"frames; untrained model {untrained_mae:.2f} px"
    )

    picture = args.output / "predictions.png"
    draw_predictions(batch, predicted, picture, args.num_images)
    print(
        f"[4/4] predicted (red) and true (green) waypoints drawn in {picture}  "
        f"[{time.perf_counter() - start:.0f} s in total]"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
