"""Object recognition: enrolled view models, the model file, and the 1-NN recogniser.

A region is described by a :class:`Descriptor` (the thesis' rg-chromaticity histogram plus
the extra cues of ``colour+``) and given the label of the nearest enrolled view; farther
than the unknown threshold from every view it is ``unknown``.

Methods (``RecognitionConfig.method``):

- ``colour``: the thesis' baseline, Bhattacharyya distance between rg histograms
  (exactly ``cv2.compareHist(..., cv2.HISTCMP_BHATTACHARYYA)``).
- ``colour+``: a weighted sum of Bhattacharyya distances of a soft-binned rg histogram
  (bilinear votes, white pixels by their chromaticity: robust to another light and to
  exposure), a lightness histogram (relative to the region's own highlights, so exposure
  drift leaves it alone) and soft rg histograms of the region's core and rim (where
  colours sit on the object), plus a penalty when the region's area is far from the
  view's (mm^2 when both are calibrated, else px). Objects of one colour (white milk,
  sugar, plate; brown coffee, chocolate) differ in these.

Model file (YAML, readable, written atomically; see :func:`save_models`)::

    format: kitchenact-object-models
    version: 1
    descriptor: {kind: rg-chromaticity, version, bins, black_level, white_level,
                 lightness_bins, core_share, edge_px, max_pixels}
    unknown_distance: {colour: float, colour+: float}   # defaults from enrollment
    stats: {method: {own_max, own_median, other_min}}   # leave-one-view-out distances
    calibration: path or null                           # used for area_mm2
    objects:
      <label>:
        area_px: mean view mask area (px)
        area_mm2: mean area on the counter (mm^2) or null without calibration
        mean_lightness: mean (R+G+B)/3 of the views' pixels (0..255)
        perturbed: {method: float}   # largest distance from a view under another
                                     # exposure, noise and JPEG to the object's own views
        centre_height_mm: float      # optional: the height (mm) whose plane the region
                                     # centroid's ray meets above the footprint centre
                                     # (enroll --positions)
        views:
          - {file, area_px, area_mm2, mean_lightness,
             busy: float,                       # optional: busy_share of the view
             colour: [bins*bins+2 floats],      # the thesis' histogram
             soft: [bins*bins+2 floats],        # colour+ cues from here on
             lightness: [lightness_bins floats], core: [...], rim: [...]}
"""

from __future__ import annotations

import functools
import math
from collections.abc import Collection, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import cv2
import numpy as np
import numpy.typing as npt
import yaml

from kitchenact_cli.config import HistogramConfig, RecognitionConfig
from kitchenact_cli.errors import ConfigError, ModelError
from kitchenact_cli.vision.histogram import (
    DESCRIPTOR_VERSION,
    MAX_TOTAL,
    SOFT_FACTOR,
    channel_cells,
    grid_cells,
    histogram_length,
    lightness_of_counts,
    soft_counts,
)
from kitchenact_cli.outputs.results import write_text_atomic
from kitchenact_cli.vision.segment import fill_holes

# libyaml's safe loader and dumper when present (same safety as yaml.safe_load, ~30x faster
# on a model file of a few thousand numbers)
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_YAML_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)

METHODS = ("colour", "colour+")
UNKNOWN = "unknown"
FORMAT = "kitchenact-object-models"
FORMAT_VERSION = 1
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
        colour: the thesis' rg histogram, ``float32`` ``(bins*bins + 2,)``, sums to 1.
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


# A pixel is on a sharp change of grey level (a print's edge, a check pattern) when the
# Laplacian of the lightly blurred grey exceeds this share of the region's mean grey.
BUSY_LAPLACIAN = 0.2
# Fewer inner pixels than this say nothing of a region's texture.
BUSY_MIN_PX = 30
# A region this much busier (share of pixels) than every view of an object is not that
# object: on the synth seeds an enrolled object sits at most 0.15 above its busiest view,
# the checked towel 0.25-0.47 above the milk carton's.
BUSY_MARGIN = 0.2
# Added to the distances to such an object's views: beyond any unknown threshold.
BUSY_PENALTY = 1.0
# Only a region at least this share of an object's mean view area is held to it: a part
# of an object (a carton's printed face alone, a third of it) is busier than its views.
BUSY_WHOLE = 0.5


def busy_share(bgr: npt.NDArray[np.uint8], mask: npt.NDArray[np.generic]) -> float:
    """:func:`texture_of`'s busy share alone."""
    return texture_of(bgr, mask)[0]


def texture_of(
    bgr: npt.NDArray[np.uint8], mask: npt.NDArray[np.generic]
) -> tuple[float, float]:
    """Share of a region's inner pixels on a sharp change of grey level (0..1).

    The region's mask with its holes filled, less 2 px all round (its outline is no
    texture); of those pixels, the ones whose ``|Laplacian|`` of the 3 x 3 blurred grey
    exceeds :data:`BUSY_LAPLACIAN` times the region's mean grey. A checked cloth is busy,
    a carton's plain faces are not; colour histograms cannot tell the two apart when they
    share their colours.

    Returns:
        The busy share (NaN with fewer than :data:`BUSY_MIN_PX` inner pixels: a spoon's
        handle), and the region's extent: its pixels with holes filled over its pixels
        (1 for a region without holes).
    """
    # holes filled: a colour split's part of a checked cloth is its white squares, whose
    # insides alone are plain
    region = np.asarray(mask, bool)
    filled = fill_holes(region)
    extent = float(np.count_nonzero(filled)) / max(1, int(np.count_nonzero(region)))
    inner = cv2.erode(filled.view(np.uint8), _BUSY_KERNEL) > 0
    count = int(np.count_nonzero(inner))
    if count < BUSY_MIN_PX:
        return math.nan, extent
    grey = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY).astype(np.float32)
    laplacian = cv2.Laplacian(cv2.GaussianBlur(grey, (3, 3), 0), cv2.CV_32F)
    limit = BUSY_LAPLACIAN * (float(grey[inner].mean()) + 1.0)
    return float(np.count_nonzero(np.abs(laplacian[inner]) > limit)) / count, extent


