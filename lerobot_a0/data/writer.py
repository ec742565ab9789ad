"""Write LeRobot datasets in the A0 data contract from Python iterables, resumably.

Every converter and the simulator's demonstration recorder go through `WaypointDatasetWriter`:
it validates each frame's waypoint label, never leaves a half-written episode behind (a failing
episode is discarded, and the dataset is finalised on any exit, Ctrl-C included), records which
source episodes are done so that a rerun skips them, and assigns each episode to a deterministic
train/test split.

Bookkeeping lives next to LeRobot's own metadata, in ``meta/a0_episodes.json``:
``{"source_ids": [...], "split": {"train": [episode_index, ...], "test": [...]}, "test_fraction": 0.2}``.
Episode ``i`` of the LeRobot dataset is ``source_ids[i]``. Train on the train split with
``--dataset.episodes='[...]'`` (see `load_split`). Per-episode metadata (`Episode.metadata`, e.g. a
scene's randomisation) is appended to ``meta/a0_metadata.jsonl``, one line per episode, so that
writing it does not grow with the dataset (`load_metadata`).

Every saved episode is durable at once: its data and episodes rows sit in files of their own,
closed before the next episode starts, so a killed process (SIGKILL, the OOM killer) loses at
most the episode in flight. Resuming repairs what the kill left (`repair_dataset`); closing merges
the one-episode files into LeRobot-sized ones (`consolidate_episode_files`).
"""

from __future__ import annotations

import hashlib
import json
import logging
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..files import append_json_line, read_json_lines, write_json_atomically
from .contract import TASK, WAYPOINTS, WAYPOINTS_MASK, validate_waypoints
from .episode_files import INFO_BACKUP_FILE, INFO_FIELDS_NOT_BACKED_UP, INFO_FILE, consolidate_episode_files

logger = logging.getLogger(__name__)

BOOKKEEPING_FILE = "meta/a0_episodes.json"
METADATA_FILE = "meta/a0_metadata.jsonl"
DEFAULT_TEST_FRACTION = 0.2
# A file-size limit (MB) below any file's size: LeRobot then starts new files for every episode.
ONE_EPISODE_PER_FILE_MB = 1e-6


class EpisodeError(ValueError):
    """One source episode could not be written; the dataset itself is intact."""


@dataclass
class Episode:
    """One episode to write: a stable id in its source, an instruction and its frames.

    Each frame is a dict with every feature of the dataset (the frame's own ``task`` key, if
    present, overrides the episode's instruction). ``metadata`` (JSON-ready) is kept per source id
    (`load_metadata`).
    """

    source_id: str
    task: str
    frames: Iterable[Mapping[str, object]]
    metadata: Mapping[str, object] | None = None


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


def quiet_episode_progress() -> None:
    """Hide the progress bar LeRobot's parquet conversion prints for every saved episode (the
    writers show one bar for the whole dataset); for command-line entry points."""
    import datasets

    datasets.disable_progress_bars()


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


