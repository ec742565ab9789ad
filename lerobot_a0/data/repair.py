"""Bring a dataset folder that a hard kill left back to its complete episodes.

LeRobot 0.6.1 writes a parquet file's footer only when its writer closes, and rewrites info.json,
stats.json and tasks.parquet in place. `WaypointDatasetWriter` closes every episode's files as
soon as the episode is saved, so a kill can only leave the episode in flight incomplete and one
of those small files truncated. `repair_dataset` keeps the longest run of verified episodes from
episode 0, deletes everything after it and rebuilds the metadata from what it kept. Every file
is replaced atomically and info.json is written last, so a repair that is itself killed can be
run again; on a complete dataset it changes nothing.
"""

from __future__ import annotations

import copy
import io
import json
import logging
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ..files import write_atomically, write_json_atomically
from .episode_files import (
    DATA_DIR,
    DATA_LOCATION,
    EPISODES_DIR,
    INFO_BACKUP_FILE,
    INFO_FILE,
    VIDEOS_DIR,
    consolidate_episode_files,
    parquet_files,
    read_parquet,
    replace_parquet,
)
from .writer import BOOKKEEPING_FILE

if TYPE_CHECKING:
    from lerobot.datasets.utils import DatasetInfo

logger = logging.getLogger(__name__)

STATS_FILE = "meta/stats.json"
TASKS_FILE = "meta/tasks.parquet"
IMAGES_DIR = "images"  # LeRobot's staging frames of the episode being recorded


class DatasetRepairError(ValueError):
    """A dataset folder that cannot be brought back to a run of complete episodes."""


@dataclass
class RepairReport:
    """What `repair_dataset` kept, dropped and wrote (paths relative to ``root``)."""

    root: Path
    kept_episodes: int = 0
    kept_frames: int = 0
    dropped_episodes: list[int] = field(default_factory=list)
    unreadable: list[str] = field(default_factory=list)
    removed: list[str] = field(default_factory=list)
    rewritten: list[str] = field(default_factory=list)
    merged_files: int = 0

    @property
    def changed(self) -> bool:
        return bool(self.removed or self.rewritten or self.merged_files)

    def __str__(self) -> str:
        kept = (
            f"{self.root}: kept {_count(self.kept_episodes, 'complete episode')} ({self.kept_frames} frames)"
        )
        if not self.changed:
            return f"{kept}, nothing to repair"
        parts = [
            f"{kept}, dropped {_count(len(self.dropped_episodes), 'partial episode')} and "
            f"{_count(len(self.unreadable), 'unreadable file')}"
        ]
        if self.removed:
            parts.append(f"removed {', '.join(self.removed[:8])}" + (" ..." if len(self.removed) > 8 else ""))
        if self.rewritten:
            parts.append(f"rebuilt {', '.join(self.rewritten)}")
        if self.merged_files:
            parts.append(f"merged {_count(self.merged_files, 'one-episode file')} into their neighbours")
        return "; ".join(parts)


def _count(number: int, noun: str) -> str:
    return f"{number} {noun}{'' if number == 1 else 's'}"


def load_dataset_info(root: str | Path) -> DatasetInfo:
    """The dataset's ``DatasetInfo``: from info.json, or from the writer's copy when a kill left
    info.json truncated. Raises `DatasetRepairError` when neither can be read."""
    info, _ = _load_info(Path(root))
    return info


