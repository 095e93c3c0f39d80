"""Geometry of masks and boxes: regions, their boxes, outlines and areas on the counter.

What the segmentation, the state analysis, the enrolment and the recognition share:
the :class:`Region` of a mask, the two box types (:class:`Box` ``(x, y, w, h)``, a
region's ``bbox``; :class:`Corners` ``(x0, y0, x1, y1)``, the areas a snapshot changed in),
connected parts, filled holes, rims, the sides of the image a mask reaches, and areas of
outlines on the counter plane (mm^2).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import NamedTuple

import cv2
import numpy as np
import numpy.typing as npt


class Box(NamedTuple):
    """An axis-aligned box in image px: top-left corner, width and height."""

    x: int
    y: int
    w: int
    h: int


class Corners(NamedTuple):
    """An axis-aligned box in image px by its corners: ``[x0, x1) x [y0, y1)``."""

    x0: int
    y0: int
    x1: int
    y1: int


# px -> counter mm for (n, 2) arrays; None where there is no calibration
PixelsToCounter = Callable[[npt.NDArray[np.float64]], npt.NDArray[np.float64]]


@dataclass(frozen=True, slots=True)
class Region:
    """One object hypothesis in a snapshot.

    Attributes:
        mask: ``bool`` (h, w) full-image mask of the region.
        bbox: ``(x, y, w, h)`` in image px.
        area_px: pixels in the mask.
        area_mm2: area of the mask's outline on the counter plane (mm^2), 0 without calibration.
        centroid_px: ``(x, y)`` centroid of the mask in (distorted) image px.
        touches_border: the region is cut by the image border (reaches within
            :data:`BORDER_PX` of it: the cleaning can eat the last pixels).
    """

    mask: npt.NDArray[np.bool_]
    bbox: Box
    area_px: int
    area_mm2: float
    centroid_px: tuple[float, float]
    touches_border: bool


def pad_one(image: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
    """The image in a one-pixel zero frame."""
    # several times cheaper than np.pad on small masks
    return cv2.copyMakeBorder(image, 1, 1, 1, 1, cv2.BORDER_CONSTANT, value=0)


def fill_holes(mask: npt.NDArray[np.bool_]) -> npt.NDArray[np.bool_]:
    """The mask with every hole (background not connected to the border) filled."""
    # nonzero is object, whatever the dtype (a mask of other values than 0/1 included)
    return filled_uint8((np.asarray(mask) != 0).view(np.uint8))


def filled_uint8(mask: npt.NDArray[np.uint8]) -> npt.NDArray[np.bool_]:
    """:func:`fill_holes` of a ``uint8`` 0/1 mask: the background reached from the border
    is flooded with 2, and everything else is object or hole."""
    padded = pad_one(mask)
    cv2.floodFill(padded, None, (0, 0), 2)
    return (padded != 2)[1:-1, 1:-1]




def labels_dtype(mask: npt.NDArray[np.uint8]) -> int:
    """16-bit labels where they cannot run out: OpenCV labels those on the calling thread,
    32-bit ones on its thread pool, whose workers then spin on the CPU (the same labels
    either way). A mask has at most one 8-connected part per 2 x 2 block."""
    height, width = mask.shape[:2]
    return cv2.CV_16U if ((height + 1) // 2) * ((width + 1) // 2) < 1 << 16 else cv2.CV_32S


def components_with_stats(
    mask: npt.NDArray[np.uint8],
) -> tuple[int, npt.NDArray[np.integer], npt.NDArray[np.int32]]:
    """The 8-connected parts of a ``uint8`` mask as ``cv2.connectedComponentsWithStats``
    gives them (the same labels, ``uint16`` or ``int32``, and stats):
    ``(count, labels, stats)``, with ``stats[k] = (x, y, w, h, area)`` of label k >= 1
    (row 0, the background's, is not worked out and may be zeros)."""
    label_type = labels_dtype(mask)
    count, labels = cv2.connectedComponents(mask, connectivity=8, ltype=label_type)
    # cv2.connectedComponentsWithStats spends most of its time on the centroids, which
    # nothing here reads: up to 8 labels, each one's box and area from its mask cost less
    if count > 8:
        return cv2.connectedComponentsWithStats(mask, connectivity=8, ltype=label_type)[:3]
    stats = np.zeros((count, 5), np.int32)
    for label in range(1, count):
        pixels = cv2.compare(labels, label, cv2.CMP_EQ)
        stats[label, :4] = cv2.boundingRect(pixels)
        stats[label, 4] = cv2.countNonZero(pixels)
    return count, labels, stats

def median(values: npt.NDArray[np.floating]) -> float:
    """``float(np.median(values))`` (all the values, flattened; no NaN among them): the
    same middle value, or mean of the two middle ones, from one partition, without
    np.median's overhead (and its import of numpy.ma at the first call)."""
    flat = np.ravel(values)
    middle = flat.size // 2
    if flat.size % 2:
        return float(np.partition(flat, middle)[middle])
    # the mean of the two middle values as np.median takes it (in the values' dtype)
    return float(np.mean(np.partition(flat, (middle - 1, middle))[middle - 1 : middle + 1]))


def quantile(values: npt.NDArray[np.floating], q: float) -> float:
    """``float(np.quantile(values, q))`` (its default, linear method; all the values,
    flattened, no NaN among them; ``q`` a Python float in [0, 1]), from one partition as
    numpy takes it: the two order statistics around ``(n - 1) q`` and numpy's
    interpolation between them in the values' dtype. Without np.quantile's overhead and
    its import of numpy.ma at the first call."""
    flat = np.ravel(values)
    last = flat.size - 1
    virtual = last * q
    if virtual >= last:
        below = above = last
    elif virtual < 0:
        below = above = 0
    else:
        below = math.floor(virtual)
        above = below + 1
    part = np.partition(flat, (below, above) if above != below else below)
    low, high = part[below], part[above]
    weight = virtual - below
    step = high - low
    # numpy's lerp: from the nearer end
    return float(high - step * (1 - weight) if weight >= 0.5 else low + step * weight)


def hull_candidates(
    mask: npt.NDArray[np.bool_], offset: tuple[int, int] = (0, 0)
) -> npt.NDArray[np.int32]:
    """The pixels of a non-empty mask that can be corners of its convex hull, as
    ``cv2.findNonZero`` gives points ((n, 1, 2) ``int32``, x y, plus ``offset``): the first
    and the last of each row. Any other pixel lies between two of them, so
    ``cv2.convexHull`` and ``cv2.minAreaRect`` of these are those of all the mask's pixels
    (OpenCV drops the points on the hull's edges), at a fraction of the points."""
    rows = np.flatnonzero(mask.any(axis=1))
    lines = mask[rows]
    points = np.empty((2 * len(rows), 1, 2), np.int32)
    points[0::2, 0, 0] = lines.argmax(axis=1)
    points[1::2, 0, 0] = mask.shape[1] - 1 - lines[:, ::-1].argmax(axis=1)
    points[0::2, 0, 1] = rows
    points[1::2, 0, 1] = rows
    points[..., 0] += offset[0]
    points[..., 1] += offset[1]
    return points


SIDES = ("top", "bottom", "left", "right")


def border_sides(mask: npt.NDArray[np.bool_]) -> frozenset[str]:
    """The sides of the image (:data:`SIDES`) that ``mask`` (h, w) reaches."""
    return frozenset(side for side, edge in zip(
        SIDES, (mask[0], mask[-1], mask[:, 0], mask[:, -1]), strict=True) if edge.any())


# A region this close (px) to the image border is taken as cut by it.
BORDER_PX = 3

# Pieces of one thin object (a spoon's bowl and handle, parted where its neck is thinner
# than the cleaning) lie at most this far apart (px).
PIECE_GAP_PX = 8


def grown_box(
    bbox: tuple[int, int, int, int], by: int, shape: tuple[int, ...]
) -> tuple[slice, slice]:
    """The box ``(x, y, w, h)`` grown by ``by`` px on every side, within ``shape``: its
    rows and columns."""
    height, width = shape[:2]
    x, y, w, h = bbox
    return (slice(max(0, y - by), min(height, y + h + by)),
            slice(max(0, x - by), min(width, x + w + by)))


def box_gap(a: Box, b: Box) -> int:
    """Pixels between two boxes (0 when they overlap or touch)."""
    dx = max(a[0] - (b[0] + b[2]), b[0] - (a[0] + a[2]), 0)
    dy = max(a[1] - (b[1] + b[3]), b[1] - (a[1] + a[3]), 0)
    return max(dx, dy)


def without_rim(
    mask: npt.NDArray[np.bool_], bbox: Box | None = None
) -> npt.NDArray[np.bool_]:
    """The mask without its 2 px rim, where chroma subsampling (video, JPEG) mixes in the
    counter; a thin object (a spoon), which would lose most of itself, keeps its mask.

    Args:
        mask: ``bool`` (h, w).
        bbox: ``(x, y, w, h)`` holding the whole mask, eroded within it (its edges count
            as inside, as the image's edges do); None: the whole image.
    """
    x, y, w, h = bbox if bbox is not None else (0, 0, mask.shape[1], mask.shape[0])
    crop, thin = _rimless(mask[y : y + h, x : x + w])
    if thin:
        return mask
    inner = np.zeros_like(mask)
    inner[y : y + h, x : x + w] = crop
    return inner


def without_rim_in_box(mask: npt.NDArray[np.bool_], bbox: Box) -> npt.NDArray[np.bool_]:
    """``without_rim(mask, bbox)`` inside ``bbox`` alone, (h, w): no full-frame mask made."""
    x, y, w, h = bbox
    return _rimless(mask[y : y + h, x : x + w])[0]


def _rimless(crop: npt.NDArray[np.bool_]) -> tuple[npt.NDArray[np.bool_], bool]:
    """The crop without its rim (eroded, its edges inside), or the crop itself and True
    when the object is too thin to lose it."""
    eroded = cv2.erode(crop.astype(np.uint8), _RIM_SQUARE)
    if cv2.countNonZero(eroded) < THIN_SHARE * np.count_nonzero(crop):
        return crop, True
    return eroded > 0, False


# what is left of a thin object's mask without its rim
THIN_SHARE = 0.3
_RIM_SQUARE = np.ones((5, 5), np.uint8)


def mask_area_mm2(
    mask: npt.NDArray[np.bool_],
    to_counter: PixelsToCounter | None,
    offset: tuple[int, int] = (0, 0),
) -> float:
    """Area (mm^2) on the counter of the mask's outline; ``offset``: the mask's top-left."""
    if to_counter is None:
        return 0.0
    outline = largest_outline(mask)
    return 0.0 if outline is None else outline_area_mm2(outline, to_counter, offset)


def largest_outline(mask: npt.NDArray[np.generic]) -> npt.NDArray[np.int32] | None:
    """The mask's largest outer contour (px in the mask), None when it is empty."""
    contours, _ = cv2.findContours(
        mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE
    )
    return max(contours, key=cv2.contourArea) if contours else None


def outline_area_mm2(
    contour: npt.NDArray[np.int32], to_counter: PixelsToCounter | None, offset: tuple[int, int]
) -> float:
    """Area (mm^2) on the counter inside a contour (px, ``offset`` from the image's)."""
    if to_counter is None:
        return 0.0
    return outline_areas_mm2([contour + np.array(offset, np.int32)], to_counter)[0]

def region_outline(region: Region) -> npt.NDArray[np.int32]:
    """The largest outer contour of a region's mask, in image px (empty if none)."""
    x, y, w, h = region.bbox
    outline = largest_outline(region.mask[y : y + h, x : x + w])
    if outline is None:
        return np.zeros((0, 1, 2), np.int32)
    return outline + np.array([x, y], np.int32)


def outline_areas_mm2(
    outlines: Sequence[npt.NDArray[np.int32]], to_counter: PixelsToCounter
) -> list[float]:
    """:func:`outline_area_mm2` of several contours (image px), mapped in one call."""
    points = [outline.reshape(-1, 2).astype(np.float64) for outline in outlines]
    if not points:
        return []
    counter = to_counter(np.concatenate(points)).astype(np.float32)
    ends = np.cumsum([len(p) for p in points])
    return [float(abs(cv2.contourArea(counter[end - len(p) : end]))) if len(p) >= 3 else 0.0
            for p, end in zip(points, ends, strict=True)]


def region_from_mask(
    mask: npt.NDArray[np.bool_],
    to_counter: PixelsToCounter | None,
    within: Box | None = None,
    outline: npt.NDArray[np.int32] | None = None,
) -> Region:
    """The :class:`Region` of a full-image mask (non-empty).

    Args:
        mask: ``bool`` (h, w).
        to_counter: px -> counter mm, for the area in mm^2.
        within: a box ``(x, y, w, h)`` known to hold the whole mask; without it the mask's
            own box is found first (``np.nonzero`` over a whole frame costs 30 times more).
        outline: the mask's outer contour in ``within``'s coordinates, when ``within`` is
            the mask's own box and the contour is known: neither is found again.
    """
    x, y, w, h = cv2.boundingRect(mask.view(np.uint8)) if within is None else within
    crop = mask[y : y + h, x : x + w]
    # the box and the pixel sums from OpenCV, several times cheaper than np.nonzero and
    # the reductions over its indices; the sums are integers, exact in float64, so the
    # centroid is the mean of the image coordinates to the bit
    if outline is None:
        x0, y0, box_w, box_h = cv2.boundingRect(crop.view(np.uint8))
    else:
        x0, y0, box_w, box_h = 0, 0, w, h
    sums = cv2.moments(crop.view(np.uint8), binaryImage=True)
    count = sums["m00"]
    if count == 0:
        raise ValueError("region_from_mask: the mask is empty")
    height, width = mask.shape
    box = Box(x + x0, y + y0, box_w, box_h)
    return Region(
        mask=mask,
        bbox=box,
        area_px=int(count),
        area_mm2=(
            mask_area_mm2(crop[y0 : y0 + box_h, x0 : x0 + box_w], to_counter, box[:2])
            if outline is None
            else outline_area_mm2(outline, to_counter, box[:2])
        ),
        centroid_px=((sums["m10"] + x * count) / count, (sums["m01"] + y * count) / count),
        touches_border=min(box[0], box[1], width - box[0] - box[2],
                           height - box[1] - box[3]) <= BORDER_PX,
    )


def regions_from_masks(
    masks: Sequence[npt.NDArray[np.bool_]],
    to_counter: PixelsToCounter | None,
    within: Box | None = None,
) -> list[Region]:
    """:func:`region_from_mask` of each mask (``within`` holds them all), their outlines
    placed on the counter in one call: the same regions, the mapping's cost (mostly per
    call) paid once."""
    regions = [region_from_mask(mask, None, within) for mask in masks]
    if to_counter is None or not regions:
        return regions
    areas = outline_areas_mm2([region_outline(region) for region in regions], to_counter)
    return [replace(region, area_mm2=area) for region, area in zip(regions, areas, strict=True)]
