"""The arm and skin tests on a counter that is itself skin-coloured (a wood counter)."""

from __future__ import annotations

import numpy as np

from kitchenact_cli.config.state import ArmConfig, SkinConfig
from kitchenact_cli.state import arms
from kitchenact_cli.vision.geometry import region_from_mask
from kitchenact_cli.vision.recognise import UNKNOWN, Recognition

WOOD = (90, 140, 200)  # BGR, a light orange-brown: inside the YCrCb skin box
GREY = (150, 150, 150)  # a grey tile: no skin
SKIN = (120, 150, 220)
SLEEVE = (160, 60, 30)  # a blue sleeve


def _scene(counter: tuple[int, int, int], shadow_on_counter: bool):
    """A 240 x 320 image of a counter with a band from the left border (80 x 200 px) that
    is either the counter in a cast shadow (0.75 of its light, a little warmer) or an arm:
    a blue sleeve ending in a hand of skin."""
    empty = np.full((240, 320, 3), counter, np.uint8)
    image = empty.copy()
    band = (slice(80, 160), slice(0, 200))
    if shadow_on_counter:
        shaded = np.array(counter, np.float32) * np.array([0.68, 0.74, 0.8])
        image[band] = shaded.astype(np.uint8)
    else:
        image[80:160, 0:120] = SLEEVE
        image[80:160, 120:200] = SKIN
    mask = np.zeros(image.shape[:2], bool)
    mask[band] = True
    return image, empty.astype(np.float32), region_from_mask(mask, None)


def _is_arm(image, empty, region) -> tuple[bool, bool]:
    unknown = Recognition(UNKNOWN, 1.0, "cup", "cup_1.png")
    skin = arms.skin_from_border(image, [region], SkinConfig(), empty)
    arm = arms.arm_in_view(image, [region], [unknown], set(), lambda r: frozenset(),
                           ArmConfig(), empty, SkinConfig().shade_ratio)
    return skin, arm


def test_the_shadow_of_a_skin_coloured_counter_from_the_border_is_no_arm():
    image, empty, region = _scene(WOOD, shadow_on_counter=True)
    assert region.touches_border and region.area_px == 80 * 200
    # without the empty counter, the shaded wood reads as an arm's skin and sleeve
    assert arms.skin_pixels(image, region) == region.area_px
    assert arms.skin_from_border(image, [region], SkinConfig())
    assert _is_arm(image, empty, region) == (False, False)


def test_an_arm_over_a_skin_coloured_counter_is_still_an_arm():
    image, empty, region = _scene(WOOD, shadow_on_counter=False)
    # the hand is brighter than the wood in every channel: no shadow of it
    assert arms.skin_pixels(image, region, empty) == 80 * 80
    assert _is_arm(image, empty, region) == (True, True)


def test_a_skin_coloured_counter_in_shadow_counts_once_it_is_brighter_than_the_counter():
    image, empty, region = _scene(WOOD, shadow_on_counter=True)
    # the same pixels over a darker counter cannot be its shadow
    darker = empty * 0.6
    assert arms.skin_pixels(image, region, darker) == region.area_px


def test_an_arm_over_a_grey_counter_shows_its_skin():
    image, empty, region = _scene(GREY, shadow_on_counter=False)
    assert arms.skin_pixels(image, region, empty) == 80 * 80
    assert _is_arm(image, empty, region) == (True, True)


def test_a_noisy_shadow_of_a_skin_coloured_counter_is_no_arm():
    """A lossy codec's noise lifts single pixels of a shadow above the counter; the
    comparison is smoothed and allows skin.shade_ratio."""
    image, empty, region = _scene(WOOD, shadow_on_counter=True)
    # a faint shadow (0.9 of the light) with the noise on it
    noise = np.random.default_rng(5).normal(0, 8, image.shape)
    noisy = image.copy()
    noisy[80:160, 0:200] = np.clip(
        np.array(WOOD, np.float32) * 0.9 + noise[80:160, 0:200], 0, 255).astype(np.uint8)
    brighter = np.any(noisy[80:160, 0:200] > empty[80:160, 0:200], axis=2)
    assert brighter.sum() > SkinConfig().arm_skin_px  # pixel by pixel it would be an arm
    assert _is_arm(noisy, empty, region) == (False, False)
