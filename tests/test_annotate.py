"""Labels drawn on frames: the outline stays on the text on any OpenCV."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from kitchenact_cli.outputs.annotate import FONT, draw_label


def _ink_columns(mask: np.ndarray) -> tuple[int, int]:
    cols = np.flatnonzero(mask.any(axis=0))
    return int(cols[0]), int(cols[-1])


@pytest.mark.parametrize("text", ["sugar#10 0.09 MOVE", "UNCHANGED", "bowl#3 0.21 ADD"])
@pytest.mark.parametrize("scale", [0.33, 0.4, 0.5])
def test_label_ink_is_the_text_drawn_once_plus_its_outline(text: str, scale: float) -> None:
    origin = (10, 30)
    once = np.zeros((50, 400, 3), np.uint8)
    cv2.putText(once, text, origin, FONT, scale, (255, 255, 255), 1)
    first, last = _ink_columns(once.max(axis=2) > 40)

    grey = np.full((50, 400, 3), 128, np.uint8)
    draw_label(grey, text, origin, scale, (0, 200, 255))
    difference = np.abs(grey.astype(int) - 128).max(axis=2)
    inked = difference > 40
    # (OpenCV 5 smooths every glyph's edge: ink is what differs clearly from the ground)
    coloured = np.abs(grey.astype(int) - (0, 200, 255)).max(axis=2) < 60
    text_first, text_last = _ink_columns(coloured)
    # the text itself lands where a single pass puts it ...
    assert first <= text_first and text_last <= last
    assert text_last - text_first >= (last - first) * 0.9
    # ... and the outline adds a pixel or two each side, not a copy drifting off it
    ink_first, ink_last = _ink_columns(inked)
    assert first - 2 <= ink_first <= first and last <= ink_last <= last + 2


def _record(t: float) -> dict:
    return {"t": t, "motion": "static", "episode": None, "activity": None,
            "instant": {"coffee": 0.2}, "accumulated": {"coffee": 0.5}}


@pytest.mark.parametrize("size", [(64, 48), (65, 47)])
def test_annotated_video_is_h264_a_browser_plays(tmp_path, size: tuple[int, int]) -> None:
    import av

    import inspect

    from kitchenact_cli.outputs.annotate import Annotator

    panel = inspect.signature(Annotator).parameters["panel_width"].default

    path = tmp_path / "annotated.mp4"
    annotator = Annotator(path, 15.000000000084842, size, ["coffee"])
    rng = np.random.default_rng(0)
    for i in range(20):
        annotator.frame(rng.integers(0, 255, (size[1], size[0], 3), np.uint8), _record(i / 15))
    annotator.close()
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        assert stream.codec_context.name == "h264"
        assert stream.format.name == "yuv420p"  # what browsers decode
        # sides padded to even numbers for 4:2:0
        assert (stream.width, stream.height) == (size[0] + panel + (size[0] % 2),
                                                 size[1] + size[1] % 2)
        assert stream.average_rate == 15
        assert sum(1 for _ in container.decode(stream)) == 20
    # and OpenCV reads it back (the report takes its key frames from it)
    capture = cv2.VideoCapture(str(path))
    capture.set(cv2.CAP_PROP_POS_FRAMES, 10)
    ok, image = capture.read()
    capture.release()
    assert ok and image.shape[1] == size[0] + panel + (size[0] % 2)
