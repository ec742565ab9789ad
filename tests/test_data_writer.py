import json

import numpy as np
import pytest
from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata

from lerobot_a0.data import (
    METADATA_FILE,
    Episode,
    EpisodeError,
    WaypointDatasetWriter,
    load_metadata,
    load_split,
    split_of,
    waypoint_features,
)
from lerobot_a0.fixtures.synthetic_dataset import CAMERA, make_synthetic_dataset, synthetic_episodes

REPO_ID = "test/synthetic"


def _features():
    return waypoint_features({CAMERA: (64, 64)})


def _bad_episode(source_id: str, fail_at: int = 2):
    def frames():
        for i, frame in enumerate(next(iter(synthetic_episodes(1, seed=7))).frames):
            if i == fail_at:
                frame = dict(frame, **{"observation.waypoints": np.full((5, 2), np.nan, dtype=np.float32)})
            yield frame

    return Episode(source_id=source_id, task="push the red disc left", frames=frames())


def test_dataset_round_trip_keeps_labels(tmp_path):
    episodes = list(synthetic_episodes(3, seed=1))
    expected = [list(episode.frames) for episode in synthetic_episodes(3, seed=1)]
    with WaypointDatasetWriter(tmp_path / "ds", REPO_ID, 10, _features()) as writer:
        for episode in episodes:
            writer.add_episode(episode)
    dataset = LeRobotDataset(REPO_ID, root=tmp_path / "ds")
    assert dataset.meta.total_episodes == 3 and len(dataset) == 36
    item = dataset[12 + 4]  # episode 1, frame 4
    np.testing.assert_allclose(
        item["observation.waypoints"].numpy(), expected[1][4]["observation.waypoints"], atol=1e-6
    )
    assert item["task"] == episodes[1].task
    image = (item[f"observation.images.{CAMERA}"].numpy().transpose(1, 2, 0) * 255).round().astype(np.uint8)
    np.testing.assert_array_equal(image, expected[1][4][f"observation.images.{CAMERA}"])


def test_existing_output_is_refused(tmp_path):
    (tmp_path / "ds").mkdir()
    with pytest.raises(FileExistsError, match="already exists. Pass resume=True"):
        WaypointDatasetWriter(tmp_path / "ds", REPO_ID, 10, _features())


def test_resume_skips_finished_episodes_and_keeps_split(tmp_path):
    root = tmp_path / "ds"
    make_synthetic_dataset(root, num_episodes=4, repo_id=REPO_ID)
    with WaypointDatasetWriter(root, REPO_ID, 10, _features(), resume=True) as writer:
        for episode in synthetic_episodes(6):
            writer.add_episode(episode)
    assert writer.summary.written == 2 and writer.summary.skipped_existing == 4
    dataset = LeRobotDataset(REPO_ID, root=root)
    assert dataset.meta.total_episodes == 6
    bookkeeping = json.loads((root / "meta" / "a0_episodes.json").read_text())
    assert bookkeeping["source_ids"] == [f"synthetic-0-{i:05d}" for i in range(6)]
    assert sorted(load_split(root, "train") + load_split(root, "test")) == list(range(6))
    for index, source_id in enumerate(bookkeeping["source_ids"]):
        assert (index in load_split(root, "test")) == (split_of(source_id) == "test")


def test_split_is_about_eight_to_two():
    splits = [split_of(f"episode-{i}") for i in range(2000)]
    assert 0.17 < splits.count("test") / len(splits) < 0.23


def test_bad_episode_is_skipped_and_dataset_stays_clean(tmp_path):
    root = tmp_path / "ds"
    with WaypointDatasetWriter(root, REPO_ID, 10, _features()) as writer:
        episodes = list(synthetic_episodes(2))
        writer.add_episode(episodes[0])
        assert writer.add_episode(_bad_episode("broken")) is None
        writer.add_episode(episodes[1])
    assert "contains NaN" in writer.summary.failed["broken"]
    dataset = LeRobotDataset(REPO_ID, root=root)
    assert dataset.meta.total_episodes == 2 and len(dataset) == 24


def test_strict_mode_raises_on_the_first_bad_episode(tmp_path):
    with (
        pytest.raises(EpisodeError, match="episode broken: .*contains NaN"),
        WaypointDatasetWriter(tmp_path / "ds", REPO_ID, 10, _features(), strict=True) as writer,
    ):
        writer.add_episode(_bad_episode("broken"))
    assert LeRobotDatasetMetadata(REPO_ID, root=tmp_path / "ds").total_episodes == 0


def test_interrupted_run_leaves_a_loadable_dataset_and_resumes(tmp_path):
    root = tmp_path / "ds"
    episodes = synthetic_episodes(5)

    def interrupted():
        for index, episode in enumerate(episodes):
            if index == 3:
                frames = list(episode.frames)

                def half(frames=frames):
                    yield from frames[:5]
                    raise KeyboardInterrupt

                yield Episode(episode.source_id, episode.task, half())
            else:
                yield episode

    with pytest.raises(KeyboardInterrupt), WaypointDatasetWriter(root, REPO_ID, 10, _features()) as writer:
        for episode in interrupted():
            writer.add_episode(episode)
    dataset = LeRobotDataset(REPO_ID, root=root)
    assert dataset.meta.total_episodes == 3 and len(dataset) == 36  # no half episode
    with WaypointDatasetWriter(root, REPO_ID, 10, _features(), resume=True) as writer:
        for episode in synthetic_episodes(5):
            writer.add_episode(episode)
    assert writer.summary.written == 2 and writer.summary.skipped_existing == 3
    assert LeRobotDataset(REPO_ID, root=root).meta.total_episodes == 5


def test_resume_with_other_features_is_refused(tmp_path):
    root = tmp_path / "ds"
    make_synthetic_dataset(root, num_episodes=1, repo_id=REPO_ID)
    with pytest.raises(ValueError, match="its features differ"):
        WaypointDatasetWriter(root, REPO_ID, 10, waypoint_features({CAMERA: (32, 32)}), resume=True)


def test_missing_instruction_is_reported(tmp_path):
    with WaypointDatasetWriter(tmp_path / "ds", REPO_ID, 10, _features()) as writer:
        episode = next(iter(synthetic_episodes(1)))
        writer.add_episode(Episode("no-task", "  ", episode.frames))
    assert writer.summary.failed == {"no-task": "the episode has no instruction (empty task)"}


def test_episode_metadata_survives_a_torn_line_and_a_rewrite(tmp_path):
    root = tmp_path / "ds"
    episodes = list(synthetic_episodes(3, seed=2))
    with WaypointDatasetWriter(root, REPO_ID, 10, _features()) as writer:
        for i, episode in enumerate(episodes[:2]):
            writer.add_episode(Episode(episode.source_id, episode.task, episode.frames, {"draw": i}))
    lines = root / METADATA_FILE
    # a kill mid-append tears the last line, and a kill before listing leaves a spare one
    with open(lines, "a") as handle:
        handle.write(json.dumps({"source_id": "never-listed", "draw": 9}) + '\n{"source_id": "torn", "dr')
    assert load_metadata(root) == {episodes[0].source_id: {"draw": 0}, episodes[1].source_id: {"draw": 1}}
    lines.write_text('{"broken\n' + lines.read_text())
    with pytest.raises(
        ValueError, match=r"a0_metadata.jsonl line 1 is corrupt \(not JSON\); delete the file"
    ):
        load_metadata(root)
