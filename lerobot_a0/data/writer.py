"""Write LeRobot datasets in the A0 data contract from Python iterables, resumably.

Every converter and the simulator's demonstration recorder go through `WaypointDatasetWriter`:
it validates each frame's waypoint label, never leaves a half-written episode behind (a failing
episode is discarded, and the dataset is finalised on any exit, Ctrl-C included), records which
source episodes are done so that a rerun skips them, and assigns each episode to a deterministic
train/test split.

Bookkeeping lives next to LeRobot's own metadata, in ``meta/a0_episodes.json``:
``{"source_ids": [...], "split": {"train": [episode_index, ...], "test": [...]}, "test_fraction": 0.2}``.
Episode ``i`` of the LeRobot dataset is ``source_ids[i]``. Train on the train split with
``--dataset.episodes='[...]'`` (see `load_split`).
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .contract import TASK, WAYPOINTS, WAYPOINTS_MASK, validate_waypoints

logger = logging.getLogger(__name__)

BOOKKEEPING_FILE = "meta/a0_episodes.json"
DEFAULT_TEST_FRACTION = 0.2


class EpisodeError(ValueError):
    """One source episode could not be written; the dataset itself is intact."""


@dataclass
class Episode:
    """One episode to write: a stable id in its source, an instruction and its frames.

    Each frame is a dict with every feature of the dataset (the frame's own ``task`` key, if
    present, overrides the episode's instruction).
    """

    source_id: str
    task: str
    frames: Iterable[Mapping[str, object]]


@dataclass
class WriteSummary:
    written: int = 0
    skipped_existing: int = 0
    failed: dict[str, str] = field(default_factory=dict)
    frames: int = 0

    def __str__(self) -> str:
        lines = [
            f"written {self.written} episodes ({self.frames} frames), skipped {self.skipped_existing} "
            f"already present, failed {len(self.failed)}"
        ]
        lines += [f"  failed {source_id}: {reason}" for source_id, reason in list(self.failed.items())[:20]]
        if len(self.failed) > 20:
            lines.append(f"  ... and {len(self.failed) - 20} more")
        return "\n".join(lines)


def split_of(source_id: str, test_fraction: float = DEFAULT_TEST_FRACTION, seed: int = 0) -> str:
    """Deterministic split of one episode from a hash of its source id: stable under resume and
    reordering, and ``test_fraction`` of the episodes on average (the paper splits 8:2)."""
    digest = hashlib.sha256(f"{seed}:{source_id}".encode()).digest()
    return "test" if int.from_bytes(digest[:8], "big") / 2**64 < test_fraction else "train"


def load_bookkeeping(root: str | Path) -> dict:
    path = Path(root) / BOOKKEEPING_FILE
    if not path.exists():
        return {"source_ids": [], "split": {"train": [], "test": []}, "test_fraction": DEFAULT_TEST_FRACTION}
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise ValueError(
            f"{path} is corrupt ({err}); delete it and rerun the conversion without --resume."
        ) from err


def load_split(root: str | Path, split: str) -> list[int]:
    """Episode indices of ``split`` ("train" or "test") of a dataset written by this module."""
    if split not in ("train", "test"):
        raise ValueError(f"split must be 'train' or 'test', got {split!r}.")
    bookkeeping = load_bookkeeping(root)
    if not bookkeeping["source_ids"]:
        raise FileNotFoundError(
            f"{Path(root) / BOOKKEEPING_FILE} is missing or empty: {root} was not written by lerobot_a0's "
            "dataset writer, so it has no train/test split. Evaluate on all episodes instead."
        )
    return list(bookkeeping["split"][split])


def _write_json_atomically(path: Path, payload: dict) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(payload, indent=1))
    os.replace(tmp, path)


class WaypointDatasetWriter:
    """Appends episodes to a LeRobot dataset in the A0 contract. Use as a context manager.

    Args:
        root: dataset folder. It must not exist unless ``resume`` is true.
        repo_id: the dataset's hub-style id (``user/name``); nothing is uploaded.
        fps: frame rate of the episodes.
        features: LeRobot features, usually from `waypoint_features`.
        resume: continue a dataset written before; episodes whose source id is already present
            are skipped by `add_episode`.
        test_fraction / split_seed: the deterministic train/test split (see `split_of`).
        strict: re-raise a failing episode instead of recording and skipping it.
    """

    def __init__(
        self,
        root: str | Path,
        repo_id: str,
        fps: int,
        features: Mapping[str, dict],
        *,
        resume: bool = False,
        robot_type: str | None = None,
        test_fraction: float = DEFAULT_TEST_FRACTION,
        split_seed: int = 0,
        strict: bool = False,
        image_writer_threads: int = 4,
    ):
        from lerobot.datasets.lerobot_dataset import LeRobotDataset

        self.root = Path(root)
        self.strict = strict
        self.summary = WriteSummary()
        has_dataset = (self.root / "meta" / "info.json").exists()
        if self.root.exists() and not resume:
            raise FileExistsError(
                f"Output folder {self.root} already exists. Pass resume=True (CLI: --resume) to continue "
                "writing into it, or choose another output folder; nothing was overwritten."
            )
        if resume and has_dataset:
            self.dataset = LeRobotDataset.resume(
                repo_id, root=self.root, image_writer_threads=image_writer_threads
            )
            stored = {k: tuple(v["shape"]) for k, v in self.dataset.meta.features.items()}
            wanted = {k: tuple(v["shape"]) for k, v in features.items()}
            mismatched = {k: (stored.get(k), s) for k, s in wanted.items() if stored.get(k) != s}
            if mismatched:
                self.dataset.finalize()
                raise ValueError(
                    f"Cannot resume {self.root}: its features differ from this run's (stored, wanted): "
                    f"{mismatched}. Use the same conversion options as the first run, or write to a new "
                    "folder."
                )
        else:
            if resume and self.root.exists():
                if any(self.root.iterdir()):
                    raise FileExistsError(
                        f"{self.root} exists but holds no LeRobot dataset (no meta/info.json): refusing to "
                        "write into it. Remove it or choose another output folder."
                    )
                self.root.rmdir()
            self.dataset = LeRobotDataset.create(
                repo_id,
                fps=fps,
                features=dict(features),
                root=self.root,
                robot_type=robot_type,
                use_videos=any(v["dtype"] == "video" for v in features.values()),
                image_writer_threads=image_writer_threads,
            )
        self.bookkeeping = load_bookkeeping(self.root)
        if len(self.bookkeeping["source_ids"]) != self.dataset.meta.total_episodes:
            raise ValueError(
                f"{self.root / BOOKKEEPING_FILE} lists {len(self.bookkeeping['source_ids'])} episodes but "
                f"the dataset holds {self.dataset.meta.total_episodes}; the folder was modified outside "
                "lerobot_a0. Write to a new folder."
            )
        self.bookkeeping["test_fraction"] = test_fraction
        self._done = set(self.bookkeeping["source_ids"])
        self._test_fraction = test_fraction
        self._split_seed = split_seed
        self._closed = False

    # ------------------------------------------------------------------ context manager
    def __enter__(self) -> WaypointDatasetWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Discard any unfinished episode and finalise, so the folder always holds a loadable dataset."""
        if self._closed:
            return
        self._closed = True
        if self.dataset.has_pending_frames():
            self.dataset.clear_episode_buffer()
        self.dataset.finalize()

    # ------------------------------------------------------------------ writing
    def has_episode(self, source_id: str) -> bool:
        return source_id in self._done

    def add_episode(self, episode: Episode) -> int | None:
        """Write one episode; return its index, or None if it was already there or failed.

        A failing episode (bad label, wrong image shape, a corrupt source file raising while its
        frames are read) is discarded and recorded in `summary.failed`, unless ``strict``.
        """
        if self.has_episode(episode.source_id):
            self.summary.skipped_existing += 1
            return None
        if not episode.task or not str(episode.task).strip():
            return self._fail(episode.source_id, EpisodeError("the episode has no instruction (empty task)"))
        num_frames = 0
        try:
            for frame_index, frame in enumerate(episode.frames):
                self.dataset.add_frame(self._checked_frame(frame, episode, frame_index))
                num_frames += 1
            if num_frames == 0:
                raise EpisodeError("the episode has no frames")
            self.dataset.save_episode()
        except (KeyboardInterrupt, SystemExit):
            raise
        except Exception as err:  # noqa: BLE001 - any failure of one source episode is reported, not fatal
            if self.dataset.has_pending_frames():
                self.dataset.clear_episode_buffer()
            return self._fail(episode.source_id, err)
        index = len(self.bookkeeping["source_ids"])
        self.bookkeeping["source_ids"].append(episode.source_id)
        self.bookkeeping["split"][split_of(episode.source_id, self._test_fraction, self._split_seed)].append(
            index
        )
        _write_json_atomically(self.root / BOOKKEEPING_FILE, self.bookkeeping)
        self._done.add(episode.source_id)
        self.summary.written += 1
        self.summary.frames += num_frames
        return index

    def _checked_frame(self, frame: Mapping[str, object], episode: Episode, frame_index: int) -> dict:
        frame = dict(frame)
        frame.setdefault(TASK, episode.task)
        if WAYPOINTS in frame:
            waypoints = np.asarray(frame[WAYPOINTS], dtype=np.float32)
            mask = np.asarray(frame[WAYPOINTS_MASK], dtype=np.float32)
            validate_waypoints(waypoints, mask, where=f"episode {episode.source_id} frame {frame_index}")
            frame[WAYPOINTS], frame[WAYPOINTS_MASK] = waypoints, mask
        return frame

    def _fail(self, source_id: str, err: Exception) -> None:
        if self.strict:
            raise EpisodeError(f"episode {source_id}: {err}") from err
        reason = f"{type(err).__name__}: {err}" if not isinstance(err, EpisodeError) else str(err)
        logger.warning("skipping episode %s: %s", source_id, reason)
        self.summary.failed[source_id] = reason
        return None


def write_waypoint_dataset(
    root: str | Path,
    repo_id: str,
    fps: int,
    features: Mapping[str, dict],
    episodes: Iterable[Episode],
    *,
    resume: bool = False,
    strict: bool = False,
    progress: bool = True,
    total: int | None = None,
    **writer_kwargs,
) -> WriteSummary:
    """Write ``episodes`` (any iterable, consumed lazily) into a dataset at ``root``; return a summary."""
    from tqdm.auto import tqdm

    with WaypointDatasetWriter(
        root, repo_id, fps, features, resume=resume, strict=strict, **writer_kwargs
    ) as writer:
        bar = tqdm(
            episodes, total=total, desc=f"writing {Path(root).name}", unit="episode", disable=not progress
        )
        for episode in bar:
            writer.add_episode(episode)
            bar.set_postfix(
                written=writer.summary.written,
                skipped=writer.summary.skipped_existing,
                failed=len(writer.summary.failed),
            )
    return writer.summary


def iter_episode_frames(dataset, episode_index: int) -> Iterator[dict]:
    """Frames of one episode of a loaded LeRobotDataset (for tests and offline evaluation)."""
    start = int(dataset.meta.episodes["dataset_from_index"][episode_index])
    stop = int(dataset.meta.episodes["dataset_to_index"][episode_index])
    for index in range(start, stop):
        yield dataset[index]
