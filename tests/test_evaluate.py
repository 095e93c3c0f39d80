"""Scoring against truth: matching by time and position, what counts, hidden objects."""

from __future__ import annotations

import pytest

from kitchenact_cli.evaluation.evaluate import (
    HIDDEN_BELOW_PX,
    MISSED,
    SPURIOUS,
    TruthObject,
    TruthState,
    score_states,
)


def found(label: str, x: float, y: float, action: str = "UNCHANGED") -> dict:
    return {"id": f"{label}#1", "label": label, "x_mm": x, "y_mm": y, "action": action}


def test_objects_are_matched_by_position_and_scored() -> None:
    truth = [TruthState(1.0, (
        TruthObject("cup", "cup#1", 0.0, 0.0, "ADD"),
        TruthObject("milk", "milk#1", 300.0, 0.0, "UNCHANGED"),
        TruthObject("sugar", "sugar#1", 0.0, 300.0, "UNCHANGED"),
    ))]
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
    truth = [TruthState(1.0, (
        TruthObject("cereal", "cereal#1", 0.0, 0.0, "MOVE", visible_px=9000),
        TruthObject("apple", "apple#1", 60.0, 0.0, "UNCHANGED", visible_px=0),
        TruthObject("spoon", "spoon#1", 400.0, 0.0, "UNCHANGED", visible_px=behind),
    ))]
    # the apple's place holds a guess; the spoon is not found at all
    events = [{"t": 1.0, "objects": [found("cereal", 1.0, 0.0, "MOVE"), found("cup", 62.0, 0.0)]}]
    scores = score_states(truth, events)
    assert scores.labels == {("cereal", "cereal"): 1}
    assert scores.actions == {("MOVE", "MOVE"): 1}
    assert scores.hidden == 2 and scores.summary()["hidden_objects"] == 2
    # visible enough, or visibility not given: scored as before
    seen = [TruthState(1.0, (TruthObject("spoon", "spoon#1", 400.0, 0.0, "UNCHANGED",
                                         visible_px=HIDDEN_BELOW_PX),
                             TruthObject("apple", "apple#1", 60.0, 0.0, "UNCHANGED")))]
    scores = score_states(seen, events)
    assert scores.labels == {("spoon", MISSED): 1, ("apple", "cup"): 1, (SPURIOUS, "cereal"): 1}
    assert scores.hidden == 0


def test_a_state_never_analysed_misses_its_visible_objects_only() -> None:
    truth = [TruthState(10.0, (TruthObject("cup", "cup#1", 0.0, 0.0, "ADD", visible_px=900),
                               TruthObject("glass", "glass#1", 90.0, 0.0, "ADD", visible_px=3)))]
    scores = score_states(truth, [{"t": 1.0, "objects": []}])
    assert scores.labels == {("cup", MISSED): 1} and scores.actions == {("ADD", MISSED): 1}
    assert scores.states_matched == 0 and scores.states_total == 1 and scores.hidden == 1
