"""Colour descriptors of an image region: the rg-chromaticity histogram and its companions.

The thesis' histogram: every pixel of the region with ``R + G + B < 3 * black_level`` counts
in one *black* cell, every pixel with all three channels above ``white_level`` in one
*white* cell (their chromaticity is noise or clipping), and every other pixel in the cell
of its chromaticity ``r = R / (R + G + B)``, ``g = G / (R + G + B)`` on a ``bins x bins``
grid over ``[0, 1]``. The result is L1-normalised (sums to 1), ``float32`` so it can go
straight to :func:`cv2.compareHist`.

Cell layout of the returned vector, length ``bins * bins + 2``: cell ``r_bin * bins + g_bin``
for chromatic pixels (``r_bin = floor(r * bins)``, clipped to ``bins - 1``), then cell
``bins * bins`` (black), then ``bins * bins + 1`` (white). Because ``r + g <= 1`` about half
of the grid is always empty; keeping the full grid keeps the thesis' layout.

Regions are given as a BGR image and a mask of the same height and width (nonzero =
inside), both in image pixels; a crop around the region is as good as the whole frame and
much faster.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
import numpy.typing as npt

from kitchenact_cli.config import HistogramConfig

#: Version of the descriptor definitions; stored in model files so an old model is refused.
DESCRIPTOR_VERSION = 3


def histogram_length(bins: int) -> int:
    """Cells of an rg histogram with ``bins`` bins per axis (grid + black + white)."""
    return bins * bins + 2


def region_pixels(
    bgr: npt.NDArray[np.uint8], mask: npt.NDArray[np.generic]
) -> npt.NDArray[np.int32]:
    """The region's pixels as ``int32`` of shape ``(n, 3)`` in BGR order.

    Args:
        bgr: ``uint8`` image, shape ``(h, w, 3)``, BGR.
        mask: shape ``(h, w)``, nonzero (or True) inside the region.

    Raises:
        ValueError: the shapes disagree.

    """
    if bgr.ndim != 3 or bgr.shape[2] != 3:
        raise ValueError(f"bgr must have shape (h, w, 3), got {bgr.shape}")
    if mask.shape != bgr.shape[:2]:
        raise ValueError(f"mask shape {mask.shape} differs from image shape {bgr.shape[:2]}")
    return bgr[mask.astype(bool, copy=False)].astype(np.int32)


def cell_indices(pixels: npt.NDArray[np.int32], cfg: HistogramConfig) -> npt.NDArray[np.intp]:
    """The histogram cell of every pixel, shape ``(n,)``, values in ``[0, bins*bins + 1]``.

    Args:
        pixels: ``int32`` of shape ``(n, 3)``, BGR order, values 0..255.
        cfg: bins and the black and white levels.

    """
    bins = cfg.bins
    b, g, r = pixels[:, 0], pixels[:, 1], pixels[:, 2]
    total = b + g + r
    # Integer arithmetic: floor(bins * R / S) without a float division per pixel.
    safe = np.maximum(total, 1)
    r_bin = np.minimum((r * bins) // safe, bins - 1)
    g_bin = np.minimum((g * bins) // safe, bins - 1)
    cells = r_bin * bins + g_bin
    black = (total < 3 * cfg.black_level) | (total == 0)
    white = (np.minimum(np.minimum(b, g), r) > cfg.white_level) & ~black
    cells[black] = bins * bins
    cells[white] = bins * bins + 1
    return cells.astype(np.intp, copy=False)


def rg_histogram_of_pixels(
    pixels: npt.NDArray[np.int32], cfg: HistogramConfig
) -> npt.NDArray[np.float32]:
    """The normalised rg histogram of a set of pixels (see the module docstring).

    Args:
        pixels: ``int32`` of shape ``(n, 3)``, BGR order, ``n > 0``.
        cfg: bins and the black and white levels.

    Returns:
        ``float32`` of shape ``(bins * bins + 2,)``, summing to 1.

    Raises:
        ValueError: no pixels.

    """
    if len(pixels) == 0:
        raise ValueError("cannot build the histogram of an empty region")
    counts = np.bincount(cell_indices(pixels, cfg), minlength=histogram_length(cfg.bins))
    return (counts / len(pixels)).astype(np.float32)


def rg_histogram(
    bgr: npt.NDArray[np.uint8],
    mask: npt.NDArray[np.generic],
    cfg: HistogramConfig | None = None,
) -> npt.NDArray[np.float32]:
    """The thesis' rg-chromaticity histogram of a region.

    Args:
        bgr: ``uint8`` image, shape ``(h, w, 3)``, BGR.
        mask: shape ``(h, w)``, nonzero inside the region.
        cfg: bins and black/white levels (defaults: 10 bins, 40, 215).

    Returns:
        ``float32`` of shape ``(bins * bins + 2,)``, L1-normalised; layout in the module
        docstring.

    Raises:
        ValueError: the mask is empty or its shape differs from the image's.

    """
    cfg = cfg or HistogramConfig()
    if bgr.ndim != 3 or bgr.shape[2] != 3:
        raise ValueError(f"bgr must have shape (h, w, 3), got {bgr.shape}")
    if mask.shape != bgr.shape[:2]:
        raise ValueError(f"mask shape {mask.shape} differs from image shape {bgr.shape[:2]}")
    cells, _ = cell_image(bgr, cfg)
    return histogram_of_cells(cells, mask.astype(bool, copy=False), histogram_length(cfg.bins))


def cell_image(
    bgr: npt.NDArray[np.uint8], cfg: HistogramConfig
) -> tuple[npt.NDArray[np.integer], npt.NDArray[np.uint16]]:
    """The histogram cell of every pixel of an image (or crop), and its ``R + G + B``.

    Same cells as :func:`cell_indices`, computed on the whole crop with ``uint16``
    arithmetic, which is several times faster than gathering the region's pixels first.

    Args:
        bgr: ``uint8`` ``(h, w, 3)``, BGR.
        cfg: bins and the black and white levels.

    Returns:
        ``cells`` ``(h, w)`` (``uint8`` for ``bins <= 15``, else ``uint16``) and ``total``
        ``uint16`` ``(h, w)``, the channel sum (0..765).
    """
    cells, total, _ = cell_images(bgr, cfg, fine=False)
    return cells, total


def cell_images(
    bgr: npt.NDArray[np.uint8], cfg: HistogramConfig, *, fine: bool = True
) -> tuple[npt.NDArray[np.integer], npt.NDArray[np.uint16], npt.NDArray[np.uint16] | None]:
    """:func:`cell_image`'s cells and sums, and :func:`fine_cell_image`'s cells, in one pass.

    Returns:
        ``(cells, total, fine_cells)``, each ``(h, w)``; ``fine_cells`` None unless ``fine``.
    """
    h, w = bgr.shape[:2]
    cells, total, fine_cells = pixel_cells(bgr.reshape(h * w, 3), cfg, fine=fine)
    return (
        cells.reshape(h, w),
        total.reshape(h, w),
        None if fine_cells is None else fine_cells.reshape(h, w),
    )


def pixel_cells(
    pixels: npt.NDArray[np.uint8], cfg: HistogramConfig, *, fine: bool = True
) -> tuple[npt.NDArray[np.integer], npt.NDArray[np.uint16], npt.NDArray[np.unsignedinteger] | None]:
    """Grid cells, channel sums and fine cells of a list of pixels (:func:`channel_cells`).

    Same cells as :func:`cell_indices`. The grid's bins follow from the fine bins by
    integer division by ``SOFT_FACTOR`` (``floor(floor(x) / k) = floor(x / k)``).

    Args:
        pixels: ``uint8`` ``(n, 3)``, BGR.
        cfg: bins and the black and white levels.
        fine: also the fine cells of :func:`fine_cell_image`.

    Returns:
        ``(cells, total, fine_cells)``, each ``(n,)``: cells ``uint8`` (``uint16`` for more
        than 15 bins), ``total = R + G + B`` ``uint16``, fine cells (``uint16``) or None.
    """
    fine_cells, total, white = channel_cells(pixels[:, 0], pixels[:, 1], pixels[:, 2], cfg)
    assert white is not None
    kind = np.uint16 if cfg.bins * cfg.bins + 2 > 255 else np.uint8
    cells: npt.NDArray[np.integer] = grid_cells(fine_cells, white, cfg.bins).astype(kind)
    return cells, total, fine_cells if fine else None


#: largest channel sum ``R + G + B`` of a ``uint8`` pixel
MAX_TOTAL = 3 * 255


@functools.lru_cache(maxsize=8)
def fine_tables(bins: int, black_level: int) -> tuple[npt.NDArray[np.unsignedinteger], ...]:
    """Look-up tables of the fine chromaticity bins, indexed by ``S * 256 + channel``.

    ``S = R + G + B``. The r table holds ``min(floor(fine * c / S), fine - 1)``
    (``fine = bins * SOFT_FACTOR``), except ``fine`` for dark pixels (``S < 3 *
    black_level`` or ``S = 0``); the g table the same with 0 for dark pixels, so
    ``r_table * fine + g_table`` is the fine cell, ``fine * fine`` when dark.

    Returns:
        ``(r_table, g_table)``, read-only, ``((MAX_TOTAL + 1) * 256,)``, ``uint16`` (``uint32``
        for a fine grid too large for it).
    """
    fine = bins * SOFT_FACTOR
    total = np.arange(MAX_TOTAL + 1)[:, None]
    value = np.arange(256)[None, :]
    cells = np.minimum(value * fine // np.maximum(total, 1), fine - 1)
    dark = (total < 3 * black_level) | (total == 0)
    kind = np.uint16 if fine * fine < 2**16 - 1 else np.uint32
    tables: tuple[npt.NDArray[Any], ...] = (
        np.where(dark, fine, cells).astype(kind).ravel(),
        np.where(dark, 0, cells).astype(kind).ravel(),
    )
    for table in tables:
        table.setflags(write=False)
    return tables


def channel_cells(
    b: npt.NDArray[np.uint8],
    g: npt.NDArray[np.uint8],
    r: npt.NDArray[np.uint8],
    cfg: HistogramConfig,
    *,
    white: bool = True,
) -> tuple[npt.NDArray[np.unsignedinteger], npt.NDArray[np.uint16], npt.NDArray[np.bool_] | None]:
    """Fine cells, channel sums and white flags of pixels given channel by channel.

    The fine bins ``floor(bins * SOFT_FACTOR * R / S)`` come from :func:`fine_tables`: two
    look-ups per pixel instead of two integer divisions, exact.

    Args:
        b: ``uint8`` ``(n,)`` blue values (a strided view is fine); ``g``, ``r`` alike.
        g: green values.
        r: red values.
        cfg: bins and the black and white levels.
        white: also tell the white pixels.

    Returns:
        ``(fine_cells, total, white)``, each ``(n,)``: the fine cell ``r_fine * fine +
        g_fine`` (``fine * fine`` for a dark pixel; ``uint16``, see :func:`fine_tables`),
        ``R + G + B`` (``uint16``) and whether every channel is above ``white_level``
        (``bool``, never for a dark pixel; None unless ``white``).
    """
    r_table, g_table = fine_tables(cfg.bins, cfg.black_level)
    total = np.add(b, g, dtype=np.uint16)
    total += r
    row = np.multiply(total, 256, dtype=np.intp)
    fine_cells = r_table.take(row + r)
    fine_cells *= cfg.bins * SOFT_FACTOR
    fine_cells += g_table.take(row + g)
    if not white:
        return fine_cells, total, None
    flags = np.minimum(np.minimum(b, g), r) > cfg.white_level
    if cfg.white_level + 1 < cfg.black_level:  # otherwise no white pixel can be dark
        flags &= total >= 3 * cfg.black_level
    return fine_cells, total, flags


@functools.lru_cache(maxsize=8)
def grid_table(bins: int) -> npt.NDArray[np.intp]:
    """Fine cell (plus ``fine * fine + 1`` when white) -> cell of the thesis' histogram.

    Returns:
        ``intp`` ``(2 * (fine * fine + 1),)``, read-only, values in ``[0, bins * bins + 1]``.
    """
    fine = bins * SOFT_FACTOR
    cell = np.arange(fine * fine)
    chromatic = (cell // fine // SOFT_FACTOR) * bins + (cell % fine) // SOFT_FACTOR
    table = np.concatenate([chromatic, [bins * bins], np.full(fine * fine + 1, bins * bins + 1)])
    table = table.astype(np.intp)
    table.setflags(write=False)
    return table


def grid_cells(
    fine_cells: npt.NDArray[np.integer], white: npt.NDArray[np.bool_], bins: int
) -> npt.NDArray[np.intp]:
    """The thesis' histogram cell of pixels from :func:`channel_cells`, ``intp`` ``(n,)``."""
    fine = bins * SOFT_FACTOR
    return grid_table(bins).take(fine_cells + white * (fine * fine + 1))  # type: ignore[no-any-return]


