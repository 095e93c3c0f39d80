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
from kitchenact_cli.config import ArmConfig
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


def skin_pixels(bgr: npt.NDArray[np.uint8], region: Region,
                reference: npt.NDArray[np.generic] | None = None) -> int:
    """Skin-coloured pixels of a region (:data:`SKIN_YCRCB`); with the empty counter's
    ``reference``, only those over a counter not of skin colour itself: on a wooden
    counter every changed pixel (a shadow, an exposure step) is of skin colour, and skin
    tells nothing there."""
    x, y, w, h = region.bbox
    skin = _skin(bgr[y : y + h, x : x + w])
    if reference is not None:
        skin &= ~_skin(reference[y : y + h, x : x + w])
    return int(np.count_nonzero(skin & region.mask[y : y + h, x : x + w]))


def _skin(bgr: npt.NDArray[np.generic]) -> npt.NDArray[np.bool_]:
    if bgr.dtype != np.uint8:  # the segmenter's reference is a float mean of frames
        bgr = np.clip(np.rint(bgr), 0, 255).astype(np.uint8)
    return cv2.inRange(cv2.cvtColor(bgr, cv2.COLOR_BGR2YCrCb), *SKIN_YCRCB) > 0


def skin_from_border(bgr: npt.NDArray[np.uint8], regions: Sequence[Region],
                     arm_skin_px: int, reference: npt.NDArray[np.generic] | None = None) -> bool:
    """A region from the image border shows an arm's skin (``arm_skin_px`` pixels, over
    a counter not of skin colour: :func:`skin_pixels`)."""
    return any(region.touches_border and skin_pixels(bgr, region, reference) >= arm_skin_px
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
    reference: npt.NDArray[np.generic] | None = None,
) -> bool:
    """Whether an unknown region is an arm (then the state is no static state).

    A large unknown region from the image border is an arm in a long sleeve. So is an
    unknown hand, mostly skin, whose changed area (shadows included) reaches the border
    where the session's arms come in (``entry``, :func:`entry_sides`): its sleeve has the
    counter's colour, and the segmentation took it for shadow.
    """
    for region, recognition in zip(regions, recognitions, strict=True):
        if recognition.label != UNKNOWN:
            continue
        if region.touches_border and region.area_px >= config.arm_area_px:
            return True
        if entry and not region.touches_border:
            skin = skin_pixels(bgr, region, reference)
            if (skin >= config.hand_skin_px and skin >= config.hand_skin_share * region.area_px
                    and entry & sides_reached(region)):
                return True
    return False
