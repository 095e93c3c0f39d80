"""Object regions of a static snapshot against the empty-counter reference.

A pixel belongs to an object when its colour differs from the counter's: either its
rg-chromaticity moved, or its intensity changed more than a shadow can explain. A darker
pixel of unchanged chromaticity whose local texture still correlates with the counter's is
a shadow. Before comparing, the reference is rescaled per channel to the snapshot (exposure
and white-balance drift), using the median ratio over the whole frame, which objects
covering a minority of the counter do not move.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.config import SegmentConfig
from kitchenact_cli.vision.reduce import reduce_to_width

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
    bbox: tuple[int, int, int, int]
    area_px: int
    area_mm2: float
    centroid_px: tuple[float, float]
    touches_border: bool


def exposure_gains(
    snapshot: npt.NDArray[np.uint8], reference: npt.NDArray[np.float32], stride: int = 2
) -> npt.NDArray[np.float32]:
    """Per-channel gains (3,) that bring the reference to the snapshot's exposure and white
    balance: the median ratio over the frame (every ``stride``-th pixel is plenty)."""
    # channels as contiguous rows: a partition per row is several times cheaper than
    # np.median down the columns of an (n, 3) array
    snap = snapshot[::stride, ::stride].reshape(-1, 3).T.astype(np.float32)
    ref = reference[::stride, ::stride].reshape(-1, 3).T.astype(np.float32)
    ratio = (snap + 1.0) / (ref + 1.0)
    middle = ratio.shape[1] // 2
    return np.partition(ratio, middle, axis=1)[:, middle]


def match_exposure(
    snapshot: npt.NDArray[np.uint8],
    reference: npt.NDArray[np.float32],
    gains: npt.NDArray[np.float32] | None = None,
) -> npt.NDArray[np.float32]:
    """The reference rescaled per channel to the snapshot (gains from the whole frame)."""
    if gains is None:
        gains = exposure_gains(snapshot, reference)
    return _rescaled(reference, gains)


def _rescaled(
    reference: npt.NDArray[np.float32], gains: npt.NDArray[np.float32]
) -> npt.NDArray[np.float32]:
    """Each channel of ``reference`` times its gain.

    cv2.transform by the gains' diagonal gives the products cv2.multiply by them gives, at
    half its cost on a crop (a strided view).
    """
    return cv2.transform(reference, np.diag(np.asarray(gains, np.float32)))


def _local_ncc(a: npt.NDArray[np.float32], b: npt.NDArray[np.float32], size: int):
    """Normalised cross-correlation of a and b over size x size windows."""
    box = (size, size)
    mean_a = cv2.boxFilter(a, -1, box)
    mean_b = cv2.boxFilter(b, -1, box)
    cov = cv2.boxFilter(cv2.multiply(a, b), -1, box) - cv2.multiply(mean_a, mean_b)
    var_a = cv2.boxFilter(cv2.multiply(a, a), -1, box) - cv2.multiply(mean_a, mean_a)
    var_b = cv2.boxFilter(cv2.multiply(b, b), -1, box) - cv2.multiply(mean_b, mean_b)
    return cv2.divide(cov, cv2.sqrt(cv2.max(cv2.multiply(var_a, var_b), 1e-3)))


_DISC_5 = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))


def _high_pass(image: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
    """The image's fine texture: itself minus its blur (sigma 2 px)."""
    return cv2.subtract(image, cv2.GaussianBlur(image, (0, 0), 2))


_SUM_OF_CHANNELS = np.ones((1, 3), np.float32)


