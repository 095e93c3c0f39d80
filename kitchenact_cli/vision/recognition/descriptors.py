"""Region descriptors: the thesis' rg-chromaticity histogram and the colour+ cues.

A region (a BGR crop and its mask) becomes a :class:`Descriptor`; :func:`describe_many`
describes a batch in one pass over the pixels.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.config import HistogramConfig, RecognitionConfig
from kitchenact_cli.vision.histogram import (
    MAX_TOTAL,
    SOFT_FACTOR,
    channel_cells,
    grid_cells,
    histogram_length,
    lightness_of_counts,
    soft_counts,
)
from kitchenact_cli.vision.geometry import fill_holes

METHODS = ("colour", "colour+")
# every cue a model file stores; colour+ compares the last four
CUES = ("colour", "soft", "lightness", "core", "rim")
EXTENDED_CUES = ("soft", "lightness", "core", "rim")


@dataclass(frozen=True, slots=True)
class DescriptorParams:
    """What a descriptor depends on; a model file must match these to be used."""

    bins: int = 10
    black_level: int = 40
    white_level: int = 215
    lightness_bins: int = 8
    core_share: float = 0.5
    edge_px: int = 1
    max_pixels: int = 1000

    @classmethod
    def from_config(
        cls, histogram: HistogramConfig, recognition: RecognitionConfig | None = None
    ) -> DescriptorParams:
        """The parameters of a config."""
        recognition = recognition or RecognitionConfig()
        return cls(
            bins=histogram.bins,
            black_level=histogram.black_level,
            white_level=histogram.white_level,
            lightness_bins=recognition.lightness_bins,
            core_share=recognition.core_share,
            edge_px=recognition.edge_px,
            max_pixels=recognition.max_pixels,
        )

    @property
    def histogram(self) -> HistogramConfig:
        """The histogram part as a :class:`HistogramConfig`."""
        return HistogramConfig(
            bins=self.bins, black_level=self.black_level, white_level=self.white_level
        )

    def lengths(self) -> dict[str, int]:
        """Length of each cue's vector."""
        n = histogram_length(self.bins)
        return {"colour": n, "soft": n, "lightness": self.lightness_bins, "core": n, "rim": n}


@dataclass(frozen=True, slots=True)
class Descriptor:
    """What the recogniser compares, for one region or enrolled view.

    Attributes:
        colour: the thesis' rg-chromaticity histogram, ``float32`` ``(bins*bins + 2,)``, sums to 1.
        soft: the bilinear (soft-binned) rg histogram of
            :func:`~kitchenact_cli.vision.histogram.soft_histograms`, same layout (white cell
            empty); empty when only the colour was computed.
        lightness: relative lightness histogram, ``float32`` ``(lightness_bins,)``; empty
            ``(0,)`` when only the colour was computed.
        core: soft rg histogram of the inner pixels, like ``soft`` (or empty).
        rim: soft rg histogram of the outer pixels, like ``soft`` (or empty).
        area_px: pixels in the region.
        area_mm2: area on the counter plane (mm^2), 0 when unknown.
        mean_lightness: mean ``(R + G + B) / 3`` of the region's pixels (0..255).
        busy: :func:`busy_share` of the region (NaN: not measured).
        elongation: :func:`elongation` of the region (NaN: not measured).

    """

    colour: npt.NDArray[np.float32]
    soft: npt.NDArray[np.float32] = field(default_factory=lambda: np.zeros(0, np.float32))
    lightness: npt.NDArray[np.float32] = field(default_factory=lambda: np.zeros(0, np.float32))
    core: npt.NDArray[np.float32] = field(default_factory=lambda: np.zeros(0, np.float32))
    rim: npt.NDArray[np.float32] = field(default_factory=lambda: np.zeros(0, np.float32))
    area_px: float = 0.0
    area_mm2: float = 0.0
    mean_lightness: float = 0.0
    busy: float = math.nan
    elongation: float = math.nan

    @property
    def extended(self) -> bool:
        """Whether the ``colour+`` cues are present."""
        return self.soft.size > 0


def border_distance(mask: npt.NDArray[np.generic]) -> npt.NDArray[np.float32]:
    """Distance (px) of every pixel of the mask to the nearest pixel outside it.

    OpenCV's 3x3 L2 approximation (a pixel next to the outside is 0.955 away, one touching
    it diagonally 1.37); the image border counts as outside. ``float32`` ``(h, w)``, 0
    outside the mask.
    """
    inside = mask.view(np.uint8) if mask.dtype == bool else (mask != 0).view(np.uint8)
    padded = cv2.copyMakeBorder(inside, 1, 1, 1, 1, cv2.BORDER_CONSTANT, value=0)
    dist = cv2.distanceTransform(padded, cv2.DIST_L2, 3)
    return np.asarray(dist[1:-1, 1:-1], np.float32)


