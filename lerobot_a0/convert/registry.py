"""The sources of ``lerobot-a0-convert``: each source module registers one here, the CLI reads them.

A source adds its own arguments to its subcommand and prepares, from the parsed arguments, a
`Conversion` (features and lazy episodes); `lerobot_a0.convert.cli` owns everything the
sources share (output folder, resume, strict, split, progress bar, summary).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Iterable
from dataclasses import dataclass

from ..data.writer import Episode


@dataclass
class Conversion:
    """What a source hands the shared driver: the features, the lazy episodes to write and the frame
    rate."""

    features: dict[str, dict]
    episodes: Iterable[Episode]
    fps: int
    total: int | None = None
    robot_type: str | None = None
    notes: Iterable[str] | None = None  # extra summary lines (e.g. "skipped 12 frames: point behind camera")


@dataclass(frozen=True)
class Source:
    name: str
    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    prepare: Callable[[argparse.Namespace], Conversion]


_SOURCES: dict[str, Source] = {}


def register_source(
    name: str,
    help: str,
    add_arguments: Callable[[argparse.ArgumentParser], None],
    prepare: Callable[[argparse.Namespace], Conversion],
) -> Source:
    """Make ``lerobot-a0-convert <name>`` available; call once at the bottom of a source module."""
    if name in _SOURCES and _SOURCES[name].prepare is not prepare:
        raise ValueError(
            f"A conversion source named {name!r} is already registered ({_SOURCES[name].prepare})."
        )
    _SOURCES[name] = Source(name, help, add_arguments, prepare)
    return _SOURCES[name]


def get_source(name: str) -> Source:
    if name not in _SOURCES:
        raise ValueError(f"Unknown conversion source {name!r}; known sources: {', '.join(sorted(_SOURCES))}.")
    return _SOURCES[name]


def available_sources() -> list[Source]:
    """The registered sources, in the order they registered (the CLI lists them so)."""
    return list(_SOURCES.values())
