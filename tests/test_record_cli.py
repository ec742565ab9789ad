"""lerobot-a0-record: expert demonstrations as a LeRobot dataset in the A0 data contract."""

import json

import numpy as np
import pytest

from lerobot_a0.benchmarks.tabletop.record import frame_labels, main, source_id
from lerobot_a0.sim.tasks.base import COLORS
from lerobot_a0.sim.wordings import all_instructions


def _load(root):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset("lerobot_a0/a0_tabletop_panda", root=root)


def test_labels_follow_the_point_through_the_waypoints_still_ahead():
    # The point rests, then moves one unit per step along x; waypoints complete at actions 2 and 4.
    points = np.array([[0, 0, 0], [0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0], [4, 0, 0]], dtype=float)

    def project(world):
        return world[:, :2] * 10 + 5

    labels, masks = frame_labels(points, [2, 4], project, width=100, height=100, num_waypoints=4)
    assert labels.shape == (5, 4, 2) and masks.shape == (5, 4)
    x = labels[..., 0] * 100
    np.testing.assert_allclose(x[0], [5, 25, 45, 45])  # now, after action 2, after action 4, padded
    np.testing.assert_allclose(x[3], [25, 45, 45, 45])  # only the second waypoint is still ahead
    np.testing.assert_allclose(x[4], [35, 45, 45, 45])
    assert np.all(masks == 1)
    passed, _ = frame_labels(points, [1, 2], project, width=100, height=100, num_waypoints=4)
    np.testing.assert_allclose(passed[4, :, 0] * 100, [35, 35, 35, 35])  # all behind: the point itself
    # A point outside the image is clipped and not supervised (the contact point always is).
    outside, mask = frame_labels(points * 100, [2], project, width=100, height=100, num_waypoints=3)
    assert mask[0].tolist() == [1, 0, 0] and outside.max() <= 1.0


def test_record_writes_resumes_and_refuses_to_overwrite(tmp_path, capsys):
    root = tmp_path / "demos"
    args = [
        "--output",
        str(root),
        "--tasks",
        "press_button",
        "--robot",
        "panda",
        "--episodes",
        "1",
        "--no-progress",
    ]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "| press_button | 1/1 | 0 | 0 |" in out

    dataset = _load(root)
    assert dataset.meta.total_episodes == 1
    for key in (
        "observation.images.front",
        "observation.waypoints",
        "observation.waypoints_mask",
        "observation.state",
        "action",
        "observation.camera_intrinsics",
        "observation.camera_extrinsics",
    ):
        assert key in dataset.meta.features
    assert dataset.meta.features["observation.waypoints"]["shape"] == (5, 2)
    first = dataset[0]
    # the episode's own instruction, worded from the training split
    assert any(first["task"] in all_instructions("press_button", "train", color=color) for color in COLORS)
    assert first["observation.images.front"].shape == (3, 224, 224)

    # Frame 0's label is the expert's ground truth as executed, and the actions are the plan.
    from lerobot_a0.sim.env import A0TabletopEnv
    from lerobot_a0.sim.experts import ScriptedExpert

    env = A0TabletopEnv(task="press_button", robot="panda", terminate_on_success=False)
    try:
        expert = ScriptedExpert(env)
        rollout = expert.rollout(0)
        np.testing.assert_allclose(first["observation.waypoints"][0].numpy(), rollout.waypoints[0], atol=2e-3)
        actions = np.stack([dataset[i]["action"].numpy() for i in range(dataset.meta.total_frames)])
        np.testing.assert_allclose(
            actions,
            np.concatenate(
                [
                    rollout.plan.actions,
                    np.repeat(rollout.plan.actions[-1:], len(actions) - len(rollout.plan.actions), axis=0),
                ]
            ),
            atol=1e-6,
        )
    finally:
        env.close()
    np.testing.assert_allclose(
        first["observation.state"][:7].numpy(), expert.planner.robot.spec.home, atol=1e-3
    )

    # Without --resume the folder is left alone.
    assert main(args) == 1
    assert "already exists" in capsys.readouterr().err
    # With --resume, seed 0 is skipped and seed 1 is added.
    assert main([*args[:-3], "--episodes", "2", "--resume", "--no-progress"]) == 0
    assert "| press_button | 1/1 | 0 | 1 |" in capsys.readouterr().out
    dataset = _load(root)
    assert dataset.meta.total_episodes == 2

    bookkeeping = json.loads((root / "meta" / "a0_episodes.json").read_text())
    assert bookkeeping["source_ids"] == [
        source_id("press_button", "panda", 0),
        source_id("press_button", "panda", 1),
    ]


def test_unknown_tasks_are_refused(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["--output", str(tmp_path / "x"), "--tasks", "juggle"])
    assert "unknown task(s) ['juggle']" in capsys.readouterr().err
