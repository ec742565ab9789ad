"""An independent re-statement of the official A0 network, for the import tests.

Written from the official code's math (CloudEngineHub/A0, models/dit/*.py and models/runner.py
with timm 1.0.3), not from this project's modules: the official key names and tensor layouts
(bf16, (1, N, H) position embeddings, fused ``qkv`` / ``kv``), timm 1.0.3's RmsNorm (divides by the
unbiased variance), the ``[cos | sin]`` timestep features computed in float32, explicit softmax
attention, the FinalLayer, and the DPM-Solver++ loop of ``conditional_sample``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import torch
import torch.nn.functional as F  # noqa: N812
from diffusers import DPMSolverMultistepScheduler

ADAPTOR_LAYERS = {"lang_adaptor": 2, "img_adaptor": 2, "state_adaptor": 3}


def official_shapes(
    *,
    hidden: int,
    depth: int,
    text_dim: int,
    image_dim: int,
    image_tokens: int,
    max_text_tokens: int = 1024,
    horizon: int = 5,
    point_dim: int = 2,
) -> dict[str, tuple[int, ...]]:
    """Every key of the official state dict with its shape (the official module tree)."""
    shapes: dict[str, tuple[int, ...]] = {
        "model.x_pos_embed": (1, horizon + 1, hidden),
        "model.lang_cond_pos_embed": (1, max_text_tokens, hidden),
        "model.img_cond_pos_embed": (1, image_tokens, hidden),
        "model.t_embedder.mlp.0.weight": (hidden, 256),
        "model.t_embedder.mlp.0.bias": (hidden,),
        "model.t_embedder.mlp.2.weight": (hidden, hidden),
        "model.t_embedder.mlp.2.bias": (hidden,),
    }

    def linear(name: str, fan_in: int, fan_out: int) -> None:
        shapes[f"{name}.weight"] = (fan_out, fan_in)
        shapes[f"{name}.bias"] = (fan_out,)

    for i in range(depth):
        block = f"model.blocks.{i}"
        shapes[f"{block}.norm1.weight"] = (hidden,)
        linear(f"{block}.attn.qkv", hidden, 3 * hidden)
        linear(f"{block}.attn.proj", hidden, hidden)
        linear(f"{block}.cross_attn.q", hidden, hidden)
        linear(f"{block}.cross_attn.kv", hidden, 2 * hidden)
        linear(f"{block}.cross_attn.proj", hidden, hidden)
        shapes[f"{block}.norm2.weight"] = (hidden,)
        linear(f"{block}.ffn.fc1", hidden, hidden)
        linear(f"{block}.ffn.fc2", hidden, hidden)
        shapes[f"{block}.norm3.weight"] = (hidden,)
    shapes["model.final_layer.norm_final.weight"] = (hidden,)
    linear("model.final_layer.ffn_final.fc1", hidden, hidden)
    linear("model.final_layer.ffn_final.fc2", hidden, point_dim)
    for prefix, in_features in (
        ("lang_adaptor", text_dim),
        ("img_adaptor", image_dim),
        ("state_adaptor", point_dim),
    ):
        for layer in range(ADAPTOR_LAYERS[prefix]):
            linear(f"{prefix}.{2 * layer}", in_features if layer == 0 else hidden, hidden)
    return shapes


def add_qk_norms(shapes: dict[str, tuple[int, ...]], depth: int, head_dim: int) -> dict[str, tuple[int, ...]]:
    """The per-head query / key RmsNorms of both attentions of every block."""
    for i in range(depth):
        for attention in ("attn", "cross_attn"):
            for norm in ("q_norm", "k_norm"):
                shapes[f"model.blocks.{i}.{attention}.{norm}.weight"] = (head_dim,)
    return shapes


def official_layout(
    *, hidden: int, depth: int, heads: int, text_dim: int, image_dim: int, image_tokens: int, **sizes
) -> dict[str, tuple[int, ...]]:
    shapes = official_shapes(
        hidden=hidden, depth=depth, text_dim=text_dim, image_dim=image_dim, image_tokens=image_tokens, **sizes
    )
    return add_qk_norms(shapes, depth, hidden // heads)


def random_official_state_dict(shapes: dict[str, tuple[int, ...]], seed: int = 0) -> dict[str, torch.Tensor]:
    """bf16 tensors of the official layout, scaled so activations stay O(1) through the network."""
    generator = torch.Generator().manual_seed(seed)
    state = {}
    for key, shape in shapes.items():
        noise = torch.randn(shape, generator=generator)
        if key.endswith("_pos_embed"):
            value = 0.5 * noise
        elif "norm" in key.split(".")[-2]:
            value = 1.0 + 0.2 * noise
        elif key.endswith(".bias"):
            value = 0.1 * noise
        else:
            value = noise / math.sqrt(shape[1])
        state[key] = value.to(torch.bfloat16)
    return state


def meta_official_state_dict(shapes: dict[str, tuple[int, ...]]) -> dict[str, torch.Tensor]:
    return {key: torch.empty(shape, dtype=torch.bfloat16, device="meta") for key, shape in shapes.items()}


# The official forward pass, in float32 ---------------------------------------------------------


def timm103_rms_norm(x: torch.Tensor, weight: torch.Tensor, eps: float = 1e-6) -> torch.Tensor:
    return x * torch.rsqrt(torch.var(x, dim=-1, keepdim=True) + eps) * weight


class OfficialReference:
    """The official DiT + adaptors on a state dict (cast to float32)."""

    def __init__(self, state_dict: dict[str, torch.Tensor], num_heads: int):
        self.sd = {key: value.float() for key, value in state_dict.items()}
        self.num_heads = num_heads
        self.depth = 1 + max(int(key.split(".")[2]) for key in self.sd if key.startswith("model.blocks."))
        self.horizon = self.sd["model.x_pos_embed"].shape[1] - 1

    def linear(self, x: torch.Tensor, name: str) -> torch.Tensor:
        return x @ self.sd[f"{name}.weight"].T + self.sd[f"{name}.bias"]

    def norm(self, x: torch.Tensor, name: str) -> torch.Tensor:
        return timm103_rms_norm(x, self.sd[f"{name}.weight"])

    def adaptor(self, x: torch.Tensor, prefix: str) -> torch.Tensor:
        x = self.linear(x, f"{prefix}.0")
        for layer in range(1, ADAPTOR_LAYERS[prefix]):
            x = self.linear(F.gelu(x, approximate="tanh"), f"{prefix}.{2 * layer}")
        return x

    @staticmethod
    def timestep_features(t: torch.Tensor, dim: int = 256, max_period: float = 10000.0) -> torch.Tensor:
        half = dim // 2
        freqs = torch.exp(-math.log(max_period) * torch.arange(start=0, end=half, dtype=torch.float32) / half)
        args = t[:, None].float() * freqs[None]
        return torch.cat([torch.cos(args), torch.sin(args)], dim=-1)

    def attention(self, x, name, context=None, mask=None):
        batch, length, channels = x.shape
        head_dim = channels // self.num_heads
        if context is None:
            qkv = self.linear(x, f"{name}.qkv").reshape(batch, length, 3, self.num_heads, head_dim)
            q, k, v = qkv.permute(2, 0, 3, 1, 4).unbind(0)
        else:
            q = (
                self.linear(x, f"{name}.q")
                .reshape(batch, length, self.num_heads, head_dim)
                .permute(0, 2, 1, 3)
            )
            kv = self.linear(context, f"{name}.kv").reshape(
                batch, context.shape[1], 2, self.num_heads, head_dim
            )
            k, v = kv.permute(2, 0, 3, 1, 4).unbind(0)
        q, k = self.norm(q, f"{name}.q_norm"), self.norm(k, f"{name}.k_norm")
        scores = (q * head_dim**-0.5) @ k.transpose(-2, -1)
        if mask is not None:
            scores = scores.masked_fill(~mask.reshape(batch, 1, 1, -1), float("-inf"))
        out = scores.softmax(dim=-1) @ v
        return self.linear(out.permute(0, 2, 1, 3).reshape(batch, length, channels), f"{name}.proj")

    def denoise(self, noisy, t, lang_tokens, lang_mask, img_tokens):
        """The runner's adaptors + DiT.forward: (B, T, 2) model output."""
        lang = (
            self.adaptor(lang_tokens, "lang_adaptor")
            + self.sd["model.lang_cond_pos_embed"][:, : lang_tokens.shape[1]]
        )
        img = self.adaptor(img_tokens, "img_adaptor") + self.sd["model.img_cond_pos_embed"]
        x = self.adaptor(noisy, "state_adaptor")
        t_emb = self.linear(
            F.silu(self.linear(self.timestep_features(t), "model.t_embedder.mlp.0")), "model.t_embedder.mlp.2"
        )[:, None]
        if t_emb.shape[0] == 1:
            t_emb = t_emb.expand(x.shape[0], -1, -1)
        x = torch.cat([t_emb, x], dim=1) + self.sd["model.x_pos_embed"]
        for i in range(self.depth):
            block = f"model.blocks.{i}"
            context, mask = (lang, lang_mask) if i % 2 == 0 else (img, None)
            x = x + self.attention(self.norm(x, f"{block}.norm1"), f"{block}.attn")
            x = x + self.attention(self.norm(x, f"{block}.norm2"), f"{block}.cross_attn", context, mask)
            h = self.linear(self.norm(x, f"{block}.norm3"), f"{block}.ffn.fc1")
            x = x + self.linear(F.gelu(h, approximate="tanh"), f"{block}.ffn.fc2")
        x = self.norm(x, "model.final_layer.norm_final")
        x = self.linear(
            F.gelu(self.linear(x, "model.final_layer.ffn_final.fc1"), approximate="tanh"),
            "model.final_layer.ffn_final.fc2",
        )
        return x[:, -self.horizon :]

    def sample(self, noise, lang_tokens, lang_mask, img_tokens, steps: int = 5):
        """``conditional_sample``: DPM-Solver++ with the official scheduler settings."""
        scheduler = DPMSolverMultistepScheduler(
            num_train_timesteps=1000, beta_schedule="squaredcos_cap_v2", prediction_type="sample"
        )
        scheduler.set_timesteps(steps)
        x = noise
        for t in scheduler.timesteps:
            output = self.denoise(x, t.unsqueeze(-1), lang_tokens, lang_mask, img_tokens)
            x = scheduler.step(output, t, x).prev_sample
        return x


