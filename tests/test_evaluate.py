"""`lerobot-a0-eval`: waypoint MAE in original-image pixels over a dataset's test split, the JSON
report and the grid, with a tiny random-weight A0 checkpoint and with stand-in policies whose
errors are known by hand."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from lerobot_a0 import evaluate
from lerobot_a0.data import (
    Episode,
    load_split,
    original_image_size,
    record_original_image_size,
    single_point_label,
    waypoint_features,
    write_waypoint_dataset,
)
from lerobot_a0.fixtures.synthetic_dataset import make_synthetic_dataset


def test_errors_are_per_coordinate_pixels_over_supervised_points():
    errors = evaluate.WaypointErrors()
    predicted = np.array([[[0.5, 0.5], [0.0, 0.0]], [[0.1, 0.2], [0.9, 0.9]]])
    true = np.array([[[0.6, 0.5], [1.0, 1.0]], [[0.1, 0.4], [0.9, 0.9]]])
    mask = np.array([[1, 0], [1, 1]])
    errors.add(predicted, true, mask, width=200, height=100)
    # supervised: (|0.1| 200 + 0) / 2 = 10, (0 + |0.2| 100) / 2 = 10, 0; the masked (1, 1) error is ignored
    assert errors.points == 3 and errors.first_points == 2
    assert errors.mae_px == pytest.approx(20 / 3)
    assert errors.first_point_mae_px == pytest.approx(10.0)
    assert errors.mean_distance_px == pytest.approx((20 + 20 + 0) / 3)
    with pytest.raises(
        ValueError, match=r"Shapes do not match: predicted \(2, 2, 2\), true \(2, 2, 2\), mask \(2,\)"
    ):
        errors.add(predicted, true, np.ones(2), 1, 1)
    assert np.isnan(evaluate.WaypointErrors().mae_px)


def test_original_size_comes_from_the_converter_or_the_frames():
    features = waypoint_features({"front": (90, 160)})
    assert original_image_size(features, "observation.images.front") == ((160, 90), "stored frame size")
    record_original_image_size(features, 1920, 1080)
    assert original_image_size(features, "observation.images.front") == (
        (1920, 1080),
        "recorded by the converter",
    )


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    """A random-weight checkpoint of the a0_tiny preset (config, weights and processors) for 32x32
    'front' frames."""
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata
    from lerobot.utils.feature_utils import dataset_to_policy_features

    from lerobot_a0.configuration_a0 import A0Config
    from lerobot_a0.modeling_a0 import A0Policy
    from lerobot_a0.processor_a0 import make_a0_pre_post_processors

    base = tmp_path_factory.mktemp("eval")
    make_synthetic_dataset(base / "synthetic", num_episodes=10, image_size=32, num_frames=6)
    meta = LeRobotDatasetMetadata("test/synthetic", root=base / "synthetic")
    features = {
        k: v for k, v in dataset_to_policy_features(meta.features).items() if k.startswith("observation.")
    }
    preset = json.loads((Path(__file__).parents[1] / "configs" / "a0_tiny.json").read_text())["policy"]
    preset = {key: value for key, value in preset.items() if key != "type"}
    config = A0Config(**preset, input_features=features, output_features={})
    policy = A0Policy(config)
    policy.save_pretrained(base / "checkpoint")
    for processor in make_a0_pre_post_processors(config):
        processor.save_pretrained(base / "checkpoint")
    return base


class ConstantPolicy(torch.nn.Module):
    """Stands in for A0Policy: predicts the same point for every waypoint of every frame."""

    def __init__(self, config, point):
        super().__init__()
        self.config = config
        self.point = torch.tensor(point)
        self.dummy = torch.nn.Parameter(torch.zeros(1))
        self.seen_shapes = set()

    def predict_waypoints(self, batch, noise=None):
        images = batch[self.config.image_key]
        self.seen_shapes.add(tuple(images.shape[1:]))
        return self.point.expand(len(images), self.config.num_waypoints, 2).clone()


def labels_of_split(root, split="test"):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    dataset = LeRobotDataset("test/x", root=root, episodes=load_split(root, split))
    items = [dataset[i] for i in range(len(dataset))]
    return (
        np.stack([i["observation.waypoints"].numpy() for i in items]),
        np.stack([i["observation.waypoints_mask"].numpy() for i in items]),
    )


def test_mae_of_a_known_prediction_matches_a_hand_computation(checkpoint):
    from lerobot_a0.configuration_a0 import A0Config

    config = A0Config.from_pretrained(checkpoint / "checkpoint")
    policy = ConstantPolicy(config, [0.25, 0.75])
    result, grid = evaluate.evaluate_dataset(
        policy, lambda batch: batch, checkpoint / "synthetic", batch_size=4, grid_size=3
    )
    waypoints, mask = labels_of_split(checkpoint / "synthetic")
    per_point = (np.abs(waypoints[..., 0] - 0.25) * 32 + np.abs(waypoints[..., 1] - 0.75) * 32) / 2
    assert result.frames == len(waypoints) == 6 * len(load_split(checkpoint / "synthetic", "test"))
    assert result.mae_px == pytest.approx(per_point.mean(), rel=1e-6)
    assert result.first_point_mae_px == pytest.approx(per_point[:, 0].mean(), rel=1e-6)
    assert policy.seen_shapes == {(2, 3, 32, 32)}  # [previous, current] as in training
    assert len(grid) == 3 and grid[0].image.shape == (32, 32, 3) and grid[0].task

    doubled, _ = evaluate.evaluate_dataset(
        policy, lambda batch: batch, checkpoint / "synthetic", original_size=(64, 64), grid_size=0
    )
    assert doubled.mae_px == pytest.approx(2 * result.mae_px, rel=1e-6)
    assert doubled.original_size_source == "--original-size"


def test_masked_waypoints_are_ignored_and_frames_are_resized(checkpoint, tmp_path):
    """A PixMo-like dataset: one supervised point per frame, 48x96 frames of another camera, a
    recorded original size of 480x960, no split (so every episode is evaluated)."""
    from lerobot_a0.configuration_a0 import A0Config

    features = record_original_image_size(waypoint_features({"side": (48, 96)}), 960, 480)
    rng = np.random.default_rng(0)
    points = rng.uniform(0, 1, size=(3, 2))
    episodes = []
    for k, (u, v) in enumerate(points):
        waypoints, mask = single_point_label(np.array([u * 960, v * 480]), 960, 480)
        frame = {
            "observation.images.side": np.zeros((48, 96, 3), np.uint8),
            "observation.waypoints": waypoints,
            "observation.waypoints_mask": mask,
        }
        episodes.append(Episode(f"point-{k}", "point to the cup", [frame]))
    write_waypoint_dataset(tmp_path / "points", "test/points", 10, features, episodes, progress=False)
    (tmp_path / "points" / "meta" / "a0_episodes.json").unlink()  # as if written by another tool: no split

    policy = ConstantPolicy(A0Config.from_pretrained(checkpoint / "checkpoint"), [0.5, 0.5])
    result, _ = evaluate.evaluate_dataset(policy, lambda batch: batch, tmp_path / "points", grid_size=0)
    expected = ((np.abs(points[:, 0] - 0.5) * 960 + np.abs(points[:, 1] - 0.5) * 480) / 2).mean()
    assert result.supervised_points == 3
    assert result.mae_px == pytest.approx(expected, rel=1e-5)
    assert result.first_point_mae_px == pytest.approx(expected, rel=1e-5)
    assert (result.split, result.original_width, result.original_height) == ("all", 960, 480)
    assert policy.seen_shapes == {(2, 3, 32, 32)}
    assert result.notes == [
        f"{tmp_path / 'points'} records no train/test split: evaluated on all episodes",
        "frames (48, 96) resized to the policy's (32, 32)",
    ]


def test_cli_reports_table_json_and_grid_reproducibly(checkpoint, tmp_path, capsys):
    args = [
        "--checkpoint",
        str(checkpoint / "checkpoint"),
        "--dataset",
        f"synth={checkpoint / 'synthetic'}",
        "--device",
        "cpu",
        "--no-progress",
        "--grid-size",
        "5",
        "--batch-size",
        "8",
    ]
    assert evaluate.main([*args, "--output-dir", str(tmp_path / "a")]) == 0
    printed = capsys.readouterr().out
    table = printed[printed.index("dataset ") :].splitlines()
    assert table[0].split()[:5] == ["dataset", "split", "episodes", "frames", "MAE"]
    assert table[2].split()[:2] == ["synth", "test"]
    report = json.loads((tmp_path / "a" / "waypoint_mae.json").read_text())
    result = report["datasets"]["synth"]
    assert (
        result["split"] == "test"
        and result["frames"] > 0
        and result["supervised_points"] == 5 * result["frames"]
    )
    assert 0 <= result["mae_px"] <= 32 and 0 <= result["first_point_mae_px"] <= 32
    from PIL import Image

    with Image.open(tmp_path / "a" / "synth_grid.png") as grid:
        assert grid.size == (4 * 224, 2 * (224 + 14))  # 5 tiles in 4 columns
    assert evaluate.main([*args, "--output-dir", str(tmp_path / "b")]) == 0  # same seed, same numbers
    again = json.loads((tmp_path / "b" / "waypoint_mae.json").read_text())["datasets"]["synth"]
    assert again["mae_px"] == result["mae_px"]


def test_cli_errors_name_the_problem(checkpoint, tmp_path, capsys):
    assert evaluate.main(["--checkpoint", str(tmp_path), "--dataset", str(checkpoint / "synthetic")]) == 2
    assert f"{tmp_path} is not an A0 checkpoint (no config.json)" in capsys.readouterr().err
    assert (
        evaluate.main(
            [
                "--checkpoint",
                str(checkpoint / "checkpoint"),
                "--dataset",
                str(tmp_path / "none"),
                "--device",
                "cpu",
                "--output-dir",
                str(tmp_path / "out"),
            ]
        )
        == 2
    )
    assert f"{tmp_path / 'none'} is not a LeRobot dataset (no meta/info.json)" in capsys.readouterr().err
    assert (
        evaluate.main(
            ["--checkpoint", str(checkpoint / "checkpoint"), "--dataset", "a=x", "b/a", "--device", "cpu"]
        )
        == 2
    )
    assert "Datasets need distinct names, ['a'] repeat; name them as NAME=PATH." in capsys.readouterr().err
    make_synthetic_dataset(tmp_path / "three", num_episodes=2, image_size=32, num_frames=3, num_waypoints=3)
    assert (
        evaluate.main(
            [
                "--checkpoint",
                str(checkpoint / "checkpoint"),
                "--dataset",
                str(tmp_path / "three"),
                "--device",
                "cpu",
                "--split",
                "all",
            ]
        )
        == 2
    )
    assert "labels 3 waypoints per frame, the checkpoint predicts 5" in capsys.readouterr().err


@pytest.mark.slow
def test_console_script_end_to_end(checkpoint, tmp_path):
    """The installed `python -m lerobot_a0.evaluate` in a fresh process, as a user runs it."""

    env = {**os.environ, "HF_HUB_OFFLINE": "1"}
    completed = subprocess.run(
        [
            sys.executable,
            "-m",
            "lerobot_a0.evaluate",
            "--checkpoint",
            str(checkpoint / "checkpoint"),
            "--dataset",
            str(checkpoint / "synthetic"),
            "--device",
            "cpu",
            "--no-progress",
            "--output-dir",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    assert completed.returncode == 0, completed.stderr[-2000:]
    assert "waypoint_mae.json" in completed.stdout
    report = json.loads((tmp_path / "waypoint_mae.json").read_text())
    assert report["datasets"]["synthetic"]["frames"] > 0 and (tmp_path / "synthetic_grid.png").is_file()