_BUSY_KERNEL = np.ones((5, 5), np.uint8)


def describe(
    bgr: npt.NDArray[np.uint8],
    mask: npt.NDArray[np.generic],
    params: DescriptorParams | None = None,
    *,
    extended: bool = True,
    area_mm2: float = 0.0,
) -> Descriptor:
    """The descriptor of one region (see :func:`describe_many`).

    Args:
        bgr: ``uint8`` image (or a crop around the region), ``(h, w, 3)``, BGR.
        mask: ``(h, w)``, nonzero inside the region.
        params: histogram parameters (defaults: the config's defaults).
        extended: also compute the ``colour+`` cues (soft, lightness, core, rim).
        area_mm2: the region's area on the counter (mm^2) when known, else 0.

    Raises:
        ValueError: empty mask, or mask and image shapes differ.
    """
    return describe_many([(bgr, mask, area_mm2)], params, extended=extended)[0]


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
        colour: ``float32`` ``(k, bins*bins + 2)``, the thesis' histograms.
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

    ``colour``: the thesis' histogram; ``extended``: the ``colour+`` cues; ``mean``: the
    mean lightness. Every pixel's codes come from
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
                busy=busy_share(regions[i][0], regions[i][1]) if extended else math.nan,
                **more,
            )
        )
    return out


@dataclass(frozen=True, slots=True)
class ViewModel:
    """One enrolled view of an object: where it came from and its descriptor."""

    file: str
    descriptor: Descriptor


@dataclass(frozen=True, slots=True)
class ObjectModel:
    """An object's enrolled views (the thesis: five, from different sides)."""

    label: str
    views: tuple[ViewModel, ...]
    # method -> largest distance from a perturbed view to the object's own views
    perturbed: dict[str, float] = field(default_factory=dict)
    # the height (mm) at which the visible centroid's ray passes above the footprint's
    # centre (from views whose positions are known); None: not measured
    centre_height_mm: float | None = None

    def __post_init__(self) -> None:
        if not self.views:
            raise ValueError(f"object {self.label!r} has no views")

    @property
    def area_px(self) -> float:
        """Mean mask area of the views (px)."""
        return float(np.mean([v.descriptor.area_px for v in self.views]))

    @property
    def area_mm2(self) -> float:
        """Mean area of the views on the counter (mm^2), 0 without calibration."""
        return float(np.mean([v.descriptor.area_mm2 for v in self.views]))

    def holds_one(self, area_px: float, area_mm2: float, tolerance: float) -> bool:
        """A region of these areas is no larger than one of this object: at most
        ``exp(tolerance)`` times its largest view (mm^2 when both are known, else px)."""
        largest_mm2 = max(v.descriptor.area_mm2 for v in self.views)
        if area_mm2 > 0 and largest_mm2 > 0:
            return area_mm2 <= largest_mm2 * math.exp(tolerance)
        return area_px <= max(v.descriptor.area_px for v in self.views) * math.exp(tolerance)

    def size_gap(self, area_px: float, area_mm2: float) -> float:
        """|log| of a region's area over the views' mean (mm^2 when both are known, else
        px): how far it is in size from one of this object."""
        if area_mm2 > 0 and self.area_mm2 > 0:
            return abs(math.log(area_mm2 / self.area_mm2))
        return abs(math.log(max(area_px, 1.0) / self.area_px))

    @property
    def mean_lightness(self) -> float:
        """Mean lightness (0..255) of the views."""
        return float(np.mean([v.descriptor.mean_lightness for v in self.views]))

    @property
    def busy(self) -> float:
        """The busiest view's :func:`busy_share` (NaN: none measured)."""
        shares = [v.descriptor.busy for v in self.views if math.isfinite(v.descriptor.busy)]
        return max(shares) if shares else math.nan


@dataclass(frozen=True, slots=True)
class MethodStats:
    """Leave-one-view-out distances of one method over an enrollment.

    Attributes:
        own_max: largest distance from a view to the nearest other view of its object.
        own_median: median of those distances.
        other_min: smallest distance between views of different objects (inf for one object).

    """

    own_max: float
    own_median: float
    other_min: float


@dataclass(frozen=True, slots=True)
class ModelSet:
    """Every enrolled object with the parameters the descriptors were computed with."""

    params: DescriptorParams
    objects: dict[str, ObjectModel]
    unknown_distance: dict[str, float] = field(default_factory=dict)
    stats: dict[str, MethodStats] = field(default_factory=dict)
    calibration: str | None = None

    @property
    def labels(self) -> list[str]:
        """Object labels in file order."""
        return list(self.objects)

    def views(self) -> list[tuple[str, ViewModel]]:
        """``(label, view)`` of every view, objects in order."""
        return [(label, view) for label, obj in self.objects.items() for view in obj.views]


# --------------------------------------------------------------------------- distances


def bhattacharyya_matrix(
    queries: npt.NDArray[np.floating], views: npt.NDArray[np.floating]
) -> npt.NDArray[np.float64]:
    """Bhattacharyya distances between every query and every view histogram.

    Equal to ``cv2.compareHist(q, v, cv2.HISTCMP_BHATTACHARYYA)`` for every pair:
    ``sqrt(max(0, 1 - sum(sqrt(q * v)) / sqrt(sum(q) * sum(v))))``, computed for all pairs
    with one matrix product.

    Args:
        queries: ``(m, d)`` non-negative histograms.
        views: ``(n, d)`` non-negative histograms.

    Returns:
        ``float64`` ``(m, n)``, values in ``[0, 1]``.

    """
    q = np.asarray(queries, np.float64)
    v = np.asarray(views, np.float64)
    return _bhattacharyya_sqrt(np.sqrt(q), q.sum(axis=1), np.sqrt(v), v.sum(axis=1))


