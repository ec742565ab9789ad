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


def append_json_line(path: str | Path, record) -> None:
    """Append ``record`` as one line of JSON and flush it to disk. A kill can tear only the line being
    written, which `read_json_lines` skips."""
    with open(path, "a", encoding="utf-8") as handle:
        handle.write(json.dumps(record, separators=(",", ":")) + "\n")
        handle.flush()
        os.fsync(handle.fileno())


def read_json_lines(path: str | Path) -> list:
    """The records of a file written by `append_json_line` (none if it does not exist); a torn last
    line, the mark of a kill mid-write, is left out."""
    path = Path(path)
    if not path.exists():
        return []
    lines = path.read_text(encoding="utf-8").splitlines()
    records = []
    for number, line in enumerate(lines):
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError as err:
            if number != len(lines) - 1:
                raise ValueError(
                    f"{path} line {number + 1} is corrupt (not JSON); delete the file to drop it."
                ) from err
    return records