def repair_dataset(root: str | Path) -> RepairReport:
    """Keep the longest run of complete episodes of ``root`` from episode 0 and drop the rest.

    An episode is complete when its meta/episodes row is readable, its data file is readable and
    holds its rows ``[dataset_from_index, dataset_to_index)``, its videos exist, and (for
    datasets of this package) meta/a0_episodes.json lists it. Everything after the run goes:
    unreadable or partial files, staging frames, bookkeeping entries. tasks.parquet, stats.json
    (the kept episodes' own stats aggregated), the bookkeeping and info.json, last, are rebuilt
    from the kept episodes; one-episode files are then merged (`consolidate_episode_files`).
    Raises `DatasetRepairError` for what a kill cannot leave (incomplete episodes before
    complete ones, saved episodes without any readable index), changing nothing.
    """
    scan = _Scan.of(Path(root))
    root, report = scan.root, RepairReport(scan.root, unreadable=list(scan.unreadable))
    kept, reason = scan.complete_run()
    scan.refuse_what_a_kill_cannot_leave(kept, reason)
    rows = [scan.episodes[i].row for i in range(kept)]
    report.kept_episodes, report.kept_frames = kept, sum(row["length"] for row in rows)
    _drop_after(scan, kept, report)
    num_tasks = _rebuild_tasks(root, rows, report)
    if not _stats_describe(scan, report):
        _rebuild_stats(root, rows, report)
    if scan.bookkeeping is not None:
        _truncate_bookkeeping(root, scan.bookkeeping, kept, report)
    _rebuild_info(scan, kept, report.kept_frames, num_tasks, report)
    report.merged_files = consolidate_episode_files(root, scan.info.data_path, episodes_tables=scan.tables)
    if report.dropped_episodes or report.unreadable or (scan.listed or 0) > kept:
        logger.warning("%s", report)
    else:
        logger.info("%s", report)
    return report


# ---------------------------------------------------------------------------------- reading
@dataclass
class _EpisodeRow:
    row: dict
    path: Path  # its meta/episodes file


@dataclass
class _Scan:
    """What a dataset folder holds, read without changing anything."""

    root: Path
    info: DatasetInfo
    info_on_disk: dict | None  # info.json as stored, None when unreadable
    bookkeeping: dict | None
    episodes: dict[int, _EpisodeRow]  # each episode's first readable row
    tables: dict[Path, pa.Table]  # the readable meta/episodes files
    unreadable: list[str]  # meta files and info.json that could not be read
    data: _DataFiles

    @classmethod
    def of(cls, root: Path) -> _Scan:
        info, info_on_disk = _load_info(root)
        unreadable = [INFO_FILE] if info_on_disk is None and (root / INFO_FILE).exists() else []
        episodes, tables = {}, {}
        for path in parquet_files(root, EPISODES_DIR):
            table = read_parquet(path)
            if table is None:
                unreadable.append(path.relative_to(root).as_posix())
                continue
            tables[path] = table
            # A second row of an episode is what an interrupted merge left (see
            # `consolidate_episode_files`): the merged file sorts first and wins.
            for row in table.to_pylist():
                episodes.setdefault(row["episode_index"], _EpisodeRow(row, path))
        bookkeeping = _load_bookkeeping(root)
        return cls(
            root, info, info_on_disk, bookkeeping, episodes, tables, unreadable, _DataFiles(root, info)
        )

    @property
    def listed(self) -> int | None:
        return None if self.bookkeeping is None else len(self.bookkeeping["source_ids"])

    def complete_run(self) -> tuple[int, str | None]:
        """How many episodes from 0 are complete, and why the next one is not."""
        kept, frames = 0, 0
        while True:
            if self.listed is not None and kept >= self.listed:
                return kept, f"is not listed in {BOOKKEEPING_FILE} (the run stopped before recording it)"
            if kept not in self.episodes:
                return kept, "has no readable meta/episodes row"
            row = self.episodes[kept].row
            if row["dataset_from_index"] != frames:
                return kept, f"starts at frame {row['dataset_from_index']}, not {frames}"
            reason = self.missing_part(kept)
            if reason is not None:
                return kept, reason
            kept, frames = kept + 1, row["dataset_to_index"]

    def missing_part(self, episode: int) -> str | None:
        """Why ``episode`` is incomplete on disk, or None when its frames and videos are all there."""
        row = self.episodes[episode].row
        path = self.data.path_of(row)
        where = path.relative_to(self.root).as_posix()
        rows = self.data.rows(path)
        if rows is None:
            return f"has no readable data file ({where})"
        index, episode_index = rows
        found = np.sort(index[episode_index == episode])
        expected = np.arange(row["dataset_from_index"], row["dataset_to_index"])
        if len(expected) != row["length"] or not np.array_equal(found, expected):
            return f"has {len(found)} of its {row['length']} frames in {where}"
        for video in self.videos_of(episode):
            if not video.is_file() or video.stat().st_size == 0:
                return f"has no video {video.relative_to(self.root).as_posix()}"
        return None

    def videos_of(self, episode: int) -> list[Path]:
        row = self.episodes[episode].row
        keys = [name for name, feature in self.info.features.items() if feature["dtype"] == "video"]
        return [
            self.root
            / self.info.video_path.format(
                video_key=key,
                chunk_index=row.get(f"videos/{key}/chunk_index"),
                file_index=row.get(f"videos/{key}/file_index"),
            )
            for key in keys
        ]

    def refuse_what_a_kill_cannot_leave(self, kept: int, reason: str | None) -> None:
        """A kill leaves at most the episode in flight incomplete. Complete episodes after an
        incomplete one, or saved episodes without any readable index, mean something else
        happened: the folder is left as it is."""
        listed = self.listed
        later = [
            i
            for i in sorted(self.episodes)
            if i > kept and (listed is None or i < listed) and self.missing_part(i) is None
        ]
        if later:
            raise DatasetRepairError(
                f"Cannot repair {self.root}: episode {kept} {reason}, yet episodes {later[0]} to "
                f"{later[-1]} after it are complete. A killed run leaves only its last episode incomplete, "
                "so files were removed or edited by hand; nothing was changed. Restore the missing files, "
                "or write the dataset to a new folder."
            )
        saved = listed if listed is not None else self.info.total_episodes - 1  # less the one in flight
        if not self.episodes and saved > 0 and parquet_files(self.root, DATA_DIR):
            unreadable = [u for u in self.unreadable if u.startswith(EPISODES_DIR)]
            detail = f"{', '.join(unreadable)} without a parquet footer" if unreadable else "none was written"
            raise DatasetRepairError(
                f"Cannot repair {self.root}: it holds the frames of {_count(saved, 'saved episode')} but no "
                f"readable meta/episodes file ({detail}), so the frames cannot be told apart into episodes. "
                "A writer that closes its files only when it finishes (LeRobot's own) was killed. Delete "
                "the folder and write the dataset again, without --resume."
            )


