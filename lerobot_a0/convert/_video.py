"""`VideoReader`: the frames of one video file, decoded forward with PyAV, for the converters.

Converters read a source video front to back (HOI4D's action segments in order, a ManiSkill
trajectory's kept steps), so the reader keeps one decoder open and only reopens the file when
asked for a frame before the last one it returned; seeking in the source codecs would be slower
and is not frame-exact. Every failure is an `EpisodeError` naming the file and what to do.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np

from ..data.writer import EpisodeError


def _decoding_errors() -> tuple[type[Exception], ...]:
    """What PyAV raises for a damaged file: its own errors, most of which also derive from OSError or
    ValueError."""
    import av

    return av.error.FFmpegError, OSError, ValueError


class VideoReader:
    """Frames of ``path`` as uint8 (H, W, 3) RGB, resized to ``size`` = (width, height) if given.

    ``remedy`` ends the error messages, e.g. "download it again" or "render it again";
    ``default_rate`` is the frame rate assumed when the stream does not state one.
    """

    def __init__(
        self, path: Path, size: tuple[int, int] | None = None, *, remedy: str, default_rate: float = 0.0
    ):
        self.path, self.size, self.remedy, self.default_rate = path, size, remedy, default_rate
        self._container = None
        self._frames: Iterator | None = None
        self._position = 0  # index of the next frame the decoder returns
        self.original_size: tuple[int, int] | None = None  # (width, height) of the stored frames
        self.num_frames = 0  # as the stream header says (or duration x rate); 0 if it does not say
        self.rate = 0.0  # average frame rate of the stream, else ``default_rate``

    def open(self) -> VideoReader:
        import av

        if not self.path.is_file():
            raise EpisodeError(f"missing video {self.path}")
        try:
            self._container = av.open(str(self.path))
        except _decoding_errors() as err:
            raise EpisodeError(f"video {self.path} is corrupt or truncated ({err}); {self.remedy}") from err
        if not self._container.streams.video:
            self.close()
            raise EpisodeError(
                f"video {self.path} has no video stream: it is corrupt or truncated; {self.remedy}"
            )
        stream = self._container.streams.video[0]
        stream.thread_type = "AUTO"
        self.original_size = (stream.codec_context.width, stream.codec_context.height)
        self.rate = float(stream.average_rate or 0) or self.default_rate
        seconds = float(stream.duration * stream.time_base) if stream.duration else 0.0
        self.num_frames = stream.frames or int(round(seconds * self.rate))
        self._frames = self._container.decode(stream)
        self._position = 0
        return self

    @property
    def is_open(self) -> bool:
        return self._container is not None

    def close(self) -> None:
        if self._container is not None:
            self._container.close()
            self._container = None

    def __enter__(self) -> VideoReader:
        return self.open()

    def __exit__(self, *exc_info) -> None:
        self.close()

    def __len__(self) -> int:
        """The exact number of frames: the header's count, else every frame decoded and counted."""
        if not self.is_open:
            self.open()
        if self._container.streams.video[0].frames:
            return self._container.streams.video[0].frames
        count = self._position + sum(1 for _ in self._next_frames())
        self.close()  # the decoder is spent: the next read starts over
        return count

    def read(self, indices: Iterable[int]) -> Iterator[np.ndarray]:
        """The frames at ``indices`` (increasing), decoding forward from the last frame returned."""
        indices = [int(index) for index in indices]
        if not self.is_open or (indices and indices[0] < self._position):
            self.close()
            self.open()
        for index in indices:
            frame = None
            while self._position <= index:
                frame = self._next_frame(needed=index)
            yield self._to_rgb(frame)

    def _next_frame(self, needed: int):
        try:
            frame = next(self._frames)
        except StopIteration:
            raise EpisodeError(
                f"video {self.path} ends after {self._position} frames, before frame {needed}: it is "
                f"truncated; {self.remedy}"
            ) from None
        except _decoding_errors() as err:
            raise EpisodeError(
                f"video {self.path} is corrupt after frame {self._position - 1} ({err}); {self.remedy}"
            ) from err
        self._position += 1
        return frame

    def _next_frames(self) -> Iterator:
        try:
            for frame in self._frames:
                self._position += 1
                yield frame
        except _decoding_errors() as err:
            raise EpisodeError(
                f"video {self.path} is corrupt after frame {self._position - 1} ({err}); {self.remedy}"
            ) from err

    def _to_rgb(self, frame) -> np.ndarray:
        if self.size is None:
            return frame.to_ndarray(format="rgb24")
        width, height = self.size
        return frame.reformat(width=width, height=height, format="rgb24", interpolation="AREA").to_ndarray()
