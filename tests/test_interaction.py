import numpy as np

from kitchenact_cli.config import FunctionalConfig
from kitchenact_cli.functional.interaction import InteractionRecorder
from kitchenact_cli.records import Frame, HandPosition
from tests.test_position import tilted_camera

OBJECT_RADIUS_M = FunctionalConfig().object_radius_m
HAND_GAP_FRAMES = FunctionalConfig().hand_gap_frames


def frame(index: int, hand_m: np.ndarray | None) -> Frame:
    hands = () if hand_m is None else (HandPosition("right_hand_1", tuple(hand_m)),)
    return Frame(index, index / 15, index, np.zeros((4, 4, 3), np.uint8), hands=hands)


def test_hand_approaching_touching_carrying_and_leaving_gives_the_states() -> None:
    calibration = tilted_camera()
    recorder = InteractionRecorder(calibration, {"cup": 100.0}, FunctionalConfig(d1=0.3, d2=0.08))
    cup_top = calibration.counter_to_camera([[0.0, 0.0]], 100.0)[0]  # m, camera frame
    up = calibration.counter_to_camera([[0.0, 0.0]], 1000.0)[0] - cup_top
    up /= np.linalg.norm(up)
    objects = {"cup#1": ("cup", 0.0, 0.0)}
    heights = [0.6, 0.5, 0.25, 0.15, 0.05, 0.0, 0.0, 0.0, 0.05, 0.2, 0.4]
    for i, gap in enumerate(heights):  # the hand comes down onto the cup's top and back up
        hand = cup_top + up * (gap + OBJECT_RADIUS_M)
        recorder.update(frame(i, hand), objects, carried={"cup#1"} if 5 <= i <= 7 else ())
    recorder.update(frame(len(heights), None), objects, carried=())  # hand lost: idle
    (label, string), = recorder.strings().values()
    assert label == "cup"
    assert string == "IIAACUUUCLII"
    assert recorder.hands_seen


def test_object_away_from_the_counter_and_back_is_held_while_a_hand_is_in_view() -> None:
    calibration = tilted_camera()
    recorder = InteractionRecorder(calibration, {"milk": 200.0},
                                   FunctionalConfig(d1=0.3, d2=0.08))
    on_counter = {"milk#1": ("milk", 0.0, 0.0)}
    in_view = calibration.counter_to_camera([[0.0, 0.0]], 600.0)[0]  # far above the milk
    out_of_view = calibration.counter_to_camera([[3000.0, 0.0]], 300.0)[0]
    assert recorder._in_view(in_view[None]) and not recorder._in_view(out_of_view[None])
    recorder.update(frame(0, in_view), on_counter, carried=())
    recorder.update(frame(1, in_view), on_counter, carried={"milk#1"}, moving=True)
    # a static state sees it gone: held while pouring, carried (moving), then out of view
    recorder.update(frame(2, in_view), {}, carried=(), moving=False)
    recorder.update(frame(3, in_view), {}, carried=(), moving=False)
    recorder.update(frame(4, in_view), {}, carried=(), moving=True)
    recorder.update(frame(5, out_of_view), {}, carried=(), moving=True)
    recorder.update(frame(6, None), {}, carried=(), moving=False)
    recorder.update(frame(7, in_view), on_counter, carried=())  # back with its id
    assert recorder.strings() == {"milk#1": ("milk", "IUCCUIII")}


def test_object_that_never_comes_back_ends_where_it_left() -> None:
    calibration = tilted_camera()
    recorder = InteractionRecorder(calibration, {}, FunctionalConfig(d1=0.3, d2=0.08))
    hand = calibration.counter_to_camera([[0.0, 0.0]], 10.0)[0]
    recorder.update(frame(0, hand), {"cup#1": ("cup", 0.0, 0.0)}, carried=())
    for i in range(1, 50):
        recorder.update(frame(i, hand), {}, carried=(), moving=True)
    assert recorder.strings() == {"cup#1": ("cup", "C")}