def soft_counts(counts: npt.NDArray[np.number], bins: int) -> npt.NDArray[np.float64]:
    """The bilinear map of :func:`soft_matrix` applied to fine-cell counts or shares.

    Args:
        counts: ``(k, fine * fine + 1)``, per fine cell (the dark one last).
        bins: grid bins per axis.

    Returns:
        ``float64`` ``(k, bins * bins + 2)``: votes spread over the grid, the dark count in
        the black cell, the white cell 0. Linear: counts in, counts out.
    """
    fine = bins * SOFT_FACTOR
    axis = soft_axis(bins)
    grid = axis.T @ counts[:, : fine * fine].reshape(-1, fine, fine) @ axis
    out = np.zeros((len(counts), bins * bins + 2))
    out[:, : bins * bins] = grid.reshape(len(counts), bins * bins)
    out[:, bins * bins] = counts[:, fine * fine]
    return out


_THIRDS = np.arange(MAX_TOTAL + 1) / 3.0  # lightness (R + G + B) / 3 of each channel sum


def lightness_of_counts(counts: npt.NDArray[np.integer], bins: int) -> npt.NDArray[np.float32]:
    """:func:`lightness_of_totals` of several regions from their channel-sum counts.

    Args:
        counts: ``(k, MAX_TOTAL + 1)``, pixels of each region per value of ``R + G + B``;
            no row empty.
        bins: lightness bins.

    Returns:
        ``float32`` ``(k, bins)``, each row summing to 1.
    """
    k, width = counts.shape
    cum = counts.reshape(-1).cumsum()
    ends = cum[width - 1 :: width]
    starts = np.concatenate([[0], ends[:-1]])
    sizes = ends - starts
    # the 90th percentile (lower interpolation) of each row, from the running counts: the
    # rows follow each other, so one search finds them all
    rank = (0.9 * (sizes - 1)).astype(np.intp)
    p90 = cum.searchsorted(starts + rank, side="right") - np.arange(k) * width
    scale = np.maximum(p90 / 3.0, 1.0)
    index = (_THIRDS[:width] * (bins / (1.25 * scale))[:, None]).astype(np.intp)
    np.minimum(index, bins - 1, out=index)
    index += (np.arange(k) * bins)[:, None]
    hist = np.bincount(index.ravel(), weights=counts.ravel(), minlength=k * bins)
    return (hist.reshape(k, bins) / sizes[:, None]).astype(np.float32)


