"""The grounding metric (a contact point on the named object's pixels) and the pointing set's labels."""

import numpy as np
import pytest

from lerobot_a0.benchmarks.tabletop.grounding import (
    GroundingScene,
    contact_hits,
    distance_to_mask,
    grounding_report,
    target_pixels,
)

TASKS = ("place_object", "open_drawer", "press_button", "wipe_board")


def _square_mask(height=20, width=30, rows=(5, 9), cols=(10, 14)):
    mask = np.zeros((height, width), dtype=bool)
    mask[rows[0] : rows[1] + 1, cols[0] : cols[1] + 1] = True
    return mask


def test_distance_to_a_hand_built_mask():
    mask = _square_mask()
    assert distance_to_mask((12, 7), mask) == 0.0  # inside
    assert distance_to_mask((17, 7), mask) == pytest.approx(3.0)  # 3 px right of column 14
    assert distance_to_mask((17, 12), mask) == pytest.approx(np.hypot(3, 3))  # off the corner (14, 9)
    assert distance_to_mask((0, 0), np.zeros((4, 4), dtype=bool)) == float("inf")


def test_contact_hits_within_the_tolerance_only():
    mask = _square_mask()  # 30 x 20 image: (u, v) = (x / 30, y / 20)
    assert contact_hits((12 / 30, 7 / 20), mask)
    assert contact_hits((16 / 30, 7 / 20), mask)  # 2 px off: on the band's edge
    assert not contact_hits((16.5 / 30, 7 / 20), mask)
    assert contact_hits((16.5 / 30, 7 / 20), mask, tolerance_px=2.5)
    with pytest.raises(ValueError, match="mask must be a \\(H, W\\) boolean image"):
        distance_to_mask((1, 1), np.zeros(5, dtype=bool))


def test_grounding_report_counts_hits_per_task():
    mask = _square_mask()
    truth = np.tile([[12 / 30, 7 / 20]], (5, 1)).astype(np.float32)
    scenes = [
        GroundingScene(
            "press_button", s, "press the red button", np.zeros((20, 30, 3), np.uint8), mask, truth
        )
        for s in range(4)
    ]
    predictions = np.stack([truth, truth, truth + [5 / 30, 0], truth + [10 / 30, 0]])  # 0, 0, 3 and 8 px off
    report = grounding_report(scenes, predictions)["press_button"]
    assert (report["hits"], report["scenes"], report["hit_rate"]) == (2, 4, 0.5)
    assert report["median_contact_error_px"] == pytest.approx(2.5)
    assert [m["seed"] for m in report["misses"]] == [2, 3]
    assert [m["off_px"] for m in report["misses"]] == [3.0, 8.0]
    assert report["misses"][0]["instruction"] == "press the red button"


@pytest.mark.parametrize("task", TASKS)
def test_ground_truth_contact_lies_on_the_named_object_and_not_on_others(task):
    from lerobot_a0.sim.env import A0TabletopEnv
    from lerobot_a0.sim.experts import ground_truth_waypoints

    env = A0TabletopEnv(task=task, obs_mode="rgb")
    try:
        for seed in (1000, 1001, 1002):
            env.reset(seed=seed)
            mask = target_pixels(env)
            assert 50 < mask.sum() < 0.2 * mask.size  # the object is visible, and not the whole image
            assert contact_hits(ground_truth_waypoints(env)[0], mask)
            assert not contact_hits([0.0, 0.0], mask)  # the image corner is table or background
    finally:
        env.close()


@pytest.mark.parametrize("labels", ["contact", "waypoints"])
def test_pointing_set_labels_land_on_the_named_object(tmp_path, labels):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_a0.benchmarks.tabletop.pointing import write_pointing_dataset
    from lerobot_a0.sim.env import A0TabletopEnv

    seeds = range(5000, 5002)
    summary = write_pointing_dataset(
        tmp_path / "pointing",
        list(TASKS),
        scenes=len(seeds),
        labels=labels,
        seed_start=seeds.start,
        frame_size=64,
        progress=False,
    )
    assert (summary.written, summary.failed) == (2 * len(TASKS), {})
    dataset = LeRobotDataset("lerobot_a0/pointing", root=tmp_path / "pointing")
    assert tuple(dataset[0]["observation.images.front"].shape) == (3, 64, 64)  # stored at the model's size
    assert dataset.meta.features["observation.waypoints"]["info"]["original_image_size"] == {
        "width": 224,
        "height": 224,
    }
    for index, (task, seed) in enumerate((t, s) for t in TASKS for s in seeds):
        item = dataset[index]
        env = A0TabletopEnv(task=task, obs_mode="rgb")
        try:
            env.reset(seed=seed)
            assert contact_hits(item["observation.waypoints"][0].numpy(), target_pixels(env))
            mask = item["observation.waypoints_mask"].numpy()
            if labels == "contact":
                assert mask.tolist() == [1, 0, 0, 0, 0]
                assert item["task"].startswith(("point to the", "where is the", "the "))
                assert env.task_oracle().target_name.split()[0] in item["task"]  # the colour is named
            else:
                assert mask[0] == 1 and item["task"] == env.task_description
        finally:
            env.close()


def test_pointing_set_refuses_an_existing_folder(tmp_path):
    from lerobot_a0.benchmarks.tabletop.pointing import main

    (tmp_path / "out").mkdir()
    assert (
        main(["--output", str(tmp_path / "out"), "--tasks", "press_button", "--scenes", "1", "--no-progress"])
        == 1
    )


def test_a_replan_scene_is_a_partly_wiped_board_labelled_over_the_remaining_marks():
    from lerobot_a0.benchmarks.tabletop.pointing import REPLAN_SEED_OFFSET, replan_scene
    from lerobot_a0.sim import experts
    from lerobot_a0.sim.env import A0TabletopEnv

    env = A0TabletopEnv(task="wipe_board", obs_mode="rgbd")
    try:
        expert = experts.ScriptedExpert(env)
        for seed in range(5000 + REPLAN_SEED_OFFSET, 5000 + REPLAN_SEED_OFFSET + 6):
            observation = replan_scene(env, expert, seed)
            if observation is not None:
                break
        assert observation is not None, "no short sweep out of 6 left marks on the board"
        wiped = env.episode.wiped
        assert wiped.any() and not env.unwrapped.evaluate()["is_success"]  # part of the board wiped
        assert expert.waypoints() is not None and observation["pixels"]["front"].shape == (224, 224, 3)
        labels = experts.ground_truth_waypoints(env)
        assert contact_hits(labels[0], target_pixels(env))  # the eraser, wherever the sweep left it
        # The strokes cover the marks still drawn, not the ones already wiped.
        env.episode.wiped = np.zeros_like(wiped)
        all_marks = experts.ground_truth_waypoints(env)
        env.episode.wiped = wiped
        assert not np.allclose(labels[1:], all_marks[1:])
    finally:
        env.close()


def test_replan_scenes_are_written_after_the_still_scenes_and_need_stroke_labels(tmp_path):
    from lerobot_a0.benchmarks.tabletop.pointing import write_pointing_dataset

    summary = write_pointing_dataset(
        tmp_path / "pointing",
        ["wipe_board"],
        scenes=1,
        labels="waypoints",
        seed_start=5000,
        frame_size=64,
        replan_scenes=2,
        progress=False,
    )
    assert (summary.written, summary.failed) == (3, {})
    with pytest.raises(ValueError, match="use labels='waypoints'"):
        write_pointing_dataset(tmp_path / "other", ["wipe_board"], scenes=1, replan_scenes=1, progress=False)
