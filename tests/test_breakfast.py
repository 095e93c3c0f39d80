"""Breakfast importer: generated label files, and a few real ones (skipped without data)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from kitchenact_cli.activity import breakfast as bf
from kitchenact_cli.errors import ConfigError, SourceError

REPO = Path(__file__).resolve().parents[1]


def write_session(folder: Path, name: str, rows: list[tuple[int, int, str]]) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.txt"
    lines = [f"# {name} (cam01); 15 fps; start_frame end_frame label (inclusive)"]
    lines += [f"{a} {b} {label}" for a, b, label in rows]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def actions(event: dict) -> dict[str, str]:
    return {o["label"]: o["action"] for o in event["objects"]}


def test_events_add_then_move_with_container_and_fallback(tmp_path: Path) -> None:
    path = write_session(
        tmp_path,
        "P01_tea",
        [(0, 9, "SIL"), (10, 19, "add_teabag"), (20, 29, "pour_water"), (30, 39, "SIL")],
    )
    session = bf.read_session(path)
    assert (session.person, session.dish, session.frames, session.fps) == ("P01", "tea", 40, 15.0)
    mapping = bf.load_mapping()
    first, second = bf.session_events(session, mapping)
    # no container touched yet: `$container|cup` falls back to the cup
    assert first["frame"] == 10 and actions(first) == {"teabag": "ADD", "cup": "ADD"}
    assert actions(second) == {
        "teabag": "UNCHANGED",
        "cup": "MOVE",
        "water": "ADD",
        "kettle": "ADD",
    }
    ends = bf.session_events(session, mapping, event_at="end")
    assert [e["frame"] for e in ends] == [20, 30]
    assert set(first["objects"][0]) == {"id", "label", "distance", "x_mm", "y_mm", "bbox", "action"}
    moving = bf.session_motion(session)
    assert moving.sum() == 20 and moving[10:30].all()


def test_container_is_the_last_one_touched(tmp_path: Path) -> None:
    path = write_session(
        tmp_path, "P02_cereals", [(0, 4, "pour_cereals"), (5, 9, "pour_milk"), (10, 12, "SIL")]
    )
    events = bf.session_events(bf.read_session(path), bf.load_mapping())
    assert actions(events[1]) == {"cereal": "UNCHANGED", "bowl": "MOVE", "milk": "ADD"}
    recorded = bf.to_recorded(bf.read_session(path), bf.load_mapping())
    assert recorded.truth == "cereals" and recorded.group == "P02"
    assert [f for f, _ in recorded.events] == [0, 5]


def test_bad_inputs(tmp_path: Path) -> None:
    path = write_session(tmp_path, "P03_tea", [(0, 4, "juggle_eggs")])
    with pytest.raises(ConfigError, match="label 'juggle_eggs' is not in the object mapping"):
        bf.session_events(bf.read_session(path), bf.load_mapping())
    bad = tmp_path / "P04_tea.txt"
    bad.write_text("0 x SIL\n", encoding="utf-8")
    with pytest.raises(SourceError, match="line 1: expected 'start_frame end_frame label'"):
        bf.read_session(bad)
    with pytest.raises(SourceError, match="not a Breakfast session file"):
        bf.read_session(tmp_path / "notes.txt")
    (tmp_path / "empty").mkdir()
    with pytest.raises(SourceError, match="no Breakfast session files"):
        bf.find_sessions(tmp_path / "empty")
    with pytest.raises(ConfigError, match="event_at"):
        bf.to_recorded(bf.read_session(path), bf.load_mapping(), event_at="middle")


def test_mapping_and_docs_cover_every_label(shared_data: Path) -> None:
    labels = [
        line.split()[1]
        for line in (shared_data / "breakfast" / "mapping_bf.txt").read_text().splitlines()
        if line.strip()
    ]
    assert len(labels) == 48
    mapping = bf.load_mapping()
    assert bf.unmapped_labels(set(labels), mapping) == []
    docs = (REPO / "docs" / "breakfast.md").read_text(encoding="utf-8")
    documented = set(re.findall(r"^\| `([A-Za-z0-9_]+)` \|", docs, flags=re.MULTILINE))
    assert set(labels) <= documented
    # every object a mapping entry names has a recipe that uses it, or is a container
    from kitchenact_cli.activity.recipes import load_recipes

    used = set().union(*(r.objects for r in load_recipes(REPO / "recipes" / "breakfast")))
    assert mapping.objects() - set(mapping.containers) <= used


def test_real_sessions_import(shared_data: Path) -> None:
    folder = shared_data / "breakfast" / "segments"
    mapping = bf.load_mapping()
    coffee = bf.read_session(folder / "P16_coffee.txt")
    events = bf.session_events(coffee, mapping)
    assert [e["frame"] for e in events] == [49, 289]
    assert actions(events[0]) == {"coffee": "ADD", "cup": "ADD"}
    assert actions(events[1]) == {"coffee": "UNCHANGED", "cup": "MOVE", "milk": "ADD"}
    recorded = bf.to_recorded(coffee, mapping)
    assert recorded.frames == 571 and int(recorded.moving.sum()) == 387 - 49 + 1
    for name in ("P20_milk", "P33_sandwich", "P39_scrambledegg"):
        session = bf.read_session(folder / f"{name}.txt")
        records = bf.session_events(session, mapping)
        frames = [r["frame"] for r in records]
        assert frames and frames == sorted(frames) and frames[-1] < session.frames
        assert all(
            o["action"] in {"ADD", "MOVE", "UNCHANGED"} for r in records for o in r["objects"]
        )
    assert len(bf.find_sessions(shared_data / "breakfast")) == 233