def histogram_of_cells(
    cells: npt.NDArray[np.integer], mask: npt.NDArray[np.bool_], length: int
) -> npt.NDArray[np.float32]:
    """L1-normalised counts of ``cells`` inside ``mask`` (bool, same shape), ``(length,)``.

    Raises:
        ValueError: the mask is empty.

    """
    counts = np.bincount(cells[mask], minlength=length)
    total = counts.sum()
    if total == 0:
        raise ValueError("cannot build the histogram of an empty region")
    return (counts / total).astype(np.float32)


#: colour+'s soft histogram quantises chromaticity this many times finer than the grid
SOFT_FACTOR = 4


def fine_cell_image(bgr: npt.NDArray[np.uint8], cfg: HistogramConfig) -> npt.NDArray[np.uint16]:
    """Each pixel's cell on a grid ``SOFT_FACTOR`` times finer than ``bins``, ``(h, w)``.

    Cells ``r_fine * fine + g_fine`` (``fine = bins * SOFT_FACTOR``) for every pixel but
    the dark ones (``R + G + B < 3 * black_level``), which get cell ``fine * fine``. No white
    cell: what counts as white depends on the exposure, so bright pixels go by their
    chromaticity like any other.
    """
    fine = cell_images(bgr, cfg, fine=True)[2]
    assert fine is not None
    return fine


