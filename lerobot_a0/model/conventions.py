"""How frames and waypoints meet the network: one object per ``A0Config.convention``.

`A0Policy` picks one in ``__init__`` (`make_frame_convention`) and calls the same five methods
whatever the convention:

- ``blank(frames)``: the flat previous frame that hides the motion cue in training;
- ``accepts(shape)``: whether frames of another (C, H, W) than the policy's give a valid input;
- ``encode(images, pooled_text)``: image tokens (and the pointer's estimates, if any);
- ``to_model_space(waypoints)`` / ``from_model_space(points)``: (u, v) of the original frame to
  the space the network diffuses in and back, exactly.
"""

from __future__ import annotations

from typing import Protocol

from torch import Tensor

from lerobot_a0.letterbox import Letterbox

from .conditioning import blank_like
from .diffusion import from_diffusion_space, to_diffusion_space
from .official import OfficialFramePreprocessor, uniform_blank


class FrameConvention(Protocol):
    def blank(self, frames: Tensor) -> Tensor: ...

    def accepts(self, shape: tuple[int, int, int]) -> bool: ...

    def encode(self, images: Tensor, pooled_text: Tensor | None) -> tuple[Tensor, Tensor | None]: ...

    def to_model_space(self, waypoints: Tensor) -> Tensor: ...

    def from_model_space(self, points: Tensor) -> Tensor: ...


class LetterboxConvention:
    """The project's convention: frames letterboxed onto the encoder's square input, waypoints
    mapped into that square and diffused in [-1, 1], a blank frame of each frame's mean color."""

    def __init__(self, image_encoder, letterbox: Letterbox):
        self.image_encoder = image_encoder
        self.letterbox = letterbox

    def blank(self, frames: Tensor) -> Tensor:
        return blank_like(frames)

    def accepts(self, shape: tuple[int, int, int]) -> bool:
        """Frames of another size letterbox onto the same model input when their aspect ratio fits
        (e.g. a dataset stored at the model's input size, evaluated on the env's full-size frames)."""
        channels, height, width = shape
        size = self.letterbox.size
        return channels == 3 and Letterbox(height, width, size).resized_hw == self.letterbox.resized_hw

    def encode(self, images: Tensor, pooled_text: Tensor | None) -> tuple[Tensor, Tensor | None]:
        """Tokens of the frames and, with a waypoint pointer, its estimates (square coordinates)."""
        pixels = self._letterbox_for(images).images(images)
        if getattr(self.image_encoder, "text_conditioned", False):
            repeats = len(pixels) // len(pooled_text)  # current and previous frames share the words
            return self.image_encoder.encode(pixels, pooled_text.repeat(repeats, 1))
        return self.image_encoder(pixels), None

    def to_model_space(self, waypoints: Tensor) -> Tensor:
        return to_diffusion_space(self.letterbox.to_square(waypoints))

    def from_model_space(self, points: Tensor) -> Tensor:
        return self.letterbox.from_square(from_diffusion_space(points))

    def _letterbox_for(self, images: Tensor) -> Letterbox:
        height, width = images.shape[-2:]
        if (height, width) == (self.letterbox.height, self.letterbox.width):
            return self.letterbox
        return Letterbox(height, width, self.letterbox.size)


class OfficialConvention:
    """The official A0 code's convention (`lerobot_a0.model.official`): frames of any size padded
    top-left and put through SigLIP's own preprocessing, waypoints diffused as the (u, v)
    themselves, a blank frame of a uniform grey at the encoder's mean."""

    def __init__(self, image_encoder):
        self.image_encoder = image_encoder
        self.preprocessor = OfficialFramePreprocessor(
            image_encoder.input_size,
            getattr(image_encoder, "mean", (0.5, 0.5, 0.5)),
            getattr(image_encoder, "std", (0.5, 0.5, 0.5)),
        )

    def blank(self, frames: Tensor) -> Tensor:
        return uniform_blank(frames, self.preprocessor.mean)

    def accepts(self, shape: tuple[int, int, int]) -> bool:
        return shape[0] == 3  # padded to a square at any native size

    def encode(self, images: Tensor, pooled_text: Tensor | None) -> tuple[Tensor, Tensor | None]:
        return self.image_encoder.from_pixel_values(self.preprocessor(images)), None

    def to_model_space(self, waypoints: Tensor) -> Tensor:
        return waypoints

    def from_model_space(self, points: Tensor) -> Tensor:
        return points


def make_frame_convention(name: str, image_encoder, letterbox: Letterbox) -> FrameConvention:
    """The convention ``name`` (``A0Config.convention``) for ``image_encoder``; ``letterbox`` maps
    the policy's frames onto the encoder's input in the project's convention."""
    if name == "project":
        return LetterboxConvention(image_encoder, letterbox)
    if name == "official":
        return OfficialConvention(image_encoder)
    raise ValueError(f"Unknown frame convention {name!r}: 'project' or 'official'.")
