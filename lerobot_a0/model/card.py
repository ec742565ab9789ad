"""The hub model card of an A0 checkpoint, rendered from ``hub_cards/a0_model_card.md``.

`A0Policy.generate_model_card` (called by LeRobot's ``push_model_to_hub``) delegates here, so
``lerobot-train ... --policy.push_to_hub=true`` uploads a card that describes A0, the preset, the
training data and how to run it.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from huggingface_hub import ModelCard, ModelCardData

from .parameters import count_network_parameters

if TYPE_CHECKING:
    from ..configuration_a0 import A0Config

TEMPLATE_NAME = "a0_model_card.md"
PRESETS = {(2048, 28): "a0_1b", (1024, 14): "a0_170m"}
DEFAULT_EXAMPLE_TASK = "push the red square to the left"  # the card's usage example without a dataset


def template_path() -> Path:
    """The template next to the package (editable install / source checkout) or inside it."""
    package = Path(__file__).resolve().parents[1]
    for candidate in (package / "hub_cards" / TEMPLATE_NAME, package.parent / "hub_cards" / TEMPLATE_NAME):
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(
        f"The A0 model card template {TEMPLATE_NAME} is missing (looked in {package / 'hub_cards'} and "
        f"{package.parent / 'hub_cards'}); reinstall lerobot_policy_a0."
    )


def preset_name(config: A0Config) -> str:
    if config.vision_encoder == "conv":
        return "a0_tiny" if config.hidden_size <= 256 else "custom (conv encoder)"
    return PRESETS.get((config.hidden_size, config.depth), "custom")


def _network_params(config: A0Config) -> str:
    count = count_network_parameters(config)
    return f"{count / 1e9:.2f}B" if count >= 1e9 else f"{count / 1e6:.1f}M"


def render_model_card(
    config: A0Config,
    dataset_repo_id: str,
    *,
    license: str | None = None,
    tags: list[str] | None = None,
    train_config=None,
    dataset_meta=None,
    validate: bool = True,
    imported_from: str | None = None,
) -> ModelCard:
    """The card of a checkpoint trained with LeRobot, or, with ``imported_from`` (a hub id or
    folder), of the authors' weights converted by ``lerobot-a0-import``."""
    card_data = ModelCardData(
        license=license or "apache-2.0",
        library_name="lerobot",
        pipeline_tag="robotics",
        tags=sorted(set(tags or []) | {"robotics", "lerobot", "a0", "affordance", "waypoints"}),
        model_name="a0",
        datasets=dataset_repo_id,
    )
    dataset = _dataset_section(dataset_meta)
    context = {
        **_model_section(config),
        "dataset": dataset,
        "dataset_repo_id": dataset_repo_id,
        "training": _training_section(train_config),
        "repo_id": config.repo_id or "<hf_user>/<model>",
        "example_task": dataset["tasks"][0] if dataset and dataset["tasks"] else DEFAULT_EXAMPLE_TASK,
        "imported_from": imported_from,
    }
    card = ModelCard.from_template(
        card_data, template_str=template_path().read_text(encoding="utf-8"), **context
    )
    if validate:  # asks the hub to check the YAML header, as LeRobot's own cards do
        card.validate()
    return card


def _model_section(config: A0Config) -> dict:
    """The architecture, the diffusion, the inputs and the planner, as the template names them."""
    _, height, width = config.image_shape
    vision = (
        f"trainable CNN ({config.image_size} x {config.image_size} input, channels "
        f"{list(config.conv_channels)})"
        if config.vision_encoder == "conv"
        else f"`{config.vision_encoder_name_or_path}` (SigLIP, frozen)"
    )
    return {
        "preset": preset_name(config),
        "hidden_size": config.hidden_size,
        "depth": config.depth,
        "num_heads": config.num_heads,
        "network_params": _network_params(config),
        "vision_encoder": vision,
        "text_encoder": f"`{config.text_encoder_name_or_path}`",
        "poa": config.use_position_offset_attention,
        "sial": config.use_spatial_aggregation_layer,
        "num_train_timesteps": config.num_train_timesteps,
        "beta_schedule": config.beta_schedule,
        "prediction_type": config.prediction_type,
        "solver_order": config.solver_order,
        "num_inference_steps": config.num_inference_steps,
        "planner": config.planner,
        "num_waypoints": config.num_waypoints,
        "history_stride": config.history_stride,
        "image_key": config.image_key,
        "image_width": width,
        "image_height": height,
        "convention": config.convention,
        "rms_norm_variant": config.rms_norm_variant,
    }


def _dataset_section(dataset_meta) -> dict | None:
    """The training dataset's size and tasks (None without its metadata)."""
    if dataset_meta is None:
        return None
    return {
        "repo_id": dataset_meta.repo_id,
        "episodes": dataset_meta.total_episodes,
        "frames": dataset_meta.total_frames,
        "fps": dataset_meta.fps,
        "tasks": [str(task) for task in dataset_meta.tasks.index],
    }


def _training_section(train_config) -> dict | None:
    """The lerobot-train run: steps, batch, seed, optimizer (None for a card written outside it)."""
    if train_config is None:
        return None
    from lerobot.__version__ import __version__ as lerobot_version

    optimizer = getattr(train_config, "optimizer", None)
    return {
        "steps": train_config.steps,
        "batch_size": train_config.batch_size,
        "seed": train_config.seed,
        "optimizer": getattr(optimizer, "type", None),
        "lr": getattr(optimizer, "lr", None),
        "lerobot_version": lerobot_version,
    }
