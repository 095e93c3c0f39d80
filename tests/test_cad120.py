import itertools
from pathlib import Path

import numpy as np
import pytest

from kitchenact_cli.cli import app
from kitchenact_cli.errors import SourceError
from kitchenact_cli.functional.cad120 import (
    NAME_CLASSES,
    Cad120Options,
    cad120_records,
    majority_affordance,
    object_states,
    read_qsr,
)
from kitchenact_cli.functional.strings import read_strings

ENTITIES = ("Head", "RH", "LH", "bowl", "milk")
FRAMES = 50


def relations(**pairs):
    """Every pair far (2) unless given: ``RH_bowl=array`` etc."""
    table = {}
    for a, b in itertools.combinations(range(len(ENTITIES)), 2):
        key = f"{ENTITIES[a]}_{ENTITIES[b]}"
        table[(a, b)] = np.asarray(pairs.get(key, np.full(FRAMES, 2)), dtype=int)
    return table


def write_qsr(path: Path, table, entities=ENTITIES) -> Path:
    lines = [",".join(entities)]
    for (a, b), values in table.items():
        lines.append(f"{entities[a]},{entities[b]}:" + ",".join(map(str, values)))
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    return path


def reach_touch_leave():
    """Far 0-9, near 10-19, touch 20-29, near 30-39, far 40-49."""
    return np.repeat([2, 1, 0, 1, 2], 10)


def bowl_string(tmp_path: Path, options=None, **pairs) -> str:
    path = write_qsr(tmp_path / "person9" / "making_cereal_123.txt", relations(**pairs))
    video = read_qsr(path)
    return object_states(video, 3, options or Cad120Options())


def test_far_near_touch_rules(tmp_path: Path) -> None:
    # far -> I, near after far -> A, touch -> C (nothing else moves), near after touch -> L
    string = bowl_string(tmp_path, RH_bowl=reach_touch_leave())
    assert string == "I" * 10 + "A" * 10 + "C" * 10 + "L" * 10 + "I" * 10


def test_closest_hand_and_hand_choice(tmp_path: Path) -> None:
    left = np.full(FRAMES, 1)
    closest = bowl_string(tmp_path, RH_bowl=reach_touch_leave(), LH_bowl=left)
    assert closest[:10] == "A" * 10  # the left hand is near from the start
    right = bowl_string(
        tmp_path, Cad120Options(hand="right"), RH_bowl=reach_touch_leave(), LH_bowl=left
    )
    assert right[:10] == "I" * 10
    only_left = bowl_string(
        tmp_path, Cad120Options(hand="left"), RH_bowl=reach_touch_leave(), LH_bowl=left
    )
    assert set(only_left) == {"A"}


def test_moved_while_touched_is_use(tmp_path: Path) -> None:
    # the bowl's relation to the milk changes during the touch: the bowl is moved
    bowl_milk = np.r_[np.full(25, 1), np.full(25, 0)]
    string = bowl_string(tmp_path, RH_bowl=reach_touch_leave(), bowl_milk=bowl_milk)
    assert string[20:30] == "U" * 10  # the whole touch episode
    assert string[30:40] == "L" * 10
    # a change long after the touch (beyond the margin) does not count
    late = np.r_[np.full(48, 1), np.full(2, 0)]
    string = bowl_string(tmp_path, RH_bowl=reach_touch_leave(), bowl_milk=late)
    assert string[20:30] == "C" * 10
    # within the margin after the touch it does (the relations are smoothed, so delayed)
    soon = np.r_[np.full(33, 1), np.full(17, 0)]
    string = bowl_string(tmp_path, Cad120Options(margin=5), RH_bowl=reach_touch_leave(),
                         bowl_milk=soon)  # fmt: skip
    assert string[20:30] == "U" * 10
    assert bowl_string(tmp_path, Cad120Options(margin=2), RH_bowl=reach_touch_leave(),
                       bowl_milk=soon)[20:30] == "C" * 10  # fmt: skip