def inner_mask(mask: npt.NDArray[np.generic], edge_px: int) -> npt.NDArray[np.bool_]:
    """The mask without its outer ``edge_px`` pixels (:func:`border_distance` > ``edge_px``).

    Edge pixels mix the object's colour with the counter's (blur, a segmentation a pixel
    too wide), so histograms leave them out. A region too thin to keep a third of its
    pixels is used whole. ``bool``, same shape.
    """
    inside = mask.astype(bool, copy=False)
    if edge_px <= 0:
        return inside
    inner = border_distance(mask) > edge_px
    if 3 * int(np.count_nonzero(inner)) < int(np.count_nonzero(inside)):
        return inside
    return inner  # type: ignore[no-any-return]


def busy_share(
    bgr: npt.NDArray[np.uint8],
    mask: npt.NDArray[np.generic],
    config: RecognitionConfig | None = None,
) -> float:
    """:func:`texture_of`'s busy share alone."""
    return texture_of(bgr, mask, config)[0]


def texture_of(
    bgr: npt.NDArray[np.uint8],
    mask: npt.NDArray[np.generic],
    config: RecognitionConfig | None = None,
) -> tuple[float, float]:
    """Share of a region's inner pixels on a sharp change of grey level (0..1).

    The region's mask with its holes filled, less 2 px all round (its outline is no
    texture); of those pixels, the ones whose ``|Laplacian|`` of the 3 x 3 blurred grey
    exceeds ``busy_laplacian`` (:class:`~kitchenact_cli.config.RecognitionConfig`, default:
    the defaults) times the region's mean grey. A checked cloth is busy,
    a carton's plain faces are not; colour histograms cannot tell the two apart when they
    share their colours.

    Returns:
        The busy share (NaN with fewer than ``busy_min_px`` inner pixels: a spoon's
        handle), and the region's extent: its pixels with holes filled over its pixels
        (1 for a region without holes).
    """
    config = config or _DEFAULT_CONFIG
    # holes filled: a colour split's part of a checked cloth is its white squares, whose
    # insides alone are plain
    region = np.asarray(mask, bool)
    filled = fill_holes(region)
    extent = float(np.count_nonzero(filled)) / max(1, int(np.count_nonzero(region)))
    inner = cv2.erode(filled.view(np.uint8), _BUSY_KERNEL) > 0
    count = int(np.count_nonzero(inner))
    if count < config.busy_min_px:
        return math.nan, extent
    grey_levels = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
    grey = grey_levels.astype(np.float32)
    laplacian = cv2.Laplacian(cv2.GaussianBlur(grey, (3, 3), 0), cv2.CV_32F)
    limit = config.busy_laplacian * (_mean_grey(grey_levels, grey, inner, count) + 1.0)
    # the comparison over the box, then its inner pixels counted: the same pixels as
    # comparing the inner pixels picked first, without the copy
    return float(np.count_nonzero((np.abs(laplacian) > limit) & inner)) / count, extent


def _mean_grey(grey_levels: npt.NDArray[np.uint8], grey: npt.NDArray[np.float32],
               inner: npt.NDArray[np.bool_], count: int) -> float:
    """``float(grey[inner].mean())`` of a ``float32`` grey image of whole levels
    (``grey_levels``) and its ``count`` inner pixels. Below 2^24 numpy's float32 sum of
    whole levels is their exact integer sum in any order, so that sum from OpenCV over
    the box, divided as numpy divides it, is numpy's mean to the bit."""
    kept = cv2.bitwise_and(grey_levels, grey_levels, mask=inner.view(np.uint8))
    total = int(cv2.sumElems(kept)[0])
    # float32 holds every integer below 2^(mantissa bits + 1): such sums are exact
    if total >= 1 << (np.finfo(np.float32).nmant + 1):
        return float(grey[inner].mean())
    return float(np.float32(total / count))


def elongation(mask: npt.NDArray[np.generic]) -> float:
    """Long side over short side of the region's smallest rotated rectangle
    (``cv2.minAreaRect``, each side + 1 px: a one-pixel line is 1 px wide), >= 1.

    A knife is longer and thinner than a spoon of its colours; NaN for an empty mask.
    """
    # the outlines hold every extreme pixel of the region: the same rectangle as from all
    # its pixels, at a thirtieth of the cost
    outlines, _ = cv2.findContours(np.asarray(mask, bool).view(np.uint8), cv2.RETR_EXTERNAL,
                                   cv2.CHAIN_APPROX_NONE)
    if not outlines:
        return math.nan
    _, (width, height), _ = cv2.minAreaRect(np.concatenate(outlines))
    return float((max(width, height) + 1.0) / (min(width, height) + 1.0))


