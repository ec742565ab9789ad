"""The episode files of a LeRobot v3 dataset: found, read without trusting them, replaced whole.

A dataset keeps its frames in ``data/chunk-XXX/file-YYY.parquet`` and one row per episode (where
its frames and videos are, its tasks and its stats) in ``meta/episodes/chunk-XXX/file-YYY.parquet``.
`WaypointDatasetWriter` gives every episode files of its own, closed as soon as it is saved, so a
hard kill cannot reach a finished episode. LeRobot's loader pays tens of milliseconds per file
(`datasets.Dataset.from_parquet` casts each file's schema), so `consolidate_episode_files` merges
those one-episode files into LeRobot-sized ones when the writer closes and after a repair.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from ..files import write_atomically

INFO_FILE = "meta/info.json"
# A copy of info.json written atomically: LeRobot rewrites info.json in place after every episode,
# so a kill at that moment truncates it; the repair rebuilds it from this copy.
INFO_BACKUP_FILE = "meta/a0_info.json"
# What the backup leaves out: the counters the repair recounts, and the file sizes the writer sets
# while it writes (see `WaypointDatasetWriter`).
INFO_FIELDS_NOT_BACKED_UP = (
    "total_episodes",
    "total_frames",
    "total_tasks",
    "splits",
    "data_files_size_in_mb",
    "video_files_size_in_mb",
)
DATA_DIR = "data"
EPISODES_DIR = "meta/episodes"
VIDEOS_DIR = "videos"
DATA_LOCATION = ("data/chunk_index", "data/file_index")
EPISODES_LOCATION = ("meta/episodes/chunk_index", "meta/episodes/file_index")


def parquet_files(root: Path, folder: str) -> list[Path]:
    """The parquet files of ``folder`` (``data`` or ``meta/episodes``) in LeRobot's reading order."""
    return sorted((root / folder).glob("*/*.parquet"))


def read_parquet(path: Path, columns: list[str] | None = None) -> pa.Table | None:
    """A parquet file as a table, or None when it has no footer (its writer was killed before
    closing it) or cannot be opened. One file, no dataset discovery: half the time of
    ``pq.read_table`` on episodes files."""
    try:
        with pq.ParquetFile(path) as parquet:
            return parquet.read(columns=columns)
    except (pa.ArrowException, OSError):
        return None


def replace_parquet(path: Path, table: pa.Table, *, row_group_per_episode: bool = False) -> None:
    """Write ``table`` to ``path`` whole or not at all. Data files get one row group per episode,
    as LeRobot's recorder writes them (``read_row_group(i)`` reads one episode)."""
    sink = pa.BufferOutputStream()
    with pq.ParquetWriter(sink, table.schema, compression="snappy", use_dictionary=True) as writer:
        if row_group_per_episode:
            episode_index = table.column("episode_index").to_pylist()
            starts = [
                i for i in range(len(episode_index)) if i == 0 or episode_index[i] != episode_index[i - 1]
            ]
            for start, stop in zip(starts, [*starts[1:], len(episode_index)], strict=True):
                writer.write_table(table.slice(start, stop - start))
        else:
            writer.write_table(table)
    write_atomically(path, sink.getvalue().to_pybytes())


def consolidate_episode_files(
    root: str | Path,
    data_path: str,
    *,
    episodes_tables: dict[Path, pa.Table] | None = None,
    max_file_size_in_mb: float | None = None,
) -> int:
    """Merge the trailing run of one-episode files (data and meta/episodes) into files of up to
    ``max_file_size_in_mb`` (LeRobot's default); return how many files were merged away.
    ``episodes_tables`` holds meta/episodes files already read (the repair's), by path.

    The folder must be consistent (closed by its writer, or repaired). Every step leaves a folder
    that `repair_dataset` brings back: each merged file replaces the first of its group
    atomically, the data files before the episodes rows that point to them, and the merged-away
    files are deleted last (a leftover is a duplicate row or an unreferenced file).
    """
    from lerobot.datasets.utils import DEFAULT_DATA_FILE_SIZE_IN_MB

    root = Path(root)
    run = _trailing_one_episode_files(root, data_path, episodes_tables or {})
    max_size = max_file_size_in_mb or DEFAULT_DATA_FILE_SIZE_IN_MB
    data_groups, meta_groups = _groups_by_size(run, "data", max_size), _groups_by_size(run, "meta", max_size)
    if all(len(group) == 1 for group in data_groups + meta_groups):
        return 0
    data_location = {}
    for group in data_groups:
        if len(group) > 1:
            table = pa.concat_tables(
                [read_parquet(episode.data) for episode in group], promote_options="default"
            )
            replace_parquet(group[0].data, table, row_group_per_episode=True)
        data_location.update({episode.data: group[0].data_location for episode in group})
    for group in meta_groups:
        tables = [episode.table for episode in group]
        # promote: a value missing (None) in one row types its column null in that file
        table = pa.concat_tables(
            [t.select(tables[0].schema.names) for t in tables], promote_options="default"
        )
        table = _with_location(table, DATA_LOCATION, [data_location[episode.data] for episode in group])
        table = _with_location(table, EPISODES_LOCATION, [group[0].meta_location] * len(group))
        replace_parquet(group[0].meta, table)
    merged_away = [episode.meta for group in meta_groups for episode in group[1:]]
    merged_away += [episode.data for group in data_groups for episode in group[1:]]
    for path in merged_away:
        path.unlink()
    return len(merged_away)


@dataclass(frozen=True)
class _EpisodeFiles:
    meta: Path
    data: Path
    table: pa.Table  # its meta/episodes row
    meta_location: tuple[int, int]
    data_location: tuple[int, int]


def _trailing_one_episode_files(
    root: Path, data_path: str, known: dict[Path, pa.Table]
) -> list[_EpisodeFiles]:
    """The files of the dataset's last episodes, in order, back to the first episode that shares
    a file with another. Each episodes file is read once, from the last one back."""
    run = []
    for path in reversed(parquet_files(root, EPISODES_DIR)):
        table = known[path] if path in known else read_parquet(path)
        row = table.select([*DATA_LOCATION, *EPISODES_LOCATION]).to_pylist()[-1]
        data_location = tuple(row[name] for name in DATA_LOCATION)
        if run and run[-1].data_location == data_location:
            run.pop()  # its data file also holds this earlier episode
            break
        if table.num_rows != 1:
            break
        data = root / data_path.format(chunk_index=data_location[0], file_index=data_location[1])
        meta_location = tuple(row[name] for name in EPISODES_LOCATION)
        run.append(_EpisodeFiles(path, data, table, meta_location, data_location))
    return run[::-1]


def _groups_by_size(run: list[_EpisodeFiles], kind: str, max_size_in_mb: float) -> list[list[_EpisodeFiles]]:
    """Consecutive episodes of ``run`` packed into groups whose ``kind`` files ("data" or "meta")
    add up to at most ``max_size_in_mb``."""
    groups, size = [], 0.0
    for episode in run:
        file_size = getattr(episode, kind).stat().st_size / 1024**2
        if not groups or size + file_size > max_size_in_mb:
            groups.append([])
            size = 0.0
        groups[-1].append(episode)
        size += file_size
    return groups


def _with_location(table: pa.Table, names: tuple[str, str], locations: list[tuple[int, int]]) -> pa.Table:
    """``table`` with its (chunk, file) columns ``names`` set row by row from ``locations``."""
    for position, name in enumerate(names):
        column = pa.array([location[position] for location in locations], type=table.schema.field(name).type)
        table = table.set_column(table.schema.get_field_index(name), name, column)
    return table
