import numpy as np

from kitchenact_cli.config import FunctionalConfig
from kitchenact_cli.interaction import OBJECT_RADIUS_M, InteractionRecorder
from kitchenact_cli.records import Frame, HandPosition
from tests.test_position import tilted_camera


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
