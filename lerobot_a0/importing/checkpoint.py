"""An official A0 checkpoint -> the `A0Config` that reproduces it and a LeRobot checkpoint folder.

No encoder is loaded: the network is built on the meta device for its parameter shapes, the
encoders' token shapes come from their configs (`lerobot_a0.model.parameters`), and the folder is
written the way `A0Policy.save_pretrained` writes it (config.json, model.safetensors with the
policy's ``model.*`` keys, the pre/post-processors), plus the rendered model card.
"""

from __future__ import annotations

import shutil
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import torch
from lerobot.utils.feature_utils import dataset_to_policy_features

from ..configuration_a0 import A0_PRESETS, A0Config
from ..data.contract import waypoint_features
from ..model.card import render_model_card
from ..model.factory import make_network
from ..model.parameters import text_token_dim, vision_token_shape
from .architecture import (
    CUSTOM,
    PRESET_BY_SHAPE,
    OfficialArchitecture,
    OfficialCheckpointError,
    preset_mismatches,
)
from .key_map import convert_state_dict

OFFICIAL_DATASET = "JianZhangAI/A0-Dataset"
# What the official code does, as A0Config settings (the `convention` docstring explains each).
OFFICIAL_SETTINGS = {
    "convention": "official",
    "rms_norm_variant": "variance",
    "text_add_special_tokens": False,
    "history_stride": 1,  # the official evaluation's previous frame is t-1
    "frames_without_poa": "both",  # the official ablation without POA reads both raw frames
    "vision_encoder": "siglip",
}


@dataclass(frozen=True)
class ImportOptions:
    """How the imported policy meets its data (none of it is in the official checkpoint)."""

    camera: str = "front"
    frame_hw: tuple[int, int] = (480, 640)
    vision_encoder: str = "google/siglip-so400m-patch14-384"
    text_encoder: str = "Qwen/Qwen2.5-7B"
    encoder_dtype: str = "bfloat16"
    position_offset_attention: bool = True
    device: str | None = None


def imported_config(architecture: OfficialArchitecture, preset: str, options: ImportOptions) -> A0Config:
    """The preset's settings (``custom``: a0_1b's but for the sizes), the checkpoint's sizes and
    the official conventions; raises naming every preset setting the checkpoint contradicts."""
    if preset != CUSTOM and preset not in PRESET_BY_SHAPE.values():
        raise OfficialCheckpointError(
            f"Unknown preset {preset!r} for an official checkpoint: use auto, {CUSTOM} or one of "
            f"{sorted(PRESET_BY_SHAPE.values())}."
        )
    base = dict(A0_PRESETS["a0_1b" if preset == CUSTOM else preset]["policy"])
    if preset != CUSTOM:
        mismatches = preset_mismatches(architecture, base)
        if mismatches:
            raise OfficialCheckpointError(
                f"The checkpoint does not have the {preset} architecture: " + "; ".join(mismatches) + ". "
                f"Pass --preset {CUSTOM} to import it with its own sizes."
            )
    features = waypoint_features({options.camera: tuple(options.frame_hw)}, architecture.num_waypoints)
    settings = {
        **base,
        **OFFICIAL_SETTINGS,
        "hidden_size": architecture.hidden_size,
        "depth": architecture.depth,
        "num_heads": architecture.num_heads,
        "ffn_ratio": architecture.ffn_ratio,
        "num_waypoints": architecture.num_waypoints,
        "text_max_length": architecture.max_text_tokens,
        "text_adaptor": architecture.text_adaptor,
        "image_adaptor": architecture.image_adaptor,
        "waypoint_adaptor": architecture.waypoint_adaptor,
        "use_position_offset_attention": options.position_offset_attention,
        "vision_encoder_name_or_path": options.vision_encoder,
        "text_encoder_name_or_path": options.text_encoder,
        "encoder_dtype": options.encoder_dtype,
        "camera": options.camera,
        "input_features": dataset_to_policy_features(features),
        "output_features": {},
    }
    if options.device is not None:
        settings["device"] = options.device
    return A0Config(**settings)


