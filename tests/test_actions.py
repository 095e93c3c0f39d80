from dataclasses import replace

from kitchenact_cli.config import ActionConfig
from kitchenact_cli.state.actions import ActionKind, Detection, ObjectTracker


def det(label, x, y, distance=0.1):
    return Detection(label, distance, x, y, (int(x), int(y), 10, 10))


def actions(states):
    return {s.id: s.action for s in states}


def test_first_state_undetermined_then_add_move_unchanged_remove() -> None:
    tracker = ObjectTracker()
    first = tracker.update([det("cup", 0, 0), det("milk", 100, 0)])
    assert actions(first) == {"cup#1": ActionKind.UNDETERMINED, "milk#1": ActionKind.UNDETERMINED}
    second = tracker.update([det("cup", 3, 0), det("milk", 150, 20), det("spoon", 300, 0)])
    assert actions(second) == {
        "cup#1": ActionKind.UNCHANGED,  # 3 mm is within the 5 mm tolerance
        "milk#1": ActionKind.MOVE,
        "spoon#1": ActionKind.ADD,
    }
    third = tracker.update([det("spoon", 300, 0)])
    assert actions(third) == {
        "spoon#1": ActionKind.UNCHANGED,
        "cup#1": ActionKind.REMOVE,
        "milk#1": ActionKind.REMOVE,
    }
    removed = [s for s in third if s.id == "milk#1"][0]
    assert (removed.x_mm, removed.y_mm) == (150, 20)  # last position


def test_lifted_and_put_back_is_move() -> None:
    tracker = ObjectTracker()
    tracker.update([det("cup", 0, 0)])
    again = tracker.update([det("cup", 1, 1)], lifted={"cup#1"})
    assert again[0].action is ActionKind.MOVE


def test_an_object_carried_across_the_counter_is_moved_not_replaced() -> None:
    tracker = ObjectTracker()
    tracker.update([det("milk", -280, 280), det("unknown", 0, 0), det("cup", 300, 0)])
    # the milk put down 700 mm away after pouring; an unknown region as far is another one
    after = tracker.update([det("milk", 180, -240), det("unknown", 700, 0), det("cup", 300, 0)])
    assert actions(after) == {
        "milk#1": ActionKind.MOVE,
        "unknown#1": ActionKind.REMOVE,
        "unknown#2": ActionKind.ADD,
        "cup#1": ActionKind.UNCHANGED,
    }


def test_an_object_whose_pixels_did_not_change_is_only_a_region_over_its_old_box() -> None:
    # a spoon whose pixels did not change, its region not found this time: the spoon put
    # down 180 mm away is another one, not this one moved or kept at its old place, and
    # this one stays where it stood; a region over its old box is it, kept in place
    tracker = ObjectTracker()
    tracker.update([det("spoon", 0, 0)])
    after = tracker.update([det("spoon", 180, 0)], still={"spoon#1"})
    assert actions(after) == {"spoon#2": ActionKind.ADD, "spoon#1": ActionKind.UNCHANGED}
    by_id = {s.id: s for s in after}
    assert by_id["spoon#2"].x_mm == 180 and by_id["spoon#1"].x_mm == 0
    tracker = ObjectTracker()
    tracker.update([det("spoon", 0, 0)])
    over = Detection("spoon", 0.1, 6.0, 2.0, (6, 2, 10, 10))  # its region re-cut, in place
    [kept] = tracker.update([over], still={"spoon#1"})
    assert (kept.id, kept.action, kept.x_mm, kept.y_mm) == ("spoon#1", ActionKind.UNCHANGED, 0, 0)


def test_an_object_whose_pixels_did_not_change_stays_when_its_region_is_missed() -> None:
    tracker = ObjectTracker()
    tracker.update([det("cup", 0, 0), det("milk", 300, 0)])
    # neither region found: the cup's pixels did not change, so it is there, unseen; the
    # milk's did, so it was taken away; lifted, the cup is gone whatever its pixels say
    after = tracker.update([], still={"cup#1"})
    assert actions(after) == {"cup#1": ActionKind.UNCHANGED, "milk#1": ActionKind.REMOVE}
    cup = [s for s in after if s.id == "cup#1"][0]
    assert (cup.x_mm, cup.y_mm) == (0, 0)
    gone = tracker.update([], still={"cup#1"}, lifted={"cup#1"})
    assert actions(gone) == {"cup#1": ActionKind.REMOVE}


