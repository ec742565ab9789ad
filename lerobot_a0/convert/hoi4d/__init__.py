"""`lerobot-a0-convert hoi4d`: raw HOI4D (official release layout) -> A0 waypoint datasets.

One LeRobot episode per action segment of ``action/color.json``. The waypoints of every frame
follow the manipulated object: the centroid of its part mask in ``2Dseg/mask/<frame>.png``, taken
at a stride along the segment and padded with the last centroid (the paper's 2-D track labels),
normalized by the mask's own size (1920x1080 in the release). The instruction names the action
and the object ("pick up the mug", "open the drawer").

Layout read (one sequence per ``ZY2021080000*/H*/C*/N*/S*/s*/T*`` folder)::

    <root>/<seq>/align_rgb/image.mp4          RGB video (frames decoded with PyAV, streaming)
    <annotations>/<seq>/action/color.json     action segments, in seconds
    <annotations>/<seq>/2Dseg/mask/00042.png  color-coded part masks (or 2Dseg/shift_mask/)

``color.json`` comes in two variants, both read: ``{"info": {"duration": s}, "events": [{"event",
"startTime", "endTime"}]}`` and ``{"info": {"Duration": s}, "markResult": {"marks": [{"event",
"hdTimeStart", "hdTimeEnd"}]}}``. A video holds 300 frames whatever its duration (20 s or 10 s), so
times map to frames with the video's own rate ``frames / duration``. Part masks use the PASCAL-VOC
color palette: part label ``i`` of the category (HOI4D-Instructions ``definitions/motion
segmentation/label.csv``) is palette color ``i``, e.g. label 1 = (128, 0, 0).

Modules: `categories` (what the part labels, tasks and event names mean), `layout` (the release's
folders and annotation files), `episodes` (masks -> object track -> waypoint episodes); this one
holds the command's arguments.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ...data.contract import DEFAULT_NUM_WAYPOINTS, record_original_image_size, waypoint_features
from .._common import DEFAULT_CAMERA, DEFAULT_STRIDE, NON_MANIPULATION_EVENTS
from ..registry import Conversion, register_source
from .episodes import DEFAULT_INSTRUCTION_TEMPLATE, Hoi4dOptions, hoi4d_episodes, index_sequences
from .layout import HOI4D_FPS, HOI4D_HEIGHT, HOI4D_WIDTH


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--root",
        type=Path,
        required=True,
        help="HOI4D release folder holding ZY2021080000*/.../T*/align_rgb/image.mp4",
    )
    parser.add_argument(
        "--annotations",
        type=Path,
        default=None,
        help="HOI4D annotations folder (action/color.json, 2Dseg/); default: --root",
    )
    parser.add_argument(
        "--sequences",
        type=Path,
        default=None,
        help="text file of sequence paths to convert, one per line (e.g. HOI4D's release.txt)",
    )
    parser.add_argument(
        "--original-size",
        type=int,
        nargs=2,
        metavar=("HEIGHT", "WIDTH"),
        default=(HOI4D_HEIGHT, HOI4D_WIDTH),
        help="size of the release's frames and masks, which normalize the labels (default "
        f"{HOI4D_HEIGHT} {HOI4D_WIDTH}); a sequence of another size is reported and skipped",
    )
    parser.add_argument(
        "--resize",
        "--image-size",
        dest="resize",
        type=int,
        nargs=2,
        metavar=("HEIGHT", "WIDTH"),
        default=None,
        help="store frames resized to HEIGHT WIDTH, e.g. 270 480 (labels are "
        "normalized, so they stay exact; default: original size)",
    )
    parser.add_argument(
        "--camera",
        default=DEFAULT_CAMERA,
        help=f"camera name of the stored frames, observation.images.<camera> (default: {DEFAULT_CAMERA})",
    )
    parser.add_argument(
        "--num-waypoints", type=int, default=DEFAULT_NUM_WAYPOINTS, help="waypoints per frame (T)"
    )
    parser.add_argument(
        "--stride",
        type=int,
        default=DEFAULT_STRIDE,
        help=f"frames between consecutive waypoints along the track (default {DEFAULT_STRIDE}; "
        "the paper uses 4 or 5)",
    )
    parser.add_argument("--frame-stride", type=int, default=1, help="store every k-th frame of a segment")
    parser.add_argument(
        "--max-gap",
        type=int,
        default=5,
        help="interpolate the object's centroid over at most this many frames without its mask",
    )
    parser.add_argument(
        "--min-frames", type=int, default=5, help="skip segments shorter than this many frames"
    )
    parser.add_argument(
        "--exclude-events",
        nargs="*",
        default=list(NON_MANIPULATION_EVENTS),
        help="event names to leave out, case-insensitive (default: rest reachout stop)",
    )
    parser.add_argument(
        "--instruction-template",
        default=DEFAULT_INSTRUCTION_TEMPLATE,
        help="format of the instruction; fields {verb} {object} {event} {task} {category} "
        "(the authors' style: 'Task: {task}. {event} {object}.')",
    )
    parser.add_argument(
        "--video", action="store_true", help="store frames as AV1 video instead of PNG images"
    )
    parser.add_argument("--workers", type=int, default=2, help="threads reading part masks (default 2)")


def options_from_args(args: argparse.Namespace) -> Hoi4dOptions:
    for name in ("num_waypoints", "stride", "frame_stride", "min_frames", "workers"):
        if getattr(args, name) < 1:
            raise ValueError(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}.")
    if args.max_gap < 0:
        raise ValueError(f"--max-gap must be >= 0, got {args.max_gap}.")
    for name in ("resize", "original_size"):
        size = getattr(args, name)
        if size is not None and min(size) < 1:
            raise ValueError(
                f"--{name.replace('_', '-')} needs a positive HEIGHT and WIDTH, got {list(size)}."
            )
    return Hoi4dOptions(
        root=args.root,
        annotations=args.annotations or args.root,
        camera=args.camera,
        original_size=(args.original_size[1], args.original_size[0]),
        image_size=(args.resize[1], args.resize[0]) if args.resize else None,
        num_waypoints=args.num_waypoints,
        stride=args.stride,
        frame_stride=args.frame_stride,
        max_gap=args.max_gap,
        min_frames=args.min_frames,
        excluded_events=tuple(args.exclude_events),
        instruction_template=args.instruction_template,
        sequence_list=args.sequences,
        workers=args.workers,
    )


def prepare(args: argparse.Namespace) -> Conversion:
    """The episodes to write (one per kept action segment) and their features."""
    options = options_from_args(args)
    index = index_sequences(options)
    width, height = options.stored_size
    features = waypoint_features(
        {options.camera: (height, width)}, options.num_waypoints, use_videos=args.video
    )
    record_original_image_size(features, *options.original_size)
    notes = [
        f"left out {index.excluded} segments named {', '.join(options.excluded_events)} (no object motion)"
    ]
    return Conversion(
        features,
        hoi4d_episodes(options, index),
        HOI4D_FPS,
        total=index.total,
        robot_type="human_hand",
        notes=notes,
    )


register_source(
    "hoi4d",
    "raw HOI4D: part-mask centroid tracks per action segment of action/color.json",
    add_arguments,
    prepare,
)