def check_encoders(architecture: OfficialArchitecture, config: A0Config) -> tuple[int, int]:
    """The vision encoder's (rows, cols) patch grid, after checking that the configured encoders
    give the token widths and counts the checkpoint's adaptors and position embeddings expect."""
    problems = []
    text_dim = text_token_dim(config.text_encoder_name_or_path)
    if text_dim != architecture.text_dim:
        problems.append(
            f"lang_adaptor reads {architecture.text_dim}-d text tokens but the text encoder "
            f"{config.text_encoder_name_or_path!r} gives {text_dim}-d ones (--text-encoder)"
        )
    image_dim, grid = vision_token_shape(config)
    if image_dim != architecture.image_dim:
        problems.append(
            f"img_adaptor reads {architecture.image_dim}-d image tokens but the vision encoder "
            f"{config.vision_encoder_name_or_path!r} gives {image_dim}-d ones (--vision-encoder)"
        )
    tokens = config.image_frame_slots * grid[0] * grid[1]
    if tokens != architecture.image_tokens:
        problems.append(
            f"model.img_cond_pos_embed has {architecture.image_tokens} image tokens but "
            f"{config.image_frame_slots} frame(s) of the vision encoder's {grid[0]} x {grid[1]} patches make "
            f"{tokens}"
        )
    if problems:
        raise OfficialCheckpointError("The encoders do not fit the checkpoint: " + "; ".join(problems) + ".")
    return grid


def network_shapes(config: A0Config, architecture: OfficialArchitecture, grid) -> dict[str, torch.Size]:
    """Parameter shapes of the `AffordanceDiT` ``config`` describes (built on the meta device)."""
    with torch.device("meta"):
        network = make_network(
            config, text_dim=architecture.text_dim, image_dim=architecture.image_dim, image_grid=tuple(grid)
        )
    return {key: value.shape for key, value in network.state_dict().items()}


def convert_checkpoint(
    official: Mapping[str, torch.Tensor], architecture: OfficialArchitecture, config: A0Config
) -> dict[str, torch.Tensor]:
    """The policy's state dict (``model.<parameter>``, float32) from the official tensors."""
    grid = check_encoders(architecture, config)
    network = convert_state_dict(official, network_shapes(config, architecture, grid))
    return {f"model.{key}": value for key, value in network.items()}


def prepare_output(output: str | Path, overwrite: bool) -> Path:
    """An empty folder for the checkpoint. An existing one is an error unless ``overwrite``, and
    even then only an empty folder or a checkpoint folder (with a config.json) is replaced."""
    output = Path(output)
    if output.exists():
        if not overwrite:
            raise FileExistsError(
                f"The output folder {output} already exists: choose another --output, or pass --overwrite to "
                "replace it."
            )
        if not output.is_dir() or (any(output.iterdir()) and not (output / "config.json").is_file()):
            raise FileExistsError(
                f"--overwrite replaces checkpoint folders only, and {output} is not one (no config.json); "
                "remove it yourself or choose another --output."
            )
        shutil.rmtree(output)
    output.mkdir(parents=True)
    return output


def write_checkpoint(
    output: Path, config: A0Config, state_dict: Mapping[str, torch.Tensor], *, imported_from: str
) -> None:
    """config.json, model.safetensors, the policy's processors and README.md into ``output``."""
    from safetensors.torch import save_file

    from ..processor_a0 import make_a0_pre_post_processors

    config._save_pretrained(output)
    save_file(dict(state_dict), str(output / "model.safetensors"), metadata={"format": "pt"})
    preprocessor, postprocessor = make_a0_pre_post_processors(config)
    preprocessor.save_pretrained(output)
    postprocessor.save_pretrained(output)
    card = render_model_card(
        config, OFFICIAL_DATASET, tags=["imported"], validate=False, imported_from=imported_from
    )
    card.save(output / "README.md")