def _bhattacharyya_sqrt(
    sqrt_q: npt.NDArray[np.float64],
    sum_q: npt.NDArray[np.float64],
    sqrt_v: npt.NDArray[np.float64],
    sum_v: npt.NDArray[np.float64],
) -> npt.NDArray[np.float64]:
    coefficient = sqrt_q @ sqrt_v.T
    return _distance_from_coefficient(coefficient, np.outer(sum_q, sum_v))


def _distance_from_coefficient(
    coefficient: npt.NDArray[np.float64], sum_product: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    """``sqrt(max(0, 1 - BC / sqrt(sum_q * sum_v)))`` elementwise (OpenCV's formula).

    OpenCV divides without a guard; an all-zero histogram has ``BC = 0`` and comes out at
    distance 1 here instead of NaN.
    """
    ratio = coefficient / np.sqrt(np.maximum(sum_product, 1e-300))
    np.subtract(1.0, ratio, out=ratio)
    return np.sqrt(np.maximum(ratio, 0.0, out=ratio), out=ratio)  # type: ignore[no-any-return]


def area_penalty(
    query: npt.NDArray[np.float64],
    views: npt.NDArray[np.float64],
    cfg: RecognitionConfig,
    alone: npt.NDArray[np.bool_] | None = None,
) -> npt.NDArray[np.float64]:
    """How much the query areas disagree with the views' areas, ``(m, n)``, >= 0.

    ``|log(query / view)|`` beyond a tolerance; smaller regions are tolerated more than
    larger ones because partial occlusion only ever removes pixels.

    Args:
        query: ``(m,)`` areas (mm^2 or px; 0 = unknown: no penalty).
        views: ``(n,)`` areas in the same unit (0 = unknown: no penalty).
        cfg: the tolerances.
        alone: ``(m,)`` the queries nothing beside them could hide part of: they may fall
            short of a view only by ``area_tolerance_alone``.

    """
    return _log_area_penalty(_log_areas(query), _log_areas(views), cfg, alone)


def _log_areas(
    areas: npt.NDArray[np.float64],
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_] | None]:
    """``log`` of areas and which are known (> 0; None: all are)."""
    a = np.asarray(areas, np.float64)
    known = a > 0
    # unknown (0) areas at NaN-free placeholders, masked out by the caller
    return np.log(np.maximum(a, 1e-12)), None if np.logical_and.reduce(known) else known


def _log_area_penalty(
    query: tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_] | None],
    views: tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_] | None],
    cfg: RecognitionConfig,
    alone: npt.NDArray[np.bool_] | None = None,
) -> npt.NDArray[np.float64]:
    """:func:`area_penalty` from :func:`_log_areas` of the queries and of the views;
    ``alone`` marks queries nothing can hide part of (``area_tolerance_alone``)."""
    (log_q, q_known), (log_v, v_known) = query, views
    log_ratio = np.subtract.outer(log_q, log_v)
    if q_known is not None or v_known is not None:  # no penalty where an area is unknown
        rows = np.ones(len(log_q), bool) if q_known is None else q_known
        columns = np.ones(len(log_v), bool) if v_known is None else v_known
        log_ratio *= np.outer(rows, columns)
    # tolerances are >= 0, so at most one of the two is positive
    smaller: float | npt.NDArray[np.float64] = cfg.area_tolerance_smaller
    if alone is not None and alone.any():
        smaller = np.where(alone, cfg.area_tolerance_alone, smaller)[:, None]
    penalty = np.maximum(log_ratio - cfg.area_tolerance_larger, -log_ratio - smaller)
    return np.maximum(penalty, 0.0, out=penalty)


