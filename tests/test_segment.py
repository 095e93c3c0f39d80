"""Segmentation of static snapshots: the region-of-interest path against the whole frame."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt
import pytest

from kitchenact_cli.config import AnalysisConfig, SegmentConfig
from kitchenact_cli.vision.enroll import object_mask
from kitchenact_cli.vision.segment import (
    TEXTURE_WINDOW,
    Segmenter,
    _channel_sum,
    _chroma_and_ratio,
    _high_pass,
    _local_ncc,
    _object_pixels,
    change_boxes,
    exposure_gains,
    foreground_mask,
)
from kitchenact_cli.vision.split import split_touching
from tests.scene import counter

ENROLL = Path(__file__).resolve().parents[1] / "sample_videos" / "enroll"
PLACED = {"cereal": (-200, -120), "milk": (-60, 120), "coffee": (120, -100), "bowl": (220, 100)}


def _scene(gain: tuple[float, float, float] = (1.0, 1.0, 1.0)):
    """The empty counter and a snapshot with four enrolled objects pasted apart, the
    snapshot's exposure scaled per channel by ``gain``."""
    config = AnalysisConfig()
    background = cv2.imread(str(next(ENROLL.glob("background.*"))))
    image = background.copy()
    truth = {}
    for label, (dx, dy) in PLACED.items():
        view = cv2.imread(str(next((ENROLL / label).glob("view_1.*"))))
        mask = object_mask(view, background, config)
        ys, xs = np.nonzero(mask)
        moved = np.zeros(mask.shape, bool)
        moved[ys + dy, xs + dx] = True
        image[ys + dy, xs + dx] = view[ys, xs]
        truth[label] = moved
    image = np.clip(image * np.array(gain), 0, 255).astype(np.uint8)
    return background, image, truth


@pytest.fixture(scope="module")
def scene():
    if not ENROLL.is_dir():
        pytest.skip("sample_videos/enroll is not in this checkout")
    return _scene(gain=(1.06, 1.0, 0.95))


def test_roi_mask_is_the_whole_frame_mask(scene) -> None:
    background, image, truth = scene
    config = AnalysisConfig().segment
    whole = Segmenter(replace(config, roi=False), background=background)._foreground(image)[0]
    roi, boxes = Segmenter(config, background=background)._foreground(image)
    # the two paths differ only by the gains' sampling: a handful of edge pixels
    assert np.count_nonzero(whole != roi) <= 0.005 * np.count_nonzero(whole)
    # every object inside a box, and the boxes cover far less than the frame
    for mask in truth.values():
        ys, xs = np.nonzero(mask)
        assert any(x0 <= xs.min() and xs.max() < x1 and y0 <= ys.min() and ys.max() < y1
                   for x0, y0, x1, y1 in boxes)
    area = sum((x1 - x0) * (y1 - y0) for x0, y0, x1, y1 in boxes)
    assert area < 0.4 * image.shape[0] * image.shape[1]


def test_segment_finds_each_object_once_under_exposure_drift(scene) -> None:
    background, image, truth = scene
    regions = Segmenter(AnalysisConfig().segment, background=background).segment(image)
    assert len(regions) == len(truth)
    for mask in truth.values():
        overlaps = [np.count_nonzero(r.mask & mask) / np.count_nonzero(mask) for r in regions]
        assert max(overlaps) > 0.85
        assert sorted(overlaps)[-2] < 0.05  # and no other region takes part of it


def test_empty_counter_gives_no_box_and_no_region(scene) -> None:
    background, _, _ = scene
    rng = np.random.default_rng(3)
    noisy = np.clip(background + rng.normal(0, 2.0, background.shape), 0, 255).astype(np.uint8)
    segmenter = Segmenter(AnalysisConfig().segment, background=background)
    mask, boxes = segmenter._foreground(noisy)
    assert boxes == [] and not mask.any()
    assert segmenter.segment(noisy) == []


