"""Durable episodes and the repair of a folder a hard kill left (in-process; the real SIGKILLs of
the command-line writers are in tests/test_hard_kill.py).

A kill is simulated by copying the dataset folder while the writer is in the middle of its work:
the copy holds exactly the bytes a SIGKILL at that moment would leave, footerless parquet files
of LeRobot's own writer included.
"""

import json
import logging
import shutil

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.datasets.utils import DEFAULT_DATA_FILE_SIZE_IN_MB

from lerobot_a0.data import (
    DatasetRepairError,
    Episode,
    WaypointDatasetWriter,
    episode_files as episode_files_module,
    repair_dataset,
    waypoint_features,
)
from lerobot_a0.data.episode_files import consolidate_episode_files
from lerobot_a0.fixtures.synthetic_dataset import CAMERA, synthetic_episodes

REPO_ID = "test/repair"
FEATURES = waypoint_features({CAMERA: (16, 16)})
EPISODES = 5


def _episodes(count: int = EPISODES):
    return synthetic_episodes(count, image_size=16, num_frames=2, stride=1)


def _write(root, count: int = EPISODES) -> None:
    with WaypointDatasetWriter(root, REPO_ID, 10, FEATURES) as writer:
        for episode in _episodes(count):
            writer.add_episode(episode)


def _resume(root) -> WaypointDatasetWriter:
    with WaypointDatasetWriter(root, REPO_ID, 10, FEATURES, resume=True) as writer:
        for episode in _episodes():
            writer.add_episode(episode)
    return writer


def _killed_in_frames(tmp_path, complete: int = 3, frames: int = 1):
    """The folder a kill leaves after ``complete`` episodes and ``frames`` frames of the next."""
    live, killed = tmp_path / "live", tmp_path / "killed"

    def stopping(episode: Episode) -> Episode:
        def frames_then_copy():
            for index, frame in enumerate(episode.frames):
                if index == frames:
                    writer.dataset.writer._wait_image_writer()  # the frames' PNGs reach the disk
                    shutil.copytree(live, killed)
                    raise KeyboardInterrupt
                yield frame

        return Episode(episode.source_id, episode.task, frames_then_copy())

    with pytest.raises(KeyboardInterrupt), WaypointDatasetWriter(live, REPO_ID, 10, FEATURES) as writer:
        for index, episode in enumerate(_episodes(max(EPISODES, complete + 1))):
            writer.add_episode(stopping(episode) if index == complete else episode)
    return killed


def _parquet_files(root):
    return sorted(p.relative_to(root).as_posix() for p in root.rglob("*.parquet"))


def _contents(root) -> dict:
    """Everything that makes two datasets equal: frames (images, labels, indices), metadata, split."""
    dataset = LeRobotDataset(REPO_ID, root=root)  # LeRobot loads it
    assert len(dataset) == dataset.meta.total_frames
    frames = pa.concat_tables(
        [pq.read_table(root / path) for path in _parquet_files(root) if "data/" in path]
    )
    info = json.loads((root / "meta/info.json").read_text())
    return {
        "frames": frames.to_pydict(),
        "info": {k: info[k] for k in ("total_episodes", "total_frames", "total_tasks", "splits", "features")},
        "tasks": dataset.meta.tasks["task_index"].to_dict(),
        "bookkeeping": json.loads((root / "meta/a0_episodes.json").read_text()),
        "last item": {k: v for k, v in dataset[len(dataset) - 1].items() if k != "task"},
    }