class ViewTable:
    """Every enrolled view's cues laid out for one batched matrix product.

    Attributes:
        cues: the cues used, in order.
        width: length of the longest cue; shorter ones are padded with zeros.
        roots: ``float64`` ``(n_cues, width, n_views)``: column ``j`` of ``roots[c]`` holds
            the square root of view ``j``'s cue ``c``, so ``sqrt(queries) @ roots`` gives
            every cue/query/view Bhattacharyya coefficient (queries from :meth:`queries`).
        sums: ``float64`` ``(n_cues, n_views)``, each view's cue sums.
        area_px: ``float64`` ``(n_views,)``, each view's area (px).
        area_mm2: ``float64`` ``(n_views,)``, each view's area on the counter (mm^2, 0
            unknown).
        all_mm2: whether every view's area on the counter is known.
        log_area_px: :func:`_log_areas` of ``area_px``; ``log_area_mm2`` alike.
        busy: ``float64`` ``(n_views,)``, the :attr:`ObjectModel.busy` of each view's
            object (NaN: not measured); ``object_area_px``, ``object_area_mm2``: its
            object's mean view areas alike. any_busy: whether any object has a busy share
            (models enrolled before it have none, and skip the texture test).

    """

    def __init__(self, models: ModelSet, extended: bool) -> None:
        pairs = models.views()
        self.labels = np.array([label for label, _ in pairs], dtype=object)
        self.label_names = models.labels
        self.label_index = np.array([self.label_names.index(lb) for lb, _ in pairs], np.intp)
        self.cues = EXTENDED_CUES if extended else ("colour",)
        lengths = models.params.lengths()
        self.width = max(lengths[cue] for cue in self.cues)
        queries = self.queries([v.descriptor for _, v in pairs])
        self.roots: npt.NDArray[np.float64] = np.sqrt(queries).transpose(0, 2, 1).copy()
        self.sums: npt.NDArray[np.float64] = queries.sum(axis=2)
        self.area_px = np.array([v.descriptor.area_px for _, v in pairs], np.float64)
        self.area_mm2 = np.array([v.descriptor.area_mm2 for _, v in pairs], np.float64)
        self.all_mm2 = bool(np.all(self.area_mm2 > 0))
        self.log_area_px = _log_areas(self.area_px)
        self.log_area_mm2 = _log_areas(self.area_mm2)
        busiest = {label: obj.busy for label, obj in models.objects.items()}
        self.busy = np.array([busiest[label] for label, _ in pairs], np.float64)
        self.any_busy = bool(np.isfinite(self.busy).any())
        self.object_area_px = np.array([models.objects[lb].area_px for lb, _ in pairs])
        self.object_area_mm2 = np.array([models.objects[lb].area_mm2 for lb, _ in pairs])

    def __len__(self) -> int:
        return len(self.labels)

    def queries(self, descriptors: Sequence[Descriptor]) -> npt.NDArray[np.float64]:
        """The descriptors' cues, ``float64`` ``(n_cues, m, width)`` (zero-padded)."""
        out = np.zeros((len(self.cues), len(descriptors), self.width))
        for c, cue in enumerate(self.cues):
            rows = np.array([getattr(d, cue) for d in descriptors], np.float64)
            out[c, :, : rows.shape[1]] = rows
        return out

    def queries_of_cues(self, cues: _Cues) -> npt.NDArray[np.float64]:
        """:meth:`queries` from a batch's cues (see :func:`_describe_cues`)."""
        if self.cues == ("colour",):
            assert cues.colour is not None
            return cues.colour[None].astype(np.float64)
        assert cues.soft is not None and cues.lightness is not None
        k = len(cues.areas_px)
        out = np.zeros((len(self.cues), k, self.width))
        out[0] = cues.soft[:k]
        out[1, :, : cues.lightness.shape[1]] = cues.lightness
        out[2] = cues.soft[k::2]
        out[3] = cues.soft[k + 1 :: 2]
        return out

    def distances_by_cue(self, queries: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Bhattacharyya distances of :meth:`queries` to every view, ``(n_cues, m, n)``."""
        coefficient = np.sqrt(queries) @ self.roots
        sums = np.add.reduce(queries, axis=2)[:, :, None] * self.sums[:, None, :]
        return _distance_from_coefficient(coefficient, sums)


def distance_matrix(
    descriptors: Sequence[Descriptor],
    table: ViewTable,
    method: str,
    cfg: RecognitionConfig,
) -> npt.NDArray[np.float64]:
    """Distances ``(m, n)`` from every descriptor to every enrolled view under a method.

    ``colour``: the Bhattacharyya distance of the rg histograms. ``colour+``: the weighted
    mean of the cues' Bhattacharyya distances (soft rg histogram, lightness, core and rim
    sharing the layout weight) plus ``weight_area`` x :func:`area_penalty`.
    """
    return _method_distances(
        table.distances_by_cue(table.queries(descriptors)),
        np.array([d.area_px for d in descriptors], np.float64),
        np.array([d.area_mm2 for d in descriptors], np.float64),
        table,
        method,
        cfg,
    )


def _method_distances(
    per_cue: npt.NDArray[np.float64],
    area_px: npt.NDArray[np.float64],
    area_mm2: npt.NDArray[np.float64],
    table: ViewTable,
    method: str,
    cfg: RecognitionConfig,
    alone: npt.NDArray[np.bool_] | None = None,
) -> npt.NDArray[np.float64]:
    """:func:`distance_matrix` from the per-cue distances ``(n_cues, m, n)`` and areas
    (``alone``: the queries nothing can hide part of)."""
    if method not in METHODS:
        raise ValueError(f"unknown recognition method {method!r}; known: {', '.join(METHODS)}")
    if method == "colour":
        return per_cue[0]
    if table.cues != EXTENDED_CUES:
        raise ValueError("colour+ needs a ViewTable built with extended=True")
    n_cues, m, n = per_cue.shape
    weights = _cue_weights(cfg.weight_colour, cfg.weight_lightness, cfg.weight_layout)
    distance = (weights @ per_cue.reshape(n_cues, m * n)).reshape(m, n)
    if cfg.weight_area > 0:
        use_mm2 = table.all_mm2 and bool(np.logical_and.reduce(area_mm2 > 0))
        if use_mm2:
            penalty = _log_area_penalty(_log_areas(area_mm2), table.log_area_mm2, cfg, alone)
        else:
            penalty = _log_area_penalty(_log_areas(area_px), table.log_area_px, cfg, alone)
        distance += cfg.weight_area * penalty
    return distance  # type: ignore[no-any-return]


@functools.lru_cache(maxsize=16)
def _cue_weights(colour: float, lightness: float, layout: float) -> npt.NDArray[np.float64]:
    """``colour+``'s weights of the soft, lightness, core and rim distances, summing to 1."""
    weights = np.array([colour, lightness, layout / 2, layout / 2])
    weights /= weights.sum() or 1.0
    weights.setflags(write=False)
    return weights


# --------------------------------------------------------------------------- recogniser


@dataclass(frozen=True, slots=True)
class Recognition:
    """The recogniser's answer for one region.

    Attributes:
        label: the nearest enrolled object, or ``unknown`` beyond the threshold.
        distance: distance to the nearest enrolled view (method's unit, 0 = identical).
        nearest: the nearest enrolled object even when ``label`` is ``unknown``.
        view: file name of the nearest view.
        refused: the objects the texture test refused the region as (``colour+``).

    """

    label: str
    distance: float
    nearest: str
    view: str
    refused: frozenset[str] = frozenset()


