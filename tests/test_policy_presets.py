"""configs/<preset>.json (what users pass to lerobot-train) are written from the presets in Python."""

from pathlib import Path

import pytest

from lerobot_a0.configuration_a0 import A0_PRESETS, A0Config, write_preset_configs

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def test_config_files_are_the_regenerated_presets(tmp_path):
    for written in write_preset_configs(tmp_path):
        committed = CONFIGS / written.name
        assert committed.is_file() and committed.read_text() == written.read_text(), (
            f"configs/{written.name} differs from A0_PRESETS in lerobot_a0/configuration_a0.py; "
            "regenerate the files with `python configs/regenerate.py`."
        )
    assert sorted(path.stem for path in CONFIGS.glob("*.json")) == sorted(A0_PRESETS)


def test_paper_presets_use_the_papers_encoders_and_diffusion():
    for name in ("a0_1b", "a0_170m"):
        config = A0Config.from_preset(name, device="cpu")
        assert config.vision_encoder_name_or_path == "google/siglip-so400m-patch14-384"
        assert config.text_encoder_name_or_path == "Qwen/Qwen2.5-7B"
        assert (config.num_train_timesteps, config.beta_schedule, config.prediction_type) == (
            1000,
            "squaredcos_cap_v2",
            "sample",
        )
        assert (config.num_inference_steps, config.solver_order) == (5, 2)
    assert (
        A0Config.from_preset("a0_1b", device="cpu").hidden_size,
        A0Config.from_preset("a0_1b", device="cpu").depth,
    ) == (2048, 28)
    assert A0Config.from_preset("a0_170m", device="cpu").hidden_size == 1024


def test_unknown_preset_lists_the_known_ones():
    with pytest.raises(
        ValueError,
        match=r"Unknown A0 preset 'a0_7b'; available: \['a0_170m', 'a0_1b', 'a0_metaworld', 'a0_tiny'\]",
    ):
        A0Config.from_preset("a0_7b")
