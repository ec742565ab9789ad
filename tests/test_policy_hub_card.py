"""push_to_hub through LeRobot's machinery renders A0's model card (hub client mocked, offline)."""

from pathlib import Path
from types import SimpleNamespace
from unittest import mock

from lerobot.configs.default import DatasetConfig
from lerobot.configs.train import TrainPipelineConfig

from lerobot_a0.fixtures.policies import tiny_config, tiny_policy
from lerobot_a0.model.card import preset_name, render_model_card, template_path


class FakeMeta:
    repo_id = "lerobot_a0/synthetic"
    total_episodes = 12
    total_frames = 144
    fps = 10
    robot_type = None
    camera_keys = ["observation.images.front"]
    tasks = SimpleNamespace(index=["push the red square left", "slide the blue disc up"])


def test_push_to_hub_uploads_the_a0_card():
    policy = tiny_policy()
    policy.config.repo_id = "someone/a0-tiny-synthetic"
    cfg = TrainPipelineConfig(
        dataset=DatasetConfig(repo_id="lerobot_a0/synthetic"), policy=policy.config, steps=300
    )
    uploaded = {}

    def upload_folder(repo_id, folder_path, **kwargs):
        folder = Path(folder_path)
        uploaded["files"] = sorted(p.name for p in folder.iterdir())
        uploaded["readme"] = (folder / "README.md").read_text()
        uploaded["repo_id"] = repo_id
        return SimpleNamespace(repo_url=SimpleNamespace(url=f"https://huggingface.co/{repo_id}"))

    api = mock.MagicMock()
    api.create_repo.return_value = SimpleNamespace(repo_id="someone/a0-tiny-synthetic")
    api.upload_folder.side_effect = upload_folder
    with (
        mock.patch("lerobot.policies.pretrained.HfApi", return_value=api),
        mock.patch("huggingface_hub.ModelCard.validate") as validate,  # the hub's YAML check, offline
    ):
        policy.push_model_to_hub(cfg, dataset_meta=FakeMeta())
    validate.assert_called_once()

    assert uploaded["repo_id"] == "someone/a0-tiny-synthetic"
    assert {"README.md", "config.json", "model.safetensors", "train_config.json"} <= set(uploaded["files"])
    readme = uploaded["readme"]
    assert readme.startswith("---\n")
    assert "# A0 (a0_tiny): affordance-aware waypoint prediction" in readme
    assert "hidden 32, depth 2, 2 heads" in readme
    assert "12 episodes, 144 frames at 10 fps" in readme
    assert '"push the red square left"' in readme
    assert 'A0Policy.from_pretrained("someone/a0-tiny-synthetic")' in readme
    assert "300 steps, batch size 8" in readme
    assert "library_name: lerobot" in readme and "- a0" in readme


def test_presets_are_named_on_the_card():
    assert preset_name(tiny_config()) == "a0_tiny"
    assert (
        preset_name(tiny_config(vision_encoder="siglip", hidden_size=2048, depth=28, num_heads=32)) == "a0_1b"
    )
    assert (
        preset_name(tiny_config(vision_encoder="siglip", hidden_size=1024, depth=14, num_heads=32))
        == "a0_170m"
    )


def test_card_renders_without_training_metadata():
    card = render_model_card(tiny_config(), "user/data", validate=False)
    text = str(card)
    assert "Dataset: `user/data`" in text and "Training:" not in text
    assert template_path().name == "a0_model_card.md"
