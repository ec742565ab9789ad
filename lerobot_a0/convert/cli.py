"""`lerobot-a0-convert <source> ...`: build A0 training sets as LeRobot datasets.

Each source lives in its own module of this package and registers itself with
`lerobot_a0.convert.registry.register_source`: it adds its own arguments and yields `Episode`s
lazily; this module owns what every converter shares (output folder, resume, strict, split,
progress bar and the closing summary).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterable
from pathlib import Path

from ..data.writer import (
    DEFAULT_TEST_FRACTION,
    Episode,
    WriteSummary,
    quiet_episode_progress,
    write_waypoint_dataset,
)
from .registry import available_sources, get_source

# Importing a source module registers its source; ``--help`` lists them in this order.
from . import a0_dataset, hoi4d, droid, pixmo, maniskill, recordings  # noqa: E402, F401  # isort: skip


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="lerobot-a0-convert", description=__doc__.splitlines()[0])
    subparsers = parser.add_subparsers(dest="source", required=True, metavar="SOURCE")
    for source in available_sources():
        sub = subparsers.add_parser(source.name, help=source.help, description=source.help)
        sub.add_argument(
            "--output",
            type=Path,
            required=True,
            help="dataset folder to write (must not exist unless --resume)",
        )
        sub.add_argument(
            "--repo-id",
            default=None,
            help="dataset id recorded in its metadata (default: lerobot_a0/<source>)",
        )
        sub.add_argument(
            "--resume",
            action="store_true",
            help="continue an interrupted conversion, skipping finished episodes",
        )
        sub.add_argument(
            "--strict", action="store_true", help="stop at the first bad episode instead of skipping it"
        )
        sub.add_argument(
            "--test-fraction",
            type=float,
            default=DEFAULT_TEST_FRACTION,
            help="share of episodes in the test split (deterministic by episode id; default 0.2 = 8:2)",
        )
        sub.add_argument(
            "--max-episodes", type=int, default=None, help="convert at most this many source episodes"
        )
        sub.add_argument("--no-progress", action="store_true", help="hide the progress bar")
        source.add_arguments(sub)
    return parser


def _limited(episodes: Iterable[Episode], limit: int | None) -> Iterable[Episode]:
    for index, episode in enumerate(episodes):
        if limit is not None and index >= limit:
            return
        yield episode


def convert(args: argparse.Namespace) -> WriteSummary:
    source = get_source(args.source)
    conversion = source.prepare(args)
    total = (
        conversion.total
        if args.max_episodes is None
        else min(conversion.total or args.max_episodes, args.max_episodes)
    )
    summary = write_waypoint_dataset(
        args.output,
        args.repo_id or f"lerobot_a0/{args.source}",
        conversion.fps,
        conversion.features,
        _limited(conversion.episodes, args.max_episodes),
        resume=args.resume,
        strict=args.strict,
        progress=not args.no_progress,
        total=total,
        robot_type=conversion.robot_type,
        test_fraction=args.test_fraction,
    )
    print(f"{args.source} -> {args.output}: {summary}")
    for note in conversion.notes or []:
        print(f"  {note}")
    return summary


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    quiet_episode_progress()
    try:
        convert(args)
    except (FileExistsError, FileNotFoundError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