# Files ----------------------------------------------------------------------------------------------


def save_tiny_encoders(root: Path) -> Path:
    """Tiny random SigLIP (28 px input, 14 px patches: 2 x 2 tokens of 16-d) and Qwen2 (24-d, with
    the packaged MiniLM tokenizer) saved with save_pretrained under ``root``."""
    from transformers import AutoTokenizer, Qwen2Config, Qwen2Model, SiglipVisionConfig, SiglipVisionModel

    from lerobot_a0.model.text import packaged_minilm_path

    torch.manual_seed(0)
    SiglipVisionModel(
        SiglipVisionConfig(
            hidden_size=16,
            intermediate_size=32,
            num_hidden_layers=1,
            num_attention_heads=2,
            image_size=28,
            patch_size=14,
        )
    ).save_pretrained(root / "siglip")
    Qwen2Model(
        Qwen2Config(
            vocab_size=30522,
            hidden_size=24,
            intermediate_size=32,
            num_hidden_layers=1,
            num_attention_heads=2,
            num_key_value_heads=1,
            max_position_embeddings=64,
        )
    ).save_pretrained(root / "qwen")
    AutoTokenizer.from_pretrained(packaged_minilm_path()).save_pretrained(root / "qwen")
    return root


def write_official_folder(folder: Path, state_dict: dict, config: dict | None = None) -> Path:
    """An official checkpoint folder: ``torch.save``d pytorch_model.bin (+ config.json)."""
    folder.mkdir(parents=True)
    torch.save(state_dict, folder / "pytorch_model.bin")
    if config is not None:
        (folder / "config.json").write_text(json.dumps(config))
    return folder