def test_same_label_instances_keep_ids_by_position() -> None:
    tracker = ObjectTracker()
    tracker.update([det("cup", 0, 0), det("cup", 200, 0)])
    swapped_order = tracker.update([det("cup", 201, 0), det("cup", 0, 40)])
    by_id = {s.id: s for s in swapped_order}
    assert by_id["cup#2"].action is ActionKind.UNCHANGED
    assert by_id["cup#1"].action is ActionKind.MOVE
    assert by_id["cup#1"].y_mm == 40
    # a third cup while both are on the counter gets a fresh number, never a reused one
    later = tracker.update([det("cup", 201, 0), det("cup", 0, 40), det("cup", 500, 500)])
    assert {s.id for s in later} == {"cup#1", "cup#2", "cup#3"}


def test_object_carried_away_and_put_back_keeps_its_id() -> None:
    tracker = ObjectTracker()
    tracker.update([det("bowl", 0, 0), det("milk", 300, 0), det("sugar", 0, 300)])
    # held still over the bowl while pouring: a static state sees the milk gone
    away = tracker.update([det("bowl", 0, 0), det("sugar", 0, 300)])
    assert actions(away)["milk#1"] is ActionKind.REMOVE
    # put down far from where it stood (beyond any same-label match)
    back = tracker.update([det("bowl", 0, 0), det("sugar", 0, 300), det("milk", -700, 200)])
    assert actions(back) == {
        "bowl#1": ActionKind.UNCHANGED,
        "sugar#1": ActionKind.UNCHANGED,
        "milk#1": ActionKind.ADD,
    }
    # two cups gone, two back: each takes the id of the one that stood nearest
    tracker.update([det("cup", 100, 100), det("cup", 500, 100)])
    tracker.update([])
    cups = tracker.update([det("cup", 520, 90), det("cup", 90, 120)])
    assert {(s.id, s.x_mm) for s in cups} == {("cup#1", 90), ("cup#2", 520)}
    # an unknown region never takes an id back
    tracker.update([det("unknown", 0, 0)])
    tracker.update([])
    assert [s.id for s in tracker.update([det("unknown", 0, 0)])] == ["unknown#2"]


def test_label_flicker_in_place_is_one_object() -> None:
    tracker = ObjectTracker()
    tracker.update([det("milk", 0, 0)])
    tracker.update([det("milk", 0, 0)])
    flicker = tracker.update([det("sugar", 2, 0)])
    assert [(s.id, s.label, s.action) for s in flicker] == [
        ("milk#1", "milk", ActionKind.UNCHANGED)
    ]


def test_an_object_gone_unknown_in_place_keeps_its_id_label_and_place() -> None:
    tracker = ObjectTracker()
    bowl = Detection("bowl", 0.2, 60.0, 0.0, (10, 10, 30, 30), (25.0, 25.0))
    tracker.update([bowl])
    # filled with cereal: unknown, and placed at the counter's height, 60 mm off
    filled = Detection("unknown", 0.4, 0.0, 0.0, (10, 10, 30, 31), (25.4, 27.0))
    state = tracker.update([filled])
    assert [(s.id, s.label, s.action) for s in state] == [("bowl#1", "bowl", ActionKind.UNCHANGED)]
    assert (state[0].x_mm, state[0].y_mm) == (60.0, 0.0)
    # an unknown region recognised later is not matched by the image: a distractor
    # (a towel) that passes once for an object does not become it
    tracker = ObjectTracker()
    tracker.update([Detection("unknown", 0.5, 0.0, 0.0, (10, 10, 40, 30), (30.0, 25.0))])
    once = tracker.update([Detection("milk", 0.3, 60.0, 0.0, (10, 10, 40, 30), (30.2, 25.0))])
    assert actions(once) == {"unknown#1": ActionKind.REMOVE, "milk#1": ActionKind.ADD}


