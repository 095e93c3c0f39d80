"""Scoring against truth: matching by time and position, what counts, hidden objects."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from kitchenact_cli.config import AnalysisConfig, SegmentConfig
from kitchenact_cli.evaluation.evaluate import MISSED, SPURIOUS, score_states
from kitchenact_cli.synth.truth import TruthObject, TruthRemoved, TruthState

HIDDEN_BELOW_PX = SegmentConfig().min_area_px


def obj(label: str, x: float, y: float, action: str, visible_px: int = 10_000) -> TruthObject:
    """A true object as the truth file gives it, with what scoring does not read left empty."""
    empty = np.zeros((0, 2))
    return TruthObject(f"{label}#1", label, None, x, y, 0.0, 50.0, None, empty.astype(np.int32),
                       empty, visible_px, action)


def state(t: float, *objects: TruthObject, removed: tuple[TruthRemoved, ...] = ()) -> TruthState:
    return TruthState(0, 0, 0, t, t + 1.0, objects, removed)


def found(label: str, x: float, y: float, action: str = "UNCHANGED") -> dict:
    return {"id": f"{label}#1", "label": label, "x_mm": x, "y_mm": y, "action": action}


def test_objects_are_matched_by_position_and_scored() -> None:
    truth = [state(1.0,
        obj("cup", 0.0, 0.0, "ADD"),
        obj("milk", 300.0, 0.0, "UNCHANGED"),
        obj("sugar", 0.0, 300.0, "UNCHANGED"),
    )]
    events = [{"t": 1.4, "objects": [
        found("cup", 3.0, 4.0, "ADD"), found("sugar", 302.0, 0.0), found("bowl", 600.0, 0.0),
    ]}]
    scores = score_states(truth, events)
    assert scores.labels == {("cup", "cup"): 1, ("milk", "sugar"): 1, ("sugar", MISSED): 1,
                             (SPURIOUS, "bowl"): 1}
    assert scores.recognition_rate() == pytest.approx(1 / 3)
    assert scores.errors_mm == pytest.approx([5.0, 2.0])
    assert scores.actions[("UNCHANGED", MISSED)] == 1 and scores.hidden == 0
    # each error under the true object's label, whatever it was taken for
    rows = {row["object"]: row["localisation_mm"] for row in scores.per_object()}
    assert rows["cup"] == {"median": pytest.approx(5.0), "p95": pytest.approx(5.0), "count": 1}
    assert rows["milk"]["median"] == pytest.approx(2.0)
    assert rows["sugar"] == {"median": None, "p95": None, "count": 0}


def test_a_hidden_object_is_not_scored_and_what_is_found_there_is_not_spurious() -> None:
    behind = HIDDEN_BELOW_PX - 1
    truth = [state(1.0,
        obj("cereal", 0.0, 0.0, "MOVE", visible_px=9000),
        obj("apple", 60.0, 0.0, "UNCHANGED", visible_px=0),
        obj("spoon", 400.0, 0.0, "UNCHANGED", visible_px=behind),
    )]
    # the apple's place holds a guess; the spoon is not found at all
    events = [{"t": 1.0, "objects": [found("cereal", 1.0, 0.0, "MOVE"), found("cup", 62.0, 0.0)]}]
    scores = score_states(truth, events)
    assert scores.labels == {("cereal", "cereal"): 1}
    assert scores.actions == {("MOVE", "MOVE"): 1}
    assert scores.hidden == 2 and scores.summary()["hidden_objects"] == 2
    # visible enough: scored as before
    seen = [state(1.0, obj("spoon", 400.0, 0.0, "UNCHANGED", visible_px=HIDDEN_BELOW_PX),
                  obj("apple", 60.0, 0.0, "UNCHANGED"))]
    scores = score_states(seen, events)
    assert scores.labels == {("spoon", MISSED): 1, ("apple", "cup"): 1, (SPURIOUS, "cereal"): 1}
    assert scores.hidden == 0


def test_a_state_never_analysed_misses_its_visible_objects_only() -> None:
    truth = [state(10.0, obj("cup", 0.0, 0.0, "ADD", visible_px=900),
                   obj("glass", 90.0, 0.0, "ADD", visible_px=3))]
    scores = score_states(truth, [{"t": 1.0, "objects": []}])
    assert scores.labels == {("cup", MISSED): 1} and scores.actions == {("ADD", MISSED): 1}
    assert scores.states_matched == 0 and scores.states_total == 1 and scores.hidden == 1


def test_hidden_is_the_runs_smallest_region_and_the_gates_are_its_config() -> None:
    # a run that kept regions of 40 px and up could find an object showing 100 px
    truth = [state(1.0, obj("spoon", 0.0, 0.0, "ADD", visible_px=100))]
    events = [{"t": 1.0, "objects": [found("spoon", 60.0, 0.0, "ADD")]}]
    assert score_states(truth, events).hidden == 1
    small = AnalysisConfig(segment=SegmentConfig(min_area_px=40))
    scores = score_states(truth, events, config=small)
    assert scores.hidden == 0 and scores.labels == {("spoon", "spoon"): 1}
    # the same object beyond a 50 mm match gate: missed, and the found one spurious
    near = dataclasses.replace(small, evaluation=dataclasses.replace(small.evaluation,
                                                                      match_mm=50.0))
    assert score_states(truth, events, config=near).labels == {
        ("spoon", MISSED): 1, (SPURIOUS, "spoon"): 1}


def test_removed_objects_are_scored_by_their_action() -> None:
    truth = [state(1.0, removed=(TruthRemoved("cup#1", "cup", 0.0, 0.0),
                                 TruthRemoved("milk#1", "milk", 300.0, 0.0)))]
    events = [{"t": 1.0, "objects": [found("cup", 2.0, 0.0, "REMOVE")]}]
    scores = score_states(truth, events)
    assert scores.actions == {("REMOVE", "REMOVE"): 1, ("REMOVE", MISSED): 1}
    assert scores.labels == {}


def test_distractors_kept_unknown_and_the_lowest_precision_are_reported() -> None:
    from collections import Counter

    from kitchenact_cli.evaluation.evaluate import SPURIOUS, Scores

    scores = Scores(labels=Counter({
        ("cup", "cup"): 8, ("unknown", "cup"): 2, ("unknown", "unknown"): 6,
        ("unknown", "spoon"): 1, ("spoon", "spoon"): 3, (SPURIOUS, "spoon"): 1,
        ("milk", "milk"): 5,
    }))
    summary = scores.summary()["recognition"]
    assert summary["distractors"] == {"count": 9, "kept_unknown": pytest.approx(6 / 9),
                                      "reported_as": {"cup": 2, "spoon": 1}}
    # spoon: 3 of its 5 reports were the spoon (a knife and a spurious region were not)
    assert summary["lowest_precision"] == {"object": "spoon", "precision": pytest.approx(0.6)}
    precision = {r["object"]: r["precision"] for r in summary["per_object"]}
    assert precision["cup"] == pytest.approx(0.8) and precision["milk"] == 1.0
