"""lerobot-train through the real CLI, single process and under accelerate launch (slow)."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from lerobot_a0.fixtures.synthetic_dataset import make_synthetic_dataset

REPO_ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
ENV = {**os.environ, "HF_HUB_OFFLINE": "1", "WANDB_MODE": "disabled", "TOKENIZERS_PARALLELISM": "false"}


@pytest.fixture(scope="module")
def robot_dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("cli") / "dataset"
    make_synthetic_dataset(root, num_episodes=4, with_actions=True, seed=2)
    return root


def run(command, cwd, timeout=600):
    result = subprocess.run(command, cwd=cwd, env=ENV, capture_output=True, text=True, timeout=timeout)
    assert result.returncode == 0, (
        f"{' '.join(map(str, command))} failed:\n{result.stdout[-3000:]}\n{result.stderr[-6000:]}"
    )
    return result


def train_args(dataset_root, output_dir, *extra):
    return [
        "--dataset.repo_id=lerobot_a0/synthetic",
        f"--dataset.root={dataset_root}",
        f"--output_dir={output_dir}",
        "--steps=3",
        "--batch_size=4",
        "--save_freq=3",
        "--log_freq=1",
        "--policy.push_to_hub=false",
        *extra,
    ]


def assert_checkpoint(output_dir, step="000003"):
    model = output_dir / "checkpoints" / step / "pretrained_model"
    for name in (
        "config.json",
        "model.safetensors",
        "train_config.json",
        "policy_preprocessor.json",
        "policy_postprocessor.json",
    ):
        assert (model / name).is_file(), name
    assert json.loads((model / "config.json").read_text())["type"] == "a0"
    return model


@pytest.mark.slow
def test_lerobot_train_with_the_tiny_preset_file(robot_dataset, tmp_path):
    output = tmp_path / "run"
    result = run(
        [
            BIN / "lerobot-train",
            f"--config_path={REPO_ROOT / 'configs' / 'a0_tiny.json'}",
            *train_args(robot_dataset, output),
        ],
        cwd=tmp_path,
    )
    assert "waypoint_mae_px" in result.stdout + result.stderr
    model = assert_checkpoint(output)

    from lerobot.policies.factory import make_pre_post_processors

    from lerobot_a0.modeling_a0 import A0Policy

    policy = A0Policy.from_pretrained(model)
    preset = json.loads((REPO_ROOT / "configs" / "a0_tiny.json").read_text())["policy"]
    assert policy.config.hidden_size == preset["hidden_size"] != 2048  # the preset, not the defaults
    preprocessor, postprocessor = make_pre_post_processors(policy.config, pretrained_path=str(model))
    batch = preprocessor(
        {
            "observation.images.front": torch.rand(3, 64, 64),
            "observation.state": torch.zeros(2),
            "task": "push the red square left",
        }
    )
    assert postprocessor(policy.select_action(batch)).shape == (1, 10)


@pytest.mark.slow
def test_lerobot_train_finds_the_plugin_by_policy_type(synthetic_dataset_root, tmp_path):
    """`--policy.type=a0` with no discovery flags: the installed lerobot_policy_a0 distribution is
    imported by LeRobot's plugin discovery. The dataset has no action feature."""
    output = tmp_path / "run"
    run(
        [
            BIN / "lerobot-train",
            "--policy.type=a0",
            "--policy.device=cpu",
            "--policy.hidden_size=32",
            "--policy.depth=2",
            "--policy.num_heads=2",
            "--policy.history_stride=2",
            "--num_workers=0",
            *train_args(synthetic_dataset_root, output),
        ],
        cwd=tmp_path,
    )
    assert_checkpoint(output)


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("accelerate", path=str(BIN)) is None, reason="accelerate CLI not installed")
@pytest.mark.parametrize(
    "launcher, processes",
    [
        (["--cpu"], 1),  # the command; accelerate 1.16 runs `--cpu` as one process without mpirun
        (["--multi_gpu"], 2),  # torchrun with 2 ranks; on a machine without GPUs they train on the CPU (gloo)
    ],
    ids=["cpu-flag", "two-ranks"],
)
def test_accelerate_launch_two_cpu_processes(robot_dataset, tmp_path, launcher, processes):
    output = tmp_path / "run"
    result = run(
        [
            BIN / "accelerate",
            "launch",
            *launcher,
            "--num_processes",
            "2",
            "--num_machines",
            "1",
            "--mixed_precision",
            "no",
            "--dynamo_backend",
            "no",
            str(BIN / "lerobot-train"),
            f"--config_path={REPO_ROOT / 'configs' / 'a0_tiny.json'}",
            *train_args(robot_dataset, output),
        ],
        cwd=tmp_path,
    )
    log = result.stdout + result.stderr
    assert f"Effective batch size: 4 x {processes} = {4 * processes}" in log
    assert_checkpoint(output)
    assert sorted(p.name for p in (output / "checkpoints").iterdir()) == ["000003", "last"]