def test_a_region_grown_around_its_old_box_has_not_moved() -> None:
    tracker = ObjectTracker()
    tracker.update([Detection("glass", 0.2, 0.0, 0.0, (20, 20, 30, 40), (35.0, 40.0))])
    # juice poured in: the glass shows more of itself, its centroid and estimate move
    filled = Detection("glass", 0.2, 9.0, 0.0, (19, 20, 32, 44), (35.0, 44.0))
    assert tracker.update([filled])[0].action is ActionKind.UNCHANGED
    # the same growth after it was lifted is a MOVE; a box moved over is one too
    assert tracker.update([filled], lifted={"glass#1"})[0].action is ActionKind.MOVE
    pushed = Detection("glass", 0.2, 18.0, 0.0, (25, 20, 32, 44), (40.0, 44.0))
    assert tracker.update([pushed])[0].action is ActionKind.MOVE


def test_a_region_shrunk_inside_its_old_box_has_not_moved() -> None:
    tracker = ObjectTracker()
    # a cup whose region held a neighbour's pixels too, or that something now hides in part
    tracker.update([Detection("cup", 0.2, 0.0, 0.0, (329, 79, 43, 49), (350.0, 103.0))])
    alone = Detection("cup", 0.2, 0.0, 30.0, (329, 79, 40, 32), (349.0, 95.0))
    assert tracker.update([alone])[0].action is ActionKind.UNCHANGED
    assert tracker.update([alone], lifted={"cup#1"})[0].action is ActionKind.MOVE
    # a smaller region that leaves the old box is a move
    slid = Detection("cup", 0.2, 0.0, 50.0, (300, 79, 40, 32), (320.0, 95.0))
    assert tracker.update([slid])[0].action is ActionKind.MOVE


def test_an_object_found_where_nothing_changed_was_there_unseen() -> None:
    tracker = ObjectTracker()
    tracker.update([det("milk", 0, 0)])
    # the cup was part of the milk's region, or missed: its pixels did not change
    states = tracker.update([det("milk", 0, 0), det("cup", 90, 0)], standing={1})
    assert actions(states) == {"milk#1": ActionKind.UNCHANGED, "cup#1": ActionKind.UNCHANGED}
    # one put down is new
    states = tracker.update([det("milk", 0, 0), det("cup", 90, 0), det("bowl", 200, 0)])
    assert actions(states)["bowl#1"] is ActionKind.ADD
    # matched objects are untouched by it: standing or not, one carried off is a move
    states = tracker.update([det("milk", 0, 0), det("cup", 90, 0), det("bowl", 300, 0)],
                            standing={2})
    assert actions(states)["bowl#1"] is ActionKind.MOVE


def test_empty_states() -> None:
    tracker = ObjectTracker()
    assert tracker.update([]) == []
    assert actions(tracker.update([det("bowl", 0, 0)])) == {"bowl#1": ActionKind.ADD}


def test_jittering_estimate_of_a_still_region_is_unchanged() -> None:
    tracker = ObjectTracker()
    still = Detection("milk", 0.1, 100.0, 50.0, (10, 10, 20, 20), centroid_px=(20.0, 20.0))
    tracker.update([still])
    tracker.update([still])
    jitter = Detection("milk", 0.1, 108.0, 46.0, (10, 10, 20, 20), centroid_px=(20.6, 19.7))
    state = tracker.update([jitter])[0]
    assert state.action is ActionKind.UNCHANGED
    assert (state.x_mm, state.y_mm) == (100.0, 50.0)
    moved = Detection("milk", 0.1, 108.0, 46.0, (14, 10, 20, 20), centroid_px=(24.0, 19.0))
    assert tracker.update([moved])[0].action is ActionKind.MOVE


def test_an_object_hidden_behind_another_stays_where_it_stood() -> None:
    tracker = ObjectTracker()
    tracker.update([det("bowl", 0, 0), det("milk", 300, 0)])
    # the cereal box put down in front of the bowl: no region of the bowl's own
    behind = tracker.update([det("milk", 300, 0), det("cereal", 0, -80)], hidden={"bowl#1"})
    assert actions(behind) == {
        "bowl#1": ActionKind.UNCHANGED, "milk#1": ActionKind.UNCHANGED, "cereal#1": ActionKind.ADD,
    }
    kept = [s for s in behind if s.id == "bowl#1"][0]
    assert (kept.x_mm, kept.y_mm) == (0, 0)
    # seen again once the box is taken away: the same object, not a new one
    again = tracker.update([det("bowl", 2, 0), det("milk", 300, 0)])
    assert actions(again) == {
        "bowl#1": ActionKind.UNCHANGED,
        "milk#1": ActionKind.UNCHANGED,
        "cereal#1": ActionKind.REMOVE,
    }
    # lifted during the movement, it was taken, whatever stands there now
    taken = tracker.update([det("milk", 300, 0), det("cereal", 0, -80)],
                           lifted={"bowl#1"}, hidden={"bowl#1"})
    assert actions(taken)["bowl#1"] is ActionKind.REMOVE


