"""Import the authors' A0 checkpoints (JianZhangAI/A0-1B, A0-170M, A0-1B-pretrain) as LeRobot
checkpoints of ``policy.type=a0`` (``lerobot-a0-import``, docs/import.md).

- `architecture`: the network's sizes read off the official tensors, checked against a preset;
- `key_map`: official keys -> `AffordanceDiT` parameters and the tensor conversions;
- `source`: a local folder or a hub repository, its weights and config;
- `checkpoint`: the `A0Config` with the official conventions, the LeRobot checkpoint folder;
- `cli`: the command line and `import_official_checkpoint`.
"""

from .architecture import OfficialArchitecture, OfficialCheckpointError, infer_architecture, pick_preset
from .checkpoint import ImportOptions, convert_checkpoint, imported_config
from .cli import ImportResult, import_official_checkpoint
from .key_map import KEY_RULES, convert_state_dict, official_key, project_key, to_official_state_dict
from .source import load_official_state_dict, resolve_source

__all__ = [
    "KEY_RULES",
    "ImportOptions",
    "ImportResult",
    "OfficialArchitecture",
    "OfficialCheckpointError",
    "convert_checkpoint",
    "convert_state_dict",
    "import_official_checkpoint",
    "imported_config",
    "infer_architecture",
    "load_official_state_dict",
    "official_key",
    "pick_preset",
    "project_key",
    "resolve_source",
    "to_official_state_dict",
]