def test_exposure_gains_recover_per_channel_scaling(scene) -> None:
    background, _, _ = scene
    scaled = np.clip(background * np.array([1.1, 0.9, 1.0]), 0, 255).astype(np.uint8)
    gains = exposure_gains(scaled, background.astype(np.float32))
    np.testing.assert_allclose(gains, [1.1, 0.9, 1.0], atol=0.02)


def test_change_boxes_grow_clip_and_merge() -> None:
    changed = np.zeros((30, 40), bool)
    changed[0:2, 0:2] = True  # at the corner: clipped
    changed[10:12, 10:12] = True
    changed[10:12, 15:17] = True  # 12 px (full size) from the one before: merged at margin 8
    changed[25:27, 35:37] = True
    boxes = sorted(change_boxes(changed, (160, 120), margin=8))
    assert boxes == [(0, 0, 16, 16), (32, 32, 76, 56), (132, 92, 156, 116)]
    assert change_boxes(np.zeros((30, 40), bool), (160, 120), 8) == []


def test_shadow_left_by_an_object_leaves_no_ghost(scene) -> None:
    # An object with its shadow stands through many states; once it is gone the counter
    # where the shadow lay must not look like an object (the reference kept it lit).
    background, image, truth = scene
    mask = truth["cereal"]
    ys, xs = np.nonzero(mask)
    shadow = np.zeros_like(mask)
    shadow[ys.min():ys.max(), xs.max() + 2:xs.max() + 40] = True
    shaded = image.copy()
    shaded[shadow] = (shaded[shadow] * 0.7).astype(np.uint8)
    segmenter = Segmenter(AnalysisConfig().segment, background=background)
    for _ in range(25):
        regions = segmenter.segment(shaded)
    assert all(np.count_nonzero(r.mask & shadow) < 0.05 * shadow.sum() for r in regions)
    assert segmenter.segment(background) == []


def test_the_reference_follows_the_counter_outside_the_change_boxes_only(scene) -> None:
    # A snapshot whose counter is lit a little more everywhere: the reference moves
    # towards it by the update rate outside the boxes around the objects and not at all
    # inside them (an object's pixels must not leak into the empty counter).
    background, image, _ = scene
    config = AnalysisConfig().segment
    brighter = np.clip(image.astype(np.int16) + 6, 0, 255).astype(np.uint8)
    segmenter = Segmenter(config, background=background)
    before = segmenter.reference.copy()
    segmenter.segment(brighter)
    boxes = segmenter._foreground(brighter)[1]
    assert boxes
    inside = np.zeros(background.shape[:2], bool)
    for x0, y0, x1, y1 in boxes:
        inside[y0:y1, x0:x1] = True
    after = segmenter.reference
    assert np.array_equal(after[inside], before[inside])
    expected = before[~inside] + config.reference_update * (brighter[~inside] - before[~inside])
    np.testing.assert_allclose(after[~inside], expected, atol=1e-3)
    assert np.abs(after[~inside] - before[~inside]).mean() > 0.1


def test_unchanged_pixels_in_boxes_equal_the_whole_frame_test() -> None:
    from kitchenact_cli.state.consistency import unchanged_pixels

    rng = np.random.default_rng(1)
    before = cv2.GaussianBlur(rng.integers(0, 255, (120, 160, 3), dtype=np.uint8), (9, 9), 3)
    now = before.copy()
    now[40:80, 60:100] = (30, 40, 200)  # something changed
    now = np.clip(now.astype(int) + 6, 0, 255).astype(np.uint8)  # and the exposure
    whole = unchanged_pixels(now, before)
    assert not whole[45:75, 65:95].any() and whole[:30, :50].mean() > 0.95
    # an object's box now and at the previous state, a pixel apart: worked in one area
    boxes = [(0, 0, 30, 20), (50, 30, 60, 60), (140, 100, 20, 20), (51, 31, 60, 58)]
    part = unchanged_pixels(now, before, boxes)
    for x, y, w, h in boxes:
        np.testing.assert_array_equal(part[y:y + h, x:x + w], whole[y:y + h, x:x + w])
    inside = np.zeros(whole.shape, bool)
    for x, y, w, h in boxes:
        inside[y:y + h, x:x + w] = True
    np.testing.assert_array_equal(part, whole & inside)  # nothing outside the boxes


