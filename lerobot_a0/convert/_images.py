"""Image reading, hashing and resizing for the converters.

`resize_image` stretches a frame to (height, width); normalised labels (u, v) = (x / W, y / H) are
unchanged by a stretch, so they stay exact. Letterboxing (PixMo, whose images all differ in size)
uses the model's own `lerobot_a0.letterbox.Letterbox`, so datasets and the model share one
pixel convention.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
from PIL import Image, UnidentifiedImageError

from ..data.writer import EpisodeError


def image_size(path: str | Path) -> tuple[int, int]:
    """(width, height) of an image file, read from its header only."""
    path = Path(path)
    if not path.is_file():
        raise EpisodeError(f"missing image {path}")
    try:
        with Image.open(path) as image:
            return image.size
    except (UnidentifiedImageError, OSError) as err:
        raise EpisodeError(f"image {path} is corrupt or truncated ({err}); download it again") from err


def load_rgb(path: str | Path) -> np.ndarray:
    """An image file as uint8 (H, W, 3), fully decoded so that a truncated file fails here."""
    path = Path(path)
    if not path.is_file():
        raise EpisodeError(f"missing image {path}")
    try:
        with Image.open(path) as image:
            return np.asarray(image.convert("RGB"))
    except (UnidentifiedImageError, OSError, ValueError) as err:
        raise EpisodeError(f"image {path} is corrupt or truncated ({err}); download it again") from err


def resize_image(image: np.ndarray, height: int, width: int) -> np.ndarray:
    """Stretch an (H, W, 3) uint8 image to (height, width); normalised labels are unchanged."""
    if image.shape[:2] == (height, width):
        return image
    return np.asarray(Image.fromarray(image).resize((width, height), Image.Resampling.BILINEAR))


def sha256_of_file(path: str | Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as file:
        for block in iter(lambda: file.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()
