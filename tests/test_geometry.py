import cv2
import numpy as np

from kitchenact_cli.config import SegmentConfig
from kitchenact_cli.vision.geometry import (
    Box,
    Corners,
    box_gap,
    hull_candidates,
    median,
    quantile,
    region_from_mask,
    regions_from_masks,
)
from kitchenact_cli.vision.segment import change_boxes, regions_of


def test_a_region_box_is_x_y_w_h_by_name() -> None:
    mask = np.zeros((40, 60), bool)
    mask[5:15, 20:50] = True
    box = region_from_mask(mask, None).bbox
    assert isinstance(box, Box)
    assert (box.x, box.y, box.w, box.h) == (20, 5, 30, 10)
    assert box == (20, 5, 30, 10)  # still a tuple to whatever unpacks it


def test_box_gap_counts_the_pixels_between_boxes() -> None:
    assert box_gap(Box(0, 0, 10, 10), Box(13, 0, 5, 5)) == 3
    assert box_gap(Box(0, 0, 10, 10), Box(5, 5, 10, 10)) == 0


def test_change_areas_are_corners_and_regions_of_reads_them_as_corners() -> None:
    changed = np.zeros((30, 40), bool)
    changed[10:12, 10:12] = True
    (corners,) = change_boxes(changed, (160, 120), margin=0)
    assert isinstance(corners, Corners)
    assert (corners.x0, corners.y0, corners.x1, corners.y1) == (40, 40, 48, 48)
    mask = np.zeros((120, 160), bool)
    mask[40:48, 40:48] = True
    mask[100:110, 100:110] = True  # outside the corners: not looked at
    config = SegmentConfig(min_area_px=10)
    (region,) = regions_of(mask, config, boxes=[corners])
    assert region.bbox == Box(40, 40, 8, 8)
    assert len(regions_of(mask, config)) == 2


def test_median_is_numpys_to_the_bit() -> None:
    rng = np.random.default_rng(3)
    for size in (1, 2, 3, 4, 7, 100, 101, 1000):
        for dtype in (np.float32, np.float64):
            values = (rng.random(size) * 3).astype(dtype)
            assert median(values) == float(np.median(values))
            # ties and a 2-D array (flattened, as np.median without an axis)
            rounded = (np.round(values * 4) / 7).astype(dtype).reshape(1, -1)
            assert median(rounded) == float(np.median(rounded))
    assert median(np.array([1.0, 2.0], np.float32)) == 1.5


def test_hull_candidates_give_the_hull_and_rectangle_of_all_pixels() -> None:
    rng = np.random.default_rng(5)
    for _ in range(200):
        height, width = (int(v) for v in rng.integers(3, 120, 2))
        mask = np.zeros((height, width), np.uint8)
        for _ in range(int(rng.integers(1, 4))):
            centre = (int(rng.integers(0, width)), int(rng.integers(0, height)))
            axes = (int(rng.integers(1, 40)), int(rng.integers(1, 40)))
            cv2.ellipse(mask, centre, axes, float(rng.integers(0, 180)), 0, 360, 1, -1)
            corner = (int(rng.integers(0, width)), int(rng.integers(0, height)))
            cv2.rectangle(mask, centre, corner, 1, -1)
        mask[rng.random((height, width)) < 0.005] = 1  # stray pixels
        every = cv2.findNonZero(mask)
        some = hull_candidates(mask.view(bool))
        assert len(some) <= 2 * height
        assert np.array_equal(cv2.convexHull(some), cv2.convexHull(every))
        assert cv2.minAreaRect(some) == cv2.minAreaRect(every)
    shifted = hull_candidates(np.ones((2, 3), bool), (10, 20))
    assert shifted.reshape(-1, 2).tolist() == [[10, 20], [12, 20], [10, 21], [12, 21]]


def test_quantile_is_numpys_to_the_bit() -> None:
    rng = np.random.default_rng(4)
    for size in (1, 2, 3, 10, 101, 500):
        for dtype in (np.float32, np.float64):
            values = (rng.random(size) * 2).astype(dtype)
            for q in (0.0, 0.1, 0.5, 0.9, 0.95, 1.0, float(rng.random())):
                assert quantile(values, q) == float(np.quantile(values, q))
    assert quantile(np.array([1.0, 2.0, 4.0], np.float32), 0.75) == 3.0


def test_regions_from_masks_are_each_masks_region() -> None:
    # a counter 2 mm a pixel and off-centre, so the areas depend on where a region lies
    def to_counter(points: np.ndarray) -> np.ndarray:
        return np.asarray(points, np.float64) * 2.0 + (7.0, -3.0)

    masks = []
    for x, y, r in ((30, 40, 12), (90, 60, 20), (50, 100, 5)):
        mask = np.zeros((140, 160), np.uint8)
        cv2.circle(mask, (x, y), r, 1, -1)
        masks.append(mask.view(bool))
    expected = [region_from_mask(mask, to_counter) for mask in masks]
    got = regions_from_masks(masks, to_counter)
    assert [(r.bbox, r.area_px, r.area_mm2, r.centroid_px) for r in got] == [
        (r.bbox, r.area_px, r.area_mm2, r.centroid_px) for r in expected]
    assert got[1].area_mm2 > 4 * 3.0 * 19 * 19  # mm^2: four times the outline's px area
    assert regions_from_masks([], to_counter) == []
