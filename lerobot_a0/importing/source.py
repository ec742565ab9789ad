"""Where an official checkpoint comes from: a local folder or a hub repository (through
``huggingface_hub.snapshot_download``, so the hub cache, ``HF_HUB_OFFLINE`` and
``local_files_only`` work as everywhere else), and reading its weights and config."""

from __future__ import annotations

import json
from pathlib import Path

import torch

WEIGHT_FILES = ("model.safetensors", "pytorch_model.bin")
CONFIG_FILES = ("config.json", "config.yaml", "config.yml", "base.yaml")


def resolve_source(
    source: str,
    *,
    cache_dir: str | Path | None = None,
    revision: str | None = None,
    local_files_only: bool = False,
) -> Path:
    """The folder holding the checkpoint: ``source`` itself if it is a folder, else the snapshot of
    the hub repository ``source`` (e.g. ``JianZhangAI/A0-1B``)."""
    path = Path(source).expanduser()
    if path.is_dir():
        return path
    if path.exists():
        raise NotADirectoryError(f"--source {source} is a file: pass the folder that holds it.")
    if source.startswith((".", "/", "~")) or source.count("/") != 1:
        raise FileNotFoundError(
            f"--source {source}: no such folder, and not a hub repository id (owner/name)."
        )
    from huggingface_hub import snapshot_download
    from huggingface_hub.errors import HfHubHTTPError, LocalEntryNotFoundError, OfflineModeIsEnabled

    try:
        folder = snapshot_download(
            repo_id=source,
            revision=revision,
            cache_dir=cache_dir,
            local_files_only=local_files_only,
            allow_patterns=[*WEIGHT_FILES, *CONFIG_FILES, "*.yaml", "*.yml"],
        )
    except (LocalEntryNotFoundError, OfflineModeIsEnabled, HfHubHTTPError) as err:
        raise FileNotFoundError(
            f"Could not get {source} from the Hugging Face hub ({type(err).__name__}: {err}). Download it "
            f"while online (`hf download {source}`), point --cache-dir at a cache that holds it, or pass "
            "its local folder as --source."
        ) from err
    return Path(folder)


def load_official_state_dict(folder: str | Path) -> dict[str, torch.Tensor]:
    """The tensors of ``model.safetensors`` or, failing that, ``pytorch_model.bin`` (loaded with
    ``weights_only=True``; a DeepSpeed-style ``{"module": ...}`` wrapper is unwrapped)."""
    folder = Path(folder)
    if (folder / "model.safetensors").is_file():
        from safetensors.torch import load_file

        return load_file(folder / "model.safetensors")
    if (folder / "pytorch_model.bin").is_file():
        state = torch.load(folder / "pytorch_model.bin", map_location="cpu", weights_only=True, mmap=True)
        for wrapper in ("module", "state_dict"):
            if isinstance(state, dict) and isinstance(state.get(wrapper), dict):
                state = state[wrapper]
        if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
            raise ValueError(f"{folder / 'pytorch_model.bin'} does not hold a state dict of tensors.")
        return dict(state)
    present = sorted(p.name for p in folder.iterdir()) if folder.is_dir() else []
    raise FileNotFoundError(
        f"No official weights in {folder}: expected {' or '.join(WEIGHT_FILES)}; it holds "
        f"{', '.join(present) or 'nothing'}."
    )


def load_official_config(folder: str | Path) -> dict:
    """The checkpoint's own config (JSON or YAML) if it ships one, else {}."""
    folder = Path(folder)
    for name in CONFIG_FILES:
        path = folder / name
        if not path.is_file():
            continue
        if path.suffix == ".json":
            return json.loads(path.read_text())
        import yaml

        return yaml.safe_load(path.read_text()) or {}
    return {}
