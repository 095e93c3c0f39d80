"""The arm and skin tests: a pause with the arm still over the counter is no static state.

A hand seen in the image (its tf position), a region from the image border that shows an
arm's skin, or an unknown region that is an arm (a long sleeve from the border, or a hand
off a sleeve of the counter's colour, from the side the session's arms come in) dismisses
the state: no object is analysed while a hand may cover it.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Sequence

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.calibration import CameraCalibration
from kitchenact_cli.config import ArmConfig, SkinConfig
from kitchenact_cli.records import HandPosition
from kitchenact_cli.vision.geometry import Region
from kitchenact_cli.vision.recognise import UNKNOWN, Recognition

# The skin colours in YCrCb (Chai and Ngan, 1999): Y, Cr, Cb from ... to.
SKIN_YCRCB = ((40, 135, 85), (255, 175, 130))


def hand_in_view(hands: Sequence[HandPosition], calibration: CameraCalibration) -> bool:
    """Some tf hand projects into the image."""
    if not hands:
        return False
    width, height = calibration.size
    pixels = calibration.camera_to_pixels([hand.xyz for hand in hands])
    u, v = pixels[:, 0], pixels[:, 1]
    with np.errstate(invalid="ignore"):  # NaN: behind the camera or outside its field
        return bool(np.any((u >= 0) & (u < width) & (v >= 0) & (v < height)))


def _skin(bgr: npt.NDArray[np.uint8]) -> npt.NDArray[np.bool_]:
    return cv2.inRange(cv2.cvtColor(bgr, cv2.COLOR_BGR2YCrCb), *SKIN_YCRCB) > 0


def skin_pixels(bgr: npt.NDArray[np.uint8], region: Region,
                counter: npt.NDArray[np.float32] | None = None, shade_ratio: float = 1.0) -> int:
    """Skin-coloured pixels of a region (:data:`SKIN_YCRCB`).

    ``counter``: the empty counter (the segmenter's reference, BGR, brought to the frame's
    exposure); where it is itself skin-coloured (a wood or cork counter), a skin-coloured
    pixel no brighter than ``shade_ratio`` of it in any channel may be its cast shadow, and
    is no evidence of an arm (a hand over such a counter shows brighter somewhere). None:
    every skin-coloured pixel counts.
    """
    return _skin_counts(bgr, region, counter, shade_ratio)[0]


def _skin_counts(bgr: npt.NDArray[np.uint8], region: Region,
                 counter: npt.NDArray[np.float32] | None,
                 shade_ratio: float) -> tuple[int, int]:
    """A region's skin-coloured pixels that are not the skin-coloured counter in shadow
    (:func:`skin_pixels`), and those that may be (0 without ``counter``)."""
    x, y, w, h = region.bbox
    crop = bgr[y : y + h, x : x + w]
    skin = _skin(crop) & region.mask[y : y + h, x : x + w]
    if counter is None:
        return int(np.count_nonzero(skin)), 0
    empty = counter[y : y + h, x : x + w]
    # smoothed as the segmenter's colour test is: a codec's noise on a grain is per pixel
    dimmed = np.all(cv2.GaussianBlur(crop.astype(np.float32), (5, 5), 0)
                    <= shade_ratio * cv2.GaussianBlur(empty, (5, 5), 0), axis=2)
    shade = _skin(np.clip(empty, 0, 255).astype(np.uint8)) & dimmed
    return int(np.count_nonzero(skin & ~shade)), int(np.count_nonzero(skin & shade))


def skin_from_border(bgr: npt.NDArray[np.uint8], regions: Sequence[Region],
                     config: SkinConfig, counter: npt.NDArray[np.float32] | None = None) -> bool:
    """A region from the image border shows an arm's skin (``config.arm_skin_px`` pixels;
    with the empty ``counter``, not counting its own shadow, see :func:`skin_pixels`)."""
    return any(region.touches_border
               and skin_pixels(bgr, region, counter, config.shade_ratio) >= config.arm_skin_px
               for region in regions)


def entry_sides(arm_sides: Counter[str]) -> set[str]:
    """The sides of the frame the session's arms come in from: those its movements covered
    most often (none before the first movement).
    """
    most = max(arm_sides.values(), default=0)
    return {side for side, count in arm_sides.items() if count == most}


def arm_in_view(
    bgr: npt.NDArray[np.uint8], regions: Sequence[Region], recognitions: Sequence[Recognition],
    entry: set[str], sides_reached: Callable[[Region], frozenset[str]], config: ArmConfig,
    counter: npt.NDArray[np.float32] | None = None, shade_ratio: float = 1.0,
) -> bool:
    """Whether an unknown region is an arm (then the state is no static state).

    A large unknown region from the image border is an arm in a long sleeve. So is an
    unknown hand, mostly skin, whose changed area (shadows included) reaches the border
    where the session's arms come in (``entry``, :func:`entry_sides`): its sleeve has the
    counter's colour, and the segmentation took it for shadow. ``counter``: the empty
    counter at the frame's exposure; a skin-coloured counter's own cast shadow (a shaded
    wood counter stays skin-coloured, :func:`skin_pixels` with ``shade_ratio``) counts
    neither as skin nor to a sleeve's area.
    """
    for region, recognition in zip(regions, recognitions, strict=True):
        if recognition.label != UNKNOWN:
            continue
        if region.touches_border and (
                region.area_px - _skin_counts(bgr, region, counter, shade_ratio)[1]
                >= config.arm_area_px):
            return True
        if entry and not region.touches_border:
            skin = skin_pixels(bgr, region, counter, shade_ratio)
            if (skin >= config.hand_skin_px and skin >= config.hand_skin_share * region.area_px
                    and entry & sides_reached(region)):
                return True
    return False