class HistogramRecogniser:
    """Nearest enrolled view by histogram distance; models are loaded once.

    Args:
        models: a :class:`ModelSet`, or the path of a model file.
        config: method, weights and the unknown threshold (``unknown_distance``; ``None``
            takes the model file's default for the method).
        histogram: the histogram parameters the caller expects; a model file built with
            others is refused.

    Raises:
        ModelError: the model file is missing, corrupt, or built with other parameters.

    """

    def __init__(
        self,
        models: ModelSet | Path | str,
        config: RecognitionConfig | None = None,
        histogram: HistogramConfig | None = None,
    ) -> None:
        self.config = config or RecognitionConfig()
        if self.config.method not in METHODS:
            raise ConfigError(
                f"recognition method {self.config.method!r} is unknown; use one of "
                f"{', '.join(METHODS)}"
            )
        expected = DescriptorParams.from_config(histogram or HistogramConfig(), self.config)
        if isinstance(models, str | Path):
            models = load_models(models, expected)
        else:
            check_params(models.params, expected, "models")
        if not models.objects:
            raise ModelError("the model set has no objects; run kitchenact enroll first")
        self.models = models
        self.method = self.config.method
        self.extended = self.method != "colour"
        self._table = ViewTable(models, self.extended)
        self._files = [view.file for _, view in models.views()]
        self.threshold = self._threshold()
        self.thresholds = self._object_thresholds()

    def _object_thresholds(self) -> npt.NDArray[np.float64]:
        """Each object's unknown distance, ``(n_objects,)``, in label order.

        ``unknown_factor`` times the largest distance from one of the object's views to
        its nearest other view, and at least :attr:`threshold`: an object whose views
        differ much (a spoon seen flat and edge-on) is recognised farther from them,
        without opening that radius to distractors near the other objects. Likewise at
        least :data:`PERTURBED_FACTOR` times the object's ``perturbed`` distance from the
        enrollment (``colour+`` only): a dark or thin object, whose cues move far under
        another exposure, noise and compression, is recognised farther from its views
        than a bright box.
        A set ``unknown_distance`` holds for every object.
        """
        n = len(self.labels)
        if self.config.unknown_distance is not None or not math.isfinite(self.threshold):
            return np.full(n, self.threshold)
        pairs = self.models.views()
        dist = distance_matrix(
            [v.descriptor for _, v in pairs], self._table, self.method, self.config
        )
        np.fill_diagonal(dist, np.inf)
        index = self._table.label_index
        same = index[:, None] == index[None, :]
        own = np.where(same, dist, np.inf).min(axis=1)  # inf for a single-view object
        spread = np.zeros(n)
        np.maximum.at(spread, index, np.where(np.isfinite(own), own, 0.0))
        # colour stays the thesis' method; its rg histogram of white objects moves so far
        # under perturbation (bowl, plate: 0.8) that the rule would accept anything
        perturbed = np.array([
            self.models.objects[label].perturbed.get(self.method, 0.0) if self.extended else 0.0
            for label in self.labels
        ])
        return np.maximum.reduce([
            np.full(n, self.threshold),
            self.config.unknown_factor * spread,
            PERTURBED_FACTOR * perturbed,
        ])

    def _threshold(self) -> float:
        if self.config.unknown_distance is not None:
            return float(self.config.unknown_distance)
        stored = self.models.unknown_distance.get(self.method)
        if stored is not None:
            return float(stored)
        stats = self.models.stats.get(self.method)
        if stats is not None:
            return default_unknown_distance(stats, self.config)
        return math.inf

    @property
    def labels(self) -> list[str]:
        """Enrolled object labels."""
        return self.models.labels

    def holds_one(self, area_px: float, area_mm2: float, label: str) -> bool:
        """A region of these areas can be one ``label`` object: it exceeds none of its
        views by more than ``area_tolerance_one`` (:meth:`ObjectModel.holds_one`)."""
        return self.models.objects[label].holds_one(
            area_px, area_mm2, self.config.area_tolerance_one)

    def size_gap(self, area_px: float, area_mm2: float, label: str) -> float:
        """How far a region of these areas is in size from one ``label`` object
        (:meth:`ObjectModel.size_gap`)."""
        return self.models.objects[label].size_gap(area_px, area_mm2)

    def describe(
        self, bgr: npt.NDArray[np.uint8], mask: npt.NDArray[np.generic], area_mm2: float = 0.0
    ) -> Descriptor:
        """The descriptor this recogniser's method needs for one region."""
        return describe(bgr, mask, self.models.params, extended=self.extended, area_mm2=area_mm2)

    def distances(self, descriptors: Sequence[Descriptor]) -> npt.NDArray[np.float64]:
        """Distances ``(m, n_views)`` from each descriptor to every enrolled view."""
        return distance_matrix(descriptors, self._table, self.method, self.config)

    def object_distances(self, descriptors: Sequence[Descriptor]) -> npt.NDArray[np.float64]:
        """Distance ``(m, n_objects)`` from each descriptor to each object's nearest view."""
        views = self.distances(descriptors)
        out = np.full((len(descriptors), len(self.labels)), np.inf)
        np.minimum.at(out.T, self._table.label_index, views.T)
        return out

    def classify(self, descriptors: Sequence[Descriptor]) -> list[Recognition]:
        """Recognise already described regions (all at once)."""
        if not descriptors:
            return []
        busy = np.array([d.busy for d in descriptors], np.float64)
        plain = self.distances(descriptors)
        raised = self._texture_refused(
            busy,
            np.array([d.area_px for d in descriptors], np.float64),
            np.array([d.area_mm2 for d in descriptors], np.float64),
        )
        return self._decide(plain + BUSY_PENALTY * raised, plain, raised)

    def _texture_refused(
        self,
        busy: npt.NDArray[np.float64],
        area_px: npt.NDArray[np.float64],
        area_mm2: npt.NDArray[np.float64],
        held: npt.NDArray[np.bool_] | None = None,
    ) -> npt.NDArray[np.bool_]:
        """``colour+``: ``(m, n_views)``, the views of objects the regions are much busier
        than (:data:`BUSY_MARGIN`), for regions at least half as large as the object's
        views (:data:`BUSY_WHOLE`) or ``held`` to them whatever their size."""
        table = self._table
        with np.errstate(invalid="ignore"):  # NaN (not measured) is never beyond
            beyond = np.subtract.outer(busy, table.busy) > BUSY_MARGIN
        if not self.extended or not beyond.any():
            return np.zeros(beyond.shape, bool)
        if table.all_mm2 and bool(np.all(area_mm2 > 0)):
            whole = np.outer(area_mm2, 1.0 / table.object_area_mm2) >= BUSY_WHOLE
        else:
            whole = np.outer(area_px, 1.0 / np.maximum(table.object_area_px, 1.0)) >= BUSY_WHOLE
        if held is not None:
            whole |= held
        return beyond & whole  # type: ignore[no-any-return]

    def _decide(
        self,
        dist: npt.NDArray[np.float64],
        plain: npt.NDArray[np.float64] | None = None,
        refused: npt.NDArray[np.bool_] | None = None,
    ) -> list[Recognition]:
        """Labels from the distances ``(m, n_views)`` of ``m`` regions to every view.

        ``plain``: the distances before the texture test (:meth:`_texture_refused`, the
        views it ``refused``); a region it leaves unknown is reported with its nearest
        view by those, so that what is done with an unknown region (split it, join its
        pieces) weighs its colours as before.
        """
        rows = np.arange(len(dist))
        best = dist.argmin(axis=1)
        nearest_d = dist[rows, best]
        best_label = self._table.label_index[best]
        limit = self.thresholds[best_label]
        unknown = nearest_d > limit
        ratio = self.config.ambiguity_ratio
        if self.extended and ratio < 1.0 and len(self.labels) > 1:
            # a region not much nearer one object than another, and not very near either,
            # looks like none of them: what a distractor does (colour+ only)
            same = self._table.label_index[None, :] == best_label[:, None]
            second = np.minimum.reduce(np.where(same, np.inf, dist), axis=1)
            unknown |= (nearest_d > 0.5 * limit) & (nearest_d > ratio * second)
        if plain is not None and plain is not dist:
            by_colour = plain.argmin(axis=1)
            best = np.where(unknown, by_colour, best)
            nearest_d = np.where(unknown, plain[rows, by_colour], nearest_d)
        labels, files = self._table.labels, self._files
        no_refusal: frozenset[str] = frozenset()
        refusals = (
            [frozenset(labels[row].tolist()) if row.any() else no_refusal for row in refused]
            if refused is not None and refused.any() else [no_refusal] * len(dist)
        )
        return [
            Recognition(
                UNKNOWN if is_unknown else str(labels[column]),
                float(distance),
                str(labels[column]),
                files[column],
                refusal,
            )
            for column, distance, is_unknown, refusal in zip(
                best.tolist(), nearest_d.tolist(), unknown.tolist(), refusals, strict=True
            )
        ]

    def recognise(
        self, bgr: npt.NDArray[np.uint8], mask: npt.NDArray[np.generic], area_mm2: float = 0.0
    ) -> Recognition:
        """Label one region: a BGR image (or crop) and its mask of the same size."""
        return self.classify([self.describe(bgr, mask, area_mm2)])[0]

    def recognise_many(
        self,
        regions: Iterable[
            tuple[npt.NDArray[np.uint8], npt.NDArray[np.generic]]
            | tuple[npt.NDArray[np.uint8], npt.NDArray[np.generic], float]
        ],
        alone: Sequence[bool] | None = None,
        held_to: Sequence[Collection[str]] | None = None,
    ) -> list[Recognition]:
        """Label several regions, each ``(bgr, mask)`` or ``(bgr, mask, area_mm2)``.

        ``alone`` marks the regions with nothing beside them that could hide part of
        them: such a region much smaller than an object's views is not that object
        (``area_tolerance_alone`` instead of ``area_tolerance_smaller``). ``held_to``: per
        region, objects whose texture test it meets whatever its size (the parts of a
        region refused as them: a checked towel's white squares are no milk carton).
        """
        full = [(r[0], r[1], float(r[2]) if len(r) > 2 else 0.0) for r in regions]
        if not full:
            return []
        # only the cues the method compares, straight from the batch's arrays
        cues = _describe_cues(
            full, self.models.params, colour=not self.extended, extended=self.extended
        )
        per_cue = self._table.distances_by_cue(self._table.queries_of_cues(cues))
        dist = _method_distances(
            per_cue, cues.areas_px, cues.areas_mm2, self._table, self.method, self.config,
            None if alone is None else np.array(alone, bool),
        )
        if self.extended and self._table.any_busy:
            busy, extent = np.array([texture_of(bgr, mask) for bgr, mask, _ in full],
                                    np.float64).reshape(-1, 2).T
            held = None
            if held_to is not None:
                labels = self._table.labels
                held = np.array([[label in names for label in labels] for names in held_to],
                                bool).reshape(len(full), len(labels))
            # a region is held to a view by its extent, holes included
            raised = self._texture_refused(
                busy, cues.areas_px * extent, cues.areas_mm2 * extent, held
            )
            return self._decide(dist + BUSY_PENALTY * raised, dist, raised)
        return self._decide(dist)

    def recognise_in_frame(
        self,
        bgr: npt.NDArray[np.uint8],
        masks: Sequence[npt.NDArray[np.bool_]],
        bboxes: Sequence[tuple[int, int, int, int]],
        areas_mm2: Sequence[float] | None = None,
        alone: Sequence[bool] | None = None,
        held_to: Sequence[Collection[str]] | None = None,
    ) -> list[Recognition]:
        """Label regions of one frame given full-frame masks and their ``(x, y, w, h)`` boxes.

        Only the box of each region is read, so this is as fast as on crops (what
        ``segment.Region`` carries: ``mask``, ``bbox``, ``area_mm2``); ``alone`` and
        ``held_to`` as in :meth:`recognise_many`.
        """
        areas = list(areas_mm2) if areas_mm2 is not None else [0.0] * len(masks)
        regions = []
        for mask, (x, y, w, h), area in zip(masks, bboxes, areas, strict=True):
            regions.append((bgr[y : y + h, x : x + w], mask[y : y + h, x : x + w], area))
        return self.recognise_many(regions, alone, held_to)


