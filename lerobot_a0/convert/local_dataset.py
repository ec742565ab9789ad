"""A local LeRobot v3 dataset read the way converters need it: one episode's columns at a time from
its data file, and frames decoded lazily (PNG cells or the episode's stretch of its video file)."""

from __future__ import annotations

import io
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

from ..data.contract import image_key
from ..data.writer import EpisodeError

BOOKKEEPING = ("timestamp", "frame_index", "episode_index", "index", "task_index")  # LeRobot writes these


def column_array(table, name: str) -> np.ndarray:
    """A parquet column as numpy: (N,) for scalars and strings, (N, D) for fixed-size vectors."""
    import pyarrow as pa

    column = table.column(name).combine_chunks()
    if pa.types.is_fixed_size_list(column.type):
        return column.flatten().to_numpy(zero_copy_only=False).reshape(len(column), column.type.list_size)
    return column.to_numpy(zero_copy_only=False)


class LocalDataset:
    """A LeRobot v3 dataset in a local folder; nothing is loaded before an episode is asked for."""

    def __init__(self, root: Path, repo_id: str, *, download_hint: str = ""):
        from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

        root = Path(root)
        if not (root / "meta" / "info.json").is_file():
            hint = f" {download_hint}" if download_hint else ""
            raise FileNotFoundError(f"{root} is not a local LeRobot dataset (no meta/info.json).{hint}")
        self.root = root
        self.meta = LeRobotDatasetMetadata(repo_id, root=root)
        self.features = self.meta.features
        self._table_key: tuple | None = None
        self._table = None

    def frame_size(self, camera: str) -> tuple[int, int]:
        height, width = self.features[image_key(camera)]["shape"][:2]
        return int(height), int(width)

    @property
    def num_episodes(self) -> int:
        return self.meta.total_episodes

    def episode(self, index: int) -> dict:
        return self.meta.episodes[index]

    def rows(self, index: int, columns: Sequence[str]) -> dict[str, np.ndarray]:
        """The columns of one episode's frames, from its data file (cached while episodes share it)."""
        import pyarrow.parquet as pq

        path = self.root / self.meta.get_data_file_path(index)
        if (path, tuple(columns)) != self._table_key:
            if not path.is_file():
                raise EpisodeError(f"missing data file {path}")
            wanted = [
                c
                for c in dict.fromkeys([*columns, "index", "frame_index"])
                if c in self.features or c in ("index", "frame_index")
            ]
            try:
                self._table = pq.read_table(path, columns=wanted)
            except Exception as err:  # noqa: BLE001 - pyarrow raises several types for a damaged file
                raise EpisodeError(f"cannot read {path} ({err}); the file is corrupt or truncated") from err
            self._table_key = (path, tuple(columns))
        episode = self.episode(index)
        start, stop = int(episode["dataset_from_index"]), int(episode["dataset_to_index"])
        rows = column_array(self._table, "index")
        selected = np.flatnonzero((rows >= start) & (rows < stop))
        if len(selected) != stop - start:
            raise EpisodeError(
                f"{path} holds {len(selected)} of the episode's {stop - start} frames: truncated"
            )
        part = self._table.take(selected)
        return {c: column_array(part, c) for c in part.column_names}

    def frames(
        self, index: int, camera: str, frame_indices: Sequence[int], chunk: int = 32
    ) -> Iterator[np.ndarray]:
        """uint8 (H, W, 3) frames of one camera at the given frame indices of an episode, decoded lazily."""
        return self.key_frames(index, image_key(camera), frame_indices, chunk)

    def key_frames(
        self, index: int, key: str, frame_indices: Sequence[int], chunk: int = 32
    ) -> Iterator[np.ndarray]:
        """`frames` of any image or video feature (``observation.previous_images.<camera>`` too)."""
        if self.features[key]["dtype"] != "video":
            yield from self._image_frames(index, key, frame_indices)
            return
        from lerobot.datasets.video_utils import decode_video_frames

        episode = self.episode(index)
        path = self.root / self.meta.get_video_file_path(index, key)
        if not path.is_file():
            raise EpisodeError(f"missing video {path}")
        offset = float(episode[f"videos/{key}/from_timestamp"])
        frame_indices = list(frame_indices)
        for at in range(0, len(frame_indices), chunk):
            timestamps = [offset + i / self.meta.fps for i in frame_indices[at : at + chunk]]
            try:
                decoded = decode_video_frames(
                    path, timestamps, tolerance_s=1e-4, backend="pyav", return_uint8=True
                )
            except Exception as err:  # noqa: BLE001 - PyAV / LeRobot raise several types for a damaged video
                raise EpisodeError(f"cannot decode frames of {path} ({type(err).__name__}: {err})") from err
            yield from decoded.permute(0, 2, 3, 1).numpy()

    def _image_frames(self, index: int, key: str, frame_indices: Sequence[int]) -> Iterator[np.ndarray]:
        import pyarrow.parquet as pq
        from PIL import Image

        episode = self.episode(index)
        path = self.root / self.meta.get_data_file_path(index)
        table = pq.read_table(path, columns=[key, "index"])
        rows = column_array(table, "index")
        first = np.flatnonzero(rows == int(episode["dataset_from_index"]))[0]
        for i in frame_indices:
            cell = table.column(key)[int(first + i)].as_py()
            with Image.open(
                io.BytesIO(cell["bytes"]) if cell.get("bytes") else self.root / cell["path"]
            ) as image:
                yield np.asarray(image.convert("RGB"))
