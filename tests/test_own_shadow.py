"""An object's own shadow taken out of its region before it is placed or measured."""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest

from kitchenact_cli.config import SegmentConfig
from kitchenact_cli.vision.segment import Segmenter, exposure_gains, without_own_shadow

SIZE = (240, 320)  # rows, columns
BOX = (slice(80, 150), slice(100, 160))  # the object, 70 x 60 px


def _striped_counter() -> np.ndarray:
    """A wooden counter: planks of two tones, 24 px wide, with a faint grain."""
    rng = np.random.default_rng(3)
    counter = np.empty((*SIZE, 3), np.float32)
    planks = (np.arange(SIZE[1]) // 24) % 2 == 0
    counter[:, planks] = (70, 130, 180)
    counter[:, ~planks] = (95, 160, 205)
    counter += rng.normal(0.0, 2.0, counter.shape).astype(np.float32)
    return counter


def _shadow_strength(hard: bool) -> np.ndarray:
    """A shadow cast to the right of and below the object, soft (a penumbra of sigma 6 px:
    a large lamp, or a window) or sharp (2 px: a small lamp)."""
    shadow = np.zeros(SIZE, np.float32)
    shadow[95:175, 130:230] = 1.0
    return cv2.GaussianBlur(shadow, (0, 0), 2.0 if hard else 6.0)


def _scene(counter: np.ndarray, shadow: np.ndarray, lamp: tuple[float, float, float],
           depth: float) -> np.ndarray:
    """The counter with one lamp's light (per channel share ``lamp``) taken away under the
    shadow, ``depth`` of it at the core; the object drawn over it."""
    taken = depth * shadow[..., None] * np.array(lamp, np.float32)[None, None]
    image = counter * (1.0 - taken)
    image[BOX] = (40, 40, 190)  # a red box
    return np.clip(image + 0.5, 0, 255).astype(np.uint8)


def _region(image: np.ndarray, counter: np.ndarray) -> np.ndarray:
    """The region as segmentation leaves it: the object and its shadow where the shadow is
    dimmer than 0.93 of the counter."""
    ratio = image.astype(np.float32).sum(axis=2) / counter.sum(axis=2)
    region = ratio < 0.93
    region[BOX] = True
    count, labels = cv2.connectedComponents(region.view(np.uint8))
    return labels == labels[BOX][0, 0]


def _body(image: np.ndarray, counter: np.ndarray, region: np.ndarray,
          config: SegmentConfig | None = None) -> np.ndarray:
    config = config or SegmentConfig()
    return without_own_shadow(region, image, counter, exposure_gains(image, counter), config)


def _object() -> np.ndarray:
    mask = np.zeros(SIZE, bool)
    mask[BOX] = True
    return mask


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.count_nonzero(a & b) / np.count_nonzero(a | b))


@pytest.mark.parametrize(("hard", "lamp"), [
    # a soft shadow of a cool lamp: blue and green lose more than red, the shadow is warmer
    (False, (0.4, 0.4, 0.25)),
    # a sharp one of a lamp near white: its edge steps in brightness, hardly in colour
    (True, (0.5, 0.5, 0.46)),
])
def test_a_shadow_over_planks_is_taken_out(hard: bool, lamp: tuple[float, float, float]) -> None:
    counter = _striped_counter()
    image = _scene(counter, _shadow_strength(hard), lamp, 1.0)
    region = _region(image, counter)
    assert np.count_nonzero(region) > 2.5 * np.count_nonzero(_object())
    body = _body(image, counter, region)
    assert _iou(body, _object()) > 0.9
    # off, the region as it was
    off = _body(image, counter, region, replace(SegmentConfig(), own_shadow_gradient=0.0))
    assert np.array_equal(off, region)


def test_a_grey_shadow_on_a_plain_counter_is_taken_out() -> None:
    counter = np.full((*SIZE, 3), (120, 130, 140), np.float32)
    image = _scene(counter, _shadow_strength(False), (0.5, 0.5, 0.5), 1.0)
    body = _body(image, counter, _region(image, counter))
    assert _iou(body, _object()) > 0.9