def load_metadata(root: str | Path) -> dict[str, dict]:
    """Each written episode's `Episode.metadata`, by source id (episodes written without any are
    absent). Lines of episodes a kill left unlisted, or that a resume wrote again, do not count
    twice: the listed episodes' latest line wins."""
    listed = set(load_bookkeeping(root)["source_ids"])
    by_id = {}
    for record in read_json_lines(Path(root) / METADATA_FILE):
        source_id = record.pop("source_id")
        if source_id in listed:
            by_id[source_id] = record
    return by_id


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
        if self.root.exists() and not resume:
            raise FileExistsError(
                f"Output folder {self.root} already exists. Pass resume=True (CLI: --resume) to continue "
                "writing into it, or choose another output folder; nothing was overwritten."
            )
        created = not (resume and self.root.exists() and _holds_dataset(self.root))
        if not created:
            self.dataset = self._resume(repo_id, features, image_writer_threads)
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
        _one_episode_per_file(self.dataset.meta.info)
        self._info_backup = None
        self._back_up_info()
        self.bookkeeping = load_bookkeeping(self.root)
        self.bookkeeping["test_fraction"] = test_fraction
        if created:  # from now on the repair keeps only the episodes listed here
            write_json_atomically(self.root / BOOKKEEPING_FILE, self.bookkeeping)
        self._done = set(self.bookkeeping["source_ids"])
        self._test_fraction = test_fraction
        self._split_seed = split_seed
        self._closed = False

    def _resume(self, repo_id: str, features: Mapping[str, dict], image_writer_threads: int):
        """Open the dataset at ``root`` for appending, once what a hard kill left is repaired."""
        from lerobot.datasets.lerobot_dataset import LeRobotDataset

        # Imported when needed, as the repair reads this module's bookkeeping.
        from .repair import DatasetRepairError, load_dataset_info, repair_dataset

        stored = {k: tuple(v["shape"]) for k, v in load_dataset_info(self.root).features.items()}
        wanted = {k: tuple(v["shape"]) for k, v in features.items()}
        mismatched = {k: (stored.get(k), s) for k, s in wanted.items() if stored.get(k) != s}
        if mismatched:
            raise DatasetRepairError(
                f"Cannot resume {self.root}: its features differ from this run's (stored, wanted): "
                f"{mismatched}. Use the same conversion options as the first run, or write to a new "
                "folder."
            )
        repair_dataset(self.root)
        dataset = LeRobotDataset.resume(repo_id, root=self.root, image_writer_threads=image_writer_threads)
        listed = len(load_bookkeeping(self.root)["source_ids"])
        if listed != dataset.meta.total_episodes:
            raise DatasetRepairError(
                f"{self.root / BOOKKEEPING_FILE} lists {listed} episodes but the dataset holds "
                f"{dataset.meta.total_episodes}; the folder was modified outside lerobot_a0. Write to a "
                "new folder."
            )
        return dataset

    # ------------------------------------------------------------------ context manager
    def __enter__(self) -> WaypointDatasetWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Discard any unfinished episode and finalise, so the folder always holds a loadable
        dataset; merge the one-episode files (LeRobot's loader pays for every file it opens)."""
        from lerobot.datasets.utils import DEFAULT_DATA_FILE_SIZE_IN_MB, DEFAULT_VIDEO_FILE_SIZE_IN_MB

        if self._closed:
            return
        self._closed = True
        if self.dataset.has_pending_frames():
            self.dataset.clear_episode_buffer()
        self.dataset.finalize()
        info = self.dataset.meta.info
        consolidate_episode_files(self.root, info.data_path)
        # Back to LeRobot's file sizes, so that a later writer (lerobot-record --resume, the
        # dataset tools) groups episodes as usual.
        info.data_files_size_in_mb = DEFAULT_DATA_FILE_SIZE_IN_MB
        info.video_files_size_in_mb = DEFAULT_VIDEO_FILE_SIZE_IN_MB
        write_json_atomically(self.root / INFO_FILE, info.to_dict(), indent=4)

    # ------------------------------------------------------------------ writing
    def has_episode(self, source_id: str) -> bool:
        return source_id in self._done

    def pending(self, seeds: Iterable[int], source_id: str, progress=None) -> Iterator[tuple[int, str]]:
        """The ``seeds`` whose episode is not written yet, each with its id (``source_id``, a template
        with ``{seed}``: ``"push-v3-seed{seed:07d}"``); the others count as ``summary.skipped_existing``.
        ``progress`` (a tqdm bar) advances once per seed."""
        for seed in seeds:
            if progress is not None:
                progress.update(1)
            episode_id = source_id.format(seed=seed)
            if self.has_episode(episode_id):
                self.summary.skipped_existing += 1
                continue
            yield seed, episode_id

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
        self._close_episode_files()
        if episode.metadata is not None:  # before the episode is listed: a kill between leaves a spare line
            append_json_line(self.root / METADATA_FILE, {"source_id": episode.source_id, **episode.metadata})
        index = len(self.bookkeeping["source_ids"])
        self.bookkeeping["source_ids"].append(episode.source_id)
        self.bookkeeping["split"][split_of(episode.source_id, self._test_fraction, self._split_seed)].append(
            index
        )
        write_json_atomically(self.root / BOOKKEEPING_FILE, self.bookkeeping)
        self._back_up_info()
        self._done.add(episode.source_id)
        self.summary.written += 1
        self.summary.frames += num_frames
        return index

    def _close_episode_files(self) -> None:
        """Write the footers of the episode just saved: LeRobot closes its data and episodes
        parquet writers only when it rotates files or finalises. `close_writer` is the data
        writer's own method; the metadata's `_close_writer` flushes its buffer of up to 10
        episodes rows and closes (what its `finalize` runs, without the flag that makes
        `finalize` run once). The next episode starts new files (`_one_episode_per_file`)."""
        self.dataset.writer.close_writer()
        self.dataset.meta._close_writer()

    def _back_up_info(self) -> None:
        """Copy info.json, less what the repair recounts, when it changed (the first episode adds
        the videos' codec info): LeRobot rewrites info.json in place, which a kill can truncate."""
        info = self.dataset.meta.info.to_dict()
        backup = {k: v for k, v in info.items() if k not in INFO_FIELDS_NOT_BACKED_UP}
        if backup != self._info_backup:
            write_json_atomically(self.root / INFO_BACKUP_FILE, backup, indent=4)
            self._info_backup = backup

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


def _holds_dataset(root: Path) -> bool:
    """Whether ``root`` holds a dataset to resume: its info.json, or the writer's copy of it."""
    return (root / INFO_FILE).exists() or (root / INFO_BACKUP_FILE).exists()


def _one_episode_per_file(info) -> None:
    """Make LeRobot start new data, episodes and video files for every episode.

    LeRobot 0.6.1 moves to a new file when the current one would pass ``data_files_size_in_mb``
    (``video_files_size_in_mb`` for the mp4s); below any file's size, every episode gets files of
    its own. Nothing ever reopens a closed file then: LeRobot's ParquetWriter would overwrite it,
    and its video writer would rewrite the last mp4 to append to it. The limit is set in memory
    (it reaches info.json with the next episode) and reset to LeRobot's defaults on close.
    """
    info.data_files_size_in_mb = ONE_EPISODE_PER_FILE_MB
    info.video_files_size_in_mb = ONE_EPISODE_PER_FILE_MB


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