def test_an_object_that_stayed_is_reported_where_it_was_put() -> None:
    tracker = ObjectTracker()
    tracker.update([Detection("cup", 0.2, 0.0, 0.0, (329, 79, 43, 49), (350.0, 103.0))])
    # the bottle put down in front hides part of it: its estimate moves 30 mm, it does not
    hidden = Detection("cup", 0.2, 0.0, 30.0, (329, 79, 40, 32), (349.0, 95.0))
    state = tracker.update([hidden])[0]
    assert state.action is ActionKind.UNCHANGED
    assert (state.x_mm, state.y_mm) == (0.0, 0.0)
    # the next state is weighed against that estimate (3 mm on: still), not the place
    again = tracker.update([Detection("cup", 0.2, 0.0, 33.0, (329, 79, 40, 32), (349.0, 95.5))])[0]
    assert again.action is ActionKind.UNCHANGED
    assert (again.x_mm, again.y_mm) == (0.0, 0.0)
    moved = tracker.update([Detection("cup", 0.2, 200.0, 0.0, (529, 79, 43, 49), (550.0, 103.0))])[0]
    assert moved.action is ActionKind.MOVE
    assert (moved.x_mm, moved.y_mm) == (200.0, 0.0)
    stays = tracker.update([Detection("cup", 0.2, 203.0, 1.0, (529, 79, 43, 49), (551.0, 103.0))])
    assert (stays[0].x_mm, stays[0].y_mm) == (200.0, 0.0)
    removed = tracker.update([])[0]
    assert removed.action is ActionKind.REMOVE
    assert (removed.x_mm, removed.y_mm) == (200.0, 0.0)


def test_an_object_taken_for_another_where_it_stood_keeps_its_id_and_nearest_name() -> None:
    # A plate with cereal in it taken for a bowl: the bowl's height places it 40 mm off,
    # its centroid has not moved. One object, named by its nearest recognition (the plate).
    tracker = ObjectTracker()
    plate = Detection("plate", 0.05, 60.0, 0.0, (10, 10, 40, 30), (30.0, 25.0))
    tracker.update([plate])
    tracker.update([plate])
    as_bowl = Detection("bowl", 0.13, 20.0, 0.0, (10, 10, 40, 30), (30.3, 25.2))
    state = tracker.update([as_bowl])
    assert [(s.id, s.label, s.action, s.x_mm) for s in state] == [
        ("plate#1", "plate", ActionKind.UNCHANGED, 60.0)]
    # first taken for a carton (0.2 from its views), then recognised nearer as a bowl
    # (0.1): the same object, named and placed anew by the bowl, not moved
    tracker = ObjectTracker()
    tracker.update([Detection("milk", 0.2, 90.0, 0.0, (10, 10, 40, 30), (30.0, 25.0))])
    state = tracker.update([Detection("bowl", 0.1, 60.0, 0.0, (10, 10, 40, 30), (30.1, 25.0))])
    assert [(s.id, s.label, s.action, s.x_mm) for s in state] == [
        ("milk#1", "bowl", ActionKind.UNCHANGED, 60.0)]


