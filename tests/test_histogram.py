from __future__ import annotations

import cv2
import numpy as np
import pytest

from kitchenact_cli.config import HistogramConfig
from kitchenact_cli.vision.histogram import (
    cell_image,
    cell_images,
    cell_indices,
    channel_cells,
    fine_cell_image,
    histogram_length,
    lightness_histogram,
    lightness_of_counts,
    lightness_of_totals,
    region_pixels,
    rg_histogram,
    rg_histogram_of_pixels,
    soft_histograms,
    soft_matrix,
)


def random_region(seed: int, size: int = 40):
    rng = np.random.default_rng(seed)
    image = rng.integers(0, 256, (size, size, 3), dtype=np.uint8)
    mask = rng.random((size, size)) < 0.6
    return image, mask


@pytest.mark.parametrize("bins", [2, 5, 10, 16])
def test_sums_to_one_and_has_grid_plus_two_cells(bins: int) -> None:
    image, mask = random_region(bins)
    hist = rg_histogram(image, mask, HistogramConfig(bins=bins))
    assert hist.dtype == np.float32
    assert hist.shape == (histogram_length(bins),) == (bins * bins + 2,)
    assert hist.sum() == pytest.approx(1.0, abs=1e-6)
    assert np.all(hist >= 0)


def test_black_and_white_cells() -> None:
    cfg = HistogramConfig(bins=10, black_level=40, white_level=215)
    image = np.zeros((1, 6, 3), np.uint8)
    image[0, 0] = (10, 20, 30)  # sum 60 < 120: black
    image[0, 1] = (39, 40, 40)  # sum 119 < 120: black
    image[0, 2] = (40, 40, 40)  # sum 120: grey, chromatic cell (1/3, 1/3)
    image[0, 3] = (216, 230, 250)  # all > 215: white
    image[0, 4] = (215, 250, 250)  # blue not above 215: chromatic
    image[0, 5] = (0, 0, 200)  # pure red: r = 1 -> last r bin, g = 0
    hist = rg_histogram(image, np.ones((1, 6), bool), cfg)
    black, white = 100, 101
    assert hist[black] == pytest.approx(2 / 6)
    assert hist[white] == pytest.approx(1 / 6)
    # grey (r = g = 1/3) and (215, 250, 250) (r = g = 250/715 = 0.35): both bins (3, 3)
    assert hist[3 * 10 + 3] == pytest.approx(2 / 6)
    assert hist[9 * 10 + 0] == pytest.approx(1 / 6)  # r = 1 is clipped into the last bin
    assert hist.sum() == pytest.approx(1.0)


def test_matches_a_float_reference_implementation() -> None:
    image, mask = random_region(7, 60)
    cfg = HistogramConfig(bins=10, black_level=30, white_level=200)
    px = image[mask].astype(np.float64)
    total = px.sum(axis=1)
    expected = np.zeros(102)
    for (b, g, r), s in zip(px, total, strict=True):
        if s < 90:
            expected[100] += 1
        elif min(b, g, r) > 200:
            expected[101] += 1
        else:
            rb = min(int(np.floor(r / s * 10)), 9)
            gb = min(int(np.floor(g / s * 10)), 9)
            expected[rb * 10 + gb] += 1
    np.testing.assert_allclose(rg_histogram(image, mask, cfg), expected / len(px), atol=1e-7)


def test_unchanged_by_exposure_for_mid_tones() -> None:
    rng = np.random.default_rng(3)
    image = rng.integers(60, 160, (30, 30, 3), dtype=np.uint8)
    mask = np.ones((30, 30), bool)
    brighter = np.clip(image.astype(np.float64) * 1.25, 0, 255).astype(np.uint8)
    a = rg_histogram(image, mask)
    b = rg_histogram(brighter, mask)
    assert cv2.compareHist(a, b, cv2.HISTCMP_BHATTACHARYYA) < 0.08


def test_empty_or_misshaped_mask_is_refused() -> None:
    image = np.zeros((5, 5, 3), np.uint8)
    with pytest.raises(ValueError, match="empty region"):
        rg_histogram(image, np.zeros((5, 5), bool))
    with pytest.raises(ValueError, match="differs"):
        region_pixels(image, np.ones((4, 5), bool))