_BUSY_KERNEL = np.ones((5, 5), np.uint8)
_DEFAULT_CONFIG = RecognitionConfig()


def describe(
    bgr: npt.NDArray[np.uint8],
    mask: npt.NDArray[np.generic],
    params: DescriptorParams | None = None,
    *,
    extended: bool = True,
    area_mm2: float = 0.0,
    config: RecognitionConfig | None = None,
) -> Descriptor:
    """The descriptor of one region (see :func:`describe_many`).

    Args:
        bgr: ``uint8`` image (or a crop around the region), ``(h, w, 3)``, BGR.
        mask: ``(h, w)``, nonzero inside the region.
        params: histogram parameters (defaults: the config's defaults).
        extended: also compute the ``colour+`` cues (soft, lightness, core, rim).
        area_mm2: the region's area on the counter (mm^2) when known, else 0.
        config: the busy share's settings (None: the defaults).

    Raises:
        ValueError: empty mask, or mask and image shapes differ.
    """
    return describe_many([(bgr, mask, area_mm2)], params, extended=extended, config=config)[0]


@dataclass(frozen=True, slots=True)
class _InnerPixels:
    """The inner pixels of a batch of regions, one region after the other.

    Attributes:
        areas: each region's area (px), before sampling.
        bounds: ``intp`` ``(k + 1,)``; region ``i``'s pixels are ``bounds[i]:bounds[i + 1]``.
        sizes: ``intp`` ``(k,)``, pixels of each region.
        bgra: ``uint8`` ``(n, 4)``, the pixels in BGR order (the 4th byte is padding).
        dist: ``float32`` ``(n,)``, each pixel's :func:`border_distance` (full-resolution
            px, also for a sampled region).

    """

    areas: list[float]
    bounds: npt.NDArray[np.intp]
    sizes: npt.NDArray[np.intp]
    bgra: npt.NDArray[np.uint8]
    dist: npt.NDArray[np.float32]


def _inner_pixels(
    regions: Sequence[tuple[npt.NDArray[np.uint8], npt.NDArray[np.generic], float]],
    params: DescriptorParams,
) -> _InnerPixels:
    """Every region's inner pixels (edge left out, to the pixel budget) and border distances.

    The regions' masks (sampled on a regular grid when over ``max_pixels``) are stacked
    one below the other, a row of zeros between them, so one distance transform measures
    them all; one ``flatnonzero`` then lists every region's inner pixels in region order.
    Each region keeps its column position (its first column 1, as in
    :func:`border_distance`): OpenCV's distance transform rounds in SIMD lanes along a row,
    so the distances, and which pixels tie, are those of the region on its own.

    Raises:
        ValueError: an empty mask, or a mask and image of different shapes.
    """
    budget = params.max_pixels
    areas: list[float] = []
    inside_counts, steps, crops, masks = [], [], [], []
    for bgr, mask, _ in regions:
        if bgr.ndim != 3 or bgr.shape[2] != 3 or bgr.dtype != np.uint8:
            raise ValueError(f"bgr must be uint8 of shape (h, w, 3), got {bgr.dtype} {bgr.shape}")
        if mask.shape != bgr.shape[:2]:
            raise ValueError(f"mask shape {mask.shape} differs from image shape {bgr.shape[:2]}")
        if mask.dtype != np.bool_:
            mask = mask != 0
        area = int(np.count_nonzero(mask))
        if area == 0:
            raise ValueError("cannot build the histogram of an empty region")
        step = 1
        if budget and area > budget:
            # a regular grid of the region's pixels estimates the same distributions; every
            # region over the budget, enrolled or recognised, is sampled the same way (and
            # its border distances measured on that grid, in full-resolution px)
            step = math.ceil(math.sqrt(area / budget))
            mask = mask[::step, ::step]
        areas.append(float(area))
        inside_counts.append(area if step == 1 else int(np.count_nonzero(mask)))
        steps.append(step)
        crops.append(bgr)
        masks.append(mask)
    tops = [1]
    for mask in masks:
        tops.append(tops[-1] + mask.shape[0] + 1)
    width = max(mask.shape[1] for mask in masks) + 2
    inside = np.zeros((tops[-1], width), np.uint8)
    # BGRA, 4 bytes a pixel: copied and gathered as uint32, much faster than 3 x uint8
    pixels = np.empty((tops[-1], width, 4), np.uint8)
    words = pixels.view(np.uint32)[..., 0]
    for top, bgr, mask, step in zip(tops, crops, masks, steps, strict=False):
        h, w = mask.shape
        inside[top : top + h, 1 : 1 + w] = mask.view(np.uint8)
        if step == 1:
            box = pixels[top : top + h, 1 : 1 + w]
            if cv2.cvtColor(bgr, cv2.COLOR_BGR2BGRA, dst=box) is not box:
                box[...] = cv2.cvtColor(bgr, cv2.COLOR_BGR2BGRA)  # OpenCV copied instead
        else:  # every step-th row converted, then every step-th pixel of it copied
            rows = cv2.cvtColor(bgr[::step], cv2.COLOR_BGR2BGRA)
            words[top : top + h, 1 : 1 + w] = rows.view(np.uint32)[:, ::step, 0]
    dist = cv2.distanceTransform(inside, cv2.DIST_L2, 3)
    for top, mask, step in zip(tops, masks, steps, strict=False):
        if step > 1:
            dist[top : top + mask.shape[0]] *= step
    inner = dist > params.edge_px
    starts = np.array(tops) * width  # flat index of each region's first row
    # array methods, not numpy's Python-level wrappers: on arrays this small the wrappers
    # cost as much as the work
    where = inner.reshape(-1).nonzero()[0]
    bounds = where.searchsorted(starts)
    sizes = bounds[1:] - bounds[:-1]
    thin = 3 * sizes < np.array(inside_counts)
    if thin.any():
        for i in thin.nonzero()[0]:  # too thin to lose its edge: used whole
            inner[tops[i] : tops[i + 1]] = inside[tops[i] : tops[i + 1]] != 0
        where = inner.reshape(-1).nonzero()[0]
        bounds = where.searchsorted(starts)
        sizes = bounds[1:] - bounds[:-1]
    return _InnerPixels(
        areas,
        bounds,
        sizes,
        words.reshape(-1).take(where).view(np.uint8).reshape(-1, 4),
        cast(npt.NDArray[np.float32], dist.reshape(-1).take(where)),
    )


