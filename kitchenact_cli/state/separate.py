"""Touching objects of different colours split by histogram back-projection.

Two objects that touch make one foreground region, and its histogram matches neither. Each
pixel's colour cell is scored by every enrolled object's mean histogram (Swain and
Ballard's back-projection), the scores smoothed over a small window, and each pixel given
to the best object; where two or more objects each hold a large connected part, the region
is split along those parts and each part is recognised on its own.

White boxes standing together (milk and sugar) are explained by several objects almost
everywhere, so the per-pixel vote of all candidates scatters. For every pair of candidates
the region is also cut in two by which of the two explains each pixel better; the pair
whose two parts are both recognised, as those two different objects and each nearer its
views than the whole region is to any, is the split (:func:`best_pair_split`).

The other way round, a thin object (a spoon: a narrow handle and its bowl) falls apart
into pieces that match nothing alone; unknown pieces that nearly touch are joined when
together they are an object (:func:`join_pieces`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from itertools import combinations

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.config import HistogramConfig
from kitchenact_cli.vision.histogram import cell_indices
from kitchenact_cli.vision.recognise import UNKNOWN, ModelSet, Recognition
from kitchenact_cli.vision.geometry import (
    PIECE_GAP_PX,
    PixelsToCounter,
    Region,
    box_gap,
    components_with_stats,
    region_from_mask,
)

# Smoothing window (px) of the per-object scores: colour labels on a box are small.
WINDOW = 11
# A part must hold this share of the region to count as an object of its own.
MIN_SHARE = 0.12
# Objects scored per pixel: those whose colours best explain the region as a whole (a
# part of 12% or more of the region is among them).
CANDIDATES = 4


class ColourSeparator:
    """Splits regions of touching objects using the enrolled models' colours.

    Args:
        models: the enrolled objects (their views' rg histograms).
        histogram: the histogram parameters the models were built with.
        min_area_px: smallest part (px) kept as an object.
    """

    def __init__(self, models: ModelSet, histogram: HistogramConfig, min_area_px: int) -> None:
        self.histogram = histogram
        self.min_area_px = min_area_px
        self.labels = models.labels
        table = np.stack([
            np.mean([view.descriptor.colour for view in obj.views], axis=0)
            for obj in models.objects.values()
        ])
        # log-probability of each cell for each object, floored so no cell is impossible
        self._log_p = np.log(table + 1e-3).astype(np.float32)  # (objects, cells)

    def scores(self, bgr: npt.NDArray[np.uint8], region: Region) -> npt.NDArray[np.float32]:
        """The per-pixel log-likelihoods of the region's likeliest objects, smoothed over a
        small window, ``(candidates, h, w)`` over the region's box: what both splits cut
        by (worked out once per region)."""
        x, y, w, h = region.bbox
        mask = region.mask[y : y + h, x : x + w]
        crop = bgr[y : y + h, x : x + w].reshape(-1, 3).astype(np.int32)
        cells = cell_indices(crop, self.histogram).reshape(h, w)
        # only the objects the region's colours make likeliest can hold a part of it
        counts = np.bincount(cells[mask], minlength=self._log_p.shape[1])
        candidates = np.argsort(self._log_p @ counts)[::-1][:CANDIDATES]
        scores = self._log_p[candidates][:, cells]  # (candidates, h, w)
        weight = mask.astype(np.float32)
        norm = cv2.boxFilter(weight, -1, (WINDOW, WINDOW), normalize=False) + 1e-6
        smoothed = np.stack([
            cv2.boxFilter(score * weight, -1, (WINDOW, WINDOW), normalize=False) / norm
            for score in scores
        ])
        return smoothed

    def pair_splits(
        self,
        region: Region,
        smoothed: npt.NDArray[np.float32],
        to_counter: PixelsToCounter | None,
    ) -> list[list[Region]]:
        """The region cut in two for every pair of its likeliest objects (``smoothed``:
        :meth:`scores`).

        Each pixel goes to the one of the two whose colours explain it better, and each
        side keeps its largest connected part. Only cuts whose two parts both hold
        ``MIN_SHARE`` of the region (and ``min_area_px``) are returned, as
        ``[part_a, part_b]``.
        """
        x, y, w, h = region.bbox
        mask = region.mask[y : y + h, x : x + w]
        minimum = max(self.min_area_px, MIN_SHARE * region.area_px)
        cuts = []
        for a, b in combinations(range(len(smoothed)), 2):
            first = mask & (smoothed[a] > smoothed[b])
            parts = [_largest(first), _largest(mask & ~first)]
            if any(part is None or np.count_nonzero(part) < minimum for part in parts):
                continue
            regions = []
            for part in parts:
                full = np.zeros_like(region.mask)
                full[y : y + h, x : x + w] = part
                regions.append(region_from_mask(full, to_counter, region.bbox))
            cuts.append(regions)
        return cuts

    def split(
        self,
        region: Region,
        smoothed: npt.NDArray[np.float32],
        to_counter: PixelsToCounter | None,
    ) -> list[Region]:
        """The region's objects: itself, or its parts where different objects hold them
        (``smoothed``: :meth:`scores`)."""
        x, y, w, h = region.bbox
        mask = region.mask[y : y + h, x : x + w]
        best = np.argmax(smoothed, axis=0)
        keep: list[npt.NDArray[np.bool_]] = []
        kept_labels: list[int] = []
        minimum = max(self.min_area_px, MIN_SHARE * region.area_px)
        for label in np.unique(best[mask]):
            part = ((best == label) & mask).astype(np.uint8)
            count, components, stats = components_with_stats(part)
            for component in range(1, count):
                if stats[component, cv2.CC_STAT_AREA] >= minimum:
                    keep.append(components == component)
                    kept_labels.append(int(label))  # index into the candidates
        if len(set(kept_labels)) < 2:
            return [region]
        seeds = np.zeros((h, w), np.int32)
        for index, part in enumerate(keep):
            seeds[part] = index + 1
        # pixels in no kept part: the best-scoring kept object among its labels
        free = mask & (seeds == 0)
        choice = np.argmax(np.stack([smoothed[label] for label in kept_labels]), axis=0)
        seeds[free] = choice[free] + 1
        parts = []
        for index in range(len(keep)):
            full = np.zeros_like(region.mask)
            full[y : y + h, x : x + w] = seeds == index + 1
            if full.any():
                parts.append(region_from_mask(full, to_counter, region.bbox))
        return parts


def best_pair_split(
    cuts: Sequence[list[Region]],
    found: Sequence[Recognition],
    whole: Recognition,
    thresholds: dict[str, float],
) -> tuple[list[Region], list[Recognition]] | None:
    """The cut that explains a region as two touching objects, or None.

    Args:
        cuts: :meth:`ColourSeparator.pair_splits` of the region.
        found: the recognitions of the cuts' parts, in order (two per cut).
        whole: the region's own recognition.
        thresholds: each object's unknown distance.

    A cut counts when both parts are recognised as two different objects; the best is the
    one whose worse part is nearest its views relative to that object's threshold, and it
    must be nearer than the whole region is to its nearest object.
    """
    best = None
    best_score = whole.distance / thresholds[whole.nearest]
    for k, parts in enumerate(cuts):
        pair = found[2 * k : 2 * k + 2]
        if UNKNOWN in (pair[0].label, pair[1].label) or pair[0].label == pair[1].label:
            continue
        score = max(r.distance / thresholds[r.label] for r in pair)
        if score < best_score:
            best, best_score = (parts, list(pair)), score
    return best


def join_pieces(
    regions: Sequence[Region],
    found: Sequence[Recognition],
    recognise: Callable[[Sequence[Region]], list[Recognition]],
    to_counter: PixelsToCounter | None,
    fits_one: Callable[[Region, str], bool] | None = None,
    size_gap: Callable[[Region, str], float] | None = None,
) -> tuple[list[Region], list[Recognition]]:
    """Join pieces that nearly touch (:data:`PIECE_GAP_PX`) when together they are an
    object.

    Two unknown pieces are joined first, a pair at a time, when their union is recognised.
    Then two pieces recognised as the same object (an object cut in two by a shadow or a
    highlight, a carton's top off its side) are joined when their union is that object and
    nearer its views than the farther piece (a spoon's bowl alone can be nearer them than
    the whole spoon), and ``fits_one(union, label)`` (no larger than one such object): two
    such objects side by side stay apart. Then each chain of three or more unknown pieces,
    each near the next (an object cut at more than one neck: no two of its pieces are the
    object), is tried as a whole. Last, an unknown piece and a
    recognised one farther apart (:data:`FAR_PIECE_GAP_PX`: a white carton's top and its
    labelled side, the grey side between lost to a grey counter) are joined, as the filled
    convex hull of both, when that is the recognised object, nearer its views and no
    larger than one, nearer one in size than the recognised piece (``size_gap``: an object
    seen whole does not take in a thing beside it), and the two lie apart
    (:data:`APART_PX`: pieces cut from one region by a split stay as the split left
    them). Such a pair that is not joined so, and is thin together
    (:data:`THIN_ASPECT`), is joined by a straight neck between the nearest points
    (:data:`NECK_PX`: a spoon's bowl off its handle, the steel neck lost to the cleaning)
    when that is the recognised object, no larger than one and no farther from its views
    than the recognised piece by more than :data:`THIN_DISTANCE_SLACK` (the small piece
    adds little to the colours), whatever its size (a thin object's region is its shadow
    as much as itself); two unknown pieces so placed (a spoon's bowl and its handle,
    neither enough of it to be recognised) are joined by the neck when that is an object
    no larger than one. What took in a far piece is tried again with its other
    same-object pieces (a spoon's bowl and the top of its handle, then the handle's end).

    Args:
        regions: the regions of a state; found: their recognitions, alike.
        recognise: recognitions of the regions given.
        to_counter: px -> counter mm, for the joined regions' areas.
        fits_one: whether a region is small enough to be one object of a label (None: any
            region is).
        size_gap: how far a region is in size from one object of a label (None: the
            farther pieces are not joined).

    Returns:
        The regions and recognitions, joined pieces replaced by their union (at the end).
    """
    regions, found = _joined_pairs(
        list(regions), list(found), recognise, to_counter,
        joinable=lambda first, second: first[1].label == second[1].label == UNKNOWN,
        accept=lambda union, together, first, second: together.label != UNKNOWN)

    def same_object(regions: list[Region], found: list[Recognition]
                    ) -> tuple[list[Region], list[Recognition]]:
        return _joined_pairs(
            regions, found, recognise, to_counter,
            joinable=lambda first, second: (
                first[1].label != UNKNOWN and first[1].label == second[1].label),
            accept=lambda union, together, first, second: (
                together.label == first[1].label
                and together.distance < max(first[1].distance, second[1].distance)
                and (fits_one is None or fits_one(union, together.label))))

    regions, found = same_object(regions, found)
    regions, found = _joined_chains(regions, found, recognise, to_counter)
    if size_gap is None:
        return regions, found

    def rest_of_known(slack: float, by_size: bool
                      ) -> Callable[[Region, Recognition, _Piece, _Piece], bool]:
        # the recognised object, nearer its views (give or take the slack), no larger
        # than one, and (by_size) nearer one in size than the recognised piece
        def accept(union: Region, together: Recognition, first: _Piece,
                   second: _Piece) -> bool:
            region, known = second if first[1].label == UNKNOWN else first
            return (together.label == known.label
                    and together.distance < known.distance * (1.0 + slack)
                    and (fits_one is None or fits_one(union, known.label))
                    and (not by_size
                         or size_gap(union, known.label) < size_gap(region, known.label)))
        return accept

    def one_known(first: _Piece, second: _Piece) -> bool:
        return (first[1].label == UNKNOWN) != (second[1].label == UNKNOWN)

    count = len(regions)
    regions, found = _joined_pairs(
        regions, found, recognise, to_counter,
        joinable=lambda first, second: (one_known(first, second)
                                        and _apart(first[0], second[0], APART_PX)),
        accept=rest_of_known(0.0, by_size=True), gap_px=FAR_PIECE_GAP_PX,
        joined_mask=_hull_of)
    def thin_apart(first: _Piece, second: _Piece) -> bool:
        return _elongated(first[0], second[0]) and _apart(first[0], second[0], APART_PX)

    # a thin object's region is its shadow as much as itself: its size does not tell, and
    # a small piece adds little to its colours
    regions, found = _joined_pairs(
        regions, found, recognise, to_counter,
        joinable=lambda first, second: one_known(first, second) and thin_apart(first, second),
        accept=rest_of_known(THIN_DISTANCE_SLACK, by_size=False), gap_px=FAR_PIECE_GAP_PX,
        joined_mask=_bridged)
    # both pieces of a thin object unknown (a spoon's bowl and its handle, each too little
    # of it): joined by the neck when that is an object, no larger than one
    regions, found = _joined_pairs(
        regions, found, recognise, to_counter,
        joinable=lambda first, second: (first[1].label == second[1].label == UNKNOWN
                                        and thin_apart(first, second)),
        accept=lambda union, together, first, second: (
            together.label != UNKNOWN
            and (fits_one is None or fits_one(union, together.label))),
        gap_px=FAR_PIECE_GAP_PX, joined_mask=_bridged)
    if len(regions) < count:  # what took in its far piece may now be whole with another
        regions, found = same_object(regions, found)
    return regions, found


_Piece = tuple[Region, Recognition]


def _joined_chains(
    regions: list[Region],
    found: list[Recognition],
    recognise: Callable[[Sequence[Region]], list[Recognition]],
    to_counter: PixelsToCounter | None,
) -> tuple[list[Region], list[Recognition]]:
    gone: set[int] = set()
    unions: list[_Piece] = []
    for chain in _chains(regions, _unknown(found)):
        union = region_from_mask(np.logical_or.reduce([regions[k].mask for k in chain]),
                                 to_counter)
        together = recognise([union])[0]
        if together.label != UNKNOWN:
            gone.update(chain)
            unions.append((union, together))
    keep = [k for k in range(len(regions)) if k not in gone]
    return ([regions[k] for k in keep] + [u for u, _ in unions],
            [found[k] for k in keep] + [t for _, t in unions])


def _joined_pairs(
    regions: list[Region],
    found: list[Recognition],
    recognise: Callable[[Sequence[Region]], list[Recognition]],
    to_counter: PixelsToCounter | None,
    joinable: Callable[[_Piece, _Piece], bool],
    accept: Callable[[Region, Recognition, _Piece, _Piece], bool],
    gap_px: int = PIECE_GAP_PX,
    joined_mask: Callable[[Region, Region], npt.NDArray[np.bool_]] | None = None,
) -> tuple[list[Region], list[Recognition]]:
    """Join, a pair at a time until none is left, the pieces (region and recognition)
    within ``gap_px`` of each other that are ``joinable`` and whose union (or what
    ``joined_mask`` makes of the two) ``accept(union, its recognition, first, second)``
    takes."""
    joined = True
    while joined:
        joined = False
        pieces = list(zip(regions, found, strict=True))
        for i, j in combinations(range(len(pieces)), 2):
            if (box_gap(regions[i].bbox, regions[j].bbox) > gap_px
                    or not joinable(pieces[i], pieces[j])):
                continue
            mask = (regions[i].mask | regions[j].mask if joined_mask is None
                    else joined_mask(regions[i], regions[j]))
            union = region_from_mask(mask, to_counter)
            together = recognise([union])[0]
            if accept(union, together, pieces[i], pieces[j]):
                regions, found = _replaced(regions, found, [i, j], union, together)
                joined = True
                break
    return regions, found


# Box gap (px) up to which an unknown piece may be the rest of a recognised object.
FAR_PIECE_GAP_PX = 20


# Pieces nearer than this (px) were cut from one region, not parted by lost pixels.
APART_PX = 3


def _apart(a: Region, b: Region, gap_px: int) -> bool:
    """No pixel of ``a`` lies within ``gap_px`` (chessboard distance) of one of ``b``."""
    x0 = max(min(a.bbox[0], b.bbox[0]) - gap_px, 0)
    y0 = max(min(a.bbox[1], b.bbox[1]) - gap_px, 0)
    x1 = max(a.bbox[0] + a.bbox[2], b.bbox[0] + b.bbox[2]) + gap_px
    y1 = max(a.bbox[1] + a.bbox[3], b.bbox[1] + b.bbox[3]) + gap_px
    grown = cv2.dilate(a.mask[y0:y1, x0:x1].astype(np.uint8),
                       np.ones((2 * gap_px + 1, 2 * gap_px + 1), np.uint8))
    return not bool(np.any(grown.astype(bool) & b.mask[y0:y1, x0:x1]))


# A thin object's pieces (a spoon's bowl off its handle, the neck between lost to the
# cleaning) are joined by a neck this wide (px; a spoon's is 2-3 px) when their union is
# this many times longer than wide, and at most this much farther (relative) from its
# views than the recognised piece alone.
NECK_PX = 3
THIN_ASPECT = 3.0
THIN_DISTANCE_SLACK = 0.05


def _elongated(a: Region, b: Region) -> bool:
    """Whether the smallest rectangle enclosing both regions is :data:`THIN_ASPECT` times
    longer than wide."""
    x0, y0 = min(a.bbox[0], b.bbox[0]), min(a.bbox[1], b.bbox[1])
    x1 = max(a.bbox[0] + a.bbox[2], b.bbox[0] + b.bbox[2])
    y1 = max(a.bbox[1] + a.bbox[3], b.bbox[1] + b.bbox[3])
    union = a.mask[y0:y1, x0:x1] | b.mask[y0:y1, x0:x1]
    (_, (width, height), _) = cv2.minAreaRect(cv2.findNonZero(union.view(np.uint8)))
    return max(width, height) >= THIN_ASPECT * max(min(width, height), 1.0)


def _outline(region: Region) -> npt.NDArray[np.intp]:
    """The region's outline points, full-frame px (n, 2)."""
    x, y, w, h = region.bbox
    contours, _ = cv2.findContours(region.mask[y : y + h, x : x + w].view(np.uint8),
                                   cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    return np.concatenate([c.reshape(-1, 2) for c in contours]) + (x, y)


def _bridged(a: Region, b: Region) -> npt.NDArray[np.bool_]:
    """Two regions and a straight neck (:data:`NECK_PX`) between their nearest points."""
    outline_a, outline_b = _outline(a), _outline(b)
    gaps = ((outline_a[:, None, :] - outline_b[None, :, :]) ** 2).sum(axis=2)
    i, j = np.unravel_index(int(np.argmin(gaps)), gaps.shape)
    neck = np.zeros(a.mask.shape, np.uint8)
    cv2.line(neck, (int(outline_a[i][0]), int(outline_a[i][1])),
             (int(outline_b[j][0]), int(outline_b[j][1])), 1, NECK_PX)
    return a.mask | b.mask | neck.view(bool)


def _hull_of(a: Region, b: Region) -> npt.NDArray[np.bool_]:
    """The filled convex hull of two regions."""
    return _filled_hull(a.mask | b.mask)


def _filled_hull(mask: npt.NDArray[np.bool_]) -> npt.NDArray[np.bool_]:
    points = cv2.findNonZero(mask.astype(np.uint8))
    out = np.zeros(mask.shape, np.uint8)
    cv2.fillConvexPoly(out, cv2.convexHull(points), 1)
    return out.astype(bool) | mask


def _unknown(found: Sequence[Recognition]) -> list[int]:
    return [i for i, f in enumerate(found) if f.label == UNKNOWN]


def _replaced(
    regions: list[Region], found: list[Recognition], gone: Sequence[int], region: Region,
    recognition: Recognition,
) -> tuple[list[Region], list[Recognition]]:
    keep = [k for k in range(len(regions)) if k not in gone]
    return [regions[k] for k in keep] + [region], [found[k] for k in keep] + [recognition]


def _chains(regions: Sequence[Region], pieces: Sequence[int]) -> list[list[int]]:
    """The groups of three or more ``pieces`` (indices) linked by near boxes."""
    group = {i: i for i in pieces}

    def root(i: int) -> int:
        while group[i] != i:
            i = group[i]
        return i

    for i, j in combinations(pieces, 2):
        if box_gap(regions[i].bbox, regions[j].bbox) <= PIECE_GAP_PX:
            group[root(j)] = root(i)
    members: dict[int, list[int]] = {}
    for i in pieces:
        members.setdefault(root(i), []).append(i)
    return [chain for chain in members.values() if len(chain) >= 3]


def _largest(mask: npt.NDArray[np.bool_]) -> npt.NDArray[np.bool_] | None:
    """The largest 8-connected part of a mask (None when it is empty)."""
    count, labels, stats = components_with_stats(mask.astype(np.uint8))
    if count <= 1:
        return None
    return labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))


_SQUARE_5 = np.ones((5, 5), np.uint8)

# A previous object whose pixels are unchanged to this share is still there, as it was.
STILL_SHARE = 0.85
# Grey-level change (after exposure matching) below which a pixel is unchanged.
UNCHANGED_LEVEL = 12.0


def unchanged_pixels(
    bgr: npt.NDArray[np.uint8],
    previous_bgr: npt.NDArray[np.uint8],
    boxes: Sequence[tuple[int, int, int, int]] | None = None,
) -> npt.NDArray[np.bool_]:
    """Pixels (h, w) that look as they did in the previous snapshot (exposure drift aside).

    Args:
        bgr: the new snapshot, BGR ``uint8``.
        previous_bgr: the previous one.
        boxes: only these ``(x, y, w, h)`` are compared (the previous objects' boxes, all
            that is read); the rest comes out False. None: the whole frame.
    """
    height, width = bgr.shape[:2]
    # the exposure step from a sparse grid of the whole frame
    grey = cv2.cvtColor(np.ascontiguousarray(bgr[::4, ::4]), cv2.COLOR_BGR2GRAY)
    before = cv2.cvtColor(np.ascontiguousarray(previous_bgr[::4, ::4]), cv2.COLOR_BGR2GRAY)
    offset = float(np.median(grey.astype(np.float32) - before.astype(np.float32)))
    out = np.zeros((height, width), bool)
    reach = 2  # the 5 x 5 blur's
    for x, y, w, h in boxes if boxes is not None else [(0, 0, width, height)]:
        x0, y0 = max(0, x - reach), max(0, y - reach)
        x1, y1 = min(width, x + w + reach), min(height, y + h + reach)
        now = cv2.cvtColor(bgr[y0:y1, x0:x1], cv2.COLOR_BGR2GRAY).astype(np.float32)
        then = cv2.cvtColor(previous_bgr[y0:y1, x0:x1], cv2.COLOR_BGR2GRAY).astype(np.float32)
        same = cv2.absdiff(cv2.GaussianBlur(now, (5, 5), 0) - offset,
                           cv2.GaussianBlur(then, (5, 5), 0)) < UNCHANGED_LEVEL
        out[y:y + h, x:x + w] = same[y - y0:y - y0 + h, x - x0:x - x0 + w]
    return out


def _box_of(region: Region) -> tuple[slice, slice]:
    x, y, w, h = region.bbox
    return slice(y, y + h), slice(x, x + w)


def is_unchanged(unchanged: npt.NDArray[np.bool_], region: Region) -> bool:
    """Whether every pixel of ``region`` (to ``STILL_SHARE``) is unchanged."""
    return _unchanged_share(unchanged, region) >= STILL_SHARE


def _unchanged_share(unchanged: npt.NDArray[np.bool_], region: Region) -> float:
    """The share of ``region``'s pixels that are unchanged (0 for an empty region)."""
    box = _box_of(region)
    inside = region.mask[box]
    return float(unchanged[box][inside].mean()) if inside.any() else 0.0


def still_objects(unchanged: npt.NDArray[np.bool_], previous: dict[str, Region]) -> set[str]:
    """Ids of the previous objects whose every pixel (to ``STILL_SHARE``) is unchanged."""
    return {object_id for object_id, region in previous.items()
            if is_unchanged(unchanged, region)}


# A region that covers a still object's previous region to this IoU is that object where it
# stood.
SETTLED_IOU = 0.9


def settled_regions(still: set[str], previous: dict[str, Region], regions: Sequence[Region]
                    ) -> dict[int, str]:
    """The regions that are a still object where it stood (:data:`SETTLED_IOU`), by index,
    with that object's id: whatever splitting made of it at the previous state holds now,
    so it is not tried again."""
    settled = {}
    for index, region in enumerate(regions):
        for object_id in sorted(still):
            if where_it_stood(previous[object_id], region):
                settled[index] = object_id
                break
    return settled


def where_it_stood(old: Region, region: Region) -> bool:
    """Whether ``region`` covers ``old`` to :data:`SETTLED_IOU`: the same object in place."""
    shared = overlap(old, region)
    return shared >= SETTLED_IOU * (old.area_px + region.area_px - shared)


# A part inside a handled object's old place is what that object hid of a still
# neighbour when it is at most this share of the handled object (a handled object put
# back fills about all of its old place).
REVEALED_SHARE = 0.5


def _revealed_of(
    part: npt.NDArray[np.bool_], kept: Sequence[npt.NDArray[np.bool_]], handled: Sequence[Region]
) -> int | None:
    """The index of the kept object a new part belongs to, when the part is what a handled
    object used to hide of it (the glass behind a carton taken away), else ``None``.

    The part must lie inside a handled object's old mask, be a small share of it, and
    touch the kept object.
    """
    area = int(np.count_nonzero(part))
    hidden = any(
        np.count_nonzero(part & old.mask) >= 0.8 * area  # inside, up to its ragged edge
        and area <= REVEALED_SHARE * old.area_px
        for old in handled
    )
    if not hidden or not kept:
        return None
    grown = cv2.dilate(part.view(np.uint8), _SQUARE_5) > 0
    touching = [i for i, mask in enumerate(kept) if (grown & mask).any()]
    return touching[0] if len(touching) == 1 else None


def overlap(a: Region, b: Region) -> int:
    """Pixels the two regions share (counted in the intersection of their boxes)."""
    ax, ay, aw, ah = a.bbox
    bx, by, bw, bh = b.bbox
    x0, y0 = max(ax, bx), max(ay, by)
    x1, y1 = min(ax + aw, bx + bw), min(ay + ah, by + bh)
    if x0 >= x1 or y0 >= y1:
        return 0
    return int(np.count_nonzero(a.mask[y0:y1, x0:x1] & b.mask[y0:y1, x0:x1]))


# A region holds an old object when it covers this share of it.
HELD_SHARE = 0.9
# A split that leaves at least this share of an unchanged object in each of two or more
# regions cut through it.
CUT_SHARE = 0.1


def rejoined_over_still(
    still: set[str],
    previous: dict[str, Region],
    regions: list[Region],
    to_counter: PixelsToCounter | None,
) -> list[Region]:
    """Join again the regions a split of touching objects cut an unchanged object into.

    The waist split (``segment.split_touching``) knows nothing of the previous state: an
    object put down against one that did not change can be parted from it along another
    line, which leaves pieces of the old object in two regions, and then neither holds it
    (:func:`split_by_previous` cuts a region only by an old object it holds). Regions that
    together hold an unchanged object (:data:`HELD_SHARE`), each at least :data:`CUT_SHARE`
    of it, and that touch (the split's one-pixel line between them, filled again inside the
    old object) are one region, which :func:`split_by_previous` then cuts by the old object.

    Args:
        still: ids of the previous objects unchanged since (:func:`still_objects`) that
            were recognised (an unknown region can be two things the split rightly parts).
        previous: the previous state's object regions by id.
        regions: the new snapshot's regions.
        to_counter: px -> counter mm, for the joined regions' areas.
    """
    regions = list(regions)
    for object_id in sorted(still):
        old = previous[object_id]
        shares = [overlap(old, region) for region in regions]
        cut = [k for k, share in enumerate(shares) if share >= CUT_SHARE * old.area_px]
        if len(cut) < 2 or sum(shares[k] for k in cut) < HELD_SHARE * old.area_px:
            continue
        joined = np.logical_or.reduce([regions[k].mask for k in cut])
        # the pieces' boxes hold the union: no search of the whole frame for it
        x0 = min(regions[k].bbox[0] for k in cut)
        y0 = min(regions[k].bbox[1] for k in cut)
        x1 = max(regions[k].bbox[0] + regions[k].bbox[2] for k in cut)
        y1 = max(regions[k].bbox[1] + regions[k].bbox[3] for k in cut)
        enclosing = (x0, y0, x1 - x0, y1 - y0)
        box = _padded_box(enclosing, joined.shape)
        line = cv2.morphologyEx(joined[box].view(np.uint8), cv2.MORPH_CLOSE, _SQUARE_3) > 0
        joined[box] |= line & old.mask[box]
        if cv2.connectedComponents(joined[box].view(np.uint8), connectivity=8)[0] != 2:
            continue  # apart: not one component cut in two
        regions = [r for k, r in enumerate(regions) if k not in cut]
        regions.append(region_from_mask(joined, to_counter, enclosing))
    return regions


_SQUARE_3 = np.ones((3, 3), np.uint8)


# A new part narrower than twice this (px) everywhere is a sliver left along an old
# object's edge, no object.
MIN_PART_DEPTH_PX = 4.0


def split_by_previous(
    still: set[str],
    previous: dict[str, Region],
    regions: list[Region],
    to_counter: PixelsToCounter | None,
    min_area_px: int,
) -> list[Region]:
    """Split regions where an object put down touches one that did not change.

    A region that holds an object of the previous state whose pixels are unchanged since
    then is cut into that object (its previous mask) and the rest, which is what the person
    changed: a new object placed against an old one becomes a region of its own. Two or
    more unchanged objects that now make one region (a shadow or a neighbour's edge joins
    them) stay apart as they were. What an object the person handled used to hide of an
    unchanged one goes to the unchanged one (:func:`_revealed_of`). A rest narrower than
    twice :data:`MIN_PART_DEPTH_PX` everywhere (a band left along an old object's edge) is
    no new object.

    Args:
        still: ids of the previous objects unchanged since (:func:`still_objects`).
        previous: the previous state's object regions by id.
        regions: the new snapshot's regions.
        to_counter: px -> counter mm, for the parts' areas.
        min_area_px: smallest new part (px) kept.
    """
    if not previous:
        return regions
    out: list[Region] = []
    for region in regions:
        kept_parts = []
        handled: list[Region] = []  # previous objects in the region that changed
        rest = None
        for object_id, old in previous.items():
            inside = overlap(old, region)
            if object_id not in still and inside > 0:
                handled.append(old)
            if inside < HELD_SHARE * old.area_px or inside == region.area_px:
                continue
            if object_id in still:
                kept_parts.append(old.mask & region.mask)
                rest = (region.mask if rest is None else rest) & ~old.mask
        if rest is None:
            out.append(region)
            continue
        box = _padded_box(region.bbox, region.mask.shape)
        new_parts = []
        for piece in _new_pieces(rest[box], min_area_px):
            part = np.zeros_like(region.mask)
            part[box] = piece
            owner = _revealed_of(part, kept_parts, handled)
            if owner is None:
                new_parts.append(part)
            else:
                kept_parts[owner] |= part
        if not new_parts and len(kept_parts) < 2:
            out.append(region)  # nothing new beside the old object: leave it whole
            continue
        out.extend(region_from_mask(part, to_counter, region.bbox)
                   for part in kept_parts + new_parts)
    return out


def _padded_box(bbox: tuple[int, int, int, int], shape: tuple[int, ...]) -> tuple[slice, slice]:
    """A box ``(x, y, w, h)`` and 3 px more, within ``shape``: there the opening of
    :func:`_new_pieces` erodes as it would on the whole frame (zeros beyond the region)."""
    height, width = shape[:2]
    x, y, w, h = bbox
    return (slice(max(0, y - 3), min(height, y + h + 3)),
            slice(max(0, x - 3), min(width, x + w + 3)))


def _new_pieces(rest: npt.NDArray[np.bool_], min_area_px: int) -> list[npt.NDArray[np.bool_]]:
    """The pieces of what is left of a region (a crop, :func:`_padded_box`) once old objects
    are cut off that can be objects: after a 5 x 5 opening, at least ``min_area_px`` and
    not narrower than twice :data:`MIN_PART_DEPTH_PX` everywhere."""
    opened = cv2.morphologyEx(rest.astype(np.uint8), cv2.MORPH_OPEN, _SQUARE_5)
    count, labels, stats = components_with_stats(opened)
    depth = cv2.distanceTransform(opened, cv2.DIST_L2, 5)
    pieces = []
    for k in range(1, count):
        if stats[k, cv2.CC_STAT_AREA] < min_area_px:
            continue
        piece = labels == k
        if depth[piece].max() >= MIN_PART_DEPTH_PX:
            pieces.append(piece)
    return pieces


# An old object whose pixels are unchanged to this share, and whose changed ones something
# new now covers, is still there, in part behind it.
PART_SEEN_SHARE = 0.15


def hidden_in_part(
    unchanged: npt.NDArray[np.bool_],
    previous: dict[str, Region],
    still: set[str],
    regions: Sequence[Region],
    min_area_px: int,
) -> dict[str, npt.NDArray[np.bool_]]:
    """The previous objects, not still, that an object put down now hides in part, with
    the part of each still seen.

    Such an object's pixels are unchanged to :data:`PART_SEEN_SHARE`, the rest covered:
    it lies (to 90%) in one new region, which also holds a new piece (outside every old
    object, :func:`_new_pieces`) that reaches its changed pixels: the object in front of
    it. An object moved leaves counter where it stood; one put back a little off leaves
    at most a band too thin to be a piece.

    Args:
        unchanged: :func:`unchanged_pixels` of the new snapshot.
        previous: the previous state's object regions by id.
        still: the ids that are still already (:func:`still_objects`).
        regions: the new snapshot's regions.
        min_area_px: smallest new piece (px).

    Returns:
        By id, the object's unchanged pixels (``bool`` (h, w), opened by 5 x 5, at least
        ``min_area_px``): what the object in front leaves of it.
    """
    hidden: dict[str, npt.NDArray[np.bool_]] = {}
    for object_id, old in previous.items():
        if object_id in still:
            continue
        if _unchanged_share(unchanged, old) < PART_SEEN_SHARE:
            continue
        region = next((r for r in regions
                       if HELD_SHARE * old.area_px <= overlap(old, r) < r.area_px),
                      None)
        if region is None:
            continue
        box = _padded_box(region.bbox, region.mask.shape)
        rest = region.mask[box].copy()
        for other in previous.values():
            rest &= ~other.mask[box]
        changed = (old.mask[box] & ~unchanged[box]).astype(np.uint8)
        reach = cv2.dilate(changed, _SQUARE_5) > 0
        if not any((piece & reach).any() for piece in _new_pieces(rest, min_area_px)):
            continue
        seen = cv2.morphologyEx((old.mask[box] & unchanged[box]).astype(np.uint8),
                                cv2.MORPH_OPEN, _SQUARE_5)
        if cv2.countNonZero(seen) >= min_area_px:
            hidden[object_id] = np.zeros_like(old.mask)
            hidden[object_id][box] = seen > 0
    return hidden
