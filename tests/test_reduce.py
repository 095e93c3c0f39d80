"""Area reduction by linear halvings against OpenCV's area resize."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from kitchenact_cli.vision.reduce import reduce_to_width


@pytest.mark.parametrize(("size", "width", "smooth"), [
    ((480, 640), 160, False), ((480, 640), 40, False), ((481, 641), 160, False),
    ((480, 640), 150, True),  # not a power of two: other footprints, fine on smooth images
])
def test_reduction_is_the_area_average(size: tuple[int, int], width: int, smooth: bool) -> None:
    rng = np.random.default_rng(4)
    image = rng.integers(0, 256, (*size, 3), dtype=np.uint8)
    if smooth:
        image = cv2.GaussianBlur(image, (0, 0), 6)
    small = reduce_to_width(image, width)
    height = round(size[0] * width / size[1])
    assert small.shape == (height, width, 3) and small.dtype == np.uint8
    area = cv2.resize(image, (width, height), interpolation=cv2.INTER_AREA)
    # halvings round at every step: at most a level or two from one area resize
    assert np.abs(small.astype(int) - area.astype(int)).max() <= 2


def test_grey_and_float_keep_their_type() -> None:
    grey = np.arange(480 * 640, dtype=np.float32).reshape(480, 640)
    small = reduce_to_width(grey, 160)
    assert small.shape == (120, 160) and small.dtype == np.float32
    # a linear ramp's area means are exact
    expected = cv2.resize(grey, (160, 120), interpolation=cv2.INTER_AREA)
    np.testing.assert_allclose(small, expected, rtol=1e-6)