def default_unknown_distance(stats: MethodStats, cfg: RecognitionConfig) -> float:
    """The unknown threshold an enrollment suggests for a method.

    ``unknown_factor`` times the largest distance from an enrolled view to its object's
    nearest other view (session frames, with their compression and exposure drift, sit
    farther from the enrolled views than the views sit from each other), at least halfway
    to the nearest other object's view, and at most ``OTHER_LIMIT`` times the distance
    between the two most alike enrolled objects: one object with views far apart (a
    spoon seen edge-on) must not open the door to every distractor. Never below
    ``MIN_UNKNOWN``: two alike objects (a white bowl and a milk carton) must not close it
    on the frames of a session, which always sit farther from the views than that.
    """
    midpoint = 0.5 * (stats.own_max + stats.other_min)
    spread = max(cfg.unknown_factor * stats.own_max, midpoint)
    if math.isfinite(stats.other_min):
        spread = min(spread, max(OTHER_LIMIT * stats.other_min, MIN_UNKNOWN))
    return float(spread)


# A session region of an object sits up to about this many times farther from its views
# than the enrollment's perturbed copies of them (synth seeds 7-16: the dark cup).
PERTURBED_FACTOR = 1.3

# On the synth sessions, enrolled objects sit up to about 1.6x the closest two objects'
# distance from their views, distractors beyond (docs: README "Run").
OTHER_LIMIT = 1.7
# Enrolled objects in the synth sessions sit up to about 0.3 from their views.
MIN_UNKNOWN = 0.3


