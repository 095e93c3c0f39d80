"""Frames reduced by area averaging, cheaply.

A linear resize to exactly half the size samples between every two pixels, so it is the
mean of each 2 x 2 block: an area average several times cheaper than ``INTER_AREA``.
Halvings down to the wanted width, then one area resize for what is left: for a
power-of-two ratio (640 -> 160 px) the same image as one area resize (to rounding) at a
fraction of the cost; otherwise the last step's footprints differ a little from one
area resize's, which smooth images do not show.
"""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt


def reduce_to_width(image: npt.NDArray[np.generic], width: int) -> npt.NDArray[np.generic]:
    """``image`` (h, w[, c]) area-averaged to ``width`` px wide, aspect kept, same dtype."""
    height, full = image.shape[:2]
    target = (width, max(1, round(height * width / full)))
    small = image
    while small.shape[1] >= 2 * width and small.shape[1] % 2 == 0 and small.shape[0] % 2 == 0:
        small = cv2.resize(small, (small.shape[1] // 2, small.shape[0] // 2),
                           interpolation=cv2.INTER_LINEAR)
    if (small.shape[1], small.shape[0]) != target:
        small = cv2.resize(small, target, interpolation=cv2.INTER_AREA)
    return small
