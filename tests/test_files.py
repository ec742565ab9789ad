"""`lerobot_a0.files`: a file is written whole or not at all."""

from __future__ import annotations

import json

import pytest

from lerobot_a0.files import write_atomically, write_json_atomically


def test_text_and_bytes_round_trip_and_leave_no_temporary(tmp_path):
    text, data = tmp_path / "notes.txt", tmp_path / "frame.bin"
    assert write_atomically(text, "line one\nline two\n") == text
    assert write_atomically(data, b"\x00\xff\x10") == data
    assert text.read_text() == "line one\nline two\n"
    assert data.read_bytes() == b"\x00\xff\x10"
    assert sorted(path.name for path in tmp_path.iterdir()) == ["frame.bin", "notes.txt"]


def test_a_rewrite_replaces_the_old_content(tmp_path):
    path = tmp_path / "report.json"
    write_json_atomically(path, {"step": 1})
    write_json_atomically(path, {"step": 2, "done": [1, 2]}, indent=2)
    assert json.loads(path.read_text()) == {"step": 2, "done": [1, 2]}
    assert path.read_text() == json.dumps({"step": 2, "done": [1, 2]}, indent=2)
    assert [p.name for p in tmp_path.iterdir()] == ["report.json"]


def test_a_failing_write_leaves_the_old_file_intact(tmp_path):
    path = tmp_path / "bookkeeping.json"
    write_json_atomically(path, {"source_ids": ["a"]})
    with pytest.raises(TypeError):
        write_json_atomically(path, {"source_ids": [object()]})  # not JSON-serializable
    with pytest.raises(UnicodeEncodeError):
        write_atomically(path, "\ud800")  # a lone surrogate fails half-way through the write
    assert json.loads(path.read_text()) == {"source_ids": ["a"]}
    assert [p.name for p in tmp_path.iterdir()] == ["bookkeeping.json"]
