"""Result files: atomic writes, JSONL flushed per line, truncated last line tolerated."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from kitchenact_cli.errors import SourceError
from kitchenact_cli.outputs.results import JsonlWriter, read_json, read_jsonl, write_json_atomic


def test_write_json_atomic_replaces_and_leaves_no_temp(tmp_path: Path) -> None:
    path = tmp_path / "activities.json"
    write_json_atomic(path, {"fps": np.float32(15.0), "frames": np.int64(3), "x": math.nan})
    write_json_atomic(path, {"fps": 30.0, "v": np.arange(3)})
    assert read_json(path) == {"fps": 30.0, "v": [0, 1, 2]}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["activities.json"]


def test_failed_write_keeps_the_old_file(tmp_path: Path, monkeypatch) -> None:
    path = tmp_path / "a.json"
    write_json_atomic(path, {"old": True})

    def broken(src: str, dst: str) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", broken)
    with pytest.raises(OSError):
        write_json_atomic(path, {"new": True})
    assert json.loads(path.read_text()) == {"old": True}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json"]


def test_jsonl_lines_are_readable_before_close(tmp_path: Path) -> None:
    path = tmp_path / "frames.jsonl"
    with JsonlWriter(path) as writer:
        writer.write({"frame": 0, "v": math.inf})
        writer.write({"frame": 1})
        assert [r["frame"] for r in read_jsonl(path)] == [0, 1]
    assert list(read_jsonl(path))[0]["v"] is None
    assert writer.count == 2


def test_truncated_last_line_is_skipped(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    path = tmp_path / "events.jsonl"
    path.write_text('{"frame": 0}\n{"frame": 1}\n{"frame": 2, "obj', encoding="utf-8")
    assert [r["frame"] for r in read_jsonl(path)] == [0, 1]
    assert "truncated" in caplog.text


def test_damaged_line_in_the_middle_is_an_error(tmp_path: Path) -> None:
    path = tmp_path / "events.jsonl"
    path.write_text('{"frame": 0}\n{"frame": \n{"frame": 2}\n', encoding="utf-8")
    with pytest.raises(SourceError, match="line 2: not a JSON line"):
        list(read_jsonl(path))


def test_missing_files_are_source_errors(tmp_path: Path) -> None:
    with pytest.raises(SourceError, match="cannot read"):
        list(read_jsonl(tmp_path / "none.jsonl"))
    (tmp_path / "bad.json").write_text("{", encoding="utf-8")
    with pytest.raises(SourceError, match="not valid JSON"):
        read_json(tmp_path / "bad.json")