def _assert_same_dataset(root, reference) -> None:
    got, want = _contents(root), _contents(reference)
    for key in ("frames", "info", "tasks", "bookkeeping"):
        assert got[key] == want[key], key
    for key, value in want["last item"].items():
        np.testing.assert_array_equal(np.asarray(got["last item"][key]), np.asarray(value), err_msg=key)
    got_stats = json.loads((root / "meta/stats.json").read_text())
    want_stats = json.loads((reference / "meta/stats.json").read_text())
    assert got_stats.keys() == want_stats.keys()
    for feature, stats in want_stats.items():
        for name, value in stats.items():
            np.testing.assert_allclose(
                got_stats[feature][name], value, rtol=1e-6, err_msg=f"{feature}/{name}"
            )


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted run of the five episodes."""
    root = tmp_path_factory.mktemp("reference") / "dataset"
    _write(root)
    return root


def test_every_saved_episode_sits_in_closed_files_of_its_own(tmp_path):
    root = tmp_path / "ds"
    with WaypointDatasetWriter(root, REPO_ID, 10, FEATURES) as writer:
        for count, episode in enumerate(_episodes(3), start=1):
            writer.add_episode(episode)
            files = [p for p in _parquet_files(root) if p != "meta/tasks.parquet"]
            assert len(files) == 2 * count  # one data file and one episodes file per episode
            for path in files:
                pq.read_table(root / path)  # a footer: readable while the writer goes on
    # Closing merges them into LeRobot-sized files and restores LeRobot's file sizes.
    assert _parquet_files(root) == [
        "data/chunk-000/file-000.parquet",
        "meta/episodes/chunk-000/file-000.parquet",
        "meta/tasks.parquet",
    ]
    info = json.loads((root / "meta/info.json").read_text())
    assert info["data_files_size_in_mb"] == DEFAULT_DATA_FILE_SIZE_IN_MB
    dataset = LeRobotDataset(REPO_ID, root=root)
    assert dataset.meta.total_episodes == 3 and len(dataset) == 6
    assert pq.ParquetFile(root / "data/chunk-000/file-000.parquet").metadata.num_row_groups == 3


def test_footerless_files_of_lerobots_writer_are_repaired_and_resumed(
    tmp_path, reference, monkeypatch, caplog
):
    """The kill lands after LeRobot saved episode 3 into its open parquet writers (no footers)."""
    live, killed = tmp_path / "live", tmp_path / "killed"
    close = WaypointDatasetWriter._close_episode_files
    saved = []

    def copy_before_closing(writer):
        saved.append(True)
        if len(saved) == 4:
            writer.dataset.meta._flush_metadata_buffer()  # the row reaches the open episodes file
            shutil.copytree(live, killed)
            raise KeyboardInterrupt
        close(writer)

    monkeypatch.setattr(WaypointDatasetWriter, "_close_episode_files", copy_before_closing)
    with pytest.raises(KeyboardInterrupt):
        _write(live)
    monkeypatch.undo()
    for path in ("data/chunk-000/file-003.parquet", "meta/episodes/chunk-000/file-003.parquet"):
        with pytest.raises(pa.ArrowInvalid, match="magic bytes not found in footer"):
            pq.read_table(killed / path)

    with caplog.at_level(logging.INFO, logger="lerobot_a0.data.repair"):
        writer = _resume(killed)
    assert (
        "kept 3 complete episodes (6 frames), dropped 1 partial episode and 2 unreadable files" in caplog.text
    )
    assert writer.summary.written == 2 and writer.summary.skipped_existing == 3
    _assert_same_dataset(killed, reference)


def test_a_kill_inside_an_episode_is_repaired_and_its_frames_removed(tmp_path, reference):
    killed = _killed_in_frames(tmp_path, complete=3, frames=1)
    assert (killed / "images" / f"observation.images.{CAMERA}" / "episode-000003").is_dir()
    report = repair_dataset(killed)
    assert (report.kept_episodes, report.kept_frames, report.dropped_episodes) == (3, 6, [3])
    assert "images" in report.removed and not (killed / "images").exists()
    assert LeRobotDataset(REPO_ID, root=killed).meta.total_episodes == 3
    _resume(killed)
    _assert_same_dataset(killed, reference)


def test_truncated_info_stats_and_tasks_are_rebuilt(tmp_path, reference):
    killed = _killed_in_frames(tmp_path, complete=3, frames=1)
    for name in ("info.json", "stats.json", "tasks.parquet"):
        path = killed / "meta" / name
        path.write_bytes(path.read_bytes()[: len(path.read_bytes()) // 2])  # cut short by the kill
    report = repair_dataset(killed)
    assert {"meta/info.json", "meta/stats.json", "meta/tasks.parquet"} <= set(report.unreadable)
    assert {"meta/info.json", "meta/stats.json", "meta/tasks.parquet"} <= set(report.rewritten)
    dataset = LeRobotDataset(REPO_ID, root=killed)
    assert (dataset.meta.total_episodes, dataset.meta.total_frames, dataset.meta.total_tasks) == (3, 6, 3)
    _resume(killed)
    _assert_same_dataset(killed, reference)


def test_a_second_repair_changes_nothing(tmp_path):
    killed = _killed_in_frames(tmp_path, complete=2, frames=1)
    assert repair_dataset(killed).changed
    before = {p: (p.stat().st_mtime_ns, p.read_bytes()) for p in killed.rglob("*") if p.is_file()}
    report = repair_dataset(killed)
    assert not report.changed and str(report).endswith(
        "kept 2 complete episodes (4 frames), nothing to repair"
    )
    assert {p: (p.stat().st_mtime_ns, p.read_bytes()) for p in killed.rglob("*") if p.is_file()} == before


def test_a_kill_before_the_first_episode_was_listed_starts_over(tmp_path, reference):
    killed = _killed_in_frames(tmp_path, complete=0, frames=1)
    report = repair_dataset(killed)
    assert (report.kept_episodes, report.dropped_episodes) == (0, [0])
    _resume(killed)
    _assert_same_dataset(killed, reference)


@pytest.mark.parametrize("interrupted", ["after merging the data", "while deleting the merged files"])
def test_an_interrupted_merge_is_repaired(tmp_path, reference, monkeypatch, interrupted):
    """Closing merges the one-episode files; a kill at any step of it leaves a repairable folder."""
    killed = _killed_in_frames(tmp_path, complete=5, frames=0)  # five closed one-episode files each
    target = (
        (episode_files_module, "replace_parquet")
        if "data" in interrupted
        else (episode_files_module.Path, "unlink")
    )
    original, calls = getattr(*target), []

    def stop_midway(*args, **kwargs):
        calls.append(True)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return original(*args, **kwargs)

    monkeypatch.setattr(*target, stop_midway)
    with pytest.raises(KeyboardInterrupt):
        consolidate_episode_files(killed, "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet")
    monkeypatch.undo()
    report = repair_dataset(killed)
    assert report.kept_episodes == 5 and report.dropped_episodes == []
    assert len(_parquet_files(killed)) == 3  # merged: one data file, one episodes file, the tasks
    _assert_same_dataset(killed, reference)


# ------------------------------------------------------------------------------ what cannot be repaired
def _lerobot_killed_without_finalize(tmp_path):
    """LeRobot's own writer, three episodes saved, its files still open (no footers)."""
    live, killed = tmp_path / "live", tmp_path / "killed"
    dataset = LeRobotDataset.create(REPO_ID, fps=10, features=dict(FEATURES), root=live, use_videos=False)
    for episode in _episodes(3):
        for frame in episode.frames:
            dataset.add_frame({**frame, "task": episode.task})
        dataset.save_episode()
    shutil.copytree(live, killed)
    dataset.finalize()
    return killed


