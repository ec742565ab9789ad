"""LeRobot's baselines as the benchmarks train them on CPU: the ``lerobot-train`` arguments that
size a policy for a few thousand CPU steps and that nothing downloads for."""

from __future__ import annotations

# Small U-Net, no pretrained backbone (nothing downloads), group norm in place of the batch norm a
# from-scratch backbone would need. DDIM with 10 steps at inference: a chunk of 8 actions costs 10
# U-Net passes instead of 100.
CPU_DIFFUSION = [
    "--policy.type=diffusion",
    "--policy.down_dims=[64,128,256]",
    "--policy.pretrained_backbone_weights=null",
    "--policy.use_group_norm=true",
    "--policy.noise_scheduler_type=DDIM",
    "--policy.num_inference_steps=10",
    "--num_workers=0",
]
CROP_FRACTION = 0.875  # LeRobot's own diffusion recipe crops 84 of 96 px


def diffusion_arguments(frame_size: int) -> list[str]:
    """`CPU_DIFFUSION` with the random crop sized to ``frame_size`` px frames."""
    crop = round(frame_size * CROP_FRACTION)
    return [*CPU_DIFFUSION, f"--policy.crop_shape=[{crop},{crop}]"]
