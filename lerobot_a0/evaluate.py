"""`lerobot-a0-eval`: offline waypoint evaluation of an A0 checkpoint (paper section 5.1).

For each converted dataset, the checkpoint predicts the waypoints of every frame of the test split
(all episodes if the dataset records no split) and the errors are reported in pixels of the
ORIGINAL image, as the paper does:

- ``mae_px``: mean absolute error per coordinate, ``(|du| W + |dv| H) / 2``, averaged over every
  supervised waypoint (``observation.waypoints_mask`` == 1), the paper's MAE (the official code's
  L1 loss on (u, v), scaled to pixels);
- ``first_point_mae_px``: the same over contact points (waypoint 0) alone, the metric of the
  comparison with RoboPoint;
- ``mean_distance_px``: the mean Euclidean distance, for reference.

Results go to a printed table, ``<output-dir>/waypoint_mae.json`` and one grid PNG per dataset
with true (green) and predicted (red) waypoints drawn on the frames, the contact point larger.

Usage::

    lerobot-a0-eval --checkpoint outputs/train/a0/checkpoints/last/pretrained_model \\
        --dataset data/hoi4d data/droid --output-dir outputs/a0_eval
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .checkpoints import load_checkpoint
from .data.contract import (
    IMAGES_PREFIX,
    TASK,
    WAYPOINTS,
    WAYPOINTS_MASK,
    camera_names,
    original_image_size,
)
from .data.writer import load_split
from .model.metrics import WaypointErrors
from .visualization import GridSample, draw_waypoint_grid, frame_to_image


@dataclass
class DatasetResult:
    name: str
    root: str
    split: str
    episodes: int
    frames: int
    supervised_points: int
    original_width: int
    original_height: int
    original_size_source: str
    mae_px: float
    first_point_mae_px: float
    mean_distance_px: float
    grid: str | None = None
    notes: list[str] = field(default_factory=list)


def split_episodes(root: Path, split: str) -> tuple[list[int] | None, str | None]:
    """Episode indices of ``split`` (None = all) and a note when the dataset records no split."""
    if split == "all":
        return None, None
    try:
        return load_split(root, split), None
    except FileNotFoundError:
        return None, f"{root} records no train/test split: evaluated on all episodes"


def dataset_camera(features: Mapping[str, dict], policy_key: str, camera: str | None) -> str:
    """The dataset image key to feed to the policy's camera."""
    cameras = camera_names(features)
    if camera is not None:
        if camera not in cameras:
            raise ValueError(f"--camera {camera!r} is not a camera of this dataset; it has {cameras}.")
        return IMAGES_PREFIX + camera
    if policy_key in features:
        return policy_key
    if len(cameras) == 1:
        return IMAGES_PREFIX + cameras[0]
    raise ValueError(
        f"The policy reads {policy_key!r}, which this dataset lacks; it has cameras {cameras}. Choose one "
        "with --camera."
    )


def _frame_indices(num_frames: int, frame_stride: int, max_frames: int | None) -> list[int]:
    indices = list(range(0, num_frames, frame_stride))
    if max_frames is not None and len(indices) > max_frames:  # evenly spread, deterministic
        indices = [indices[i] for i in np.linspace(0, len(indices) - 1, max_frames).round().astype(int)]
    return indices


# --------------------------------------------------------------------------- evaluation
@dataclass
class EvaluationSplit:
    """One dataset's frames to evaluate and how to read them for a given policy."""

    dataset: object  # LeRobotDataset over the split's episodes
    source_key: str  # the dataset camera fed to the policy
    width: int  # the original image size errors are measured in
    height: int
    size_source: str
    split: str  # "test" / "train", or "all" when the dataset records no split
    episodes: int
    notes: list[str]