def test_an_object_side_of_the_counters_colour_inside_its_outline_stays() -> None:
    """A box's shaded front, of the counter's colour dimmed as its shadow is and touching
    it, lies inside the outline of the rest of the box: it is the box's; the shadow beyond
    it is not."""
    counter = np.full((*SIZE, 3), (120, 130, 140), np.float32)
    shadow = _shadow_strength(False)
    image = _scene(counter, shadow, (0.5, 0.5, 0.5), 1.0)
    front = (slice(125, 150), slice(115, 145))  # the box's lower edge, above the shadow
    dimmed = counter[front] * (1.0 - 0.5 * shadow[front][..., None])
    image[front] = np.clip(dimmed + 0.5, 0, 255).astype(np.uint8)
    body = _body(image, counter, _region(image, counter))
    assert body[front].all()
    assert _iou(body, _object()) > 0.9


def test_a_clear_glass_showing_the_counter_dimmed_stays_whole() -> None:
    """The counter seen through a clear glass is dimmed alike and its planks go on, as in a
    shadow; taking it out would leave less of the glass than ``own_shadow_least``."""
    counter = _striped_counter()
    image = np.clip(counter + 0.5, 0, 255).astype(np.uint8)
    yy, xx = np.mgrid[: SIZE[0], : SIZE[1]]
    glass = (yy - 120) ** 2 + (xx - 160) ** 2 < 40 ** 2
    image[glass] = np.clip(counter[glass] * 0.85, 0, 255).astype(np.uint8)
    body = _body(image, counter, glass)
    assert np.array_equal(body, glass)


def test_the_segmenter_places_by_the_regions_without_their_shadows() -> None:
    counter = _striped_counter()
    image = _scene(counter, _shadow_strength(False), (0.4, 0.4, 0.25), 1.0)
    empty = np.clip(counter + 0.5, 0, 255).astype(np.uint8)
    segmenter = Segmenter(SegmentConfig(), background=empty)
    region = _region(image, counter)
    (body,) = segmenter.without_own_shadows(image, [region])
    assert _iou(body, _object()) > 0.9


@pytest.mark.parametrize("apart", [True, False])
def test_run_places_an_object_marked_shadow_apart_without_its_shadow(apart: bool) -> None:
    """The position step places an object whose model says ``shadow_apart`` by its region
    without the shadow (as its heights were measured), any other by the whole region."""
    from types import SimpleNamespace

    from kitchenact_cli.calibration import CameraCalibration
    from kitchenact_cli.config import AnalysisConfig
    from kitchenact_cli.state import steps
    from kitchenact_cli.vision.geometry import region_from_mask

    counter = _striped_counter()
    image = _scene(counter, _shadow_strength(False), (0.4, 0.4, 0.25), 1.0)
    empty = np.clip(counter + 0.5, 0, 255).astype(np.uint8)
    region = region_from_mask(_region(image, counter), None)
    # looking straight down, 1 px = 1 mm: a flat object's place is its centroid
    flat = CameraCalibration(K=np.array([[500.0, 0, 160], [0, 500.0, 120], [0, 0, 1]]),
                             dist=np.zeros(5), size=(SIZE[1], SIZE[0]), homography=np.eye(3))
    model = SimpleNamespace(shadow_apart=apart, centre_height_mm=None, centre_from_views=False,
                            area_mm2=0.0)
    found = SimpleNamespace(label="box", distance=0.05)
    work = SimpleNamespace(
        tools=SimpleNamespace(recogniser=SimpleNamespace(models=SimpleNamespace(
            objects={"box": model})), heights_mm={}, calibration=flat,
            segmenter=Segmenter(SegmentConfig(), background=empty)),
        frame=SimpleNamespace(bgr=image, depth=None), config=AnalysisConfig(),
        pieces=[SimpleNamespace(region=region, label="box", found=found)],
        thresholds=lambda: {"box": 0.3}, detections=None)
    steps.position(work)
    (detection,) = work.detections
    box = region_from_mask(_object(), None).centroid_px
    expected = box if apart else region.centroid_px
    assert (detection.x_mm, detection.y_mm) == pytest.approx(expected, abs=3.0)
    # the shadow lies to the right of and below the box: the two places differ
    assert np.hypot(*np.subtract(box, region.centroid_px)) > 10.0