def test_change_caused_by_a_held_object_is_not_ours(tmp_path: Path) -> None:
    bowl_milk = np.r_[np.full(25, 1), np.full(25, 0)]
    milk_held = np.r_[np.full(22, 1), np.full(6, 0), np.full(22, 1)]  # LH holds the milk
    pairs = {"RH_bowl": reach_touch_leave(), "bowl_milk": bowl_milk, "LH_milk": milk_held}
    assert bowl_string(tmp_path, **pairs)[20:30] == "C" * 10
    plain = Cad120Options(attribute=False, head_use=False)
    assert bowl_string(tmp_path, plain, **pairs)[20:30] == "U" * 10


def test_touching_the_head_is_use(tmp_path: Path) -> None:
    head = np.r_[np.full(24, 2), np.full(3, 0), np.full(23, 2)]  # drinking, frames 24-26
    string = bowl_string(tmp_path, RH_bowl=reach_touch_leave(), Head_bowl=head)
    assert string[20:30] == "CCCCUUUCCC"
    plain = Cad120Options(attribute=False, head_use=False)
    # without head_use, the head is not an object: its relation changes do not count
    assert (
        bowl_string(tmp_path, plain, RH_bowl=reach_touch_leave(), Head_bowl=head)[20:30] == "C" * 10
    )


def test_busy_hand_makes_near_idle(tmp_path: Path) -> None:
    # the right hand stays near the bowl and touches the milk in frames 10-29
    holds_milk = np.r_[np.full(10, 1), np.full(20, 0), np.full(20, 1)]
    pairs = {"RH_bowl": np.full(FRAMES, 1), "RH_milk": holds_milk}
    assert bowl_string(tmp_path, **pairs) == "A" * FRAMES
    busy = Cad120Options(busy_idle=True)
    assert bowl_string(tmp_path, busy, **pairs) == "A" * 10 + "I" * 20 + "A" * 20
    # a free left hand near the bowl keeps it approached
    free_left = np.r_[np.full(15, 2), np.full(35, 1)]
    assert bowl_string(tmp_path, busy, **pairs, LH_bowl=free_left) == (
        "A" * 10 + "I" * 5 + "A" * 35
    )


def test_lookahead_direction_of_near_runs(tmp_path: Path) -> None:
    twice = np.repeat([1, 0, 1, 0, 1], 10)  # near, touch, near, touch, near
    assert bowl_string(tmp_path, RH_bowl=twice) == "A" * 10 + "C" * 10 + "L" * 10 + "C" * 10 + (
        "L" * 10
    )
    look = Cad120Options(lookahead=True)
    # between two touches: leaving, then approaching again; the video's end counts as far
    assert bowl_string(tmp_path, look, RH_bowl=twice) == (
        "A" * 10 + "C" * 10 + "L" * 5 + "A" * 5 + "C" * 10 + "L" * 10
    )
    passing = np.repeat([2, 1, 2], [10, 11, 29])  # a hand passes by without touching
    assert bowl_string(tmp_path, RH_bowl=passing) == "I" * 10 + "A" * 11 + "I" * 29
    assert bowl_string(tmp_path, look, RH_bowl=passing) == "I" * 10 + "A" * 6 + "L" * 5 + "I" * 29


def test_cli_rule_flags(tmp_path: Path, runner) -> None:
    holds_milk = np.r_[np.full(10, 1), np.full(20, 0), np.full(20, 1)]
    table = relations(RH_bowl=np.full(FRAMES, 1), RH_milk=holds_milk)
    qsr = write_qsr(tmp_path / "person9" / "making_cereal_5.txt", table)
    out = tmp_path / "s.jsonl"
    for flags, bowl in (
        ([], "A" * FRAMES),
        (["--busy-idle"], "A" * 10 + "I" * 20 + "A" * 20),
        (["--busy-idle", "--lookahead"], "A" * 10 + "I" * 20 + "L" * 20),
    ):
        result = runner.invoke(app, ["functional", "strings", "--from", "cad120", str(qsr),
                                     "--out", str(out), *flags])  # fmt: skip
        assert result.exit_code == 0, result.output
        assert read_strings(out)[0]["string"] == bowl


