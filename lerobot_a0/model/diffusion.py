"""Training noise (diffusers DDPM) and fast sampling (diffusers DPM-Solver++) for waypoints.

Waypoints live in [0, 1]; the diffusion runs on ``2 x - 1`` in [-1, 1] so that the clean signal
and the unit Gaussian noise have comparable scales.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from diffusers import DDPMScheduler, DPMSolverMultistepScheduler


def to_diffusion_space(points01: torch.Tensor) -> torch.Tensor:
    return points01 * 2.0 - 1.0


def from_diffusion_space(points: torch.Tensor) -> torch.Tensor:
    return (points + 1.0) * 0.5


def make_train_scheduler(
    num_train_timesteps: int, beta_schedule: str, prediction_type: str, clip_sample: bool
) -> DDPMScheduler:
    return DDPMScheduler(
        num_train_timesteps=num_train_timesteps,
        beta_schedule=beta_schedule,
        prediction_type=prediction_type,
        clip_sample=clip_sample,
    )


def make_sample_scheduler(
    num_train_timesteps: int, beta_schedule: str, prediction_type: str, solver_order: int
) -> DPMSolverMultistepScheduler:
    return DPMSolverMultistepScheduler(
        num_train_timesteps=num_train_timesteps,
        beta_schedule=beta_schedule,
        prediction_type=prediction_type,
        algorithm_type="dpmsolver++",
        solver_order=solver_order,
    )


def predicted_clean_sample(
    scheduler: DDPMScheduler, model_output: torch.Tensor, noisy: torch.Tensor, timesteps: torch.Tensor
) -> torch.Tensor:
    """The model's one-step estimate of the clean sample x0 from its raw output at ``timesteps``."""
    prediction_type = scheduler.config.prediction_type
    if prediction_type == "sample":
        return model_output
    alphas_cumprod = scheduler.alphas_cumprod.to(device=noisy.device, dtype=noisy.dtype)[timesteps]
    alpha = alphas_cumprod.sqrt().view(-1, *[1] * (noisy.ndim - 1))
    sigma = (1.0 - alphas_cumprod).sqrt().view(-1, *[1] * (noisy.ndim - 1))
    if prediction_type == "epsilon":
        return (noisy - sigma * model_output) / alpha
    if prediction_type == "v_prediction":
        return alpha * noisy - sigma * model_output
    raise ValueError(f"Unsupported prediction_type {prediction_type!r}.")


def training_target(
    scheduler: DDPMScheduler, clean: torch.Tensor, noise: torch.Tensor, timesteps
) -> torch.Tensor:
    prediction_type = scheduler.config.prediction_type
    if prediction_type == "sample":
        return clean
    if prediction_type == "epsilon":
        return noise
    if prediction_type == "v_prediction":
        return scheduler.get_velocity(clean, noise, timesteps)
    raise ValueError(f"Unsupported prediction_type {prediction_type!r}.")


@torch.no_grad()
def sample(
    scheduler: DPMSolverMultistepScheduler,
    denoise: Callable[[torch.Tensor, torch.Tensor], torch.Tensor],
    noise: torch.Tensor,
    num_inference_steps: int,
) -> torch.Tensor:
    """Run the solver from ``noise`` for ``num_inference_steps`` steps; ``denoise(x, t)`` returns the
    model output for the batch ``x`` at the scalar timestep tensor ``t``."""
    scheduler.set_timesteps(num_inference_steps, device=noise.device)
    x = noise
    for timestep in scheduler.timesteps:
        x = scheduler.step(denoise(x, timestep), timestep, x).prev_sample
    return x