def _load_info(root: Path) -> tuple[DatasetInfo, dict | None]:
    """(info, the info.json dict as stored or None when unreadable)."""
    from lerobot.datasets.utils import DatasetInfo

    for path in (root / INFO_FILE, root / INFO_BACKUP_FILE):
        stored = _read_json(path)
        try:  # DatasetInfo.from_dict keeps (and edits) the dict's features: give it a copy
            info = None if stored is None else DatasetInfo.from_dict(copy.deepcopy(stored))
        except (TypeError, ValueError):
            info = None
        if info is not None:
            return info, stored if path.name == Path(INFO_FILE).name else None
    state = "missing" if not (root / INFO_FILE).exists() else "unreadable (cut short while being written)"
    found = [p.relative_to(root).as_posix() for p in sorted(root.rglob("*")) if p.is_file()]
    raise DatasetRepairError(
        f"Cannot repair {root}: its meta/info.json is {state} and there is no copy of it "
        f"({INFO_BACKUP_FILE}), so the dataset's features are unknown (it holds "
        f"{_count(len(found), 'file')}: {', '.join(found[:4])}). Delete the folder and write the dataset "
        "again, without --resume."
    )


def _read_json(path: Path) -> dict | None:
    try:
        payload = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return payload if isinstance(payload, dict) else None


def _load_bookkeeping(root: Path) -> dict | None:
    path = root / BOOKKEEPING_FILE
    if not path.exists():
        return None
    bookkeeping = _read_json(path)
    if bookkeeping is None or not isinstance(bookkeeping.get("source_ids"), list):
        raise DatasetRepairError(
            f"Cannot repair {root}: {BOOKKEEPING_FILE} is not readable (the writer replaces it whole, so "
            "it was changed by hand). Restore it, or delete the folder and write the dataset again."
        )
    return bookkeeping