def test_records_ids_classes_affordances(tmp_path: Path) -> None:
    table = relations(RH_bowl=reach_touch_leave())
    write_qsr(tmp_path / "qsr" / "person2" / "making_cereal_77.txt", table)
    entities = ("Head", "RH", "LH", "box", "box")
    boxes = {(a, b): np.full(FRAMES, 2) for a, b in itertools.combinations(range(5), 2)}
    write_qsr(tmp_path / "qsr" / "person2" / "stacking_objects_78.txt", boxes, entities)
    labels = tmp_path / "labels.txt"
    labels.write_text(
        "77,1,reaching,reachable,stationary\n77,2,moving,movable,stationary\n"
        "77,3,pouring,pourto,stationary\n77,4,pouring,pourto,stationary\n"
        "78,1,null,stationary,movable\n"
    )
    records = cad120_records([tmp_path / "qsr"], labels)
    assert [r["id"] for r in records] == [
        "person2/bowl#1", "person2/milk#1", "person2/box#1", "person2/box#2"
    ]  # fmt: skip
    assert [r["class"] for r in records] == ["container"] + ["ingredient"] * 3
    assert [r["affordance"] for r in records] == ["pourto", "stationary", "stationary",
                                                  "movable"]  # fmt: skip
    assert {r["group"] for r in records} == {"77", "78"}
    assert all(r["subject"] == "person2" and len(r["string"]) == FRAMES for r in records)
    with pytest.raises(SourceError, match="no labels for video 78"):
        labels.write_text("77,1,reaching,reachable,stationary\n")
        cad120_records([tmp_path / "qsr"], labels)
    assert majority_affordance([["movable"], ["pourto"], ["pourto"]], 0) == "pourto"
    assert majority_affordance([["movable"], ["pourto"]], 0) == "movable"  # first seen


def test_bad_files(tmp_path: Path) -> None:
    table = relations()
    path = write_qsr(tmp_path / "a_1.txt", table)
    text = path.read_text()
    path.write_text(text.replace("RH,LH:", "LH,RH:"))
    with pytest.raises(SourceError, match="expected pair RH,LH"):
        read_qsr(path)
    path.write_text("\n".join(text.splitlines()[:-1]))
    with pytest.raises(SourceError, match="pair lines"):
        read_qsr(path)
    path.write_text(text.replace("Head,RH,LH,bowl,milk", "RH,LH,bowl,milk,Head"))
    with pytest.raises(SourceError, match="Head,RH,LH"):
        read_qsr(path)
    path.write_text(text.replace(":2,", ":7,", 1))
    with pytest.raises(SourceError, match="0, 1 or 2"):
        read_qsr(path)
    with pytest.raises(SourceError, match="no such file"):
        cad120_records([tmp_path / "missing"], None)


def test_real_cad120(shared_data: Path, runner, tmp_path: Path) -> None:
    qsr = shared_data / "cad120" / "qsr"
    labels = shared_data / "cad120" / "labels" / "Segmentation_labeling.txt"
    if not qsr.is_dir():
        pytest.skip("CAD-120 relations are absent")
    files = sorted(qsr.rglob("*.txt"))
    assert len(files) == 75
    video = read_qsr(files[0])
    assert video.entities[:3] == ("Head", "RH", "LH") and video.frames > 100
    out = tmp_path / "cad.jsonl"
    result = runner.invoke(
        app,
        ["functional", "strings", "--from", "cad120", str(qsr / "person1"), "--labels",
         str(labels), "--out", str(out)],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    records = read_strings(out)
    assert {r["subject"] for r in records} == {"person1"}
    assert all(r["class"] == NAME_CLASSES[r["object"]] for r in records)
    assert all(r["affordance"] for r in records)
    states = "".join(r["string"] for r in records)
    assert set(states) == set("IALCU")  # every state occurs on real data
    assert {"container", "ingredient", "support area", "tool"} <= {r["class"] for r in records}
