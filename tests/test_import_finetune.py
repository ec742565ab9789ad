"""Pretrain -> fine-tune: `lerobot-train --policy.path=<imported checkpoint>` keeps the official
conventions of an imported checkpoint and trains it (LeRobot's train entry, in-process, on the
synthetic dataset; tiny random SigLIP / Qwen2 stand in for the paper's encoders)."""

import json
import sys

import torch
from official_reference import (
    official_layout,
    random_official_state_dict,
    save_tiny_encoders,
    write_official_folder,
)
from safetensors.torch import load_file

from lerobot_a0.importing import ImportOptions, import_official_checkpoint
from lerobot_a0.model.conventions import OfficialConvention

CONVENTIONS = {
    "convention": "official",
    "rms_norm_variant": "variance",
    "text_add_special_tokens": False,
    "history_stride": 1,
    "vision_encoder": "siglip",
}


def test_lerobot_train_fine_tunes_an_imported_checkpoint(synthetic_dataset_root, tmp_path, monkeypatch):
    from lerobot.scripts.lerobot_train import train

    from lerobot_a0.modeling_a0 import A0Policy

    encoders = save_tiny_encoders(tmp_path / "encoders")
    shapes = official_layout(
        hidden=32, depth=2, heads=4, text_dim=24, image_dim=16, image_tokens=8, max_text_tokens=16
    )
    source = write_official_folder(tmp_path / "A0-toy", random_official_state_dict(shapes, seed=2))
    imported = import_official_checkpoint(
        str(source),
        tmp_path / "imported",
        preset="custom",
        options=ImportOptions(
            camera="front",
            frame_hw=(64, 64),  # the synthetic dataset's frames
            vision_encoder=str(encoders / "siglip"),
            text_encoder=str(encoders / "qwen"),
            encoder_dtype="float32",
            device="cpu",
        ),
    ).output

    output = tmp_path / "train"
    argv = [
        "lerobot-train",
        f"--policy.path={imported}",
        "--dataset.repo_id=lerobot_a0/synthetic",
        f"--dataset.root={synthetic_dataset_root}",
        f"--output_dir={output}",
        "--steps=2",
        "--batch_size=2",
        "--num_workers=0",
        "--save_freq=2",
        "--log_freq=1",
        "--policy.push_to_hub=false",
        "--policy.optimizer_lr=1e-3",
        "--policy.scheduler_warmup_steps=0",
    ]
    monkeypatch.setattr(sys, "argv", argv)
    train()  # what `lerobot-train` runs, parsing the flags above

    trained = output / "checkpoints" / "last" / "pretrained_model"
    config = json.loads((trained / "config.json").read_text())
    assert {key: config[key] for key in CONVENTIONS} == CONVENTIONS
    before, after = load_file(imported / "model.safetensors"), load_file(trained / "model.safetensors")
    assert set(before) == set(after)
    assert any(not torch.equal(before[key], after[key]) for key in before)  # it trained
    policy = A0Policy.from_pretrained(trained)
    assert isinstance(policy.frame_convention, OfficialConvention)
    waypoints = policy.predict_waypoints(
        {"observation.images.front": torch.rand(1, 2, 3, 64, 64), "task": ["push the red square left"]}
    )
    assert waypoints.shape == (1, 5, 2)