class _DataFiles:
    """The (index, episode_index) columns of the data files, read once each."""

    def __init__(self, root: Path, info):
        self.root = root
        self.info = info
        self.columns = {name for name, feature in info.features.items() if feature["dtype"] != "video"}
        self._read: dict[Path, tuple[np.ndarray, np.ndarray] | None] = {}

    def path_of(self, row: dict) -> Path:
        chunk, file = (row[name] for name in DATA_LOCATION)
        return self.root / self.info.data_path.format(chunk_index=chunk, file_index=file)

    def rows(self, path: Path) -> tuple[np.ndarray, np.ndarray] | None:
        """(index, episode_index) of every row of ``path``; None when it cannot be read."""
        if path not in self._read:
            self._read[path] = self._index_columns(path) if path.exists() else None
        return self._read[path]

    def _index_columns(self, path: Path) -> tuple[np.ndarray, np.ndarray] | None:
        try:
            with pq.ParquetFile(path) as parquet:
                columns = set(parquet.schema_arrow.names)
                if columns != self.columns:
                    raise DatasetRepairError(
                        f"Cannot repair {self.root}: {path.relative_to(self.root)} has the columns "
                        f"{sorted(columns)} but meta/info.json describes {sorted(self.columns)}: the folder "
                        "mixes files of different datasets. Write the dataset to a new folder."
                    )
                table = parquet.read(columns=["index", "episode_index"])
        except (pa.ArrowException, OSError):  # no footer: its writer was killed
            return None
        return table.column("index").to_numpy(), table.column("episode_index").to_numpy()


# ---------------------------------------------------------------------------------- dropping
def _drop_after(scan: _Scan, kept: int, report: RepairReport) -> None:
    """Delete or trim every file that holds anything but the first ``kept`` episodes."""
    root = scan.root
    dropped = {i for i in scan.episodes if i >= kept}
    report.removed += [
        _remove(root, root / path) for path in scan.unreadable if path.startswith(EPISODES_DIR)
    ]
    for path, table in list(scan.tables.items()):
        keep = [i < kept and scan.episodes[i].path == path for i in table.column("episode_index").to_pylist()]
        if not all(keep):
            _keep_rows(root, path, keep, report, row_group_per_episode=False)
            del scan.tables[path]  # changed on disk
    owners: dict[Path, list[int]] = {}
    for i in range(kept):
        owners.setdefault(scan.data.path_of(scan.episodes[i].row), []).append(i)
    for path in parquet_files(root, DATA_DIR):
        rows = scan.data.rows(path)
        if rows is None:
            report.unreadable.append(path.relative_to(root).as_posix())
            report.removed.append(_remove(root, path))
            continue
        keep = np.isin(rows[1], owners.get(path, []))
        dropped.update(int(i) for i in np.unique(rows[1][~keep]) if i >= kept)
        _keep_rows(root, path, keep.tolist(), report, row_group_per_episode=True)
    videos = {video for i in range(kept) for video in scan.videos_of(i)}
    report.removed += [
        _remove(root, p) for p in sorted((root / VIDEOS_DIR).glob("*/*/*.mp4")) if p not in videos
    ]
    images = root / IMAGES_DIR
    if images.is_dir() and any(p.is_file() for p in images.rglob("*")):
        dropped.update(int(p.name.split("-")[-1]) for p in images.glob("*/episode-*"))
        report.removed.append(_remove(root, images))
    # LeRobot's video encoder works in tmp* folders of the root; atomic writes in .*.tmp files.
    leftovers = [p for p in root.glob("tmp*") if p.is_dir()] + list(root.glob("**/.*.tmp"))
    report.removed += [_remove(root, path) for path in leftovers]
    # Unreadable files and a count beyond the kept episodes are all a kill leaves of the episode in flight.
    claimed = (scan.info_on_disk or {}).get("total_episodes", 0)
    if claimed > kept or any(path.startswith((DATA_DIR, EPISODES_DIR)) for path in report.unreadable):
        dropped.add(kept)
    report.dropped_episodes = sorted(dropped)


def _keep_rows(
    root: Path, path: Path, keep: list[bool], report: RepairReport, *, row_group_per_episode: bool
):
    if all(keep):
        return
    if not any(keep):
        report.removed.append(_remove(root, path))
        return
    table = read_parquet(path).filter(pa.array(keep))
    replace_parquet(path, table, row_group_per_episode=row_group_per_episode)
    report.rewritten.append(path.relative_to(root).as_posix())


def _remove(root: Path, path: Path) -> str:
    if path.is_dir():
        shutil.rmtree(path)
    else:
        path.unlink(missing_ok=True)
    return path.relative_to(root).as_posix()


