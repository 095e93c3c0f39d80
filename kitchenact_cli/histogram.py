"""Colour descriptors of an image region: the rg-chromaticity histogram and its companions.

The seed's histogram: every pixel of the region with ``R + G + B < 3 * black_level`` counts
in one *black* cell, every pixel with all three channels above ``white_level`` in one
*white* cell (their chromaticity is noise or clipping), and every other pixel in the cell
of its chromaticity ``r = R / (R + G + B)``, ``g = G / (R + G + B)`` on a ``bins x bins``
grid over ``[0, 1]``. The result is L1-normalised (sums to 1), ``float32`` so it can go
straight to :func:`cv2.compareHist`.

Cell layout of the returned vector, length ``bins * bins + 2``: cell ``r_bin * bins + g_bin``
for chromatic pixels (``r_bin = floor(r * bins)``, clipped to ``bins - 1``), then cell
``bins * bins`` (black), then ``bins * bins + 1`` (white). Because ``r + g <= 1`` about half
of the grid is always empty; keeping the full grid keeps the seed's layout.

Regions are given as a BGR image and a mask of the same height and width (nonzero =
inside), both in image pixels; a crop around the region is as good as the whole frame and
much faster.
"""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.config import HistogramConfig

#: Version of the descriptor definitions; stored in model files so an old model is refused.
DESCRIPTOR_VERSION = 2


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
    """The seed's rg-chromaticity histogram of a region.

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
) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.uint16]]:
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
    bins = cfg.bins
    b, g, r = cv2.split(bgr)
    total = cv2.add(cv2.add(b, g, dtype=cv2.CV_16U), r, dtype=cv2.CV_16U)
    safe = np.maximum(total, 1)
    kind = np.uint16 if bins * bins + 2 > 255 else np.uint8
    r_bin = np.minimum(r.astype(np.uint16) * bins // safe, bins - 1)
    g_bin = np.minimum(g.astype(np.uint16) * bins // safe, bins - 1)
    cells = (r_bin * bins + g_bin).astype(kind)
    black = total < 3 * cfg.black_level
    if cfg.black_level == 0:
        black |= total == 0
    white = (cv2.min(cv2.min(b, g), r) > cfg.white_level) & ~black
    cells[black] = bins * bins
    cells[white] = bins * bins + 1
    return cells, total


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


def soft_votes(
    pixels: npt.NDArray[np.integer], cfg: HistogramConfig
) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.float32]]:
    """Bilinear votes of pixels into the rg grid (``colour+``'s soft histogram).

    Each chromatic pixel spreads its vote over the four cells around its chromaticity, by
    its distance to their centres, so a small shift of colour (another light, another
    side of the object lit) moves weight gradually instead of jumping a bin. Only dark
    pixels keep a cell of their own (their chromaticity is noise); bright and white
    pixels vote by chromaticity like any other, since what counts as "white" depends on
    the exposure. The white cell stays empty.

    Args:
        pixels: ``(n, 3)`` BGR values 0..255.
        cfg: bins and the black level.

    Returns:
        ``index`` ``(4, n)`` cells and ``weight`` ``(4, n)`` votes (each column sums to 1).
    """
    bins = cfg.bins
    px = pixels.astype(np.float32)
    total = px.sum(axis=1)
    black = (total < 3 * cfg.black_level) | (total == 0)
    safe = np.maximum(total, 1.0)
    u = px[:, 2] * (bins / safe) - 0.5
    v = px[:, 1] * (bins / safe) - 0.5
    i0 = np.floor(u)
    j0 = np.floor(v)
    fu = u - i0
    fv = v - j0
    i0 = i0.astype(np.intp)
    j0 = j0.astype(np.intp)
    last = bins - 1
    index = np.empty((4, len(px)), np.intp)
    weight = np.empty((4, len(px)), np.float32)
    for k, (di, dj) in enumerate(((0, 0), (1, 0), (0, 1), (1, 1))):
        ii = np.clip(i0 + di, 0, last)
        jj = np.clip(j0 + dj, 0, last)
        index[k] = ii * bins + jj
        weight[k] = (fu if di else 1 - fu) * (fv if dj else 1 - fv)
    index[:, black] = bins * bins
    weight[:, black] = 0.25
    return index, weight


def histogram_of_votes(
    index: npt.NDArray[np.intp],
    weight: npt.NDArray[np.float32],
    length: int,
    select: npt.NDArray[np.bool_] | None = None,
) -> npt.NDArray[np.float32]:
    """L1-normalised histogram of :func:`soft_votes` (of the ``select``-ed pixels only).

    Raises:
        ValueError: no pixel selected.
    """
    if select is not None:
        index, weight = index[:, select], weight[:, select]
    if index.shape[1] == 0:
        raise ValueError("cannot build the histogram of an empty region")
    counts = np.bincount(index.ravel(), weights=weight.ravel(), minlength=length)
    return (counts / counts.sum()).astype(np.float32)


def lightness_of_totals(totals: npt.NDArray[np.integer], bins: int) -> npt.NDArray[np.float32]:
    """:func:`lightness_histogram` from the pixels' channel sums ``R + G + B`` (0..765).

    Args:
        totals: the region's channel sums, any shape, non-empty.
        bins: number of bins over ``[0, 1.25]`` of lightness relative to the region's
            90th percentile.

    """
    counts = np.bincount(totals.ravel(), minlength=766)
    n = int(counts.sum())
    if n == 0:
        raise ValueError("cannot build the histogram of an empty region")
    # the 90th percentile (lower interpolation) from the cumulative counts: no sort
    p90 = int(np.searchsorted(np.cumsum(counts), int(0.9 * (n - 1)), side="right"))
    scale = max(p90 / 3.0, 1.0)
    index = np.minimum((np.arange(766) / 3.0 * (bins / (1.25 * scale))).astype(np.intp), bins - 1)
    return (np.bincount(index, weights=counts, minlength=bins) / n).astype(np.float32)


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


def core_mask(mask: npt.NDArray[np.bool_], core_share: float = 0.5) -> npt.NDArray[np.bool_]:
    """The core of a region: its ``core_share`` of pixels farthest from the region's border.

    A rotation-invariant way to describe where colours sit on an object (a box's label in
    the middle of its top, a rim of another colour); the rest of the region is its rim.

    Args:
        mask: ``bool`` ``(h, w)``, the region.
        core_share: share of the region's pixels (0..1) that form the core.

    Returns:
        ``bool`` ``(h, w)``, inside ``mask``; empty when the region has no pixels.

    """
    inside = mask.view(np.uint8) if mask.dtype == bool else (mask > 0).astype(np.uint8)
    # Pad so the image border counts as the region's border.
    padded = cv2.copyMakeBorder(inside, 1, 1, 1, 1, cv2.BORDER_CONSTANT, value=0)
    dist = cv2.distanceTransform(padded, cv2.DIST_L2, 3)[1:-1, 1:-1]
    values = dist[inside.view(bool)]
    if len(values) == 0:
        return np.zeros(mask.shape, bool)
    k = min(int(len(values) * (1.0 - core_share)), len(values) - 1)
    cut = np.partition(values, k)[k]  # O(n), unlike a full quantile
    return dist > cut  # type: ignore[no-any-return]