def test_mask_values_other_than_one_count_as_inside() -> None:
    image, mask = random_region(11)
    np.testing.assert_array_equal(
        rg_histogram(image, mask), rg_histogram(image, mask.astype(np.uint8) * 255)
    )


def test_relative_lightness_ignores_gain() -> None:
    rng = np.random.default_rng(5)
    pixels = rng.integers(20, 180, (500, 3)).astype(np.int32)
    a = lightness_histogram(pixels, 8)
    b = lightness_histogram((pixels * 1.3).astype(np.int32), 8)
    assert a.sum() == pytest.approx(1.0)
    assert cv2.compareHist(a, b, cv2.HISTCMP_BHATTACHARYYA) < 0.1
    absolute = lightness_histogram(pixels, 8, relative=False)
    assert absolute[7] == 0 and absolute[:6].sum() > 0.9


@pytest.mark.parametrize(("bins", "black", "white"), [(10, 40, 215), (16, 0, 255), (3, 90, 100)])
def test_image_cells_equal_pixel_cells(bins: int, black: int, white: int) -> None:
    rng = np.random.default_rng(bins)
    image = rng.integers(0, 256, (37, 23, 3), dtype=np.uint8)
    image[0, :4] = [(0, 0, 0), (255, 255, 255), (0, 0, 255), (1, 0, 0)]
    cfg = HistogramConfig(bins=bins, black_level=black, white_level=white)
    cells, totals = cell_image(image, cfg)
    pixels = image.reshape(-1, 3).astype(np.int32)
    np.testing.assert_array_equal(cells.ravel(), cell_indices(pixels, cfg))
    np.testing.assert_array_equal(totals.ravel(), pixels.sum(axis=1))
    mask = rng.random(image.shape[:2]) < 0.5
    np.testing.assert_allclose(
        rg_histogram(image, mask, cfg),
        rg_histogram_of_pixels(image[mask].astype(np.int32), cfg),
        atol=1e-7,
    )


def test_soft_histogram_distance_grows_smoothly_with_a_colour_shift() -> None:
    # a redder and redder light: the hard histogram's distance jumps as pixels cross bin
    # edges and stalls in between; the soft one grows steadily
    cfg = HistogramConfig()
    rng = np.random.default_rng(2)
    base = np.array([60, 70, 140]) + rng.normal(0, 3, (400, 3))

    def soft(x):
        image = np.clip(x, 0, 255).astype(np.uint8).reshape(20, 20, 3)
        return soft_histograms(fine_cell_image(image, cfg), [np.ones((20, 20), bool)], 10)[0]

    reference = soft(base)
    assert reference.sum() == pytest.approx(1.0, abs=1e-5)
    assert reference[101] == 0  # no white cell: white votes by its chromaticity
    distances = [
        cv2.compareHist(reference, soft(base * np.array([1, 1, k])), cv2.HISTCMP_BHATTACHARYYA)
        for k in np.linspace(1, 1.3, 31)
    ]
    steps = np.diff(distances)
    assert np.all(steps > -1e-3)  # monotone
    assert steps.max() < 0.04
    assert distances[-1] > 0.4


def test_soft_histogram_of_dark_white_and_pure_red_pixels() -> None:
    cfg = HistogramConfig(bins=10, black_level=40)
    image = np.array([[[5, 5, 5], [250, 250, 250], [0, 0, 255]]], np.uint8)
    hist = soft_histograms(fine_cell_image(image, cfg), [np.ones((1, 3), bool)], 10)[0]
    assert hist.sum() == pytest.approx(1.0, abs=1e-6)
    assert hist[100] == pytest.approx(1 / 3)  # dark: the black cell
    assert hist[101] == 0
    # white: r = g = 1/3, about 2.8 in grid-cell units: around cells (2..3, 2..3)
    assert hist[[22, 23, 32, 33]].sum() == pytest.approx(1 / 3, abs=1e-6)
    assert hist[33] > hist[22]
    # pure red: r = 1 at the grid's edge, its whole vote in cell (9, 0)
    assert hist[90] == pytest.approx(1 / 3, abs=1e-6)