@functools.lru_cache(maxsize=8)
def soft_axis(bins: int) -> npt.NDArray[np.float64]:
    """Bilinear votes along one chromaticity axis: fine bin -> grid bins.

    A fine bin votes from its centre into the two grid bins around it, by its distance to
    their centres (clamped at the grid's edges).

    Returns:
        ``float64`` ``(bins * SOFT_FACTOR, bins)``, each row summing to 1.
    """
    fine = bins * SOFT_FACTOR
    centres = (np.arange(fine) + 0.5) / SOFT_FACTOR - 0.5  # in grid-cell units
    low = np.floor(centres)
    frac = centres - low
    axis = np.zeros((fine, bins))
    rows = np.arange(fine)
    np.add.at(axis, (rows, np.clip(low, 0, bins - 1).astype(int)), 1 - frac)
    np.add.at(axis, (rows, np.clip(low + 1, 0, bins - 1).astype(int)), frac)
    axis.setflags(write=False)
    return axis


def soft_matrix(bins: int) -> npt.NDArray[np.float64]:
    """Fine cells -> the soft histogram's cells, ``(fine * fine + 1, bins * bins + 2)``.

    The 2-D bilinear votes (``kron`` of :func:`soft_axis` with itself), the dark cell to
    the black cell; each row sums to 1. :func:`soft_histograms` applies the same map
    axis by axis, which is cheaper.
    """
    fine = bins * SOFT_FACTOR
    axis = soft_axis(bins)
    matrix = np.zeros((fine * fine + 1, bins * bins + 2))
    matrix[: fine * fine, : bins * bins] = np.kron(axis, axis)
    matrix[fine * fine, bins * bins] = 1.0
    return matrix