# ---------------------------------------------------------------------------------- rebuilding
def _rebuild_tasks(root: Path, rows: list[dict], report: RepairReport) -> int:
    """tasks.parquet for the kept episodes, and how many tasks it lists: the stored table if it
    covers their tasks (cut to those when they come first), else rebuilt in LeRobot's order of
    first appearance."""
    import pandas as pd

    used = list(dict.fromkeys(task for row in rows for task in row["tasks"]))
    path = root / TASKS_FILE
    stored = _read_tasks(path)
    if stored is None and path.exists():
        report.unreadable.append(TASKS_FILE)
    if stored is not None and set(used) <= set(stored.index):
        first = stored[stored["task_index"] < len(used)]
        tasks = first if set(first.index) == set(used) else stored
    else:
        tasks = pd.DataFrame({"task_index": range(len(used))}, index=pd.Index(used, name="task"))
    if not used:
        if path.exists():
            report.removed.append(_remove(root, path))
    elif stored is None or not tasks.equals(stored):
        buffer = io.BytesIO()
        tasks.to_parquet(buffer)
        write_atomically(path, buffer.getvalue())
        report.rewritten.append(TASKS_FILE)
    return len(tasks) if used else 0


def _read_tasks(path: Path):
    import pandas as pd

    try:
        return pd.read_parquet(path)
    except (pa.ArrowException, OSError, ValueError):
        return None


def _stats_describe(scan: _Scan, report: RepairReport) -> bool:
    """Whether stats.json describes the kept episodes. LeRobot writes info.json, then stats.json,
    then this package's writer closes the episode's files: when info.json counts the kept
    episodes and stats.json their frames, both were written for the last kept episode."""
    stats = _read_json(scan.root / STATS_FILE)
    if stats is None and (scan.root / STATS_FILE).exists():
        report.unreadable.append(STATS_FILE)
    counted = (scan.info_on_disk or {}).get("total_episodes"), (scan.info_on_disk or {}).get("total_frames")
    frames = (stats or {}).get("index", {}).get("count")
    frames = 0 if frames is None else int(np.ravel(frames)[0])
    return counted == (report.kept_episodes, report.kept_frames) and frames == report.kept_frames


def _rebuild_stats(root: Path, rows: list[dict], report: RepairReport) -> None:
    """stats.json as LeRobot builds it while recording: the episodes' stats folded in one by one."""
    from lerobot.datasets.compute_stats import aggregate_stats
    from lerobot.datasets.utils import serialize_dict

    path = root / STATS_FILE
    if not rows:
        if path.exists():
            report.removed.append(_remove(root, path))
        return
    stats = None
    for row in rows:
        episode = _episode_stats(row)
        stats = episode if stats is None else aggregate_stats([stats, episode])
    write_json_atomically(path, serialize_dict(stats), indent=4)
    report.rewritten.append(STATS_FILE)


def _episode_stats(row: dict) -> dict[str, dict[str, np.ndarray]]:
    """An episodes row's ``stats/<feature>/<stat>`` columns as LeRobot's nested stats."""
    stats: dict[str, dict[str, np.ndarray]] = {}
    for key, value in row.items():
        if key.startswith("stats/"):
            feature, stat = key[len("stats/") :].rsplit("/", 1)
            stats.setdefault(feature, {})[stat] = np.atleast_1d(np.asarray(value, dtype=np.float64))
    return stats


def _truncate_bookkeeping(root: Path, bookkeeping: dict, kept: int, report: RepairReport) -> None:
    truncated = dict(
        bookkeeping,
        source_ids=bookkeeping["source_ids"][:kept],
        split={
            name: [i for i in indices if i < kept] for name, indices in bookkeeping.get("split", {}).items()
        },
    )
    if truncated != bookkeeping:
        write_json_atomically(root / BOOKKEEPING_FILE, truncated)
        report.rewritten.append(BOOKKEEPING_FILE)


def _rebuild_info(scan: _Scan, kept: int, frames: int, tasks: int, report: RepairReport) -> None:
    info = scan.info
    info.total_episodes, info.total_frames, info.total_tasks = kept, frames, tasks
    info.splits = {"train": f"0:{kept}"} if kept else {}
    if info.to_dict() != scan.info_on_disk:
        write_json_atomically(scan.root / INFO_FILE, info.to_dict(), indent=4)
        report.rewritten.append(INFO_FILE)