def test_soft_matrix_rows_are_votes() -> None:
    matrix = soft_matrix(5)
    assert matrix.shape == (20 * 20 + 1, 27)
    np.testing.assert_allclose(matrix.sum(axis=1), 1.0)
    assert np.all(matrix[:, 26] == 0)  # nothing votes white


def test_soft_histograms_equal_the_full_bilinear_map() -> None:
    rng = np.random.default_rng(9)
    image = rng.integers(0, 256, (30, 30, 3), dtype=np.uint8)
    cfg = HistogramConfig(bins=6, black_level=50)
    fine = fine_cell_image(image, cfg)
    masks = [rng.random((30, 30)) < 0.5, np.ones((30, 30), bool)]
    fast = soft_histograms(fine, masks, 6)
    for mask, row in zip(masks, fast, strict=True):
        counts = np.bincount(fine[mask], minlength=24 * 24 + 1)
        np.testing.assert_allclose(row, counts / counts.sum() @ soft_matrix(6), atol=1e-6)


def test_grid_cells_from_fine_cells_equal_direct_ones() -> None:
    rng = np.random.default_rng(4)
    image = rng.integers(0, 256, (40, 40, 3), dtype=np.uint8)
    for bins in (3, 10, 16):
        cfg = HistogramConfig(bins=bins)
        direct, total, _ = cell_images(image, cfg, fine=False)
        via_fine, total_fine, fine = cell_images(image, cfg, fine=True)
        np.testing.assert_array_equal(direct, via_fine)
        np.testing.assert_array_equal(total, total_fine)
        np.testing.assert_array_equal(fine, fine_cell_image(image, cfg))


@pytest.mark.parametrize(
    ("bins", "black", "white"),
    [(10, 40, 215), (3, 0, 255), (16, 90, 100), (7, 120, 50), (63, 1, 0)],
)
def test_fine_cells_from_tables_equal_integer_division(bins: int, black: int, white: int) -> None:
    rng = np.random.default_rng(bins)
    pixels = rng.integers(0, 256, (5000, 3), dtype=np.uint8)
    pixels[:6] = [(0, 0, 0), (255, 255, 255), (0, 0, 255), (1, 0, 0), (0, 255, 0), (40, 40, 39)]
    cfg = HistogramConfig(bins=bins, black_level=black, white_level=white)
    fine_cells, total, white_flags = channel_cells(pixels[:, 0], pixels[:, 1], pixels[:, 2], cfg)
    b, g, r = pixels.astype(np.int64).T
    s = b + g + r
    fine = 4 * bins
    r_fine = np.minimum(r * fine // np.maximum(s, 1), fine - 1)
    g_fine = np.minimum(g * fine // np.maximum(s, 1), fine - 1)
    dark = (s < 3 * black) | (s == 0)
    np.testing.assert_array_equal(fine_cells, np.where(dark, fine * fine, r_fine * fine + g_fine))
    np.testing.assert_array_equal(total, s)
    np.testing.assert_array_equal(white_flags, (np.minimum(np.minimum(b, g), r) > white) & ~dark)


def test_lightness_of_counts_equals_a_percentile_reference() -> None:
    rng = np.random.default_rng(12)
    regions = [rng.integers(lo, hi, n) for lo, hi, n in [(0, 766, 900), (100, 300, 37), (5, 6, 4)]]
    counts = np.stack([np.bincount(t, minlength=766) for t in regions])
    hists = lightness_of_counts(counts, 8)
    for totals, hist in zip(regions, hists, strict=True):
        p90 = np.percentile(totals, 90, method="lower")
        scale = max(p90 / 3.0, 1.0)
        index = np.minimum((totals / 3.0 * (8 / (1.25 * scale))).astype(int), 7)
        np.testing.assert_array_equal(
            hist, (np.bincount(index, minlength=8) / len(totals)).astype(np.float32)
        )
        np.testing.assert_array_equal(hist, lightness_of_totals(totals, 8))