def test_object_first_seen_after_a_hand_visit_was_carried_in_during_it() -> None:
    calibration = tilted_camera()
    recorder = InteractionRecorder(calibration, {}, FunctionalConfig(d1=0.3, d2=0.08))
    hand = calibration.counter_to_camera([[0.0, 0.0]], 600.0)[0]  # in view, far from the cup
    cup = {"cup#1": ("cup", 0.0, 0.0)}
    visits = [  # (hand in view, scene moving)
        (True, True), (False, False),  # an earlier visit, then the hand is away
        (True, True), (True, False), (True, True),  # brings the cup, pours (still) on the way
        (False, True), (False, False),  # leaves the view, the scene settles
    ]
    for i, (in_view, moving) in enumerate(visits):
        recorder.update(frame(i, hand if in_view else None), {}, carried=(), moving=moving)
    recorder.update(frame(len(visits), None), cup, carried=())  # the state that finds it
    assert recorder.strings() == {"cup#1": ("cup", "UCUIII")}
    # a hand in view all along: the visit counts back over two movements at most
    recorder = InteractionRecorder(calibration, {}, FunctionalConfig(d1=0.3, d2=0.08))
    for i, moving in enumerate([True, False, True, False, True, False]):
        recorder.update(frame(i, hand), {}, carried=(), moving=moving)
    recorder.update(frame(6, None), cup, carried=())
    assert recorder.strings() == {"cup#1": ("cup", "UCUCI")}


def test_a_hand_out_of_view_for_a_frame_or_two_is_still_on_the_visit_that_brings_an_object(
) -> None:
    # Carrying a cup in along the image's edge, the hand leaves the view for two frames:
    # the visit that brought the cup is the whole of it, those two frames held as well.
    # Out of view for longer, it was another visit.
    calibration = tilted_camera()
    hand = calibration.counter_to_camera([[0.0, 0.0]], 600.0)[0]
    cup = {"cup#1": ("cup", 0.0, 0.0)}

    def carried_in(gap: int) -> str:
        recorder = InteractionRecorder(calibration, {}, FunctionalConfig(d1=0.3, d2=0.08))
        in_view = [True] * 5 + [False] * gap + [True] * 4 + [False] * 3
        for i, seen in enumerate(in_view):
            recorder.update(frame(i, hand if seen else None), {}, carried=(), moving=True)
        recorder.update(frame(len(in_view), None), cup, carried=())
        return recorder.strings()["cup#1"][1]

    assert carried_in(2) == "U" * 11 + "IIII"
    assert carried_in(HAND_GAP_FRAMES + 1) == "U" * 4 + "IIII"


def test_object_hidden_where_it_stood_gets_the_hands_distance_not_held() -> None:
    calibration = tilted_camera()
    recorder = InteractionRecorder(calibration, {"bowl": 60.0}, FunctionalConfig(d1=0.3, d2=0.08))
    bowl = {"bowl#1": ("bowl", 0.0, 0.0)}
    top = calibration.counter_to_camera([[0.0, 0.0]], 60.0)[0]
    up = calibration.counter_to_camera([[0.0, 0.0]], 1000.0)[0] - top
    up /= np.linalg.norm(up)
    recorder.update(frame(0, top + up * 0.5), bowl, carried=())
    # an arm over the bowl at a static state: the state misses it, the hand comes down
    # close and goes back up; it was never seen lifted
    for i, gap in enumerate([0.2, 0.05, 0.05, 0.2], start=1):
        recorder.update(frame(i, top + up * (gap + OBJECT_RADIUS_M)), {}, carried=(),
                        moving=True)
    recorder.update(frame(5, top + up * 0.5), {"bowl#1": ("bowl", 10.0, -5.0)}, carried=())
    assert recorder.strings() == {"bowl#1": ("bowl", "IACCLI")}
    # put down elsewhere, it was away: held while a hand was in view
    for i in range(6, 8):
        recorder.update(frame(i, top + up * 0.5), {}, carried=(), moving=True)
    recorder.update(frame(8, top + up * 0.5), {"bowl#1": ("bowl", 200.0, 0.0)}, carried=())
    assert recorder.strings()["bowl#1"][1] == "IACCLIUUI"