def test_a_look_alike_recognised_once_at_the_edge_of_a_radius_goes_unknown() -> None:
    # an apple beside the cup: 0.29 from the cup's views against its unknown distance 0.3,
    # then unknown in the states after. One recognition at the edge does not name it.
    def apple(label, distance):
        return Detection(label, distance, 0.0, 0.0, (10, 10, 30, 30), (25.0, 25.0), 0.3)
    tracker = ObjectTracker()
    assert tracker.update([apple("cup", 0.29)])[0].label == "cup"
    assert tracker.update([apple("unknown", 0.31)])[0].label == "cup"  # one each: kept
    later = tracker.update([apple("unknown", 0.32)])
    assert [(s.id, s.label, s.action) for s in later] == [
        ("cup#1", "unknown", ActionKind.UNCHANGED)]
    # reported unknown, it is still matched (and analysed) as the object it was taken for
    assert later[0].name == "cup"
    assert tracker.present() == {"cup#1": ("unknown", 0.0, 0.0)}
    # recognised again as often as not: the cup's label comes back
    assert tracker.update([apple("cup", 0.28)])[0].label == "cup"
    # known_share 0: its nearest recognition names it whatever the others
    tracker = ObjectTracker(ActionConfig(known_share=0.0))
    tracker.update([apple("cup", 0.29)])
    for _ in range(3):
        state = tracker.update([apple("unknown", 0.32)])
    assert state[0].label == "cup"


def test_an_object_once_recognised_well_inside_its_radius_keeps_its_label() -> None:
    # a bowl recognised at 0.1 of a radius 0.4, then filled with cereal and unknown
    tracker = ObjectTracker()
    tracker.update([Detection("bowl", 0.1, 0.0, 0.0, (10, 10, 30, 30), (25.0, 25.0), 0.4)])
    for _ in range(4):
        state = tracker.update(
            [Detection("unknown", 0.5, 0.0, 0.0, (10, 10, 30, 31), (25.2, 25.0), 0.4)])
    assert [(s.id, s.label) for s in state] == [("bowl#1", "bowl")]
    # sure_share 0: no recognition is sure, the unknown ones outweigh it
    tracker = ObjectTracker(ActionConfig(sure_share=0.0))
    tracker.update([Detection("bowl", 0.1, 0.0, 0.0, (10, 10, 30, 30), (25.0, 25.0), 0.4)])
    for _ in range(2):
        state = tracker.update(
            [Detection("unknown", 0.5, 0.0, 0.0, (10, 10, 30, 31), (25.2, 25.0), 0.4)])
    assert state[0].label == "unknown"


def test_an_object_is_judged_by_its_last_recognitions() -> None:
    # unknown for six states (a hand over it), then recognised in three: its label, as
    # three of its last five recognitions (known_window) gave it
    def bowl(label, distance):
        return Detection(label, distance, 0.0, 0.0, (10, 10, 30, 30), (25.0, 25.0), 0.36)
    tracker = ObjectTracker()
    for _ in range(6):
        tracker.update([bowl("unknown", 0.4)])
    labels = [tracker.update([bowl("bowl", 0.22)])[0].label for _ in range(3)]
    assert labels == ["unknown", "unknown", "bowl"]
    # over its whole life (a window as long) three of nine are too few
    tracker = ObjectTracker(ActionConfig(known_window=9))
    for _ in range(6):
        tracker.update([bowl("unknown", 0.4)])
    assert [tracker.update([bowl("bowl", 0.22)])[0].label for _ in range(3)][-1] == "unknown"


def test_what_is_reported_does_not_change_which_object_is_which() -> None:
    # a steel piece beside a cup taken once for the spoon, unknown since; then the piece is
    # gone and the cup goes unknown in place (its estimate 26 mm off, 30 mm from the piece).
    # Ids and actions are those of a tracker that reports every label.
    def states(config):
        tracker = ObjectTracker(config)
        cup = Detection("cup", 0.1, 726.0, 0.0, (100, 100, 40, 40), (120.0, 120.0), 0.4)
        piece = Detection("spoon", 0.29, 670.0, 0.0, (80, 100, 10, 30), (85.0, 115.0), 0.3)
        out = [tracker.update([cup, piece])]
        piece = replace(piece, label="unknown", distance=0.35)
        for _ in range(3):
            out.append(tracker.update([cup, piece]))
        out.append(tracker.update([replace(cup, label="unknown", distance=0.5, x_mm=700.0)]))
        return out
    reporting = states(ActionConfig())
    naming = states(ActionConfig(known_share=0.0))
    assert [[(s.id, s.action) for s in state] for state in reporting] == [
        [(s.id, s.action) for s in state] for state in naming]
    assert [(s.id, s.label, s.action) for s in reporting[-1]] == [
        ("cup#1", "cup", ActionKind.UNCHANGED), ("spoon#1", "unknown", ActionKind.REMOVE)]