def test_a_large_image_tested_in_tiles_gives_the_mask_of_one_piece(scene) -> None:
    background, image, _ = scene
    config = AnalysisConfig().segment
    reference = background.astype(np.float32)
    assert image.shape[0] * image.shape[1] > 2 * config.tile_px ** 2  # the tiled path
    gains = exposure_gains(image, reference)
    tiled = foreground_mask(image, reference, config, gains)
    one = _object_pixels(image, reference, config, gains)
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))
    one = cv2.morphologyEx(one, cv2.MORPH_OPEN, disc)
    one = cv2.morphologyEx(one, cv2.MORPH_CLOSE, disc, iterations=2)
    one = cv2.floodFill(np.pad(one, 1), None, (0, 0), 2)[1][1:-1, 1:-1] != 2
    assert tiled.any()
    assert np.array_equal(tiled, one)


def test_the_texture_test_in_the_undecided_pixels_box_answers_as_over_the_whole_image(
        scene) -> None:
    background, image, _ = scene
    config = AnalysisConfig().segment
    reference = background.astype(np.float32)
    gains = exposure_gains(image, reference)
    # the tests written out over the whole image, the texture everywhere
    raw = image.astype(np.float32)
    ref = cv2.multiply(reference, (float(gains[0]), float(gains[1]), float(gains[2]), 0.0))
    smooth, smooth_ref = cv2.GaussianBlur(raw, (5, 5), 0), cv2.GaussianBlur(ref, (5, 5), 0)
    chroma, ratio = _chroma_and_ratio(smooth, smooth_ref)
    faint = (cv2.inRange(ratio, config.shadow_ratio, config.dim_ratio) > 0) | (
        cv2.inRange(ratio, config.light_ratio, config.bright_ratio) > 0)
    grey, grey_ref = _channel_sum(raw), _channel_sum(ref)
    fine = _local_ncc(_high_pass(grey), _high_pass(grey_ref), TEXTURE_WINDOW)
    # the coarse scale: twice the blur and the window, at half size (2 x 2 averages): the
    # band between a 1 and a 2 px blur there, a 15 px window, the grain's amplitude over 7
    scale = config.coarse_texture_scale
    assert scale == 2.0

    def band(image):
        return cv2.GaussianBlur(image, (0, 0), 1) - cv2.GaussianBlur(image, (0, 0), 2)

    height, width = grey.shape
    half = (width // 2, height // 2)
    coarse = band(cv2.resize(grey[: 2 * half[1], : 2 * half[0]], half,
                             interpolation=cv2.INTER_AREA))
    coarse_ref = band(cv2.resize(grey_ref[: 2 * half[1], : 2 * half[0]], half,
                                 interpolation=cv2.INTER_AREA))
    alike_half = _local_ncc(coarse, coarse_ref, 15) >= config.texture_ncc
    # the grain's amplitude at the pixel within a factor 1/a of the counter's (a = 0.5)
    energy = cv2.boxFilter(coarse * coarse, -1, (7, 7))
    energy_ref = np.maximum(cv2.boxFilter(coarse_ref * coarse_ref, -1, (7, 7)), 1e-3)
    share = np.float32(config.coarse_texture_amplitude ** 2)
    shows = alike_half & (energy >= share * energy_ref) & (share * energy <= energy_ref)
    full = np.repeat(np.repeat(shows, 2, axis=0), 2, axis=1)
    grain = np.pad(full, ((0, height - full.shape[0]), (0, width - full.shape[1])), mode="edge")
    counter = (fine >= config.texture_ncc) | grain
    outside = ~(cv2.inRange(ratio, config.dark_ratio, config.bright_ratio) > 0)
    others = (chroma > config.chroma_threshold) | outside
    # dim, the colour moved a little: a coloured shadow where the texture shows
    # ... along the warm-cool axis: ln G - (ln R + ln B) / 2 of the ratio near 0
    log_ratio = np.log((smooth + 1.0) / (smooth_ref + 1.0))
    off_axis = np.abs(log_ratio[..., 1] - (log_ratio[..., 0] + log_ratio[..., 2]) / 2)
    # ... and not within the colour blur's 5 x 5 of a pixel more vivid than that
    vivid = (chroma > config.shade_chroma_threshold).astype(np.uint8)
    beside_vivid = cv2.dilate(vivid, np.ones((5, 5), np.uint8)) > 0
    tinted = (others & ~outside & (chroma <= config.shade_chroma_threshold)
              & (ratio <= config.dim_ratio) & (off_axis <= config.shade_off_axis)
              & ~beside_vivid)
    undecided = (faint & ~others) | tinted
    by_texture = undecided & ~counter
    assert by_texture.any()  # the texture decides some pixels here
    assert np.array_equal(_object_pixels(image, reference, config, gains) > 0,
                          (others & ~tinted) | by_texture)


def test_a_split_keeps_the_thin_parts_of_the_component() -> None:
    """Two touching discs, one with a strip (an arm's sleeve, a handle) reaching down: the
    split gives both discs, and the strip goes with its disc instead of being lost."""
    mask = np.zeros((220, 240), np.uint8)
    cv2.circle(mask, (70, 70), 40, 1, -1)
    cv2.circle(mask, (140, 70), 40, 1, -1)
    cv2.rectangle(mask, (135, 100), (145, 210), 1, -1)
    parts = split_touching(mask, SegmentConfig(split_solidity=0.95))
    assert len(parts) == 2
    assert not (parts[0] & parts[1]).any()
    assert not (parts[0] | parts[1])[mask == 0].any()
    # all but the watershed's one-pixel line between the parts
    assert np.count_nonzero(parts[0] | parts[1]) >= 0.98 * np.count_nonzero(mask)
    with_strip = [part for part in parts if part[210, 140]]
    assert len(with_strip) == 1 and with_strip[0][70, 140] and not with_strip[0][70, 70]


def test_a_seed_on_a_spur_of_a_part_makes_no_part_of_its_own() -> None:
    """A carton's face with its top above a short neck, and a cup touching the face's
    corner: the top is deep enough for a seed of its own, but the face's flood takes most
    of it, leaving a sliver much thinner than the seed was deep. The split is the carton
    (face and top) and the cup, every pixel in one of them."""
    mask = np.zeros((170, 130), np.uint8)
    cv2.rectangle(mask, (10, 45), (50, 95), 1, -1)
    cv2.rectangle(mask, (8, 19), (38, 43), 1, -1)
    cv2.rectangle(mask, (20, 38), (40, 46), 1, -1)
    cv2.circle(mask, (80, 128), 21, 1, -1)
    cv2.line(mask, (50, 95), (66, 112), 1, 6)
    parts = split_touching(mask, SegmentConfig(split_solidity=0.95))
    assert len(parts) == 2
    carton = [part for part in parts if part[70, 30]]
    assert len(carton) == 1 and carton[0][25, 20] and not carton[0][128, 80]
    assert np.count_nonzero(parts[0] | parts[1]) >= 0.98 * np.count_nonzero(mask)


def test_a_hand_whose_sleeve_looks_like_a_shadow_reaches_the_border_through_it() -> None:
    background = np.clip(counter(np.random.default_rng(5)), 0, 255).astype(np.uint8)
    image = background.copy()
    # a sleeve of the counter's colour, only darker (a shadow to the colour test), from the
    # bottom edge to a hand; a block alone on the counter with its own shadow
    sleeve = np.zeros(image.shape[:2], np.uint8)
    cv2.line(sleeve, (120, 239), (120, 110), 1, 24)
    image[sleeve > 0] = (image[sleeve > 0] * 0.55).astype(np.uint8)
    cv2.circle(image, (120, 100), 15, (90, 130, 210), -1)
    shadow = np.zeros(image.shape[:2], np.uint8)
    cv2.rectangle(shadow, (236, 46), (266, 76), 1, -1)
    image[shadow > 0] = (image[shadow > 0] * 0.55).astype(np.uint8)
    cv2.rectangle(image, (230, 40), (260, 70), (40, 50, 190), -1)
    segmenter = Segmenter(AnalysisConfig().segment, background=background)
    regions = segmenter.segment(image)
    hand = next(r for r in regions if r.mask[100, 120])
    block = next(r for r in regions if r.mask[55, 245])
    assert not hand.mask[200, 120]  # the sleeve is no object: the hand is cut off it
    assert not hand.touches_border and segmenter.sides_reached(hand) == {"bottom"}
    assert segmenter.sides_reached(block) == frozenset()


def test_a_plain_grey_a_little_lighter_than_the_counter_is_object_light_on_it_is_not() -> None:
    # a grained grey counter; on it a smooth grey thing 15% lighter (a spoon's steel bowl,
    # of the counter's colour and under the bright ratio), and a patch of the counter in
    # 15% more light, its grain still there
    rng = np.random.default_rng(3)
    grain = cv2.GaussianBlur(rng.normal(0.0, 8.0, (120, 200)).astype(np.float32), (0, 0), 1.0)
    empty = np.repeat((120.0 + grain)[..., None], 3, axis=2)
    snapshot = empty.copy()
    snapshot[40:80, 30:70] = 138.0
    snapshot[40:80, 130:170] *= 1.15
    config = AnalysisConfig().segment
    mask = foreground_mask(np.clip(snapshot, 0, 255).astype(np.uint8),
                           empty.astype(np.float32), config, np.ones(3, np.float32))
    assert mask[45:75, 35:65].mean() > 0.95
    assert mask[40:80, 130:170].mean() < 0.05


def test_a_shadow_whose_fine_grain_a_codec_wiped_is_counter_a_smooth_thing_is_not() -> None:
    # a counter with a coarse grain (wood, stone) and its fine grain; in a shadow (0.85)
    # a lossy codec keeps the coarse grain only, as it does in dark blocks. Beside it a
    # smooth grey thing as dim, and one of the same shape with the counter's coarse
    # grain but half as strong again at twice the contrast: neither shows the counter
    rng = np.random.default_rng(11)
    coarse = cv2.GaussianBlur(rng.normal(0.0, 30.0, (140, 260)).astype(np.float32), (0, 0), 3.0)
    fine = cv2.GaussianBlur(rng.normal(0.0, 6.0, (140, 260)).astype(np.float32), (0, 0), 0.7)
    empty = np.repeat((130.0 + coarse + fine)[..., None], 3, axis=2)
    snapshot = empty.copy()
    shade = (slice(30, 110), slice(20, 110))
    snapshot[shade] = 0.85 * np.repeat((130.0 + coarse)[shade][..., None], 3, axis=2)
    snapshot[40:100, 150:230] = 0.85 * 130.0
    image = np.clip(snapshot, 0, 255).astype(np.uint8)
    config = AnalysisConfig().segment
    fine_only = replace(config, coarse_texture_scale=0.0)
    with_coarse = foreground_mask(image, empty.astype(np.float32), config, np.ones(3, np.float32))
    without = foreground_mask(image, empty.astype(np.float32), fine_only, np.ones(3, np.float32))
    assert without[40:100, 30:100].mean() > 0.5  # the fine scale alone takes it for object
    assert with_coarse[40:100, 30:100].mean() < 0.05
    assert with_coarse[45:95, 155:225].mean() > 0.95


def test_a_shadow_under_lamps_of_two_colours_is_counter_a_green_glass_is_not() -> None:
    # a grained wood counter; the shadow of a cool lamp leaves the warm one's light (each
    # channel dimmed by another factor: its colour moves by more than chroma_threshold,
    # along the warm-cool axis); a green glass dims it as much, off that axis
    rng = np.random.default_rng(7)
    grain = (cv2.GaussianBlur(rng.normal(0.0, 60.0, (140, 260)).astype(np.float32), (0, 0), 3.0)
             + cv2.GaussianBlur(rng.normal(0.0, 6.0, (140, 260)).astype(np.float32), (0, 0), 0.7))
    empty = np.array([90.0, 140.0, 190.0], np.float32) * (1 + grain[..., None] / 150.0)
    snapshot = empty.copy()
    snapshot[30:110, 20:110] *= np.array([0.70, 0.76, 0.83], np.float32)
    snapshot[40:100, 150:230] *= np.array([0.80, 0.90, 0.78], np.float32)
    image = np.clip(snapshot, 0, 255).astype(np.uint8)
    chroma, _ = _chroma_and_ratio(cv2.GaussianBlur(image.astype(np.float32), (5, 5), 0),
                                  cv2.GaussianBlur(empty, (5, 5), 0))
    config = AnalysisConfig().segment
    assert np.median(chroma[40:100, 30:100]) > config.chroma_threshold

    def mask(settings: SegmentConfig) -> npt.NDArray[np.bool_]:
        return foreground_mask(image, empty, settings, np.ones(3, np.float32))

    shade, glass = (slice(40, 100), slice(30, 100)), (slice(45, 95), slice(155, 225))
    assert mask(config)[shade].mean() < 0.05
    assert mask(config)[glass].mean() > 0.95
    # the colour test alone keeps the shadow; without the axis the glass is lost
    assert mask(replace(config, shade_chroma_threshold=0.0))[shade].mean() > 0.95
    assert mask(replace(config, shade_off_axis=1.0))[glass].mean() < 0.05


def test_a_shadow_on_a_plain_counter_is_no_object_a_clear_glass_on_it_is() -> None:
    """A plain counter (the texture test has nothing to compare) under a lamp's or a
    window's long shadow: every pixel dimmed by one factor, no region. A clear glass dims
    the counter seen through it alike, but its rim does not: it stays an object."""
    rng = np.random.default_rng(5)
    plain = np.full((160, 240, 3), (150.0, 160.0, 170.0), np.float32)
    snapshot = plain.copy()
    snapshot[20:60, 20:140] *= 0.86  # the shadow of something outside the view
    glass = np.zeros((160, 240), np.uint8)
    cv2.circle(glass, (180, 110), 22, 1, -1)
    snapshot[glass > 0] *= 0.86
    rim = np.zeros_like(glass)
    cv2.circle(rim, (180, 110), 21, 1, 3)
    snapshot[rim > 0] *= (1.1, 1.45, 1.2)  # its wall: a greenish highlight
    snapshot += rng.normal(0.0, 1.5, snapshot.shape)  # sensor noise, the same on both
    noisy_plain = plain + rng.normal(0.0, 1.5, plain.shape)
    image = np.clip(snapshot, 0, 255).astype(np.uint8)

    def regions(config: SegmentConfig):
        segmenter = Segmenter(config, background=np.clip(noisy_plain, 0, 255).astype(np.uint8))
        return segmenter.segment(image)

    config = AnalysisConfig().segment
    found = regions(config)
    assert len(found) == 1
    x, y, w, h = found[0].bbox
    assert abs(x + w / 2 - 180) < 3 and abs(y + h / 2 - 110) < 3
    # without the shade test the shadow is an object too
    assert len(regions(replace(config, shade_spread=0.0))) == 2
