"""Files written whole or not at all: a temporary file beside the target, renamed into place."""

from __future__ import annotations

import json
import os
from pathlib import Path


def write_atomically(path: str | Path, content: str | bytes) -> Path:
    """Write ``content`` to ``path`` so that a reader (or a rerun after a crash) sees the old file or
    the new one, never half of it. The temporary name carries the process id: two processes writing
    the same file do not share a temporary."""
    path = Path(path)
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        if isinstance(content, bytes):
            temporary.write_bytes(content)
        else:
            temporary.write_text(content)
        os.replace(temporary, path)
    except BaseException:  # a half-written temporary is no use to anyone: leave no trace
        temporary.unlink(missing_ok=True)
        raise
    return path


def write_json_atomically(path: str | Path, payload, indent: int = 1) -> Path:
    """``payload`` as JSON, written with `write_atomically`."""
    return write_atomically(path, json.dumps(payload, indent=indent))
