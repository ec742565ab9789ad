"""Every writer survives a hard kill. SIGKILLed at a chosen point (inside a frame write, between
episodes, inside a parquet write, during finalization and the merge of the one-episode files that
closes a dataset, during the repair itself), the rerun with ``--resume`` repairs the folder and
finishes it, and the result equals an uninterrupted run: the same episodes, frames, labels, source
ids and split. The kills are injected from outside the product code by tests/kill_points.py."""

from __future__ import annotations

import json
import signal
from dataclasses import dataclass
from pathlib import Path

import kill_points
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import torch
from kill_points import KillPoint
from PIL import Image

from lerobot_a0.data.writer import load_bookkeeping

ADD_FRAME = "lerobot.datasets.lerobot_dataset:LeRobotDataset.add_frame"
SAVE_EPISODE = "lerobot.datasets.lerobot_dataset:LeRobotDataset.save_episode"
WRITE_TABLE = "pyarrow.parquet:ParquetWriter.write_table"
DATASET_FINALIZE = "lerobot.datasets.lerobot_dataset:LeRobotDataset.finalize"
METADATA_FINALIZE = "lerobot.datasets.dataset_metadata:LeRobotDatasetMetadata.finalize"
MERGE = "lerobot_a0.data.episode_files:replace_parquet"  # closing merges the one-episode files
# The repair's first removal of what a kill left: the rest not dropped yet, nothing rebuilt.
REPAIR_REMOVE = "lerobot_a0.data.repair:_remove"
COMPARED_INFO = ("total_episodes", "total_frames", "total_tasks", "fps", "robot_type", "features")


@dataclass(frozen=True)
class Writer:
    command: str  # a command of kill_points.COMMANDS
    repo_id: str
    arguments: tuple[str, ...]  # beside --output (and --resume); "{source}" is the converter's input


WRITERS = {
    # 3 one-frame episodes
    "pointing": Writer(
        "pointing",
        "lerobot_a0/a0_tabletop_pointing_contact",
        ("--tasks", "press_button", "--scenes", "3", "--image-size", "64", "64", "--frame-size", "32"),
    ),
    # 2 episodes of 42 frames
    "record": Writer(
        "record",
        "lerobot_a0/a0_tabletop_panda",
        ("--tasks", "press_button", "--episodes", "2", "--image-size", "64", "64", "--frame-size", "32"),
    ),
    # 3 episodes of 6 frames (`_write_tiny_droid_cotrack`)
    "convert": Writer(
        "convert",
        "lerobot_a0/a0-dataset",
        ("a0-dataset", "--root", "{source}", "--subset", "droid-cotrack"),
    ),
}

# Per writer, where each kill lands. Each saved episode writes tasks.parquet, its data file (kept
# open by LeRobot until the writer closes it) and its episodes file, in that order: write_table's
# 5th call leaves the 2nd episode's data file without a footer, its 6th the episodes file.
KILLS = {
    "pointing": {
        "frame": KillPoint(ADD_FRAME, call=2, after=True),
        "between_episodes": KillPoint(SAVE_EPISODE, call=2, after=True),
        "parquet_write": KillPoint(WRITE_TABLE, call=5, after=True),
        "finalize": KillPoint(DATASET_FINALIZE),
        "merge": KillPoint(MERGE, call=1, after=True),
    },
    "record": {
        "frame": KillPoint(ADD_FRAME, call=60),  # frame 18 of the 2nd episode
        "between_episodes": KillPoint(SAVE_EPISODE, call=1, after=True),
        "parquet_write": KillPoint(WRITE_TABLE, call=6, after=True),
        "finalize": KillPoint(METADATA_FINALIZE),
        "merge": KillPoint(MERGE, call=2, after=True),
    },
    "convert": {
        "frame": KillPoint(ADD_FRAME, call=9),  # frame 3 of the 2nd episode
        "between_episodes": KillPoint(SAVE_EPISODE, call=1, after=True),
        "parquet_write": KillPoint(WRITE_TABLE, call=6, after=True),
        "finalize": KillPoint(DATASET_FINALIZE),
        "merge": KillPoint(MERGE, call=1, after=True),
    },
}
# The recorder's runs are the longest (~8 s each here): beyond one kill point they run with the slow
# tests. "repair" is `test_a_repair_killed_midway_is_finished_by_the_next_rerun`.
SLOW = {("record", point) for point in ("between_episodes", "parquet_write", "finalize", "merge", "repair")}


def _write_tiny_droid_cotrack(folder: Path, episodes: int = 3, frames: int = 6) -> None:
    """A tiny A0-Dataset ``droid-cotrack`` subset: 16x16 PNG frames and a straight 2-D track."""
    for episode in range(episodes):
        paths = [f"frames/episode_{episode}/{i:03d}.png" for i in range(frames)]
        for i, path in enumerate(paths):
            (folder / path).parent.mkdir(parents=True, exist_ok=True)
            pixels = np.full((16, 16, 3), (40 * episode, 30 * i, 100), dtype=np.uint8)
            Image.fromarray(pixels).save(folder / path)
        label = {
            "metadata": {"validRange": {"start": 0, "end": frames - 1}, "instructions": [f"task {episode}"]},
            "waypoints2d": [[0.1 + 0.1 * i, 0.5 - 0.05 * i] for i in range(frames)],
            "cam_highs": paths,
        }
        (folder / f"episode_{episode}.json").write_text(json.dumps(label))


