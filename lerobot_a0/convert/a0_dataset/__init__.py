"""`lerobot-a0-convert a0-dataset`: the authors' labelled A0-Dataset -> one LeRobot dataset per subset.

The layout is JianZhangAI/A0-Dataset as downloaded and unzipped into one folder (``--root``),
read the way the authors' loaders (CloudEngineHub/A0, ``data/*.py``) read it. One module per
subset of their labels reads its label files (see each module for its layout): `droid`
(``droid-cotrack``, ``droid-molmo-sam2``), `maniskill`, `hoi4d` and `hoi4d_frame`; `labels`
holds what they share and `episodes` turns their labels into contract frames.

Every frame of an episode's valid range becomes a frame of the LeRobot episode, labelled with the
paper's 5 waypoints along the track from that frame (see `_common.waypoint_indices`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ...data.contract import record_original_image_size, waypoint_features
from .._common import SkipTally, add_frame_arguments, add_track_arguments
from ..registry import Conversion, register_source
from .droid import DROID_COTRACK, DROID_MOLMO_SAM2
from .episodes import contract_episodes, first_frame_size
from .hoi4d import HOI4D
from .hoi4d_frame import HOI4D_FRAME
from .labels import Subset, SubsetContext, split_filter
from .maniskill import MANISKILL

SUBSETS: dict[str, Subset] = {
    "droid-cotrack": DROID_COTRACK,
    "droid-molmo-sam2": DROID_MOLMO_SAM2,
    "maniskill": MANISKILL,
    "hoi4d": HOI4D,
    "hoi4d-frame": HOI4D_FRAME,
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--root", type=Path, required=True, help="the unzipped A0-Dataset folder")
    parser.add_argument(
        "--subset", choices=sorted(SUBSETS), required=True, help="which labelled source to convert"
    )
    parser.add_argument(
        "--subset-dir",
        type=Path,
        default=None,
        help="the subset's folder if it is not <root>/<its name> (droid-cotrack, droid_molmo_sam2, "
        "hoi4d_metadata, hoi4d_frame, maniskill)",
    )
    parser.add_argument(
        "--hoi4d-release",
        type=Path,
        default=None,
        help="HOI4D frames decoded to <video>/align_rgb/<frame:05d>.jpg (default: <root>/HOI4D_release)",
    )
    parser.add_argument(
        "--split",
        choices=("all", "train", "test"),
        default="all",
        help="convert only the authors' train or test list where their split file exists (default: all)",
    )
    parser.add_argument(
        "--instructions",
        choices=("cycle", "first"),
        default="cycle",
        help="episodes with several instructions (droid-cotrack): 'cycle' gives frame i instruction "
        "i mod n (the authors draw one at random per sample); 'first' uses the first everywhere",
    )
    parser.add_argument(
        "--coordinates",
        choices=("auto", "pixels", "normalized"),
        default="auto",
        help="how the label files store points (default: as the authors' loaders read each subset: "
        "normalised for DROID, pixels for ManiSkill and HOI4D)",
    )
    parser.add_argument(
        "--fps", type=int, default=None, help="frame rate recorded in the dataset (default: 15, ManiSkill 20)"
    )
    add_frame_arguments(parser, default_fps=None)
    add_track_arguments(parser)


def prepare(args: argparse.Namespace) -> Conversion:
    """The episodes to write (those of the chosen A0-Dataset subset) and their features."""
    subset = SUBSETS[args.subset]
    folder = args.subset_dir or args.root / subset.folder
    if not folder.is_dir():
        raise FileNotFoundError(
            f"A0-Dataset folder {folder} not found: unzip the '{subset.folder}' archive of "
            "JianZhangAI/A0-Dataset into --root, or pass its location with --subset-dir."
        )
    hoi4d_release = None
    if subset.needs_hoi4d_release:
        hoi4d_release = args.hoi4d_release or args.root / "HOI4D_release"
        if not hoi4d_release.is_dir():
            raise FileNotFoundError(
                f"HOI4D frames folder {hoi4d_release} not found: unzip HOI4D_release and decode its videos "
                "to <video>/align_rgb/<frame:05d>.jpg (the HOI4D-Instructions utils/decode.py script), or "
                "pass --hoi4d-release."
            )
    if subset.label_files is not None and not subset.label_files(folder):
        raise ValueError(
            f"No label files in {folder}: is it the unzipped '{subset.folder}' folder? (see --subset-dir)"
        )
    for name in subset.required_files:
        if not (folder / name).is_file():
            raise FileNotFoundError(f"{folder / name} not found: the {subset.folder} folder is incomplete.")
    coordinates = subset.coordinates if args.coordinates == "auto" else args.coordinates
    ctx = SubsetContext(
        args.subset,
        folder,
        hoi4d_release,
        args,
        SkipTally(),
        split_filter(folder, subset.split_file, args.split),
        coordinates,
    )
    original_size = first_frame_size(ctx, subset.read)
    ctx.skips = SkipTally()  # forget what peeking at the first frame counted
    frame_size = tuple(args.resize) if args.resize else original_size
    features = waypoint_features({args.camera: frame_size}, use_videos=args.video)
    if args.resize:  # errors in pixels of the original frames (lerobot-a0-eval reads it)
        record_original_image_size(features, width=original_size[1], height=original_size[0])
    total = None
    if subset.label_files is not None:
        total = sum(1 for path in subset.label_files(folder) if ctx.split_filter(path))
    return Conversion(
        features=features,
        episodes=contract_episodes(ctx, subset.read, frame_size),
        fps=args.fps or subset.fps,
        total=total,
        notes=ctx.skips,
    )


register_source(
    "a0-dataset",
    "the authors' labelled A0-Dataset (droid-cotrack, droid_molmo_sam2, hoi4d, hoi4d_frame, maniskill)",
    add_arguments,
    prepare,
)