def test_lerobots_killed_dataset_without_a_readable_index_is_refused(tmp_path):
    killed = _lerobot_killed_without_finalize(tmp_path)
    message = (
        f"Cannot repair {killed}: it holds the frames of 2 saved episodes but no readable meta/episodes "
        "file (none was written), so the frames cannot be told apart into episodes."
    )
    with pytest.raises(DatasetRepairError) as error:
        repair_dataset(killed)
    assert str(error.value).startswith(message)
    assert "Delete the folder and write the dataset again, without --resume." in str(error.value)


def test_info_missing_without_its_copy_is_refused(tmp_path):
    killed = _killed_in_frames(tmp_path, complete=2, frames=1)
    (killed / "meta/info.json").unlink()
    (killed / "meta/a0_info.json").unlink()
    with pytest.raises(DatasetRepairError, match=r"its meta/info.json is missing and there is no copy of it"):
        repair_dataset(killed)
    with pytest.raises(FileExistsError, match="holds no LeRobot dataset"):
        WaypointDatasetWriter(killed, REPO_ID, 10, FEATURES, resume=True)


def test_info_cut_short_without_its_copy_is_refused(tmp_path):
    root = tmp_path / "ds"
    (root / "meta").mkdir(parents=True)
    (root / "meta/info.json").write_text('{"codebase_version": "v3.0", "fps"')
    with pytest.raises(
        DatasetRepairError, match=r"is unreadable \(cut short while being written\) and there is no copy"
    ):
        WaypointDatasetWriter(root, REPO_ID, 10, FEATURES, resume=True)


def test_damage_before_complete_episodes_is_refused_and_nothing_changes(tmp_path):
    killed = _killed_in_frames(tmp_path, complete=3, frames=1)
    (killed / "data/chunk-000/file-001.parquet").unlink()
    before = sorted(p for p in killed.rglob("*") if p.is_file())
    with pytest.raises(DatasetRepairError) as error:
        repair_dataset(killed)
    assert str(error.value).startswith(
        f"Cannot repair {killed}: episode 1 has no readable data file (data/chunk-000/file-001.parquet), yet "
        "episodes 2 to 2 after it are complete."
    )
    assert sorted(p for p in killed.rglob("*") if p.is_file()) == before


def test_resuming_with_other_features_is_refused_before_anything_changes(tmp_path):
    killed = _killed_in_frames(tmp_path, complete=2, frames=1)
    before = sorted(p for p in killed.rglob("*") if p.is_file())
    with pytest.raises(DatasetRepairError, match="its features differ from this run's"):
        WaypointDatasetWriter(killed, REPO_ID, 10, waypoint_features({CAMERA: (32, 32)}), resume=True)
    assert sorted(p for p in killed.rglob("*") if p.is_file()) == before


@pytest.mark.parametrize("command", ["pointing", "record"])
def test_the_commands_report_an_unrepairable_folder_in_one_line(tmp_path, capsys, command):
    from lerobot_a0.benchmarks.tabletop import pointing, record

    killed = _lerobot_killed_without_finalize(tmp_path)
    main, count = (pointing.main, "--scenes") if command == "pointing" else (record.main, "--episodes")
    code = main(["--output", str(killed), "--tasks", "press_button", count, "1", "--resume", "--no-progress"])
    error = capsys.readouterr().err
    lines = [line for line in error.splitlines() if line.startswith(f"lerobot-a0-{command}: ")]
    assert code == 1 and "Traceback" not in error
    assert len(lines) == 1 and f"Cannot resume {killed}: its features differ" in lines[0]