# --------------------------------------------------------------------------- model file


def check_params(found: DescriptorParams, expected: DescriptorParams, where: str) -> None:
    """Refuse a model built with other descriptor parameters.

    Raises:
        ModelError: naming the first parameter that differs.

    """
    names = (
        "bins",
        "black_level",
        "white_level",
        "lightness_bins",
        "core_share",
        "edge_px",
        "max_pixels",
    )
    for name in names:
        have, want = getattr(found, name), getattr(expected, name)
        if have != want:
            raise ModelError(
                f"{where}: built with {name} = {have}, but the config asks for {want}; "
                f"re-run kitchenact enroll with these settings (or set {name}: {have})"
            )


def _floats(values: npt.NDArray[np.floating]) -> list[float]:
    return [round(float(x), 7) for x in values]


def _view_to_yaml(view: ViewModel) -> dict[str, Any]:
    d = view.descriptor
    return {
        "file": view.file,
        "area_px": round(d.area_px, 1),
        "area_mm2": round(d.area_mm2, 1) if d.area_mm2 > 0 else None,
        "mean_lightness": round(d.mean_lightness, 2),
        **({"busy": round(d.busy, 4)} if math.isfinite(d.busy) else {}),
        **{cue: _floats(getattr(d, cue)) for cue in CUES},
    }


def models_to_yaml(models: ModelSet) -> dict[str, Any]:
    """The model set as plain data (what :func:`save_models` writes)."""
    p = models.params
    objects = {}
    for label, obj in models.objects.items():
        objects[label] = {
            "area_px": round(obj.area_px, 1),
            "area_mm2": round(obj.area_mm2, 1) if obj.area_mm2 > 0 else None,
            "mean_lightness": round(obj.mean_lightness, 2),
            **({"perturbed": {m: round(v, 5) for m, v in obj.perturbed.items()}}
               if obj.perturbed else {}),
            **({"centre_height_mm": round(obj.centre_height_mm, 1)}
               if obj.centre_height_mm is not None else {}),
            "views": [_view_to_yaml(v) for v in obj.views],
        }
    return {
        "format": FORMAT,
        "version": FORMAT_VERSION,
        "descriptor": {
            "kind": "rg-chromaticity",
            "version": DESCRIPTOR_VERSION,
            "bins": p.bins,
            "black_level": p.black_level,
            "white_level": p.white_level,
            "lightness_bins": p.lightness_bins,
            "core_share": p.core_share,
            "edge_px": p.edge_px,
            "max_pixels": p.max_pixels,
        },
        "unknown_distance": {m: round(v, 5) for m, v in models.unknown_distance.items()},
        "stats": {
            m: {
                "own_max": round(s.own_max, 5),
                "own_median": round(s.own_median, 5),
                "other_min": round(s.other_min, 5) if math.isfinite(s.other_min) else None,
            }
            for m, s in models.stats.items()
        },
        "calibration": models.calibration,
        "objects": objects,
    }


def save_models(path: Path | str, models: ModelSet) -> None:
    """Write the model file (YAML, atomically)."""
    header = (
        "# kitchenact object models: rg-chromaticity view histograms per object.\n"
        "# Written by `kitchenact enroll`; format in kitchenact_cli/recognise.py.\n"
    )
    body = yaml.dump(
        models_to_yaml(models),
        Dumper=_YAML_DUMPER,
        sort_keys=False,
        default_flow_style=None,
        width=100,
    )
    write_text_atomic(path, header + body)


def _need(mapping: Any, key: str, kind: type | tuple[type, ...], where: str) -> Any:
    if not isinstance(mapping, dict) or key not in mapping:
        raise ModelError(f"{where}: missing {key!r}; re-run kitchenact enroll")
    value = mapping[key]
    if not isinstance(value, kind) or isinstance(value, bool) and kind is not bool:
        raise ModelError(f"{where}: {key!r} has the wrong type ({type(value).__name__})")
    return value


def _vector(data: Any, key: str, length: int, where: str) -> npt.NDArray[np.float32]:
    values = _need(data, key, list, where)
    try:
        array = np.asarray(values, np.float32)
    except (TypeError, ValueError) as exc:
        raise ModelError(f"{where}: {key} holds something other than numbers") from exc
    if array.shape != (length,):
        raise ModelError(
            f"{where}: {key} has {array.size} cells, expected {length}; the file is damaged "
            "or from another version, re-run kitchenact enroll"
        )
    if not np.all(np.isfinite(array)) or np.any(array < 0) or array.sum() <= 0:
        raise ModelError(f"{where}: {key} is not a histogram (negative, NaN or all zero)")
    return array


