"""``lerobot-a0-import``: the authors' A0 checkpoints as LeRobot checkpoints of ``policy.type=a0``.

    lerobot-a0-import --source JianZhangAI/A0-1B --output outputs/imported/a0_1b
    lerobot-a0-import --source /path/to/A0-170M --output outputs/imported/a0_170m --camera exterior \\
        --frame-size 180x320

The output folder loads with ``A0Policy.from_pretrained`` and trains further with
``lerobot-train --policy.path=<output>`` (docs/import.md).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

from .architecture import CUSTOM, OfficialArchitecture, infer_architecture, pick_preset
from .checkpoint import ImportOptions, convert_checkpoint, imported_config, prepare_output, write_checkpoint
from .source import load_official_config, load_official_state_dict, resolve_source


@dataclass(frozen=True)
class ImportResult:
    output: Path
    preset: str
    architecture: OfficialArchitecture
    num_tensors: int
    num_parameters: int


def import_official_checkpoint(
    source: str,
    output: str | Path,
    *,
    preset: str = "auto",
    options: ImportOptions | None = None,
    cache_dir: str | Path | None = None,
    revision: str | None = None,
    local_files_only: bool = False,
    overwrite: bool = False,
) -> ImportResult:
    """Read, check, convert and write; see the module docstring. Raises before writing anything
    when the output folder exists (without ``overwrite``) or the checkpoint does not fit."""
    output = Path(output)
    if output.exists() and not overwrite:
        prepare_output(output, overwrite)  # raises, naming the fix
    folder = resolve_source(source, cache_dir=cache_dir, revision=revision, local_files_only=local_files_only)
    official = load_official_state_dict(folder)
    architecture = infer_architecture(official, load_official_config(folder))
    chosen = pick_preset(architecture, preset)
    config = imported_config(architecture, chosen, options or ImportOptions())
    state_dict = convert_checkpoint(official, architecture, config)
    write_checkpoint(prepare_output(output, overwrite), config, state_dict, imported_from=source)
    return ImportResult(
        output=output,
        preset=chosen,
        architecture=architecture,
        num_tensors=len(state_dict),
        num_parameters=sum(tensor.numel() for tensor in state_dict.values()),
    )


def _frame_size(text: str) -> tuple[int, int]:
    try:
        height, width = (int(part) for part in text.lower().split("x"))
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"expected HEIGHTxWIDTH, e.g. 480x640, got {text!r}") from err
    if height < 1 or width < 1:
        raise argparse.ArgumentTypeError(f"frame size must be positive, got {text!r}")
    return height, width


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    defaults = ImportOptions()
    parser = argparse.ArgumentParser(prog="lerobot-a0-import", description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--source", required=True, help="hub repository id (e.g. JianZhangAI/A0-1B) or folder"
    )
    parser.add_argument("--output", required=True, type=Path, help="the LeRobot checkpoint folder to write")
    parser.add_argument(
        "--preset",
        default="auto",
        help=f"a0_1b, a0_170m, auto (by hidden size and depth) or {CUSTOM} (the checkpoint's own sizes)",
    )
    parser.add_argument("--camera", default=defaults.camera, help="camera name: observation.images.<camera>")
    parser.add_argument(
        "--frame-size",
        type=_frame_size,
        default=defaults.frame_hw,
        help="HEIGHTxWIDTH of the camera's frames (waypoints are normalised by it; any size is accepted)",
    )
    parser.add_argument("--vision-encoder", default=defaults.vision_encoder, help="SigLIP hub id or folder")
    parser.add_argument("--text-encoder", default=defaults.text_encoder, help="text model hub id or folder")
    parser.add_argument(
        "--encoder-dtype", default=defaults.encoder_dtype, choices=("float32", "bfloat16", "float16")
    )
    parser.add_argument(
        "--no-poa",
        action="store_true",
        help="a checkpoint trained without Position Offset Attention (both raw frames as image tokens)",
    )
    parser.add_argument("--device", default=None, help="the policy's device setting (default: LeRobot's)")
    parser.add_argument(
        "--cache-dir", type=Path, default=None, help="hub cache folder (default: HF_HUB_CACHE)"
    )
    parser.add_argument("--revision", default=None, help="hub revision (branch, tag or commit)")
    parser.add_argument("--local-files-only", action="store_true", help="only the hub cache, no download")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing checkpoint folder")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    options = ImportOptions(
        camera=args.camera,
        frame_hw=args.frame_size,
        vision_encoder=args.vision_encoder,
        text_encoder=args.text_encoder,
        encoder_dtype=args.encoder_dtype,
        position_offset_attention=not args.no_poa,
        device=args.device,
    )
    try:
        result = import_official_checkpoint(
            args.source,
            args.output,
            preset=args.preset,
            options=options,
            cache_dir=args.cache_dir,
            revision=args.revision,
            local_files_only=args.local_files_only,
            overwrite=args.overwrite,
        )
    except (ValueError, OSError) as err:
        raise SystemExit(f"lerobot-a0-import: {err}") from err
    arch = result.architecture
    print(
        f"Imported {args.source} ({result.preset}: hidden {arch.hidden_size}, depth {arch.depth}, "
        f"{arch.num_heads} heads; {result.num_tensors} tensors, {result.num_parameters:,} parameters) -> "
        f"{result.output}"
    )


if __name__ == "__main__":
    main()