def _rim_pixels(inner: _InnerPixels, core_share: float) -> npt.NDArray[np.bool_]:
    """Which inner pixels form their region's rim, ``bool`` ``(n,)``.

    The core is the ``core_share`` of a region's inner pixels farthest from its border
    (ties go to the rim), the rim the rest.
    """
    sizes = inner.sizes
    cuts = np.empty(len(sizes), np.float32)
    for i, (a, n) in enumerate(zip(inner.bounds[:-1].tolist(), sizes.tolist(), strict=True)):
        cut_at = min(int(n * (1.0 - core_share)), n - 1)
        values = inner.dist[a : a + n].copy()
        values.partition(cut_at)
        cuts[i] = values[cut_at]
    return inner.dist <= cuts.repeat(sizes)  # type: ignore[no-any-return]


@dataclass(frozen=True, slots=True)
class _Cues:
    """The cues of a batch of ``k`` regions, one row per region (None: not computed).

    Attributes:
        areas_px: ``(k,)`` areas (px).
        areas_mm2: ``(k,)`` areas on the counter (mm^2, 0 unknown).
        colour: ``float32`` ``(k, bins*bins + 2)``, the thesis' rg-chromaticity histograms.
        mean_lightness: ``float64`` ``(k,)``.
        soft: ``float32`` ``(3k, bins*bins + 2)``: rows ``0..k-1`` the regions' soft
            histograms, then core and rim of region ``i`` at ``k + 2i`` and ``k + 2i + 1``.
        lightness: ``float32`` ``(k, lightness_bins)``.

    """

    areas_px: npt.NDArray[np.float64]
    areas_mm2: npt.NDArray[np.float64]
    colour: npt.NDArray[np.float32] | None = None
    mean_lightness: npt.NDArray[np.float64] | None = None
    soft: npt.NDArray[np.float32] | None = None
    lightness: npt.NDArray[np.float32] | None = None


