"""Latency and peak memory of one waypoint prediction by imported A0 checkpoints.

    python benchmarks/bench_import_latency.py --reduced            # CPU, reduced sizes, seconds
    python benchmarks/bench_import_latency.py --device cuda        # GPU, the paper's sizes

For each of the 1B and 170M models: random weights in the official layout (the authors'
checkpoints cannot be downloaded here; their numerics are the same) are written as an official
``pytorch_model.bin`` and imported with ``lerobot-a0-import``'s code; the imported policy then
predicts the waypoints of a stream of frames in bfloat16 at batch 1 and 16. Each prediction
encodes the current frame only: the previous frame's SigLIP tokens are the previous call's
(`A0Policy.encode_frames` / `conditions_from_frame_tokens`), and instructions are cached text
embeddings, so a prediction is one SigLIP pass + 5 DPM-Solver++ steps of the DiT.

Encoders have random weights of the paper's shapes (SigLIP so400m-patch14-384; a 1-layer
Qwen2-shaped 3584-d text model, since Qwen2.5-7B's weights are not here and its output is cached);
``--reduced`` uses a tiny SigLIP and text model and tiny transformers instead. Peak memory is
``torch.cuda.max_memory_allocated`` on a GPU, the process's peak RSS on the CPU.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import tempfile
import time
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")

import torch  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
PAPER = {"a0_1b": {"hidden_size": 2048, "depth": 28}, "a0_170m": {"hidden_size": 1024, "depth": 14}}
REDUCED = {"a0_1b": {"hidden_size": 64, "depth": 4}, "a0_170m": {"hidden_size": 32, "depth": 2}}
REDUCED_HEADS = 4
FRAME_HW = (480, 640)
REDUCED_FRAME_HW = (48, 64)
TASK = "push the red square to the left"


def encoder_models(reduced: bool):
    """Random-weight SigLIP vision tower and Qwen2-shaped text model (paper shapes or tiny)."""
    from transformers import AutoTokenizer, Qwen2Config, Qwen2Model, SiglipVisionConfig, SiglipVisionModel

    from lerobot_a0.model.text import packaged_minilm_path

    if reduced:
        vision = SiglipVisionConfig(
            hidden_size=32,
            intermediate_size=64,
            num_hidden_layers=2,
            num_attention_heads=2,
            image_size=56,
            patch_size=14,
        )
        text = Qwen2Config(
            vocab_size=30522,
            hidden_size=48,
            intermediate_size=64,
            num_hidden_layers=1,
            num_attention_heads=2,
            num_key_value_heads=1,
            max_position_embeddings=128,
        )
    else:
        vision = SiglipVisionConfig(
            hidden_size=1152,
            intermediate_size=4304,
            num_hidden_layers=27,
            num_attention_heads=16,
            image_size=384,
            patch_size=14,
        )
        text = Qwen2Config(
            vocab_size=30522,
            hidden_size=3584,
            intermediate_size=1024,
            num_hidden_layers=1,
            num_attention_heads=28,
            num_key_value_heads=4,
            max_position_embeddings=1024,
        )
    torch.manual_seed(0)
    return SiglipVisionModel(vision), Qwen2Model(text), AutoTokenizer.from_pretrained(packaged_minilm_path())


def write_random_official_checkpoint(folder: Path, config, text_dim: int, image_dim: int, grid) -> None:
    """A random-weight network of ``config`` written in the official layout (bf16 pytorch_model.bin)."""
    from lerobot_a0.importing import to_official_state_dict
    from lerobot_a0.model.factory import make_network

    torch.manual_seed(0)
    network = make_network(config, text_dim=text_dim, image_dim=image_dim, image_grid=grid)
    for parameter in network.decoder.mlp[-1].parameters():  # not the zero start: a real output
        torch.nn.init.normal_(parameter, std=0.02)
    folder.mkdir(parents=True)
    torch.save(to_official_state_dict(network.state_dict()), folder / "pytorch_model.bin")
    del network


def imported_policy(name: str, reduced: bool, device: str, dtype: torch.dtype, work: Path):
    from lerobot_a0.configuration_a0 import A0Config
    from lerobot_a0.importing import ImportOptions, import_official_checkpoint
    from lerobot_a0.model.text import FrozenTextEncoder
    from lerobot_a0.model.vision import SiglipImageEncoder
    from lerobot_a0.modeling_a0 import A0Policy

    siglip, text_model, tokenizer = encoder_models(reduced)
    sizes = (REDUCED if reduced else PAPER)[name]
    options = {"device": device, "encoder_dtype": "bfloat16" if dtype == torch.bfloat16 else "float32"}
    grid = (siglip.config.image_size // siglip.config.patch_size,) * 2
    if reduced:  # the importer reads the encoders' token shapes from their folders
        siglip.save_pretrained(work / "siglip")
        text_model.save_pretrained(work / "text")
        options.update(vision_encoder=str(work / "siglip"), text_encoder=str(work / "text"))
        config = A0Config.from_preset(name, **sizes, num_heads=REDUCED_HEADS)
        preset = "custom"
    else:
        config = A0Config.from_preset(name)
        preset = name
    write_random_official_checkpoint(
        work / f"official_{name}",
        config,
        text_model.config.hidden_size,
        siglip.config.hidden_size,
        grid,
    )
    frame_hw = REDUCED_FRAME_HW if reduced else FRAME_HW
    result = import_official_checkpoint(
        str(work / f"official_{name}"),
        work / f"imported_{name}",
        preset=preset,
        options=ImportOptions(frame_hw=frame_hw, **options),
    )
    image_encoder = SiglipImageEncoder.from_model(siglip.to(device=device, dtype=dtype))
    text_encoder = FrozenTextEncoder.from_parts(tokenizer, text_model.to(device))
    policy = A0Policy.from_pretrained(result.output, image_encoder=image_encoder, text_encoder=text_encoder)
    policy.model.to(dtype)
    policy.eval()
    return policy, result


def synchronize(device: str) -> None:
    if device.startswith("cuda"):
        torch.cuda.synchronize()


def stream_latency(policy, batch: int, frame_hw, repeats: int, device: str) -> dict:
    """Median / best seconds of one prediction on a stream of frames (previous tokens reused)."""
    generator = torch.Generator().manual_seed(batch)
    frames = [torch.rand(batch, 3, *frame_hw, generator=generator).to(device) for _ in range(repeats + 2)]
    texts = [TASK] * batch
    previous = None
    times = []
    if device.startswith("cuda"):
        torch.cuda.reset_peak_memory_stats()
    for index, frame in enumerate(frames):
        synchronize(device)
        start = time.perf_counter()
        with torch.no_grad():
            current = policy.encode_frames(frame)
            conditions = policy.conditions_from_frame_tokens(current, previous, texts)
            waypoints = policy.sample_waypoints(conditions)
        synchronize(device)
        if index >= 2:  # the first two fill the text cache and the previous-frame tokens
            times.append(time.perf_counter() - start)
        previous = current
    assert waypoints.shape == (batch, policy.config.num_waypoints, 2)
    if device.startswith("cuda"):
        peak, kind = torch.cuda.max_memory_allocated() / 2**20, "torch.cuda.max_memory_allocated"
    else:
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux
        kind = "peak RSS of the process so far"
    return {
        "batch": batch,
        "latency_ms_median": round(statistics.median(times) * 1e3, 3),
        "latency_ms_best": round(min(times) * 1e3, 3),
        "peak_memory_mib": round(peak, 1),
        "peak_memory_kind": kind,
    }


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--reduced", action="store_true", help="CPU, tiny random models (a smoke run)")
    parser.add_argument("--device", default=None, help="cuda or cpu (default: cpu with --reduced, else cuda)")
    parser.add_argument("--dtype", default="bfloat16", choices=("bfloat16", "float32"))
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--batch-sizes", type=int, nargs="+", default=[1, 16])
    parser.add_argument("--models", nargs="+", default=["a0_1b", "a0_170m"], choices=sorted(PAPER))
    parser.add_argument(
        "--output", type=Path, default=None, help="results JSON (default: benchmarks/results/)"
    )
    args = parser.parse_args(argv)
    device = args.device or ("cpu" if args.reduced else "cuda")
    dtype = torch.bfloat16 if args.dtype == "bfloat16" else torch.float32
    frame_hw = REDUCED_FRAME_HW if args.reduced else FRAME_HW
    report = {
        "device": torch.cuda.get_device_name()
        if device.startswith("cuda")
        else f"cpu ({torch.get_num_threads()} threads)",
        "torch": torch.__version__,
        "dtype": args.dtype,
        "reduced": args.reduced,
        "frame_hw": list(frame_hw),
        "models": {},
    }
    for name in args.models:
        with tempfile.TemporaryDirectory() as work:
            policy, result = imported_policy(name, args.reduced, device, dtype, Path(work))
            entry = {
                "hidden_size": result.architecture.hidden_size,
                "depth": result.architecture.depth,
                "network_parameters": result.num_parameters,
                "runs": [],
            }
            for batch in args.batch_sizes:
                run = stream_latency(policy, batch, frame_hw, args.repeats, device)
                entry["runs"].append(run)
                print(
                    f"{name}{' (reduced)' if args.reduced else ''} batch {batch:>2}: median "
                    f"{run['latency_ms_median']:.1f} ms, best {run['latency_ms_best']:.1f} ms, peak "
                    f"{run['peak_memory_mib']:.0f} MiB ({run['peak_memory_kind']})"
                )
            report["models"][name] = entry
            del policy
    output = args.output or RESULTS / (
        "import_latency_cpu_reduced.json" if args.reduced else f"import_latency_{device.split(':')[0]}.json"
    )
    output.parent.mkdir(parents=True, exist_ok=True)
    output.write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {output}")
    return report


if __name__ == "__main__":
    main()
