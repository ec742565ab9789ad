"""Latency of one full A0 waypoint prediction (5 DPM-Solver++ steps) and parameter counts.

    HF_HUB_OFFLINE=1 python benchmarks/bench_policy.py [--repeats 5] [--skip-170m]

- ``a0_tiny``: the real preset (trainable CNN, packaged all-MiniLM-L6-v2), random weights.
- ``a0_170m``: the paper's transformer (hidden 1024, depth 14) with random weights, and encoders
  of the paper's token shapes with random weights, because the real ones cannot be downloaded
  here: a SigLIP so400m-patch14-384 vision tower (27 layers, 1152-d, 729 tokens per frame; it runs
  on both frames of every prediction, so it is in the latency) and a 1-layer Qwen2-shaped text model
  giving 3584-d tokens (text embeddings are cached per instruction, so after the first call the text
  encoder is not in the latency; Qwen2.5-7B itself would need ~30 GB in fp32).

Everything runs in fp32 at batch size 1 on the CPU; each latency is the median of ``--repeats``
predictions after one warm-up prediction (which also fills the text cache).
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("HF_HUB_OFFLINE", "1")

import torch  # noqa: E402


def policy_features(height: int, width: int):
    from lerobot.utils.feature_utils import dataset_to_policy_features

    from lerobot_a0.data.contract import waypoint_features

    return dataset_to_policy_features(waypoint_features({"front": (height, width)}))


def paper_shaped_encoders():
    """Random-weight encoders with the paper's token shapes (see the module docstring)."""
    from transformers import AutoTokenizer, Qwen2Config, Qwen2Model, SiglipVisionConfig, SiglipVisionModel

    from lerobot_a0.model.text import FrozenTextEncoder, packaged_minilm_path
    from lerobot_a0.model.vision import SiglipImageEncoder

    siglip = SiglipVisionModel(
        SiglipVisionConfig(
            hidden_size=1152,
            intermediate_size=4304,
            num_hidden_layers=27,
            num_attention_heads=16,
            image_size=384,
            patch_size=14,
        )
    )
    qwen_shaped = Qwen2Model(
        Qwen2Config(
            vocab_size=30522,
            hidden_size=3584,
            intermediate_size=1024,
            num_hidden_layers=1,
            num_attention_heads=28,
            num_key_value_heads=4,
            max_position_embeddings=1024,
        )
    )
    tokenizer = AutoTokenizer.from_pretrained(packaged_minilm_path())
    return SiglipImageEncoder.from_model(siglip), FrozenTextEncoder.from_parts(tokenizer, qwen_shaped)


def latency(policy, height: int, width: int, repeats: int) -> tuple[float, float]:
    batch = {
        "observation.images.front": torch.rand(1, 2, 3, height, width),  # [previous, current]
        "task": ["push the red square to the left"],
    }
    policy.eval()
    policy.predict_waypoints(batch)  # warm-up; fills the text cache
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        policy.predict_waypoints(batch)
        times.append(time.perf_counter() - start)
    return statistics.median(times), min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument(
        "--skip-170m", action="store_true", help="only a0_tiny (the 170M run needs ~3 GB and minutes)"
    )
    args = parser.parse_args()

    from lerobot_a0.configuration_a0 import A0_PRESETS, A0Config
    from lerobot_a0.model.parameters import count_network_parameters
    from lerobot_a0.modeling_a0 import A0Policy

    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads, fp32, batch 1, CPU")
    print("parameters (transformer + adaptors, encoders excluded, counted on the meta device):")
    for name in A0_PRESETS:
        print(f"  {name:8s} {count_network_parameters(A0Config.from_preset(name, device='cpu')):>14,d}")

    torch.manual_seed(0)
    tiny = A0Policy(A0Config.from_preset("a0_tiny", device="cpu", input_features=policy_features(64, 64)))
    median, best = latency(tiny, 64, 64, args.repeats)
    print(
        f"a0_tiny  one prediction ({tiny.config.num_inference_steps} solver steps): median "
        f"{median * 1e3:.1f} ms, best {best * 1e3:.1f} ms"
    )

    if not args.skip_170m:
        image_encoder, text_encoder = paper_shaped_encoders()
        config = A0Config.from_preset(
            "a0_170m",
            device="cpu",
            encoder_dtype="float32",
            dtype="float32",
            input_features=policy_features(480, 640),
        )
        policy = A0Policy(config, image_encoder=image_encoder, text_encoder=text_encoder)
        median, best = latency(policy, 480, 640, args.repeats)
        print(
            f"a0_170m  one prediction ({config.num_inference_steps} solver steps, 640x480 frames, SigLIP on "
            f"both frames included): median {median:.2f} s, best {best:.2f} s"
        )
        tokens = policy._conditioning(
            torch.rand(1, 3, 480, 640), torch.rand(1, 3, 480, 640), ["push the red square"]
        )
        start = time.perf_counter()
        for _ in range(args.repeats):
            with torch.no_grad():
                policy.sample_waypoints(tokens)
        print(
            "a0_170m  transformer only (5 solver steps on cached encoder tokens): "
            f"{(time.perf_counter() - start) / args.repeats * 1e3:.0f} ms"
        )


if __name__ == "__main__":
    main()