def _describe_cues(
    regions: Sequence[tuple[npt.NDArray[np.uint8], npt.NDArray[np.generic], float]],
    params: DescriptorParams,
    *,
    colour: bool,
    extended: bool,
    mean: bool = False,
) -> _Cues:
    """The cues asked for of every region, each counted with one ``bincount``.

    ``colour``: the thesis' rg-chromaticity histogram; ``extended``: the ``colour+`` cues;
    ``mean``: the mean lightness. Every pixel's codes come from
    :func:`~kitchenact_cli.vision.histogram.channel_cells`; the region (and core or rim) is added
    to a code so one ``bincount`` counts all regions.
    """
    k = len(regions)
    inner = _inner_pixels(regions, params)
    sizes = inner.sizes
    b, g, r = inner.bgra[:, 0], inner.bgra[:, 1], inner.bgra[:, 2]
    fine_cells, total, white = channel_cells(b, g, r, params.histogram, white=colour)
    region = np.arange(k).repeat(sizes)
    cues: dict[str, Any] = {}
    if colour:
        assert white is not None
        n_cells = histogram_length(params.bins)
        cells = grid_cells(fine_cells, white, params.bins)
        cells += region * n_cells
        counts = np.bincount(cells, minlength=k * n_cells).reshape(k, n_cells)
        cues["colour"] = (counts / sizes[:, None]).astype(np.float32)
    if mean or extended:
        width = MAX_TOTAL + 1
        codes = region * width
        codes += total
        light_counts = np.bincount(codes, minlength=k * width).reshape(k, width)
    if mean:
        cues["mean_lightness"] = (light_counts @ _TOTALS) / (3.0 * sizes)
    if extended:
        rim = _rim_pixels(inner, params.core_share)
        n_fine = (params.bins * SOFT_FACTOR) ** 2 + 1
        # groups 2i (core) and 2i+1 (rim) of the fine cells; the bilinear spread is linear,
        # so a region's whole histogram is its core's plus its rim's
        codes = region * (2 * n_fine)
        codes += fine_cells
        codes += rim * n_fine
        counts = np.bincount(codes, minlength=2 * k * n_fine).reshape(2 * k, n_fine)
        spread = soft_counts(counts, params.bins)
        part_sizes = np.add.reduce(counts, axis=1)  # core, rim, core, rim, ...
        soft = np.empty((3 * k, spread.shape[1]), np.float32)
        soft[:k] = (spread[0::2] + spread[1::2]) / sizes[:, None]
        halves = spread / np.maximum(part_sizes, 1)[:, None]
        split = np.minimum.reduce(part_sizes.reshape(k, 2), axis=1) > 0
        if not split.all():  # no core (or no rim): both halves are the whole
            halves.reshape(k, 2, -1)[~split] = soft[:k][~split, None, :]
        soft[k:] = halves
        cues["soft"] = soft
        cues["lightness"] = lightness_of_counts(light_counts, params.lightness_bins)
    return _Cues(np.array(inner.areas), np.array([float(r[2]) for r in regions]), **cues)


_TOTALS = np.arange(MAX_TOTAL + 1, dtype=np.float64)  # each channel sum R + G + B


def describe_many(
    regions: Sequence[tuple[npt.NDArray[np.uint8], npt.NDArray[np.generic], float]],
    params: DescriptorParams | None = None,
    *,
    extended: bool = True,
    config: RecognitionConfig | None = None,
) -> list[Descriptor]:
    """The descriptors of several regions, their histograms computed all at once.

    The region's edge (``edge_px``) is left out of its histograms, and regions over the
    pixel budget (``max_pixels``) are sampled on a regular grid. All regions' pixels are
    then binned together and counted per region with one ``bincount`` per cue, so the
    cost per region is little more than finding its pixels.

    Args:
        regions: ``(bgr, mask, area_mm2)`` each: a BGR ``uint8`` image or crop
            ``(h, w, 3)``, a mask ``(h, w)`` nonzero inside, the area on the counter
            (mm^2, 0 when unknown).
        params: histogram parameters (defaults: the config's defaults).
        extended: also compute the ``colour+`` cues (soft, lightness, core, rim).
        config: the busy share's settings (None: the defaults).

    Raises:
        ValueError: an empty mask, or a mask and image of different shapes.
    """
    params = params or DescriptorParams()
    if not regions:
        return []
    cues = _describe_cues(regions, params, colour=True, extended=extended, mean=True)
    assert cues.colour is not None and cues.mean_lightness is not None
    k = len(regions)
    out = []
    for i in range(k):
        more = {}
        if extended:
            assert cues.soft is not None and cues.lightness is not None
            more = {
                "soft": cues.soft[i],
                "lightness": cues.lightness[i],
                "core": cues.soft[k + 2 * i],
                "rim": cues.soft[k + 2 * i + 1],
            }
        out.append(
            Descriptor(
                cues.colour[i],
                area_px=float(cues.areas_px[i]),
                area_mm2=float(cues.areas_mm2[i]),
                mean_lightness=float(cues.mean_lightness[i]),
                busy=busy_share(regions[i][0], regions[i][1], config) if extended else math.nan,
                elongation=elongation(regions[i][1]) if extended else math.nan,
                **more,
            )
        )
    return out