def soft_histograms(
    fine_cells: npt.NDArray[np.integer],
    masks: list[npt.NDArray[np.bool_]],
    bins: int,
) -> npt.NDArray[np.float32]:
    """``colour+``'s soft rg histograms of several masks of one crop at once.

    Every chromatic pixel spreads its vote over the four grid cells around its
    chromaticity (bilinear, from :func:`fine_cell_image`'s cells), so a small shift of
    colour (another light, another side of the object lit) moves weight gradually instead
    of jumping a bin. Layout as :func:`rg_histogram`, the white cell always empty.

    Args:
        fine_cells: from :func:`fine_cell_image`, ``(h, w)``.
        masks: ``bool`` ``(h, w)`` each, non-empty.
        bins: grid bins per axis.

    Returns:
        ``float32`` ``(len(masks), bins * bins + 2)``, each row summing to 1.

    Raises:
        ValueError: a mask is empty.
    """
    fine = bins * SOFT_FACTOR
    counts = np.stack([np.bincount(fine_cells[m], minlength=fine * fine + 1) for m in masks])
    totals = counts.sum(axis=1, keepdims=True)
    if np.any(totals == 0):
        raise ValueError("cannot build the histogram of an empty region")
    return soft_counts(counts / totals, bins).astype(np.float32)


def lightness_of_totals(totals: npt.NDArray[np.integer], bins: int) -> npt.NDArray[np.float32]:
    """:func:`lightness_histogram` from the pixels' channel sums ``R + G + B`` (0..765).

    Args:
        totals: the region's channel sums, any shape, non-empty.
        bins: number of bins over ``[0, 1.25]`` of lightness relative to the region's
            90th percentile.

    """
    if totals.size == 0:
        raise ValueError("cannot build the histogram of an empty region")
    counts = np.bincount(totals.ravel(), minlength=MAX_TOTAL + 1)
    return lightness_of_counts(counts[None, :], bins)[0]


def lightness_histogram(
    pixels: npt.NDArray[np.int32], bins: int, *, relative: bool = True
) -> npt.NDArray[np.float32]:
    """Histogram of pixel lightness ``(R + G + B) / 3``, L1-normalised.

    Args:
        pixels: ``int32`` of shape ``(n, 3)``, ``n > 0``.
        bins: number of equal bins.
        relative: divide lightness by the region's 90th percentile first, over ``[0, 1.25]``,
            so a global change of exposure leaves the histogram alone (what remains is how
            light and dark parts of the object compare); else absolute over ``[0, 255]``.

    Returns:
        ``float32`` of shape ``(bins,)``.

    """
    if len(pixels) == 0:
        raise ValueError("cannot build the histogram of an empty region")
    totals = pixels.sum(axis=1)
    if relative:
        return lightness_of_totals(totals, bins)
    index = np.minimum(totals * bins // 768, bins - 1)
    return (np.bincount(index, minlength=bins) / len(pixels)).astype(np.float32)
