"""A0's network and its parts: encoders, the affordance DiT, diffusion, metrics."""

from .conditioning import blank_like, position_offset_tokens, split_frames
from .dit import AffordanceDiT, RMSNorm, build_adaptor
from .embeddings import TimestepEmbedder, sincos_embedding_1d, sincos_embedding_nd
from .metrics import WaypointErrors, waypoint_mae_px
from .official import OfficialFramePreprocessor
from .text import FrozenTextEncoder, TextConditioner, TextEmbeddingCache, packaged_minilm_path
from .vision import ConvImageEncoder, FrozenModule, SiglipImageEncoder

__all__ = [
    "AffordanceDiT",
    "ConvImageEncoder",
    "FrozenModule",
    "FrozenTextEncoder",
    "OfficialFramePreprocessor",
    "RMSNorm",
    "SiglipImageEncoder",
    "TextConditioner",
    "TextEmbeddingCache",
    "TimestepEmbedder",
    "WaypointErrors",
    "blank_like",
    "build_adaptor",
    "packaged_minilm_path",
    "position_offset_tokens",
    "sincos_embedding_1d",
    "sincos_embedding_nd",
    "split_frames",
    "waypoint_mae_px",
]
