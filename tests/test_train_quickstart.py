"""The quickstart console script end to end, shortened (slow)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
from PIL import Image


@pytest.mark.slow
def test_quickstart_writes_dataset_checkpoint_and_picture(tmp_path):
    output = tmp_path / "qs"
    command = [
        str(Path(sys.executable).parent / "lerobot-a0-quickstart"),
        "--output",
        str(output),
        "--episodes",
        "10",
        "--steps",
        "20",
        "--num-images",
        "4",
    ]
    result = subprocess.run(
        command, capture_output=True, text=True, timeout=600, env={**os.environ, "HF_HUB_OFFLINE": "1"}
    )
    assert result.returncode == 0, result.stderr[-4000:]
    assert "[4/4] predicted (red) and true (green) waypoints drawn in" in result.stdout
    assert "held-out waypoint MAE" in result.stdout
    assert (output / "dataset" / "meta" / "info.json").is_file()
    assert (output / "train" / "checkpoints" / "last" / "pretrained_model" / "model.safetensors").is_file()
    picture = Image.open(output / "predictions.png")
    assert picture.size == (4 * 64 * 4, 64 * 4 + 14)  # 4 tiles of 64 px frames drawn 4x, one row
    again = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert again.returncode == 2 and "already exists; pass a new --output folder" in again.stderr
