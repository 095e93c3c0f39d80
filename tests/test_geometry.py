import numpy as np

from kitchenact_cli.config import SegmentConfig
from kitchenact_cli.vision.geometry import Box, Corners, box_gap, region_from_mask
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
