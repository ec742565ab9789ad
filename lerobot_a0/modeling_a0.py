"""`A0Policy`: A0's affordance diffusion transformer as a LeRobot policy.

- ``forward(batch)`` -> (loss, metrics): diffusion training on the batch's waypoint labels; the
  metrics include the waypoint MAE in pixels of the original image.
- ``predict_waypoints(batch)`` -> (B, T, 2) normalised (u, v) in [0, 1]: DPM-Solver++ sampling.
- ``select_action(batch)``: predicts waypoints when its action queue is empty, hands them to the
  configured planner (`lerobot_a0.planner`) and plays the planner's action chunk out step by step.

Batches are LeRobot's: ``observation.images.<camera>`` float (B, 3, H, W) in [0, 1] (or
(B, 2, 3, H, W) = [previous, current] from the trainer's observation delta indices), ``task`` a
list of instructions, and for training ``observation.waypoints`` / ``observation.waypoints_mask``.

How frames and waypoints meet the network follows ``config.convention``, one object chosen at
construction (`lerobot_a0.model.conventions`): the project's letterbox and [-1, 1] diffusion
space, or the official A0 code's top-left padding, SigLIP preprocessing and [0, 1] waypoints
(used by checkpoints from ``lerobot-a0-import``).
"""

from __future__ import annotations

from collections import deque
from typing import NamedTuple

import torch
from lerobot.policies.pretrained import PreTrainedPolicy
from torch import Tensor

from .configuration_a0 import A0Config
from .data.contract import (
    IMAGES_PREFIX,
    TASK,
    WAYPOINTS,
    WAYPOINTS_MASK,
    previous_image_key,
    stored_history_stride,
)
from .letterbox import Letterbox
from .model.augmentation import CropRotateAugmentation
from .model.card import render_model_card
from .model.conditioning import position_offset_tokens, split_frames
from .model.conventions import make_frame_convention
from .model.diffusion import (
    make_sample_scheduler,
    make_train_scheduler,
    predicted_clean_sample,
    sample,
    to_diffusion_space,
    training_target,
)
from .model.factory import make_image_encoder, make_network, make_text_encoder
from .model.instructions import frame_instructions
from .model.metrics import waypoint_mae_px
from .model.text import TextConditioner, mean_of_valid_tokens
from .planner import make_planner


class Conditions(NamedTuple):
    """Encoded inputs of the denoiser: text tokens and mask, image (POA) tokens, and the image
    encoder's waypoint estimates (B, K, 2) in normalised square coordinates (None without a pointer)."""

    text_tokens: Tensor
    text_mask: Tensor
    image_tokens: Tensor
    pointer: Tensor | None = None