def _channel_sum(image: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
    # cv2.transform sums the channels in one pass; numpy's sum over the last axis is slow
    return cv2.transform(image, _SUM_OF_CHANNELS)


# Of the counter's colour, a pixel this much dimmer (intensity ratio) or more may be shade;
# one this much lighter, up to segment.bright_ratio, a grey object a little lighter than
# the counter (a spoon's steel bowl) or light on it: the texture test tells them apart.
DIM_RATIO = 0.93
LIGHT_RATIO = 1.08


def _chroma_and_ratio(
    snapshot: npt.NDArray[np.float32], reference: npt.NDArray[np.float32]
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
    """Per pixel, the rg-chromaticity distance and the intensity ratio snapshot/reference
    of two BGR ``float32`` images (h, w, 3)."""
    # cv2.split of a float image costs three times the channel copies; cv2.transform sums
    # b + g + r in that order, as two adds would
    sum_snap = _channel_sum(snapshot) + 1.0
    sum_ref = _channel_sum(reference) + 1.0
    red = cv2.absdiff(cv2.divide(_channel(snapshot, 2), sum_snap),
                      cv2.divide(_channel(reference, 2), sum_ref))
    green = cv2.absdiff(cv2.divide(_channel(snapshot, 1), sum_snap),
                        cv2.divide(_channel(reference, 1), sum_ref))
    return cv2.add(red, green), cv2.divide(sum_snap, sum_ref)


def _channel(image: npt.NDArray[np.float32], index: int) -> npt.NDArray[np.float32]:
    return np.ascontiguousarray(image[..., index])


# NCC window (px) of the texture test
TEXTURE_WINDOW = 15


def _texture_ncc(
    texture: npt.NDArray[np.float32], reference_texture: npt.NDArray[np.float32]
) -> npt.NDArray[np.float32]:
    """Per pixel, how alike two fine textures (:func:`_high_pass`) are around it."""
    return _local_ncc(texture, reference_texture, TEXTURE_WINDOW)
# Side (px) of the tiles a large image is tested in, and the halo around a tile (or around
# the pixels the texture test decides): what the per-pixel tests reach, the texture's high
# pass (a 17-tap blur: 8 px) and window (7 px), and 1 to spare; the colour test's 5 x 5
# blur is inside that.
TILE_PX = 160
TILE_HALO_PX = 8 + TEXTURE_WINDOW // 2 + 1


def _object_pixels(
    snapshot: npt.NDArray[np.uint8],
    reference: npt.NDArray[np.float32],
    config: SegmentConfig,
    gains: npt.NDArray[np.float32],
) -> npt.NDArray[np.uint8]:
    """The per-pixel tests of :func:`foreground_mask`, before cleaning: 1 = object."""
    raw = snapshot.astype(np.float32)
    ref = _rescaled(reference, gains)
    # smoothing first: chromaticity of dark pixels is noisy
    chroma, ratio = _chroma_and_ratio(cv2.GaussianBlur(raw, (5, 5), 0),
                                      cv2.GaussianBlur(ref, (5, 5), 0))
    colour_changed = chroma > config.chroma_threshold
    # Of the counter's colour and dimmer: deep enough it is cast shadow; only slightly dimmer
    # (penumbra, or the shaded side of a grey object) or lighter (a grey object a little
    # lighter than the counter, or light on it) it is counter only where the counter's fine
    # texture is still there.
    faint = (cv2.inRange(ratio, config.shadow_ratio, DIM_RATIO) > 0) | (
        cv2.inRange(ratio, LIGHT_RATIO, config.bright_ratio) > 0)
    outside = ~(cv2.inRange(ratio, config.dark_ratio, config.bright_ratio) > 0)
    mask = colour_changed | outside
    # The texture decides only the faint pixels the other tests leave open (a few percent):
    # it runs in their box and the pixels its filters reach around it (the same values
    # there as over the whole image), or not at all.
    undecided = faint & ~mask
    if undecided.any():
        height, width = undecided.shape
        x, y, w, h = cv2.boundingRect(undecided.view(np.uint8))
        x0, y0 = max(0, x - TILE_HALO_PX), max(0, y - TILE_HALO_PX)
        x1, y1 = min(width, x + w + TILE_HALO_PX), min(height, y + h + TILE_HALO_PX)
        texture = _texture_ncc(_high_pass(_channel_sum(raw[y0:y1, x0:x1])),
                               _high_pass(_channel_sum(ref[y0:y1, x0:x1])))
        mask[y0:y1, x0:x1] |= undecided[y0:y1, x0:x1] & (texture < config.texture_ncc)
    return mask.astype(np.uint8)


def counter_texture(
    snapshot: npt.NDArray[np.uint8],
    reference: npt.NDArray[np.float32],
    gains: npt.NDArray[np.float32],
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
    """How far a snapshot shows the empty counter's fine texture, per pixel.

    Args:
        snapshot: BGR ``uint8`` (h, w, 3), a crop with :data:`TILE_HALO_PX` around what is
            looked at (the filters reach that far).
        reference: the empty counter there, BGR ``float32``.
        gains: the frame's exposure gains.

    Returns:
        The local correlation of the two textures (:data:`TEXTURE_WINDOW`) and the
        reference's texture strength (its high pass's magnitude, smoothed; sum of the
        channels' grey levels), ``float32`` (h, w) each.
    """
    ref = _rescaled(reference, gains)
    texture_ref = _high_pass(_channel_sum(ref))
    ncc = _texture_ncc(_high_pass(_channel_sum(snapshot.astype(np.float32))), texture_ref)
    return ncc, cv2.GaussianBlur(cv2.absdiff(texture_ref, 0.0), (0, 0), 4)


def foreground_mask(
    snapshot: npt.NDArray[np.uint8],
    reference: npt.NDArray[np.float32],
    config: SegmentConfig,
    gains: npt.NDArray[np.float32] | None = None,
) -> npt.NDArray[np.bool_]:
    """Pixels of the snapshot that are not counter (nor shadow on it).

    Args:
        snapshot: BGR ``uint8`` (h, w, 3).
        reference: the empty counter, BGR ``float32`` (h, w, 3).
        config: thresholds.
        gains: exposure gains of the whole frame; give them when the snapshot is a crop
            (a crop full of object would otherwise be rescaled to look like counter).

    Returns:
        ``bool`` (h, w), cleaned by a small opening and closing.
    """
    if gains is None:
        gains = exposure_gains(snapshot, reference)
    height, width = snapshot.shape[:2]
    if height * width <= 2 * TILE_PX * TILE_PX:
        mask = _object_pixels(snapshot, reference, config, gains)
    else:
        # Large images in tiles, each with the pixels around it the tests reach: the same
        # pixels (every value comes from the same neighbours) with the temporaries in the
        # cache, about a third less time than in one piece.
        mask = np.empty((height, width), np.uint8)
        for y in range(0, height, TILE_PX):
            for x in range(0, width, TILE_PX):
                y0, x0 = max(0, y - TILE_HALO_PX), max(0, x - TILE_HALO_PX)
                y1 = min(height, y + TILE_PX + TILE_HALO_PX)
                x1 = min(width, x + TILE_PX + TILE_HALO_PX)
                part = _object_pixels(snapshot[y0:y1, x0:x1], reference[y0:y1, x0:x1],
                                      config, gains)
                y_end, x_end = min(height, y + TILE_PX), min(width, x + TILE_PX)
                mask[y:y_end, x:x_end] = part[y - y0 : y_end - y0, x - x0 : x_end - x0]
    mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, _DISC_5)
    mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, _DISC_5, iterations=2)
    return _filled(mask)


def _pad1(image: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
    # a one-pixel zero frame; several times cheaper than np.pad on small masks
    return cv2.copyMakeBorder(image, 1, 1, 1, 1, cv2.BORDER_CONSTANT, value=0)


def fill_holes(mask: npt.NDArray[np.bool_]) -> npt.NDArray[np.bool_]:
    """The mask with every hole (background not connected to the border) filled."""
    # nonzero is object, whatever the dtype (a mask of other values than 0/1 included)
    return _filled((np.asarray(mask) != 0).view(np.uint8))


def _filled(mask: npt.NDArray[np.uint8]) -> npt.NDArray[np.bool_]:
    """:func:`fill_holes` of a ``uint8`` 0/1 mask: the background reached from the border
    is flooded with 2, and everything else is object or hole."""
    padded = _pad1(mask)
    cv2.floodFill(padded, None, (0, 0), 2)
    return (padded != 2)[1:-1, 1:-1]


# cv2.connectedComponentsWithStats spends most of its time on the centroids, which nothing
# here reads: up to this many labels, each one's box and area from its own mask cost less.
FEW_LABELS = 8


def _label_type(mask: npt.NDArray[np.uint8]) -> int:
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
    label_type = _label_type(mask)
    count, labels = cv2.connectedComponents(mask, connectivity=8, ltype=label_type)
    if count > FEW_LABELS:
        return cv2.connectedComponentsWithStats(mask, connectivity=8, ltype=label_type)[:3]
    stats = np.zeros((count, 5), np.int32)
    for label in range(1, count):
        pixels = cv2.compare(labels, label, cv2.CMP_EQ)
        stats[label, :4] = cv2.boundingRect(pixels)
        stats[label, 4] = cv2.countNonZero(pixels)
    return count, labels, stats


def split_touching(
    component: npt.NDArray[np.uint8], solidity_threshold: float
) -> list[npt.NDArray[np.bool_]]:
    """Split one connected component at its distance-transform ridges (watershed).

    Only components less convex than ``solidity_threshold`` are split; two round objects
    touching make a waist, one box does not. A part less than :data:`SEED_KEPT_SHARE` as
    thick as its seed was deep (a seed on a spur of another part) is no object: its pixels
    go to the parts they hang on.
    """
    return _split_touching(component, solidity_threshold)[0]


def _split_touching(
    component: npt.NDArray[np.uint8], solidity_threshold: float
) -> tuple[list[npt.NDArray[np.bool_]], npt.NDArray[np.int32] | None]:
    """:func:`split_touching`, and the component's outline (its largest outer contour)
    when it comes back whole."""
    contours, _ = cv2.findContours(component, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    if not contours:
        return [], None
    contour = max(contours, key=cv2.contourArea)
    hull_area = cv2.contourArea(cv2.convexHull(contour))
    if hull_area <= 0 or cv2.contourArea(contour) / hull_area >= solidity_threshold:
        return [component > 0], contour
    distance = cv2.distanceTransform(component, cv2.DIST_L2, 5)
    peak = float(distance.max())
    seeds = (distance > 0.6 * peak).astype(np.uint8)
    count, markers = cv2.connectedComponents(seeds, connectivity=8, ltype=_label_type(seeds))
    if count <= 2:  # one seed: nothing to split
        return [component > 0], contour
    markers = markers.astype(np.int32)  # seeds 1..count-1, 0 = to flood
    # each seed's deepest pixel (a loop: np.maximum.at costs 0.1 ms a call)
    depth = [0.0] + [float(distance[markers == label].max()) for label in range(1, count)]
    outside = component == 0
    markers[outside] = count  # the outside is a label of its own
    image = cv2.cvtColor((distance / peak * 255).astype(np.uint8), cv2.COLOR_GRAY2BGR)
    markers = cv2.watershed(255 - image, markers)
    # The outside's label also takes the component's thin parts (an arm's sleeve, a cup's
    # handle), which the distance map gives no seed a way into: a second flood gives them
    # to the part they hang on. On a flat image with a step at the component's edge, the
    # parts take the whole component (nearest through it) before any flood crosses the edge.
    markers[outside | (markers == count)] = 0
    edge = cv2.cvtColor(outside.astype(np.uint8) * 255, cv2.COLOR_GRAY2BGR)
    flooded = cv2.watershed(edge, markers.copy())
    inside = ~outside
    parts = [(flooded == label) & inside for label in range(1, count)]
    # A seed on a spur of a thick part (a carton's top beside its face) floods the thin
    # fringe around the others: its part is much thinner than its seed was deep. Such a
    # part is no object: its pixels go to the parts they hang on. Each part's own depth:
    # the watershed's lines (-1) between the parts cut them apart.
    own = cv2.distanceTransform(((flooded > 0) & inside).view(np.uint8), cv2.DIST_L2, 5)
    thin = [label for label, part in enumerate(parts, start=1)
            if part.any() and own[part].max() < SEED_KEPT_SHARE * depth[label]]
    if thin:
        if count - 1 - len(thin) < 2:
            return [component > 0], contour
        markers[np.isin(markers, thin)] = 0
        flooded = cv2.watershed(edge, markers)
        parts = [(flooded == label) & inside for label in range(1, count)]
    return [part for part in parts if part.any()], None


# A part of a split keeps its seed when it is at least this share as thick as that seed
# was deep in the whole component.
SEED_KEPT_SHARE = 0.5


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


def box_gap(a: tuple[int, int, int, int], b: tuple[int, int, int, int]) -> int:
    """Pixels between two boxes (0 when they overlap or touch)."""
    dx = max(a[0] - (b[0] + b[2]), b[0] - (a[0] + a[2]), 0)
    dy = max(a[1] - (b[1] + b[3]), b[1] - (a[1] + a[3]), 0)
    return max(dx, dy)


def without_rim(
    mask: npt.NDArray[np.bool_], bbox: tuple[int, int, int, int] | None = None
) -> npt.NDArray[np.bool_]:
    """The mask without its 2 px rim, where chroma subsampling (video, JPEG) mixes in the
    counter; a thin object (a spoon), which would lose most of itself, keeps its mask.

    Args:
        mask: ``bool`` (h, w).
        bbox: ``(x, y, w, h)`` holding the whole mask, eroded within it (its edges count
            as inside, as the image's edges do); None: the whole image.
    """
    x, y, w, h = bbox if bbox is not None else (0, 0, mask.shape[1], mask.shape[0])
    inner = np.zeros_like(mask)
    crop = cv2.erode(mask[y : y + h, x : x + w].astype(np.uint8), _RIM_SQUARE)
    if crop.sum() < THIN_SHARE * mask[y : y + h, x : x + w].sum():
        return mask
    inner[y : y + h, x : x + w] = crop > 0
    return inner


# what is left of a thin object's mask without its rim
THIN_SHARE = 0.3
_RIM_SQUARE = np.ones((5, 5), np.uint8)


def _area_mm2(
    mask: npt.NDArray[np.bool_],
    to_counter: PixelsToCounter | None,
    offset: tuple[int, int] = (0, 0),
) -> float:
    """Area (mm^2) on the counter of the mask's outline; ``offset``: the mask's top-left."""
    if to_counter is None:
        return 0.0
    outline = _largest_outline(mask)
    return 0.0 if outline is None else _outline_area_mm2(outline, to_counter, offset)


def _largest_outline(mask: npt.NDArray[np.generic]) -> npt.NDArray[np.int32] | None:
    """The mask's largest outer contour (px in the mask), None when it is empty."""
    contours, _ = cv2.findContours(
        mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE
    )
    return max(contours, key=cv2.contourArea) if contours else None


def _outline_area_mm2(
    contour: npt.NDArray[np.int32], to_counter: PixelsToCounter | None, offset: tuple[int, int]
) -> float:
    """Area (mm^2) on the counter inside a contour (px, ``offset`` from the image's)."""
    if to_counter is None:
        return 0.0
    return _outline_areas_mm2([contour + np.array(offset, np.int32)], to_counter)[0]


def regions_of(
    mask: npt.NDArray[np.bool_],
    config: SegmentConfig,
    to_counter: PixelsToCounter | None = None,
    boxes: Sequence[tuple[int, int, int, int]] | None = None,
) -> list[Region]:
    """Connected regions of a foreground mask above the minimum area, touching ones split.

    Args:
        mask: ``bool`` (h, w) foreground.
        config: minimum areas and the split threshold.
        to_counter: px -> counter mm, to measure areas in mm^2 (px areas are used without).
        boxes: only the regions inside these boxes ``(x0, y0, x1, y1)`` (the mask is
            empty around them), each found on its box alone; None: the whole mask.
    """
    height, width = mask.shape
    parts: list[tuple[npt.NDArray[np.bool_], tuple[int, int, int, int],
                      npt.NDArray[np.int32] | None]] = []
    for x_off, y_off, x_end, y_end in boxes if boxes is not None else [(0, 0, width, height)]:
        box_mask = mask[y_off:y_end, x_off:x_end]
        count, labels, stats = components_with_stats(box_mask.astype(np.uint8))
        for label in range(1, count):
            if stats[label, cv2.CC_STAT_AREA] < config.min_area_px:
                continue
            x, y, w, h = (int(v) for v in stats[label, :4])
            crop = (labels[y : y + h, x : x + w] == label).astype(np.uint8)
            x, y = x + x_off, y + y_off
            split, outline = _split_touching(_pad1(crop), config.split_solidity)
            for part in split:
                part_mask = np.zeros((height, width), bool)
                part_mask[y : y + h, x : x + w] = part[1:-1, 1:-1]
                # a whole part's outline, traced on the padded crop, is not traced again
                parts.append((part_mask, (x, y, w, h), None if outline is None else outline - 1))
    regions = [region_from_mask(part_mask, None, box, outline)
               for part_mask, box, outline in parts]
    if to_counter is None:
        return [region for region in regions if region.area_px >= config.min_area_px]
    # every outline placed on the counter in one call: the mapping's cost is mostly per call
    outlines = [_outline_of(region) if outline is None else outline + region.bbox[:2]
                for region, (_, _, outline) in zip(regions, parts, strict=True)]
    areas = _outline_areas_mm2(outlines, to_counter)
    return [replace(region, area_mm2=area) for region, area in zip(regions, areas, strict=True)
            if not area < config.min_area_mm2]


def _outline_of(region: Region) -> npt.NDArray[np.int32]:
    """The largest outer contour of a region's mask, in image px (empty if none)."""
    x, y, w, h = region.bbox
    outline = _largest_outline(region.mask[y : y + h, x : x + w])
    if outline is None:
        return np.zeros((0, 1, 2), np.int32)
    return outline + np.array([x, y], np.int32)


def _outline_areas_mm2(
    outlines: Sequence[npt.NDArray[np.int32]], to_counter: PixelsToCounter
) -> list[float]:
    """:func:`_outline_area_mm2` of several contours (image px), mapped in one call."""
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
    within: tuple[int, int, int, int] | None = None,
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
    if within is None:
        within = cv2.boundingRect(mask.view(np.uint8))
    x, y, w, h = within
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
    box = (x + x0, y + y0, box_w, box_h)
    return Region(
        mask=mask,
        bbox=box,
        area_px=int(count),
        area_mm2=(
            _area_mm2(crop[y0 : y0 + box_h, x0 : x0 + box_w], to_counter, box[:2])
            if outline is None
            else _outline_area_mm2(outline, to_counter, box[:2])
        ),
        centroid_px=((sums["m10"] + x * count) / count, (sums["m01"] + y * count) / count),
        touches_border=min(box[0], box[1], width - box[0] - box[2],
                           height - box[1] - box[3]) <= BORDER_PX,
    )


# Margin (px) around a changed area in which the full test runs. The texture window, the
# blurs and the morphology together reach about 20 px, so an object at least 12 px inside
# its box gets the mask of the whole-frame test; only counter pixels near a box edge see
# the box border, and they are no object either way.
ROI_MARGIN_PX = 16

# The reference is not updated this close (px, a square) to an object.
REFERENCE_KEEP_PX = 15
_KEEP_SQUARE = np.ones((REFERENCE_KEEP_PX, REFERENCE_KEEP_PX), np.uint8)


def _quarter(image: npt.NDArray[np.generic]) -> npt.NDArray[np.float32]:
    """The image at a quarter of its width (area average), ``float32``."""
    return reduce_to_width(image, max(1, image.shape[1] // 4)).astype(np.float32)


# Pixels of a band of rows reduced at a time (a multiple of 4 rows): a float resize to
# more than 2^16 pixels runs on OpenCV's thread pool, whose workers then spin on the CPU
# after it (on a shared machine, CPU taken from the other work), and a band that stays in
# the cache is reduced faster anyway.
REDUCE_BAND_PX = 1 << 17


def _quarter_in_bands(image: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
    """:func:`_quarter` of a float image, band by band of rows: the same image when both
    sides divide by 4 (two halvings, each output row from two input rows)."""
    height, width = image.shape[:2]
    rows = max(4, REDUCE_BAND_PX // max(1, width) // 4 * 4)
    if height % 4 or width % 4 or height <= rows:
        return _quarter(image)
    small = np.empty((height // 4, width // 4, *image.shape[2:]), np.float32)
    for y in range(0, height, rows):
        small[y // 4 : (y + rows) // 4] = _quarter(image[y : y + rows])
    return small


def changed_anywhere(
    small: npt.NDArray[np.float32],
    reference_small: npt.NDArray[np.float32],
    gains: npt.NDArray[np.float32],
    config: SegmentConfig,
) -> npt.NDArray[np.bool_]:
    """Pixels of a reduced snapshot that may be object: the tests of
    :func:`foreground_mask` with half its thresholds, on area averages (little noise).

    Args:
        small: the reduced snapshot, BGR ``float32`` (h, w, 3).
        reference_small: the empty counter at the same size, BGR ``float32``.
        gains: exposure gains (3,) of the reference to the snapshot.
        config: the thresholds of the full test.

    Returns:
        ``bool`` (h, w).
    """
    chroma, ratio = _chroma_and_ratio(small, match_exposure(small, reference_small, gains))
    # an object is anything of another colour, dimmer than DIM_RATIO (shadows included:
    # the full test tells them apart) or brighter than the bright limit
    dimmer = 1.0 - 0.5 * (1.0 - DIM_RATIO)
    brighter = 1.0 + 0.5 * (config.bright_ratio - 1.0)
    return (chroma > 0.5 * config.chroma_threshold) | (ratio < dimmer) | (ratio > brighter)


def change_boxes(
    changed: npt.NDArray[np.bool_], size: tuple[int, int], margin: int
) -> list[tuple[int, int, int, int]]:
    """Boxes ``(x0, y0, x1, y1)`` in full-size px around the changed areas of a
    quarter-size mask, grown by ``margin`` and clipped to ``size`` = (w, h); overlapping or
    touching boxes are merged, so no pixel is tested twice and no region straddles two."""
    width, height = size
    count, _, stats = components_with_stats(changed.astype(np.uint8))
    boxes = []
    for x, y, w, h in stats[1:count, :4]:
        boxes.append([max(0, 4 * int(x) - margin), max(0, 4 * int(y) - margin),
                      min(width, 4 * int(x + w) + margin), min(height, 4 * int(y + h) + margin)])
    merged = True
    while merged:
        merged = False
        for i in range(len(boxes)):
            for j in range(i + 1, len(boxes)):
                a, b = boxes[i], boxes[j]
                if a[0] <= b[2] and b[0] <= a[2] and a[1] <= b[3] and b[1] <= a[3]:
                    boxes[i] = [min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3])]
                    del boxes[j]
                    merged = True
                    break
            if merged:
                break
    return [tuple(b) for b in boxes]


class Segmenter:
    """Regions of static snapshots against an empty-counter reference kept up to date.

    Args:
        config: thresholds.
        to_counter: px -> counter mm, for areas in mm^2.
        background: the empty counter (BGR ``uint8``); without it the first
            ``config.reference_frames`` snapshots given to :meth:`learn` make it.
    """

    def __init__(
        self,
        config: SegmentConfig | None = None,
        to_counter: PixelsToCounter | None = None,
        background: npt.NDArray[np.uint8] | None = None,
    ) -> None:
        self.config = config or SegmentConfig()
        self.to_counter = to_counter
        self._reference = None if background is None else background.astype(np.float32)
        self._learned = 0 if background is None else self.config.reference_frames
        self._reference_small: npt.NDArray[np.float32] | None = None
        # the last snapshot's quarter-size changed pixels (shadows included), labelled in
        # connected parts when first asked
        self._changed_small: npt.NDArray[np.bool_] | None = None
        self._changed_parts: npt.NDArray[np.int32] | None = None

    @property
    def ready(self) -> bool:
        """Whether the reference of the empty counter exists."""
        return self._reference is not None and self._learned >= self.config.reference_frames

    @property
    def reference(self) -> npt.NDArray[np.float32] | None:
        """The empty-counter reference, BGR ``float32`` (h, w, 3)."""
        return self._reference

    def learn(self, frame: npt.NDArray[np.uint8]) -> None:
        """Average one more frame into the reference (session start)."""
        image = frame.astype(np.float32)
        self._reference_small = None
        if self._reference is None:
            self._reference = image
            self._learned = 1
            return
        self._learned += 1
        self._reference += (image - self._reference) / self._learned

    def segment(self, snapshot: npt.NDArray[np.uint8]) -> list[Region]:
        """Object regions of a static snapshot; the reference follows the counter elsewhere."""
        if self._reference is None:
            raise ValueError("Segmenter.segment before any reference frame")
        if snapshot.shape != self._reference.shape:
            raise ValueError(
                f"snapshot {snapshot.shape} and reference {self._reference.shape} differ"
            )
        mask, boxes = self._foreground(snapshot)
        regions = regions_of(mask, self.config, self.to_counter, boxes)
        self._update_reference(snapshot, mask, boxes)
        return regions

    def _foreground(
        self, snapshot: npt.NDArray[np.uint8]
    ) -> tuple[npt.NDArray[np.bool_], list[tuple[int, int, int, int]]]:
        """The foreground mask and the boxes ``(x0, y0, x1, y1)`` outside which it is
        empty: at full size around the changes (``config.roi``), over the whole frame, or at
        ``config.scale`` enlarged to the frame."""
        assert self._reference is not None
        height, width = snapshot.shape[:2]
        whole = [(0, 0, width, height)]
        if self._around_changes:
            return self._foreground_around_changes(snapshot)
        scale = self.config.scale
        if scale >= 1.0:
            return foreground_mask(snapshot, self._reference, self.config), whole
        size = (max(1, round(width * scale)), max(1, round(height * scale)))
        small = foreground_mask(
            cv2.resize(snapshot, size, interpolation=cv2.INTER_AREA),
            cv2.resize(self._reference, size, interpolation=cv2.INTER_AREA),
            self.config,
        )
        big = cv2.resize(small.astype(np.float32), (width, height),
                         interpolation=cv2.INTER_LINEAR)
        return big >= 0.5, whole

    @property
    def _around_changes(self) -> bool:
        # the full-size test only in boxes around the changes (config.roi at full scale)
        return self.config.roi and self.config.scale >= 1.0

    def _small_reference(self) -> npt.NDArray[np.float32]:
        assert self._reference is not None
        if self._reference_small is None:
            self._reference_small = _quarter_in_bands(self._reference)
        return self._reference_small

    def _foreground_around_changes(
        self, snapshot: npt.NDArray[np.uint8]
    ) -> tuple[npt.NDArray[np.bool_], list[tuple[int, int, int, int]]]:
        """:func:`foreground_mask` computed only in the boxes where a quarter-size pass
        finds anything changed; the rest of the frame is counter."""
        assert self._reference is not None
        small = _quarter(snapshot)
        reference_small = self._small_reference()
        # the gains from the quarter-size frames: the same medians at 1/64 of the cost
        gains = exposure_gains(small, reference_small, stride=2)
        changed = changed_anywhere(small, reference_small, gains, self.config)
        self._changed_small, self._changed_parts = changed, None
        height, width = snapshot.shape[:2]
        mask = np.zeros((height, width), bool)
        boxes = change_boxes(changed, (width, height), ROI_MARGIN_PX)
        for x0, y0, x1, y1 in boxes:
            mask[y0:y1, x0:x1] = foreground_mask(
                snapshot[y0:y1, x0:x1], self._reference[y0:y1, x0:x1], self.config, gains
            )
        return mask, boxes

    def sides_reached(self, region: Region) -> frozenset[str]:
        """The sides of the image (:data:`SIDES`) that the changed area around a region reaches.

        The changed area is the last snapshot's quarter-size pass, shadows included: an
        arm whose sleeve has the counter's colour is found only as its hand, joined to the
        border by the sleeve's dimmer pixels. Empty without the quarter-size pass.
        """
        if self._changed_small is None:
            return frozenset()
        if self._changed_parts is None:
            changed = self._changed_small.view(np.uint8)
            self._changed_parts = cv2.connectedComponents(
                changed, connectivity=8, ltype=cv2.CV_32S)[1]
        parts = self._changed_parts
        x, y, w, h = region.bbox
        ys, xs = np.nonzero(region.mask[y : y + h, x : x + w])
        # a pixel lies in the 4 x 4 block the quarter-size frame averages it into
        rows = np.minimum((ys + y) // 4, parts.shape[0] - 1)
        cols = np.minimum((xs + x) // 4, parts.shape[1] - 1)
        labels = np.unique(parts[rows, cols])
        labels = labels[labels > 0]
        if not labels.size:
            return frozenset()
        return border_sides(np.isin(parts, labels))

    def _update_reference(
        self,
        snapshot: npt.NDArray[np.uint8],
        foreground: npt.NDArray[np.bool_],
        boxes: list[tuple[int, int, int, int]],
    ) -> None:
        reference = self._reference
        assert reference is not None
        rate = self.config.reference_update
        # uint8 in, float32 accumulator: no float copy of the snapshot
        if self._around_changes:
            # Nothing but the counter is outside the change boxes; inside them are objects
            # and their shadows, which must not darken the reference (once the object is
            # gone its lit counter would look like a new object). The boxes are put back
            # after an update of the whole frame: a third of the masked update's cost.
            kept = [reference[y0:y1, x0:x1].copy() for x0, y0, x1, y1 in boxes]
            cv2.accumulateWeighted(snapshot, reference, rate)
            for (x0, y0, x1, y1), box in zip(boxes, kept, strict=True):
                reference[y0:y1, x0:x1] = box
        else:
            # grow the object mask so no object edge leaks into the counter's reference
            grown = cv2.dilate(foreground.astype(np.uint8), _KEEP_SQUARE)
            cv2.accumulateWeighted(snapshot, reference, rate, mask=1 - grown)
        self._reference_small = None