class Workspace:
    """Folders of one test module: the converter's input and one uninterrupted run per writer."""

    def __init__(self, root: Path):
        self.root = root
        self.source = root / "A0-Dataset"
        _write_tiny_droid_cotrack(self.source / "droid-cotrack")
        self._references: dict[str, Path] = {}

    def argv(self, writer: str, output: Path, *, resume: bool = False) -> list[str]:
        arguments = [a.format(source=self.source) for a in WRITERS[writer].arguments]
        return [*arguments, "--output", str(output), "--no-progress", *(["--resume"] if resume else [])]

    def run(self, writer: str, output: Path, *, resume: bool = False, kill: KillPoint | None = None) -> None:
        """Run ``writer`` into ``output``; it must die by SIGKILL where ``kill`` is given, else succeed."""
        log = output.with_suffix(".log")
        code = kill_points.run(WRITERS[writer].command, self.argv(writer, output, resume=resume), log, kill)
        expected = -signal.SIGKILL if kill is not None else 0
        assert code == expected, f"{writer} exited with {code}, expected {expected}:\n{_tail(log)}"

    def reference(self, writer: str) -> Path:
        if writer not in self._references:
            self._references[writer] = self.root / f"{writer}-uninterrupted"
            self.run(writer, self._references[writer])
        return self._references[writer]


def footerless_files(root: Path) -> list[str]:
    """The parquet files of ``root`` without a readable footer (a writer killed before closing)."""
    unreadable = []
    for path in sorted(root.rglob("*.parquet")):
        try:
            pq.read_schema(path)
        except (pa.ArrowException, OSError):
            unreadable.append(path.relative_to(root).as_posix())
    return unreadable


def _tail(log: Path, lines: int = 40) -> str:
    return "\n".join(log.read_text(errors="replace").splitlines()[-lines:]) if log.exists() else "(no log)"


@pytest.fixture(scope="module")
def workspace(tmp_path_factory) -> Workspace:
    return Workspace(tmp_path_factory.mktemp("hard_kill"))


def assert_same_dataset(root: Path, reference: Path, repo_id: str) -> None:
    """Both folders load with LeRobot and hold the same episodes, frames, labels, tasks, stats and
    bookkeeping (source ids and split)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ours, expected = LeRobotDataset(repo_id, root=root), LeRobotDataset(repo_id, root=reference)
    for key in COMPARED_INFO:
        assert getattr(ours.meta.info, key) == getattr(expected.meta.info, key), key
    assert list(ours.meta.tasks.index) == list(expected.meta.tasks.index)
    assert load_bookkeeping(root) == load_bookkeeping(reference)
    for episode in range(expected.meta.total_episodes):
        for key in ("length", "tasks", "dataset_from_index", "dataset_to_index"):
            assert ours.meta.episodes[episode][key] == expected.meta.episodes[episode][key], (episode, key)
    for index in range(len(expected)):
        frame, wanted = ours[index], expected[index]
        assert frame.keys() == wanted.keys()
        for key, value in wanted.items():
            same = torch.equal(frame[key], value) if isinstance(value, torch.Tensor) else frame[key] == value
            assert same, f"frame {index}: {key} differs"
    for feature, stats in expected.meta.stats.items():
        for name, value in stats.items():
            np.testing.assert_allclose(
                ours.meta.stats[feature][name], value, rtol=1e-6, atol=1e-8, err_msg=f"{feature} {name}"
            )


def _kill_cases():
    for writer, kills in KILLS.items():
        for point in kills:
            marks = (pytest.mark.slow,) if (writer, point) in SLOW else ()
            yield pytest.param(writer, point, id=f"{writer}-{point}", marks=marks)


@pytest.mark.parametrize("writer, point", _kill_cases())
def test_resume_after_a_hard_kill_equals_an_uninterrupted_run(workspace, writer, point):
    output = workspace.root / f"{writer}-{point}"
    workspace.run(writer, output, kill=KILLS[writer][point])
    if point == "parquet_write":
        assert footerless_files(output), "the kill left no parquet file without a footer"
    workspace.run(writer, output, resume=True)
    assert_same_dataset(output, workspace.reference(writer), WRITERS[writer].repo_id)


@pytest.mark.parametrize(
    "writer", [pytest.param(w, marks=(pytest.mark.slow,) if (w, "repair") in SLOW else ()) for w in WRITERS]
)
def test_a_repair_killed_midway_is_finished_by_the_next_rerun(workspace, writer):
    output = workspace.root / f"{writer}-repair"
    workspace.run(writer, output, kill=KILLS[writer]["parquet_write"])
    workspace.run(writer, output, resume=True, kill=KillPoint(REPAIR_REMOVE, after=True))
    workspace.run(writer, output, resume=True)
    assert_same_dataset(output, workspace.reference(writer), WRITERS[writer].repo_id)