def open_split(
    config,
    root: str | Path,
    *,
    name: str,
    split: str = "test",
    camera: str | None = None,
    original_size: tuple[int, int] | None = None,
) -> EvaluationSplit:
    """Check that a dataset fits the policy and open its split, with the previous frame ``history_stride``
    frames back (LeRobot delta timestamps, as in training)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata

    root = Path(root)
    if not (root / "meta" / "info.json").is_file():
        raise FileNotFoundError(f"{root} is not a LeRobot dataset (no meta/info.json).")
    meta = LeRobotDatasetMetadata(f"local/{name}", root=root)
    for key in (WAYPOINTS, WAYPOINTS_MASK):
        if key not in meta.features:
            raise ValueError(f"{root} has no {key!r}: it is not a dataset in the A0 data contract.")
    if tuple(meta.features[WAYPOINTS]["shape"]) != (config.num_waypoints, 2):
        raise ValueError(
            f"{root} labels {tuple(meta.features[WAYPOINTS]['shape'])[0]} waypoints per frame, the "
            f"checkpoint predicts {config.num_waypoints}."
        )
    source_key = dataset_camera(meta.features, config.image_key, camera)
    (width, height), size_source = original_image_size(meta.features, source_key)
    if original_size is not None:
        (width, height), size_source = original_size, "--original-size"
    episodes, split_note = split_episodes(root, split)
    notes = [split_note] if split_note else []
    if episodes is not None and not episodes:
        raise ValueError(f"The {split} split of {root} is empty; convert more episodes or pass --split all.")
    stored_hw, target_hw = tuple(meta.features[source_key]["shape"][:2]), tuple(config.image_shape[1:])
    if stored_hw != target_hw:
        notes.append(f"frames {stored_hw} resized to the policy's {target_hw}")
    delta = None
    if config.observation_delta_indices:
        delta = {source_key: [i / meta.fps for i in config.observation_delta_indices]}
    dataset = LeRobotDataset(f"local/{name}", root=root, episodes=episodes, delta_timestamps=delta)
    return EvaluationSplit(
        dataset,
        source_key,
        width,
        height,
        size_source,
        split if episodes is not None else "all",
        len(episodes) if episodes is not None else meta.total_episodes,
        notes,
    )


def _stretch(images, height_width: tuple[int, int]):
    """Resize (..., C, H, W) frames; normalised waypoints are unchanged by a stretch."""
    import torch

    if tuple(images.shape[-2:]) == height_width:
        return images
    flat = images.reshape(-1, *images.shape[-3:])
    flat = torch.nn.functional.interpolate(
        flat, size=height_width, mode="bilinear", antialias=True, align_corners=False
    )
    return flat.reshape(*images.shape[:-2], *height_width)


def evaluate_dataset(
    policy,
    preprocessor,
    root: str | Path,
    *,
    name: str | None = None,
    split: str = "test",
    camera: str | None = None,
    original_size: tuple[int, int] | None = None,
    batch_size: int = 16,
    frame_stride: int = 1,
    max_frames: int | None = None,
    grid_size: int = 16,
    seed: int = 0,
    progress: bool = False,
) -> tuple[DatasetResult, list[GridSample]]:
    """Predict the waypoints of every evaluated frame of one dataset and measure the errors.

    ``policy`` is an `A0Policy` (anything with its ``config`` and ``predict_waypoints``),
    ``preprocessor`` its input pipeline. The sampler's noise comes from ``seed``, so a rerun gives
    the same numbers. Returns the result and up to ``grid_size`` frames to draw.
    """
    import torch
    from tqdm.auto import tqdm

    name = name or Path(root).name
    config = policy.config
    opened = open_split(config, root, name=name, split=split, camera=camera, original_size=original_size)
    key = opened.source_key
    indices = _frame_indices(len(opened.dataset), frame_stride, max_frames)
    grid_at = set(_frame_indices(len(indices), 1, grid_size)) if grid_size else set()
    errors, grid = WaypointErrors(), []
    generator = torch.Generator().manual_seed(seed)
    device = next(policy.parameters()).device
    loader = torch.utils.data.DataLoader(
        torch.utils.data.Subset(opened.dataset, indices), batch_size=batch_size, shuffle=False, num_workers=0
    )
    position = 0
    for raw in tqdm(loader, desc=f"evaluating {name}", unit="batch", disable=not progress):
        batch = {
            config.image_key: _stretch(raw[key].float(), tuple(config.image_shape[1:])),
            TASK: list(raw[TASK]),
        }
        if f"{key}_is_pad" in raw:
            batch[f"{config.image_key}_is_pad"] = raw[f"{key}_is_pad"]
        noise = torch.randn((len(raw[TASK]), config.num_waypoints, 2), generator=generator).to(device)
        predicted = policy.predict_waypoints(preprocessor(batch), noise=noise).detach().cpu().numpy()
        true, mask = raw[WAYPOINTS].numpy(), raw[WAYPOINTS_MASK].numpy()
        errors.add(predicted, true, mask, opened.width, opened.height)
        for i in range(len(predicted)):
            if position + i in grid_at:
                current = raw[key][i, -1] if raw[key].ndim == 5 else raw[key][i]
                grid.append(GridSample(frame_to_image(current), predicted[i], true[i], mask[i], raw[TASK][i]))
        position += len(predicted)

    result = DatasetResult(
        name=name,
        root=str(root),
        split=opened.split,
        episodes=opened.episodes,
        frames=len(indices),
        supervised_points=errors.points,
        original_width=opened.width,
        original_height=opened.height,
        original_size_source=opened.size_source,
        mae_px=errors.mae_px,
        first_point_mae_px=errors.first_point_mae_px,
        mean_distance_px=errors.mean_distance_px,
        notes=opened.notes,
    )
    return result, grid


# --------------------------------------------------------------------------- report
def format_table(results: Sequence[DatasetResult]) -> str:
    header = (
        f"{'dataset':<20} {'split':<5} {'episodes':>8} {'frames':>7} {'MAE px':>8} {'first-pt MAE px':>15} "
        f"{'L2 px':>7}  original"
    )
    lines = [header, "-" * len(header)]
    for r in results:
        lines.append(
            f"{r.name[:20]:<20} {r.split:<5} {r.episodes:>8} {r.frames:>7} {r.mae_px:>8.2f} "
            f"{r.first_point_mae_px:>15.2f} {r.mean_distance_px:>7.2f}  "
            f"{r.original_width}x{r.original_height}"
        )
    return "\n".join(lines)


def _named_datasets(values: Sequence[str]) -> list[tuple[str, Path]]:
    named = []
    for value in values:
        name, _, root = value.rpartition("=") if "=" in value else ("", "", value)
        root = Path(root)
        named.append((name or root.name, root))
    names = [name for name, _ in named]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise ValueError(f"Datasets need distinct names, {duplicates} repeat; name them as NAME=PATH.")
    return named


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="lerobot-a0-eval",
        description=__doc__.splitlines()[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--checkpoint", type=Path, required=True, help="pretrained_model folder of an A0 checkpoint"
    )
    parser.add_argument(
        "--dataset",
        nargs="+",
        required=True,
        metavar="[NAME=]PATH",
        help="converted dataset folders (LeRobot v3, A0 data contract)",
    )
    parser.add_argument(
        "--split",
        choices=("test", "train", "all"),
        default="test",
        help="episodes to evaluate (default: test; datasets without a recorded split use all)",
    )
    parser.add_argument(
        "--output-dir",
        type=Path,
        default=Path("outputs/a0_eval"),
        help="where waypoint_mae.json and the grids go (default: outputs/a0_eval)",
    )
    parser.add_argument(
        "--camera",
        default=None,
        help="dataset camera to feed the policy (default: the policy's, or the dataset's only camera)",
    )
    parser.add_argument(
        "--original-size",
        type=int,
        nargs=2,
        metavar=("HEIGHT", "WIDTH"),
        default=None,
        help="pixels the errors are measured in (default: the size recorded by the converter, "
        "else the stored frames')",
    )
    parser.add_argument("--batch-size", type=int, default=16)
    parser.add_argument("--frame-stride", type=int, default=1, help="evaluate every k-th frame")
    parser.add_argument(
        "--max-frames",
        type=int,
        default=None,
        help="evaluate at most this many frames per dataset, evenly spread",
    )
    parser.add_argument(
        "--grid-size", type=int, default=16, help="frames drawn in each grid PNG (0: no grid)"
    )
    parser.add_argument("--device", default=None, help="torch device (default: cuda if available, else cpu)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the sampler's noise")
    parser.add_argument("--no-progress", action="store_true")
    return parser


def run(args: argparse.Namespace) -> list[DatasetResult]:
    import torch

    for name in ("batch_size", "frame_stride"):
        if getattr(args, name) < 1:
            raise ValueError(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}.")
    if args.max_frames is not None and args.max_frames < 1:
        raise ValueError(f"--max-frames must be >= 1, got {args.max_frames}.")
    datasets = _named_datasets(args.dataset)
    device = args.device or ("cuda" if torch.cuda.is_available() else "cpu")
    policy, preprocessor = load_checkpoint(args.checkpoint, device)
    original_size = (args.original_size[1], args.original_size[0]) if args.original_size else None
    results = []
    for name, root in datasets:
        result, grid = evaluate_dataset(
            policy,
            preprocessor,
            root,
            name=name,
            split=args.split,
            camera=args.camera,
            original_size=original_size,
            batch_size=args.batch_size,
            frame_stride=args.frame_stride,
            max_frames=args.max_frames,
            grid_size=args.grid_size,
            seed=args.seed,
            progress=not args.no_progress,
        )
        if grid:
            result.grid = str(draw_waypoint_grid(grid, args.output_dir / f"{name}_grid.png"))
        results.append(result)
    args.output_dir.mkdir(parents=True, exist_ok=True)
    report = {
        "checkpoint": str(args.checkpoint),
        "metric": (
            "waypoint MAE in original-image pixels: mean over supervised waypoints of (|du| W + |dv| H) / 2"
        ),
        "seed": args.seed,
        "datasets": {r.name: asdict(r) for r in results},
    }
    (args.output_dir / "waypoint_mae.json").write_text(json.dumps(report, indent=2))
    print(format_table(results))
    for r in results:
        for note in r.notes:
            print(f"  {r.name}: {note}")
    print(f"wrote {args.output_dir / 'waypoint_mae.json'}")
    return results


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        run(args)
    except (FileNotFoundError, ValueError, KeyError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