def _area(value: Any, where: str) -> float:
    if value is None:
        return 0.0
    if isinstance(value, bool) or not isinstance(value, int | float) or value < 0:
        raise ModelError(f"{where}: an area must be a non-negative number, got {value!r}")
    return float(value)


def _share(value: Any, where: str) -> float:
    if value is None:
        return math.nan  # enrolled before busy_share was measured
    if isinstance(value, bool) or not isinstance(value, int | float) or not 0 <= value <= 1:
        raise ModelError(f"{where}: busy must be a share from 0 to 1, got {value!r}")
    return float(value)


def models_from_yaml(data: Any, where: str, expected: DescriptorParams | None = None) -> ModelSet:
    """Check and convert plain model-file data.

    Args:
        data: what ``yaml.safe_load`` returned.
        where: the file, for messages.
        expected: refuse a model with other descriptor parameters (None: accept any).

    Raises:
        ModelError: anything missing, mistyped, damaged or built with other parameters.

    """
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ModelError(f"{where}: not a kitchenact object-model file (no 'format: {FORMAT}')")
    version = data.get("version")
    if version != FORMAT_VERSION:
        raise ModelError(
            f"{where}: model file version {version!r}, this kitchenact reads {FORMAT_VERSION}; "
            "re-run kitchenact enroll"
        )
    desc = _need(data, "descriptor", dict, where)
    if desc.get("kind") != "rg-chromaticity" or desc.get("version") != DESCRIPTOR_VERSION:
        raise ModelError(
            f"{where}: descriptor {desc.get('kind')!r} version {desc.get('version')!r}, "
            f"expected rg-chromaticity version {DESCRIPTOR_VERSION}; re-run kitchenact enroll"
        )
    params = DescriptorParams(
        bins=_need(desc, "bins", int, where),
        black_level=_need(desc, "black_level", int, where),
        white_level=_need(desc, "white_level", int, where),
        lightness_bins=_need(desc, "lightness_bins", int, where),
        core_share=float(_need(desc, "core_share", (int, float), where)),
        edge_px=_need(desc, "edge_px", int, where),
        max_pixels=_need(desc, "max_pixels", int, where),
    )
    if params.bins < 1 or params.lightness_bins < 1:
        raise ModelError(f"{where}: bins must be positive")
    if expected is not None:
        check_params(params, expected, where)
    lengths = params.lengths()
    objects_data = _need(data, "objects", dict, where)
    objects: dict[str, ObjectModel] = {}
    for label, obj in objects_data.items():
        at = f"{where}: object {label}"
        views_data = _need(obj, "views", list, at)
        if not views_data:
            raise ModelError(f"{at}: no views; re-run kitchenact enroll")
        views = []
        for i, view in enumerate(views_data):
            vat = f"{at} view {i + 1}"
            if not isinstance(view, dict):
                raise ModelError(f"{vat}: expected a mapping")
            descriptor = Descriptor(
                **{cue: _vector(view, cue, lengths[cue], vat) for cue in CUES},
                area_px=_area(view.get("area_px", 0), vat),
                area_mm2=_area(view.get("area_mm2"), vat),
                mean_lightness=_area(view.get("mean_lightness", 0), vat),
                busy=_share(view.get("busy"), vat),
            )
            views.append(ViewModel(str(view.get("file", f"view_{i + 1}")), descriptor))
        perturbed = obj.get("perturbed") or {}
        if not isinstance(perturbed, dict) or not all(
            isinstance(v, int | float) and not isinstance(v, bool) and v >= 0
            for v in perturbed.values()
        ):
            raise ModelError(f"{at}: perturbed must map methods to distances; re-run enroll")
        centre = obj.get("centre_height_mm")
        if centre is not None and (
            not isinstance(centre, int | float) or isinstance(centre, bool) or centre < 0
        ):
            raise ModelError(f"{at}: centre_height_mm must be a height in mm; re-run enroll")
        objects[str(label)] = ObjectModel(
            str(label), tuple(views), {str(m): float(v) for m, v in perturbed.items()},
            None if centre is None else float(centre),
        )
    unknown = data.get("unknown_distance") or {}
    if not isinstance(unknown, dict) or not all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in unknown.values()
    ):
        raise ModelError(f"{where}: unknown_distance must map methods to numbers")
    stats: dict[str, MethodStats] = {}
    all_stats = data.get("stats") or {}
    if not isinstance(all_stats, dict):
        raise ModelError(f"{where}: stats must map methods to their distances; re-run enroll")
    for method, s in all_stats.items():
        if not isinstance(s, dict):
            raise ModelError(f"{where}: stats of {method} must be a mapping")
        stats[str(method)] = MethodStats(
            own_max=float(_need(s, "own_max", (int, float), where)),
            own_median=float(_need(s, "own_median", (int, float), where)),
            other_min=math.inf
            if s.get("other_min") is None
            else float(_need(s, "other_min", (int, float), where)),
        )
    calibration = data.get("calibration")
    return ModelSet(
        params=params,
        objects=objects,
        unknown_distance={str(m): float(v) for m, v in unknown.items()},
        stats=stats,
        calibration=str(calibration) if calibration is not None else None,
    )


def load_models(path: Path | str, expected: DescriptorParams | None = None) -> ModelSet:
    """Read and check a model file.

    Args:
        path: the YAML model file.
        expected: the descriptor parameters the caller uses; a model built with others is
            refused (None: accept what the file says).

    Raises:
        ModelError: the file is missing, not YAML, damaged, or built with other parameters.

    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise ModelError(
            f"{path}: no such model file; build one with kitchenact enroll DIR --out {path}"
        ) from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise ModelError(f"{path}: cannot read the model file ({exc})") from exc
    try:
        data = yaml.load(text, Loader=_YAML_LOADER)  # noqa: S506 (a safe loader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = f" line {mark.line + 1}" if mark is not None else ""
        raise ModelError(
            f"{path}{line}: the model file is not valid YAML (damaged?); "
            "re-run kitchenact enroll to rebuild it"
        ) from exc
    return models_from_yaml(data, str(path), expected)
