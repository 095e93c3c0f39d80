"""Consistency with the previous state: what did not change is as it was.

An object whose pixels did not change since the previous static state is still there, as it
was (:func:`still_objects`); one partly behind an object put down in front of it is there
still, as much as is seen (:func:`hidden_in_part`); regions a split of touching objects
cut a still object into are one again (:func:`rejoined_over_still`), and a region that
holds a still object is cut into it and what the person changed (:func:`split_by_previous`);
a region that is a still object where it stood is that object (:func:`settle`).
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.config import (
    HiddenBehindConfig,
    PartlyHiddenConfig,
    RejoinOverStillConfig,
    SettledConfig,
    SplitByPreviousConfig,
    StillObjectsConfig,
)
from kitchenact_cli.state.pieces import Pieces
from kitchenact_cli.vision.geometry import Region, components_with_stats, grown_box, median
from kitchenact_cli.vision.recognise import UNKNOWN, Recognition

_SQUARE_5 = np.ones((5, 5), np.uint8)

def unchanged_pixels(
    bgr: npt.NDArray[np.uint8],
    previous_bgr: npt.NDArray[np.uint8],
    boxes: Sequence[tuple[int, int, int, int]] | None = None,
    level: float | None = None,
) -> npt.NDArray[np.bool_]:
    """Pixels (h, w) that look as they did in the previous snapshot (exposure drift aside).

    Args:
        bgr: the new snapshot, BGR ``uint8``.
        previous_bgr: the previous one.
        boxes: only these ``(x, y, w, h)`` are compared (the previous objects' boxes, all
            that is read); the rest comes out False. None: the whole frame.
        level: the grey-level change below which a pixel is unchanged (None: the
            default ``state.still_objects.unchanged_level``).
    """
    if level is None:
        level = StillObjectsConfig().unchanged_level
    height, width = bgr.shape[:2]
    # the exposure step from a sparse grid of the whole frame
    grey = cv2.cvtColor(np.ascontiguousarray(bgr[::4, ::4]), cv2.COLOR_BGR2GRAY)
    before = cv2.cvtColor(np.ascontiguousarray(previous_bgr[::4, ::4]), cv2.COLOR_BGR2GRAY)
    offset = median(grey.astype(np.float32) - before.astype(np.float32))
    out = np.zeros((height, width), bool)
    for (x0, y0, x1, y1), members in _blur_areas(
            boxes if boxes is not None else [(0, 0, width, height)], width, height):
        now = cv2.cvtColor(bgr[y0:y1, x0:x1], cv2.COLOR_BGR2GRAY).astype(np.float32)
        then = cv2.cvtColor(previous_bgr[y0:y1, x0:x1], cv2.COLOR_BGR2GRAY).astype(np.float32)
        same = cv2.absdiff(cv2.GaussianBlur(now, (5, 5), 0) - offset,
                           cv2.GaussianBlur(then, (5, 5), 0)) < level
        for x, y, w, h in members:
            out[y:y + h, x:x + w] = same[y - y0:y - y0 + h, x - x0:x - x0 + w]
    return out


def _blur_areas(boxes: Sequence[tuple[int, int, int, int]], width: int, height: int
                ) -> list[tuple[tuple[int, int, int, int], list[tuple[int, int, int, int]]]]:
    """The areas ``(x0, y0, x1, y1)`` :func:`unchanged_pixels` works in, each with the
    boxes ``(x, y, w, h)`` it holds: every box with the 2 px its 5 x 5 blur reaches
    (within the frame), boxes joined into one area where that costs no more pixels than
    two (an object's box now and at the previous state). A pixel's value depends on the
    pixels around it alone, so it is the same in any area that holds them."""
    reach = 2
    areas: list[tuple[list[int], list[tuple[int, int, int, int]]]] = []
    for x, y, w, h in boxes:
        box = [max(0, x - reach), max(0, y - reach),
               min(width, x + w + reach), min(height, y + h + reach)]
        for area, members in areas:
            union = [min(area[0], box[0]), min(area[1], box[1]),
                     max(area[2], box[2]), max(area[3], box[3])]
            if _pixels(union) <= _pixels(area) + _pixels(box):
                area[:] = union
                members.append((x, y, w, h))
                break
        else:
            areas.append((box, [(x, y, w, h)]))
    return [((a[0], a[1], a[2], a[3]), members) for a, members in areas]


def _pixels(corners: Sequence[int]) -> int:
    return max(0, corners[2] - corners[0]) * max(0, corners[3] - corners[1])


def _box_of(region: Region) -> tuple[slice, slice]:
    x, y, w, h = region.bbox
    return slice(y, y + h), slice(x, x + w)


def is_unchanged(unchanged: npt.NDArray[np.bool_], region: Region, still_share: float) -> bool:
    """Whether every pixel of ``region`` (to ``still_share``) is unchanged."""
    return _unchanged_share(unchanged, region) >= still_share


def _unchanged_share(unchanged: npt.NDArray[np.bool_], region: Region) -> float:
    """The share of ``region``'s pixels that are unchanged (0 for an empty region)."""
    box = _box_of(region)
    inside = region.mask[box]
    return float(unchanged[box][inside].mean()) if inside.any() else 0.0


def still_objects(unchanged: npt.NDArray[np.bool_], previous: dict[str, Region],
                  config: StillObjectsConfig) -> set[str]:
    """Ids of the previous objects whose every pixel (to ``still_share``) is unchanged."""
    return {object_id for object_id, region in previous.items()
            if is_unchanged(unchanged, region, config.still_share)}


def settle(still: set[str], previous: dict[str, Region], pieces: Pieces,
           config: SettledConfig) -> None:
    """Give each piece that is a still object where it stood (``settled_iou``) that
    object's id (:attr:`Piece.object_id`): whatever splitting made of it at the previous
    state holds now, so it is not tried again.
    """
    for piece in pieces:
        for object_id in sorted(still):
            if where_it_stood(previous[object_id], piece.region, config.settled_iou):
                piece.object_id = object_id
                break


def where_it_stood(old: Region, region: Region, settled_iou: float) -> bool:
    """Whether ``region`` covers ``old`` to ``settled_iou``: the same object in place."""
    shared = overlap(old, region)
    return shared >= settled_iou * (old.area_px + region.area_px - shared)


def _revealed_of(
    part: npt.NDArray[np.bool_], kept: Sequence[npt.NDArray[np.bool_]], handled: Sequence[Region],
    revealed_share: float, box: tuple[slice, slice],
) -> int | None:
    """The index of the kept object a new part belongs to, when the part is what a handled
    object used to hide of it (the glass behind a carton taken away), else ``None``.

    The part must lie inside a handled object's old mask, be a small share of it, and
    touch the kept object. ``part`` and ``kept`` are crops of the frame's ``box``
    (:func:`_padded_box` of their region, which holds them grown by 2 px).
    """
    area = int(np.count_nonzero(part))
    hidden = any(
        np.count_nonzero(part & old.mask[box]) >= 0.8 * area  # inside, up to its ragged edge
        and area <= revealed_share * old.area_px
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


def rejoin_over_still(
    still: set[str],
    previous: dict[str, Region],
    pieces: Pieces,
    config: RejoinOverStillConfig,
) -> None:
    """Join again the regions a split of touching objects cut an unchanged object into.

    The waist split (``segment.split_touching``) knows nothing of the previous state: an
    object put down against one that did not change can be parted from it along another
    line, which leaves pieces of the old object in two regions, and then neither holds it
    (:func:`split_by_previous` cuts a region only by an old object it holds). Regions that
    together hold an unchanged object (``held_share``), each at least ``cut_share`` of it,
    and that touch (the split's one-pixel line between them, filled again inside the old
    object) are one region, which :func:`split_by_previous` then cuts by the old object.

    Args:
        still: ids of the previous objects unchanged since (:func:`still_objects`) that
            were recognised (an unknown region can be two things the split rightly parts).
        previous: the previous state's object regions by id.
        pieces: the new snapshot's pieces; those joined are replaced by their union (at
            the end).
        config: the shares.
    """
    for object_id in sorted(still):
        old = previous[object_id]
        regions = pieces.regions
        shares = [overlap(old, region) for region in regions]
        cut = [k for k, share in enumerate(shares) if share >= config.cut_share * old.area_px]
        if len(cut) < 2 or sum(shares[k] for k in cut) < config.held_share * old.area_px:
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
        pieces.replace(cut, [pieces.piece(joined, "rejoin_over_still", enclosing)])


_SQUARE_3 = np.ones((3, 3), np.uint8)


def split_by_previous(
    still: set[str],
    previous: dict[str, Region],
    pieces: Pieces,
    min_area_px: int,
    config: SplitByPreviousConfig,
) -> None:
    """Split regions where an object put down touches one that did not change.

    A region that holds an object of the previous state whose pixels are unchanged since
    then is cut into that object (its previous mask) and the rest, which is what the person
    changed: a new object placed against an old one becomes a region of its own. Two or
    more unchanged objects that now make one region (a shadow or a neighbour's edge joins
    them) stay apart as they were. What an object the person handled used to hide of an
    unchanged one goes to the unchanged one (:func:`_revealed_of`). A rest narrower than
    twice ``min_part_depth_px`` everywhere (a band left along an old object's edge) is
    no new object.

    Args:
        still: ids of the previous objects unchanged since (:func:`still_objects`).
        previous: the previous state's object regions by id.
        pieces: the new snapshot's pieces; a region cut is replaced by its parts, in place.
        min_area_px: smallest new part (px) kept.
        config: the shares and the sliver's depth.
    """
    if not previous:
        return
    out = []
    for piece in pieces:
        region = piece.region
        # every mask below lies in the region's box: worked in it (and 3 px around, where
        # the opening and the touch test reach), placed in the frame at the end
        box = _padded_box(region.bbox, region.mask.shape)
        kept_parts = []
        handled: list[Region] = []  # previous objects in the region that changed
        rest = None
        for object_id, old in previous.items():
            inside = overlap(old, region)
            if object_id not in still and inside > 0:
                handled.append(old)
            if inside < config.held_share * old.area_px or inside == region.area_px:
                continue
            if object_id in still:
                kept_parts.append(old.mask[box] & region.mask[box])
                rest = (region.mask[box] if rest is None else rest) & ~old.mask[box]
        if rest is None:
            out.append(piece)
            continue
        new_parts = []
        for part in _new_pieces(rest, min_area_px, config.min_part_depth_px):
            owner = _revealed_of(part, kept_parts, handled, config.revealed_share, box)
            if owner is None:
                new_parts.append(part)
            else:
                kept_parts[owner] |= part
        if not new_parts and len(kept_parts) < 2:
            out.append(piece)  # nothing new beside the old object: leave it whole
            continue
        fulls = []
        for part in kept_parts + new_parts:
            full = np.zeros_like(region.mask)
            full[box] = part
            fulls.append(full)
        out.extend(pieces.pieces(fulls, "split_by_previous", region.bbox))
    pieces.set_all(out)


def _padded_box(bbox: tuple[int, int, int, int], shape: tuple[int, ...]) -> tuple[slice, slice]:
    """A box ``(x, y, w, h)`` and 3 px more, within ``shape``: there the opening of
    :func:`_new_pieces` erodes as it would on the whole frame (zeros beyond the region).
    """
    return grown_box(bbox, 3, shape)


def _new_pieces(rest: npt.NDArray[np.bool_], min_area_px: int, min_depth_px: float
                ) -> list[npt.NDArray[np.bool_]]:
    """The pieces of what is left of a region (a crop, :func:`_padded_box`) once old objects
    are cut off that can be objects: after a 5 x 5 opening, at least ``min_area_px`` and
    not narrower than twice ``min_depth_px`` everywhere.
    """
    opened = cv2.morphologyEx(rest.astype(np.uint8), cv2.MORPH_OPEN, _SQUARE_5)
    count, labels, stats = components_with_stats(opened)
    depth = cv2.distanceTransform(opened, cv2.DIST_L2, 5)
    pieces = []
    for k in range(1, count):
        if stats[k, cv2.CC_STAT_AREA] < min_area_px:
            continue
        piece = labels == k
        if depth[piece].max() >= min_depth_px:
            pieces.append(piece)
    return pieces


def hidden_in_part(
    unchanged: npt.NDArray[np.bool_],
    previous: dict[str, Region],
    still: set[str],
    regions: Sequence[Region],
    min_area_px: int,
    config: PartlyHiddenConfig,
) -> dict[str, npt.NDArray[np.bool_]]:
    """The previous objects, not still, that an object put down now hides in part, with
    the part of each still seen.

    Such an object's pixels are unchanged to ``part_seen_share``, the rest covered:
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
        config: the shares and the sliver's depth.

    Returns:
        By id, the object's unchanged pixels (``bool`` (h, w), opened by 5 x 5, at least
        ``min_area_px``): what the object in front leaves of it.
    """
    hidden: dict[str, npt.NDArray[np.bool_]] = {}
    for object_id, old in previous.items():
        if object_id in still:
            continue
        if _unchanged_share(unchanged, old) < config.part_seen_share:
            continue
        region = next((r for r in regions
                       if config.held_share * old.area_px <= overlap(old, r) < r.area_px),
                      None)
        if region is None:
            continue
        box = _padded_box(region.bbox, region.mask.shape)
        rest = region.mask[box].copy()
        for other in previous.values():
            rest &= ~other.mask[box]
        changed = (old.mask[box] & ~unchanged[box]).astype(np.uint8)
        reach = cv2.dilate(changed, _SQUARE_5) > 0
        if not any((piece & reach).any()
                   for piece in _new_pieces(rest, min_area_px, config.min_part_depth_px)):

            continue
        seen = cv2.morphologyEx((old.mask[box] & unchanged[box]).astype(np.uint8),
                                cv2.MORPH_OPEN, _SQUARE_5)
        if cv2.countNonZero(seen) >= min_area_px:
            hidden[object_id] = np.zeros_like(old.mask)
            hidden[object_id][box] = seen > 0
    return hidden


def covered_objects(
    last_seen: dict[str, Region], regions: Sequence[Region], recognitions: Sequence[Recognition],
    config: HiddenBehindConfig, settled_iou: float,
) -> set[str]:
    """Ids of the objects whose last seen region the new regions of recognised objects cover
    (``cover_share``): something now stands in front of them (the cereal box put down
    before the bowl), so they may still be there. Not an object that one new region covers
    where it stood (:func:`where_it_stood`, ``settled_iou``): that is the object itself,
    seen under another label (an unknown cup recognised now, a plate with cereal in it
    taken for a bowl), with nothing in front of it; kept, it would be reported twice at
    one place.
    """
    known = [region for region, found in zip(regions, recognitions, strict=True)
             if found.label != UNKNOWN]
    return {
        object_id for object_id, old in last_seen.items()
        if not any(where_it_stood(old, region, settled_iou) for region in known)
        and sum(overlap(old, region) for region in known) >= config.cover_share * old.area_px
    }
