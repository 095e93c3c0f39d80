"""A session's colours brought to the levels of its enrollment.

The objects are recognised by comparing a session's pixels with enrollment views taken as
photographs; a recording's pipeline can shift every level of a channel by a few grey levels
on the way. OpenCV's mp4 writer does: its colour conversion truncates where it should round,
so a frame comes back 1.5-3 levels darker per channel than the same frame as a JPEG, at
every level. The rg chromaticity does not change with a gain but does with an offset, and
most in dark pixels: a dark mug's colours move beyond its views'.

The counter is seen empty twice, by the same camera from the same place: at enrollment
(``background.*``) and at the session's start (the segmenter's reference). Both are reduced
to a grid of cell means (``recognition.level_grid_columns``; the model file keeps the
enrollment's); per channel, the median over the cells of their difference is the session's
offset, which objects standing in a minority of the cells do not move. Only an offset is
fitted: the counter's levels span too narrow a range to tell a gain from an offset, and a
gain leaves the chromaticity alone. An offset beyond ``recognition.level_offset_max`` is not
a pipeline's rounding (another light, another counter, the camera moved): the colours are
then compared as they are.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt


@dataclass(frozen=True, slots=True)
class EmptyCounter:
    """The empty counter as enrolled: the image's size and its cell means.

    Attributes:
        size: ``(width, height)`` px of ``background.*``; a session of another size is not
            the same view of the counter, and its levels are not matched.
        means: :func:`counter_grid` of it, ``(rows, cols, 3)`` float32.
    """

    size: tuple[int, int]
    means: npt.NDArray[np.float32]

    @classmethod
    def of(cls, bgr: npt.NDArray[np.generic], columns: int) -> EmptyCounter:
        """The empty counter of an image, ``columns`` cells across and rows in the image's
        proportion."""
        height, width = bgr.shape[:2]
        rows = max(1, round(columns * height / width))
        return cls((int(width), int(height)), counter_grid(bgr, rows, columns))


def counter_grid(bgr: npt.NDArray[np.generic], rows: int, cols: int) -> npt.NDArray[np.float32]:
    """The image's cell means on a ``rows`` x ``cols`` grid, ``(rows, cols, 3)`` float32."""
    image = np.asarray(bgr, np.float32)
    return cv2.resize(image, (cols, rows), interpolation=cv2.INTER_AREA).reshape(rows, cols, 3)


def level_offsets(
    session: npt.NDArray[np.floating], enrolled: npt.NDArray[np.floating], max_offset: float
) -> npt.NDArray[np.float32] | None:
    """Per channel (B, G, R), what to add to the session's levels to meet the enrollment's:
    the median over the cells of the two grids' (of one shape) difference. ``None`` when
    some channel's is beyond ``max_offset`` grey levels."""
    difference = (np.asarray(enrolled, np.float32) - np.asarray(session, np.float32))
    offsets = np.median(difference.reshape(-1, 3), axis=0).astype(np.float32)
    if np.abs(offsets).max() > max_offset:
        return None
    return offsets  # type: ignore[no-any-return]


def changes_levels(offsets: npt.NDArray[np.float32] | None) -> bool:
    """Whether adding ``offsets`` changes a level: some offset rounds to a step."""
    return offsets is not None and bool(np.abs(offsets).max() >= 0.5)


def at_levels(bgr: npt.NDArray[np.uint8], offsets: npt.NDArray[np.float32] | None
              ) -> npt.NDArray[np.uint8]:
    """The image with ``offsets`` added per channel (saturated); itself when there are none
    or every one rounds to no change."""
    if offsets is None or not changes_levels(offsets):
        return bgr
    return cv2.add(bgr, (float(offsets[0]), float(offsets[1]), float(offsets[2]), 0.0))
