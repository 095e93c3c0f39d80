"""The one reader of a user's files: every failure is a KitchenactError naming the file.

Property-based where the input space is large (hypothesis over cut points, flipped bytes,
YAML shapes); named tests for the cases of the hostile-input catalogue (issue 36).
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kitchenact_cli import user_files
from kitchenact_cli.errors import ConfigError, KitchenactError, SourceError

FUZZ = settings(max_examples=60, deadline=None, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture])
PNG = cv2.imencode(".png", np.full((8, 8, 3), 200, np.uint8))[1].tobytes()


def alias_bomb(levels: int = 9, width: int = 9) -> str:
    """The billion laughs: each level ``width`` aliases of the one before."""
    lines = [f"l0: &l0 [{', '.join(['lol'] * width)}]"]
    for n in range(1, levels):
        lines.append(f"l{n}: &l{n} [{', '.join([f'*l{n - 1}'] * width)}]")
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("data, words", [
    (PNG, ("png image", "not a config")),
    (b"\x00\x01\x02binary\x00", ("binary data",)),
    (b"a: 1\nb: caf\xe9\n", ("line 2", "not utf-8", "0xe9")),
    (b"\x89MCAP0\r\n", ("mcap recording",)),
])
def test_a_file_that_is_not_text_is_named(tmp_path: Path, data: bytes, words) -> None:
    path = tmp_path / "x.yaml"
    path.write_bytes(data)
    with pytest.raises(ConfigError) as caught:
        user_files.read_yaml(path, "config")
    message = str(caught.value).lower()
    assert str(path).lower() in message and all(w in message for w in words), message


def test_a_byte_order_mark_is_read(tmp_path: Path) -> None:
    path = tmp_path / "x.yaml"
    path.write_bytes("\ufeffa: 1\n".encode())
    assert user_files.read_yaml(path, "config") == {"a": 1}


def test_an_alias_bomb_is_refused_at_once(tmp_path: Path) -> None:
    path = tmp_path / "bomb.yaml"
    path.write_text(alias_bomb())
    started = time.perf_counter()
    with pytest.raises(ConfigError, match="alias bomb"):
        user_files.read_yaml(path, "config")
    assert time.perf_counter() - started < 5  # measured in the time of its text


def test_aliases_within_the_bound_are_expanded(tmp_path: Path) -> None:
    path = tmp_path / "ok.yaml"
    path.write_text("base: &b {x: 1}\nother: *b\n")
    assert user_files.read_yaml(path, "config") == {"base": {"x": 1}, "other": {"x": 1}}


def test_a_recursive_alias_and_deep_nesting_are_refused(tmp_path: Path) -> None:
    path = tmp_path / "x.yaml"
    path.write_text("a: &a [1, *a]\n")
    with pytest.raises(ConfigError, match="endless"):
        user_files.read_yaml(path, "config")
    depth = user_files.MAX_YAML_DEPTH + 1
    path.write_text("[" * depth + "]" * depth + "\n")
    with pytest.raises(ConfigError, match="nested deeper"):
        user_files.read_yaml(path, "config")


def test_a_file_too_large_is_refused_unread(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setattr(user_files, "MAX_TEXT_BYTES", 100)
    path = tmp_path / "big.yaml"
    path.write_text("a: " + "x" * 200 + "\n")
    with pytest.raises(ConfigError, match="larger than"):
        user_files.read_yaml(path, "config")


def test_quote_is_short_and_bounded_in_time() -> None:
    shared = ["x" * 1000] * 9
    for _ in range(8):  # 9**9 leaves if formatted whole
        shared = [shared] * 9
    started = time.perf_counter()
    text = user_files.quote(shared)
    assert len(text) <= user_files.QUOTE_CHARS and time.perf_counter() - started < 1
    long = user_files.quote("x" * 10**7)
    assert len(long) <= user_files.QUOTE_CHARS and "..." in long


@FUZZ
@given(st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=5), inner,
                                                               max_size=4),
    max_leaves=20))
def test_any_yaml_shape_reads_back_or_is_refused(data) -> None:
    text = yaml.safe_dump(data)
    try:
        loaded = user_files.parse_yaml(text, "x.yaml", "config")
    except ConfigError as exc:
        assert "x.yaml" in str(exc)
        return
    assert yaml.safe_dump(loaded) == text  # what the reader returns is the document


@FUZZ
@given(st.binary(max_size=200))
def test_random_bytes_as_yaml_end_in_our_error(tmp_path_factory, data: bytes) -> None:
    path = tmp_path_factory.mktemp("y") / "x.yaml"
    path.write_bytes(data)
    try:
        user_files.read_yaml(path, "recipe")
    except ConfigError as exc:
        assert str(path) in str(exc) and len(str(exc)) < 300


def _events(path: Path, n: int = 6) -> bytes:
    lines = [json.dumps({"frame": i, "objects": [{"id": f"o{i}"}]}) for i in range(n)]
    path.write_text("".join(line + "\n" for line in lines))
    return path.read_bytes()


@FUZZ
@given(st.data())
def test_jsonl_cut_or_flipped_anywhere_reads_or_names_the_line(tmp_path_factory, data) -> None:
    path = tmp_path_factory.mktemp("j") / "events.jsonl"
    good = _events(path)
    cut = data.draw(st.integers(0, len(good)))
    damaged = bytearray(good[:cut])
    for at in data.draw(st.lists(st.integers(0, max(len(damaged) - 1, 0)), max_size=4)):
        if damaged:
            damaged[at] = data.draw(st.integers(0, 255))
    damaged += data.draw(st.binary(max_size=40))  # random bytes appended
    path.write_bytes(bytes(damaged))
    try:
        records = list(user_files.read_jsonl(path))
    except SourceError as exc:
        assert str(path) in str(exc) and "line" in str(exc)
        return
    assert all(isinstance(r, dict) for r in records)


def test_jsonl_with_random_bytes_appended_names_the_line(tmp_path: Path) -> None:
    path = tmp_path / "events.jsonl"
    _events(path)
    with path.open("ab") as handle:
        handle.write(b"\xff\xfe\x00garbage\n\x89PNG")
    with pytest.raises(SourceError, match="line 7: not a JSON line"):
        list(user_files.read_jsonl(path))


def test_a_cut_last_line_is_skipped_even_mid_character(tmp_path: Path, caplog) -> None:
    path = tmp_path / "events.jsonl"
    path.write_bytes(b'{"a": 1}\n{"b": "caf' + "é".encode()[:1])
    assert list(user_files.read_jsonl(path)) == [{"a": 1}]
    assert "truncated" in caplog.text


def test_json_binary_and_deep_are_our_error(tmp_path: Path) -> None:
    path = tmp_path / "activities.json"
    path.write_bytes(PNG)
    with pytest.raises(SourceError, match="PNG"):
        user_files.read_json(path)
    path.write_text("[" * 100_000)
    with pytest.raises(SourceError):
        user_files.read_json(path)


def test_images_read_under_any_name(tmp_path: Path) -> None:
    name = os.fsdecode(b"bad\xffname.png")
    path = tmp_path / name
    path.write_bytes(PNG)
    assert user_files.read_image(path, "--background").shape == (8, 8, 3)
    (tmp_path / "notes.png").write_text("hello")
    with pytest.raises(KitchenactError, match="cannot read this image as --background"):
        user_files.read_image(tmp_path / "notes.png", "--background")


def test_display_name_escapes_what_is_not_utf8() -> None:
    shown = user_files.display_name(os.fsdecode(b"/x/bad\xffname.mp4"))
    assert shown == "/x/bad\\xffname.mp4"
    shown.encode("utf-8")  # printable anywhere


def test_sniff_tells_a_png_from_a_video(tmp_path: Path) -> None:
    (tmp_path / "a.mp4").write_bytes(PNG)
    assert user_files.sniff(tmp_path / "a.mp4") == "a PNG image"
    assert user_files.is_image_file(tmp_path / "a.mp4")