class A0Policy(PreTrainedPolicy):
    config_class = A0Config
    name = "a0"

    def __init__(
        self,
        config: A0Config,
        dataset_stats=None,
        dataset_meta=None,
        *,
        image_encoder=None,
        text_encoder=None,
        **kwargs,
    ):
        """``image_encoder`` / ``text_encoder`` replace the encoders the config names (e.g. randomly
        initialised ones of the paper's shapes for benchmarks); by default they are built from it."""
        super().__init__(config)
        config.validate_features()
        self.config = config
        channels, height, width = config.image_shape
        if channels != 3:
            raise ValueError(f"A0 reads RGB frames: {config.image_key} has {channels} channels, expected 3.")
        # A submodule if trainable (saved in checkpoints), else held frozen outside the module tree.
        self.text = TextConditioner(
            text_encoder or make_text_encoder(config),
            config.text_cache_size,
            add_special_tokens=config.text_add_special_tokens,
        )
        self.image_encoder = (
            image_encoder if image_encoder is not None else make_image_encoder(config, self.text.token_dim)
        )
        self.model = make_network(
            config,
            text_dim=self.text.token_dim,
            image_dim=self.image_encoder.token_dim,
            image_grid=self.image_encoder.grid,
        )
        if config.freeze_image_encoder and isinstance(self.image_encoder, torch.nn.Module):
            self.image_encoder.requires_grad_(False)
        self.letterbox = Letterbox(height, width, self.image_encoder.input_size)
        # How frames and waypoints meet the network: the project's letterbox or the official code's.
        self.frame_convention = make_frame_convention(config.convention, self.image_encoder, self.letterbox)
        self.augmentation = CropRotateAugmentation(
            config.augment_crop_prob,
            config.augment_crop_scale,
            config.augment_rotation_prob,
            config.augment_max_rotation_degrees,
        )
        self.train_scheduler = make_train_scheduler(
            config.num_train_timesteps, config.beta_schedule, config.prediction_type, config.clip_sample
        )
        self.sample_scheduler = make_sample_scheduler(
            config.num_train_timesteps, config.beta_schedule, config.prediction_type, config.solver_order
        )
        self.planner = make_planner(config.planner, **config.planner_kwargs)
        _check_stored_history(config, dataset_meta)
        self.last_waypoints: Tensor | None = None
        self.reset()

    # LeRobot policy API -----------------------------------------------------------------------

    def get_optim_params(self) -> list[Tensor]:
        return [parameter for parameter in self.parameters() if parameter.requires_grad]

    def train(self, mode: bool = True):
        super().train(mode)
        if self.config.freeze_image_encoder and isinstance(self.image_encoder, torch.nn.Module):
            self.image_encoder.eval()  # fixed: no statistics or dropout change either
        return self

    def reset(self) -> None:
        """Start a new episode: forget queued actions and past frames, reset the planner."""
        self._action_queue: deque[Tensor] = deque()
        self._frames: deque[Tensor] = deque(maxlen=self.config.history_stride + 1)
        self.planner.reset()

    @property
    def queued_actions(self) -> int:
        """Actions of the current plan not yet returned by `select_action` (0: the next call plans)."""
        return len(self._action_queue)

    def forward(self, batch: dict, reduction: str = "mean") -> tuple[Tensor, dict]:
        """Diffusion loss on the batch's waypoint labels: a scalar (``reduction="mean"``, averaged
        over supervised elements) or per-sample losses (``"none"``), and logging metrics."""
        if reduction not in ("mean", "none"):
            raise ValueError(f"reduction must be 'mean' or 'none', got {reduction!r}.")
        images = self._images(batch, training=True)
        texts = self._instructions(batch, len(images))
        if self.training:
            texts = frame_instructions(texts, self.config.augment_instruction_framing_prob)
        waypoints, mask = self._labels(batch)
        current, previous = split_frames(images, batch.get(f"{self.config.image_key}_is_pad"))
        if self.training and self.augmentation.enabled:
            frames, waypoints = self.augmentation(torch.stack([previous, current], dim=1), waypoints, mask)
            previous, current = frames.unbind(dim=1)
        if self.training and self.config.previous_frame_blank_prob + self.config.previous_frame_drop_prob > 0:
            previous = self._drop_previous_frames(current, previous)
        conditions = self._conditioning(current, previous, texts)

        clean = self.frame_convention.to_model_space(waypoints)
        noise = torch.randn_like(clean)
        timesteps = torch.randint(0, self.config.num_train_timesteps, (len(clean),), device=clean.device)
        noisy = self.train_scheduler.add_noise(clean, noise, timesteps)
        # Unsupervised waypoints carry no label: their input slots hold pure noise, so nothing about
        # a padded label can reach the prediction of the supervised ones.
        noisy = torch.where(mask[..., None] > 0, noisy, noise)
        output = self._denoise(noisy, timesteps, conditions)

        target = training_target(self.train_scheduler, clean, noise, timesteps)
        weights = self._waypoint_weights(mask)  # (B, T), zero where unsupervised
        squared_error = ((output - target) ** 2).sum(dim=-1)  # (B, T), both coordinates
        if reduction == "none":
            loss = (squared_error * weights).sum(dim=1) / (2 * weights.sum(dim=1)).clamp_min(1e-8)
        else:
            loss = (squared_error * weights).sum() / (2 * weights.sum()).clamp_min(1e-8)
        diffusion_loss, pointer_loss = loss, None
        if conditions.pointer is not None:
            pointer_loss = self._pointer_loss(conditions.pointer, waypoints, mask, reduction)
            loss = loss + self.config.contact_pointer_loss_weight * pointer_loss

        with torch.no_grad():
            estimate = predicted_clean_sample(self.train_scheduler, output.detach(), noisy, timesteps)
            estimate_uv = self.frame_convention.from_model_space(estimate).clamp(0.0, 1.0)
            _, height, width = self.config.image_shape
            mae, first_mae = waypoint_mae_px(estimate_uv, waypoints, mask, width, height)
        metrics = {
            "waypoint_mse": float(diffusion_loss.detach().mean()),
            **({"pointer_l1": float(pointer_loss.detach().mean())} if pointer_loss is not None else {}),
            "waypoint_mae_px": float(mae),
            "first_point_mae_px": float(first_mae),
        }
        return loss, metrics

    def _pointer_loss(self, pointer: Tensor, waypoints: Tensor, mask: Tensor, reduction: str) -> Tensor:
        """L1 of the image encoder's waypoint estimates in the square input's normalised coordinates:
        the contact's in full plus the mean over the supervised later waypoints it estimates. The
        contact keeps its own weight: an equal share per waypoint lowered first-frame contact hits
        on place_object from 92 % to 68 % (docs/closed_loop.md)."""
        count = pointer.shape[1]
        error = (pointer - self.letterbox.to_square(waypoints[:, :count])).abs().sum(dim=-1)  # (B, K)
        per_sample = error[:, 0] * mask[:, 0]
        if count > 1:
            later = mask[:, 1:count]
            per_sample = per_sample + (error[:, 1:] * later).sum(dim=1) / later.sum(dim=1).clamp_min(1.0)
        return per_sample if reduction == "none" else per_sample.mean()

    @torch.no_grad()
    def predict_waypoints(self, batch: dict, noise: Tensor | None = None) -> Tensor:
        """Waypoints (B, T, 2), normalised (u, v) of the original frame, clamped to [0, 1].

        A single-frame batch is its own previous frame; a (B, 2, C, H, W) batch is [previous,
        current]. ``noise`` (B, T, 2) fixes the sampler's starting point (default: fresh Gaussian).
        """
        images = self._images(batch)
        texts = self._instructions(batch, len(images))
        current, previous = split_frames(images, batch.get(f"{self.config.image_key}_is_pad"))
        waypoints = self.sample_waypoints(self._conditioning(current, previous, texts), noise=noise)
        self.last_waypoints = waypoints
        return waypoints

    @torch.no_grad()
    def sample_waypoints(self, conditions: Conditions, noise: Tensor | None = None) -> Tensor:
        """The solver loop on already encoded conditions: (B, T, 2) (u, v) of the original frame."""
        image_tokens = conditions.image_tokens
        shape = (len(image_tokens), self.config.num_waypoints, 2)
        if noise is None:
            noise = torch.randn(shape, device=image_tokens.device)
        elif tuple(noise.shape) != shape:
            raise ValueError(f"noise must have shape {shape}, got {tuple(noise.shape)}.")

        def denoise(x: Tensor, timestep: Tensor) -> Tensor:
            return self._denoise(x, timestep.to(x.device).reshape(1), conditions)

        points = sample(
            self.sample_scheduler, denoise, noise.to(image_tokens.device), self.config.num_inference_steps
        )
        return self.frame_convention.from_model_space(points).clamp(0.0, 1.0)

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict, noise: Tensor | None = None) -> Tensor:
        """Waypoints through the planner: actions (B, n_steps, action_dim)."""
        actions = self.planner.plan(self.predict_waypoints(batch, noise=noise), batch)
        if actions.ndim != 3:
            raise ValueError(
                f"Planner {self.config.planner!r} returned actions of shape {tuple(actions.shape)}; it must "
                "return (B, n_steps, action_dim)."
            )
        return actions

    @torch.no_grad()
    def select_action(self, batch: dict, noise: Tensor | None = None) -> Tensor:
        """One action per call. Remembers the episode's frames, so the previous frame is
        ``history_stride`` calls back (the current frame until the episode is that long)."""
        key = self.config.image_key
        images = self._images(batch)
        if images.ndim != 4:
            raise ValueError(
                f"select_action takes one frame per call: {key} must be (B, C, H, W), got "
                f"{tuple(images.shape)}."
            )
        self._frames.append(images)
        previous = self._frames[0] if len(self._frames) == self._frames.maxlen else images
        if not self._action_queue:
            history = {**batch, key: torch.stack([previous, images], dim=1)}
            history.pop(f"{key}_is_pad", None)
            chunk = self.predict_action_chunk(history, noise=noise)
            self._action_queue.extend(chunk.transpose(0, 1))
        return self._action_queue.popleft()

    def generate_model_card(self, dataset_repo_id, model_type, license, tags, cfg=None, dataset_meta=None):
        return render_model_card(
            self.config,
            dataset_repo_id,
            license=license,
            tags=tags,
            train_config=cfg,
            dataset_meta=dataset_meta,
        )

    # Internals --------------------------------------------------------------------------------

    def _images(self, batch: dict, training: bool = False) -> Tensor:
        """The camera's frames: (B, C, H, W), or (B, 2, C, H, W) = [previous, current] from the
        trainer's delta indices or from the dataset's stored previous frames."""
        key = self.config.image_key
        stored = self.config.previous_frame_source == "stored" and self.config.uses_previous_frame
        previous_key = previous_image_key(key)
        if stored and (previous_key in batch or training):
            if previous_key not in batch:
                raise KeyError(
                    f"previous_frame_source='stored': the batch has no {previous_key!r}. Train on a dataset "
                    "written with --history-stride, or set --policy.previous_frame_source=delta."
                )
            current = self._checked_frames(key, batch.get(key), batch)
            return torch.stack(
                [self._checked_frames(previous_key, batch[previous_key], batch), current], dim=1
            )
        return self._checked_frames(key, batch.get(key), batch)

    def _checked_frames(self, key: str, images: Tensor | None, batch: dict | None = None) -> Tensor:
        if images is None:
            cameras = sorted(k for k in batch if k.startswith(IMAGES_PREFIX))
            raise KeyError(f"A0 needs camera frames at {key!r}; the batch has {cameras or 'no images'}.")
        expected = self.config.image_shape
        shape = tuple(images.shape[-3:])
        if images.ndim not in (4, 5) or (shape != expected and not self.frame_convention.accepts(shape)):
            raise ValueError(
                f"{key}: expected frames of shape {expected} (channels, height, width) as in the policy's "
                "input features (or of any size with that aspect ratio), with a leading batch (and "
                f"optionally frame) axis; got {tuple(images.shape)}. Resize the frames to "
                f"{expected[2]}x{expected[1]} (width x height) or train a policy on frames of this size."
            )
        if not torch.is_floating_point(images):
            raise ValueError(
                f"{key}: expected float frames in [0, 1], got dtype {images.dtype}; divide uint8 frames by "
                "255."
            )
        return images

    @staticmethod
    def _instructions(batch: dict, batch_size: int) -> list[str]:
        texts = batch.get(TASK)
        if texts is None:
            raise ValueError(
                "A0 needs a language instruction: the batch has no 'task'. Pass batch['task'] = [one "
                "instruction per sample] (LeRobot datasets and envs provide it)."
            )
        if isinstance(texts, str):
            texts = [texts] * batch_size
        texts = list(texts)
        if len(texts) != batch_size:
            raise ValueError(
                f"batch['task'] has {len(texts)} instructions for a batch of {batch_size} frames."
            )
        empty = [i for i, text in enumerate(texts) if not isinstance(text, str) or not text.strip()]
        if empty:
            raise ValueError(
                "A0 needs a non-empty instruction for every sample; batch['task'] is empty at indices "
                f"{empty}."
            )
        return texts

    def _labels(self, batch: dict) -> tuple[Tensor, Tensor]:
        if WAYPOINTS not in batch:
            raise KeyError(
                f"A0 trains on waypoint labels: the batch has no {WAYPOINTS!r}. Use a dataset in the A0 data "
                "contract (lerobot_a0.data)."
            )
        waypoints = batch[WAYPOINTS]
        mask = batch.get(WAYPOINTS_MASK)
        if mask is None:
            mask = torch.ones(waypoints.shape[:-1], device=waypoints.device)
        if (
            waypoints.ndim == 4
        ):  # (B, frames, T, 2) from the observation delta indices: label of the current frame
            waypoints, mask = waypoints[:, -1], mask[:, -1]
        expected = (self.config.num_waypoints, 2)
        if tuple(waypoints.shape[1:]) != expected:
            raise ValueError(f"{WAYPOINTS}: expected (B, {expected[0]}, 2), got {tuple(waypoints.shape)}.")
        bad = (~torch.isfinite(waypoints)).flatten(1).any(dim=1)
        if bad.any():
            raise ValueError(
                f"{WAYPOINTS} holds NaN or inf in batch samples {bad.nonzero().flatten().tolist()}; repair "
                "or drop these labels (lerobot_a0.data.validate_waypoints rejects them when a dataset is "
                "written)."
            )
        return waypoints.float(), mask.float()

    def _waypoint_weights(self, mask: Tensor) -> Tensor:
        weight = self.config.contact_point_weight
        if weight is None or mask.shape[1] == 1:
            return mask
        per_index = torch.full((mask.shape[1],), (1.0 - weight) / (mask.shape[1] - 1), device=mask.device)
        per_index[0] = weight
        return mask * per_index

    def _drop_previous_frames(self, current: Tensor, previous: Tensor) -> Tensor:
        """Training only: hide the motion cue in some samples (a flat blank, or the current frame as
        at an episode start) so that the model also learns to find the object from the words."""
        draw = torch.rand(len(current), device=current.device)
        blank = draw < self.config.previous_frame_blank_prob
        drop = ~blank & (draw < self.config.previous_frame_blank_prob + self.config.previous_frame_drop_prob)
        blank_frames = self.frame_convention.blank(previous)
        previous = torch.where(blank.view(-1, 1, 1, 1), blank_frames, previous)
        return torch.where(drop.view(-1, 1, 1, 1), current, previous)

    def _conditioning(self, current: Tensor, previous: Tensor, texts: list[str]) -> Conditions:
        text_tokens, text_mask = self.text(texts, current.device)
        pooled = mean_of_valid_tokens(text_tokens, text_mask)
        if not self.config.uses_previous_frame:  # POA off, current frame alone
            tokens, pointer = self.frame_convention.encode(current, pooled)
            return Conditions(text_tokens, text_mask, position_offset_tokens(tokens, None), pointer)
        if previous is current:  # a single frame is its own previous frame: encode it once
            current_tokens, pointer = self.frame_convention.encode(current, pooled)
            previous_tokens = current_tokens
        else:
            tokens, pointer = self.frame_convention.encode(torch.cat([current, previous]), pooled)
            current_tokens, previous_tokens = tokens.split(len(current))
            pointer = pointer[: len(current)] if pointer is not None else None  # the current frame's
        image_tokens = self._frame_pair_tokens(current_tokens, previous_tokens)
        return Conditions(text_tokens, text_mask, image_tokens, pointer)

    def _frame_pair_tokens(self, current_tokens: Tensor, previous_tokens: Tensor) -> Tensor:
        if self.config.use_position_offset_attention:
            return position_offset_tokens(current_tokens, previous_tokens)
        # the official ablation without POA: both raw frames, [enc(I_prev) ; enc(I_t)]
        return torch.cat([previous_tokens, current_tokens], dim=1)

    @torch.no_grad()
    def encode_frames(self, frames: Tensor) -> Tensor:
        """Image tokens (B, N, D) of (B, C, H, W) frames in [0, 1], in the policy's convention.

        With `conditions_from_frame_tokens`, a stream of frames needs one encoder pass per frame:
        the tokens of this call's frame are the next call's previous-frame tokens. Encoders that
        read the instruction (``conv_text_film``) cannot be used this way.
        """
        if getattr(self.image_encoder, "text_conditioned", False):
            raise ValueError(
                "encode_frames needs an image encoder that does not read the instruction; this policy's "
                "conv encoder is FiLM-conditioned on the text (conv_text_film): use predict_waypoints."
            )
        frames = self._checked_frames(self.config.image_key, frames)
        tokens, _ = self.frame_convention.encode(frames, None)
        return tokens

    @torch.no_grad()
    def conditions_from_frame_tokens(
        self, current_tokens: Tensor, previous_tokens: Tensor | None, texts: list[str]
    ) -> Conditions:
        """The denoiser's conditions from already encoded frames (`encode_frames`); a missing
        previous frame is the current one, as at an episode start."""
        text_tokens, text_mask = self.text(
            self._instructions({TASK: texts}, len(current_tokens)), current_tokens.device
        )
        if not self.config.uses_previous_frame:
            return Conditions(text_tokens, text_mask, current_tokens)
        previous_tokens = current_tokens if previous_tokens is None else previous_tokens
        return Conditions(text_tokens, text_mask, self._frame_pair_tokens(current_tokens, previous_tokens))

    def _denoise(self, noisy: Tensor, timesteps: Tensor, conditions: Conditions) -> Tensor:
        pointer = None if conditions.pointer is None else to_diffusion_space(conditions.pointer)
        return self.model(
            noisy,
            timesteps,
            conditions.text_tokens,
            conditions.text_mask,
            conditions.image_tokens,
            pointer=pointer,
        )

    @property
    def num_trainable_parameters(self) -> int:
        return sum(p.numel() for p in self.parameters() if p.requires_grad)

    def network_parameter_count(self) -> int:
        """Parameters of the transformer and its adaptors (encoders excluded)."""
        return sum(p.numel() for p in self.model.parameters())


def _check_stored_history(config: A0Config, dataset_meta) -> None:
    """A dataset's stored previous frames must be the ones the policy looks back to."""
    if config.previous_frame_source != "stored" or dataset_meta is None or not config.uses_previous_frame:
        return
    stride = stored_history_stride(dataset_meta.features, config.image_key)
    if stride is not None and stride != config.history_stride:
        raise ValueError(
            f"The dataset stores previous frames {stride} steps back but "
            f"history_stride={config.history_stride}; set --policy.history_stride={stride} or record with "
            f"--history-stride {config.history_stride}."
        )
