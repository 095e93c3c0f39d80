"""The skin tests of a still scene: skin tells an arm only over a counter not of its colour."""

from __future__ import annotations

import numpy as np

from kitchenact_cli.config import AnalysisConfig
from kitchenact_cli.state.arms import skin_from_border, skin_pixels
from kitchenact_cli.vision.geometry import region_from_mask

SKIN_BGR = (120, 150, 210)  # a light skin tone: Y 165, Cr 160, Cb 103
WOOD_BGR = (80, 140, 190)  # a pine counter: Y 148, Cr 158, Cb 90, inside the skin range too
GREY_BGR = (128, 128, 128)


def _scene(counter: tuple[int, int, int], patch: tuple[int, int, int], dim: float = 1.0):
    """An empty counter, and a frame with a patch from the right border over it."""
    # a mean of frames: not whole grey levels
    reference = np.empty((120, 160, 3), np.float32)
    reference[:] = np.array(counter, np.float32) + 0.37
    frame = np.clip(reference, 0, 255).astype(np.uint8)
    frame[40:80, 100:] = np.clip(np.array(patch) * dim, 0, 255).astype(np.uint8)
    mask = np.zeros(frame.shape[:2], bool)
    mask[40:80, 100:] = True
    return frame, reference, region_from_mask(mask, None)


def test_an_arm_from_the_border_shows_skin_over_a_grey_counter() -> None:
    arm_skin_px = AnalysisConfig().state.skin.arm_skin_px
    frame, reference, region = _scene(GREY_BGR, SKIN_BGR)
    assert region.touches_border
    assert skin_pixels(frame, region, reference) == region.area_px
    assert skin_from_border(frame, [region], arm_skin_px, reference)


def test_a_shade_on_a_wooden_counter_is_no_arm_though_of_skin_colour() -> None:
    arm_skin_px = AnalysisConfig().state.skin.arm_skin_px
    # an exposure step or a shadow over the wood, cut by the border
    frame, reference, region = _scene(WOOD_BGR, WOOD_BGR, dim=0.85)
    assert skin_pixels(frame, region) == region.area_px  # without the counter: all skin
    assert skin_pixels(frame, region, reference) == 0
    assert not skin_from_border(frame, [region], arm_skin_px, reference)
    assert skin_from_border(frame, [region], arm_skin_px)
