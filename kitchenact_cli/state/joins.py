"""Pieces of one object joined again.

A thin object (a spoon: a narrow handle and its bowl) falls apart into pieces that match
nothing alone, a shadow or a highlight cuts an object in two, a grey side lost to a grey
counter leaves a carton's top apart from its labelled side. Each join is a step of its
own (:data:`JOIN_STEPS`, in the order ``state.steps`` gives), a pass that joins a pair of
pieces at a time, until none is left, when their union is what the step asks for; the
joined pieces are replaced by their union (at the end).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from itertools import combinations

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.config import JoinNeckConfig, StateConfig
from kitchenact_cli.state.pieces import Piece, Pieces
from kitchenact_cli.vision.geometry import Region, box_gap, hull_candidates
from kitchenact_cli.vision.recognise import UNKNOWN, Recognition


@dataclass(frozen=True, slots=True)
class Joiner:
    """What the joins ask of the recognition.

    Attributes:
        recognise: the recognitions of the regions given.
        fits_one: whether a region is small enough to be one object of a label (None: any
            region is).
        size_gap: how far a region is in size from one object of a label (None: the
            farther pieces, which need it, are not joined).
        unknown_distance: each label's unknown distance (None: no unknown piece is taken
            for a piece of an object by its colours).
    """

    recognise: Callable[[Sequence[Region]], list[Recognition]]
    fits_one: Callable[[Region, str], bool] | None = None
    size_gap: Callable[[Region, str], float] | None = None
    unknown_distance: Callable[[str], float] | None = None

    def one(self, region: Region, label: str) -> bool:
        """Whether the region can be one object of the label (:attr:`fits_one`)."""
        return self.fits_one is None or self.fits_one(region, label)

    def by_colour(self, piece: Piece, label: str) -> bool:
        """Whether an unknown piece is, by its colours, the object of the label: nearest
        it and within its unknown distance, left unknown by what the piece alone shows (a
        spoon's handle, more elongated than any view of the whole spoon) or by another
        object nearly as near."""
        found = piece.recognition
        return (self.unknown_distance is not None and found is not None
                and found.label == UNKNOWN and found.nearest == label
                and found.distance <= self.unknown_distance(label))


def join_unknown_pairs(pieces: Pieces, joiner: Joiner, config: StateConfig) -> None:
    """Two unknown pieces that nearly touch are joined when their union is recognised."""
    _joined_pairs(
        pieces, joiner, "join_unknown_pairs", config.join_unknown_pairs.gap_px,
        joinable=lambda first, second: first.label == second.label == UNKNOWN,
        accept=lambda union, together, first, second: together.label != UNKNOWN)


def join_same_object(pieces: Pieces, joiner: Joiner, config: StateConfig,
                     made_by: str = "join_same_object") -> None:
    """Two pieces recognised as the same object (an object cut in two by a shadow or a
    highlight, a carton's top off its side) are joined when their union is that object,
    no farther from its views than the farther piece (a spoon's bowl alone can be nearer
    them than the whole spoon) and no larger than one: two such objects side by side stay
    apart.
    """
    _joined_pairs(
        pieces, joiner, made_by, config.join_same_object.gap_px,
        joinable=lambda first, second: first.label != UNKNOWN and first.label == second.label,
        accept=lambda union, together, first, second: (
            together.label == first.label
            and together.distance <= max(first.found.distance, second.found.distance)
            and joiner.one(union, together.label)))


def join_same_object_again(pieces: Pieces, joiner: Joiner, config: StateConfig) -> None:
    """What took in a far piece (:data:`FAR_JOINS`) is tried again with its other
    same-object pieces (a spoon's bowl and the top of its handle, then the handle's end),
    as :func:`join_same_object` does.
    """
    if pieces.made_after(FAR_JOINS):
        join_same_object(pieces, joiner, config, "join_same_object_again")


def join_chains(pieces: Pieces, joiner: Joiner, config: StateConfig) -> None:
    """Each chain of three or more unknown pieces, each near the next (an object cut at
    more than one neck: no two of its pieces are the object), is tried as a whole.
    """
    regions = pieces.regions
    unknown = [k for k, piece in enumerate(pieces) if piece.label == UNKNOWN]
    gone: set[int] = set()
    unions: list[Piece] = []
    for chain in _chains(regions, unknown, config.join_chains.gap_px):
        union = pieces.region(np.logical_or.reduce([regions[k].mask for k in chain]))
        together = joiner.recognise([union])[0]
        if together.label != UNKNOWN:
            gone.update(chain)
            unions.append(Piece(union, "join_chains", together))
    pieces.replace(gone, unions)


def join_far_piece(pieces: Pieces, joiner: Joiner, config: StateConfig) -> None:
    """An unknown piece and a recognised one farther apart (a white carton's top and its
    labelled side, the grey side between lost to a grey counter) are joined, as the filled
    convex hull of both, when that is the recognised object, nearer its views and no
    larger than one, nearer one in size than the recognised piece (an object seen whole
    does not take in a thing beside it), and the two lie apart (pieces cut from one region
    by a split stay as the split left them).
    """
    if joiner.size_gap is None:
        return
    section = config.join_far_piece
    _joined_pairs(
        pieces, joiner, "join_far_piece", section.gap_px,
        joinable=lambda first, second: (_one_known(first, second)
                                        and _apart(first.region, second.region,
                                                   section.apart_px)),
        accept=_rest_of_known(joiner, 0.0, by_size=True), joined_mask=_hull_of)


def join_thin_neck(pieces: Pieces, joiner: Joiner, config: StateConfig) -> None:
    """An unknown piece and a recognised one, or two recognised as the same object, apart
    and thin together (a spoon's bowl off its handle, the steel neck lost to the
    cleaning), are joined by a straight neck between their nearest points when that is
    the recognised object and no larger than one; beside an unknown piece whose colours
    are not that object's (nearest it, within its unknown distance: a handle unknown only
    for being thinner than the whole spoon's views), also no farther from its views than
    the recognised piece by more than the slack (the small piece adds little to the
    colours), whatever its size (a thin object's region is its shadow as much as itself).
    """
    if joiner.size_gap is None:
        return
    section = config.join_thin_neck
    one_known = _rest_of_known(joiner, section.distance_slack, by_size=False)

    def accept(union: Region, together: Recognition, first: Piece, second: Piece) -> bool:
        known = second if first.label == UNKNOWN else first
        other = first if known is second else second
        if not _same_known(first, second) and not joiner.by_colour(other, known.label):
            return one_known(union, together, first, second)
        # each piece alone can match the views far better than the spoon whole (its
        # bowl's colours alone, 0.007; the whole 0.09): the union need only be it, and one
        return together.label == known.label and joiner.one(union, known.label)

    _joined_pairs(
        pieces, joiner, "join_thin_neck", section.gap_px,
        joinable=lambda first, second: ((_one_known(first, second)
                                         or _same_known(first, second))
                                        and _thin_apart(first, second, section)),
        accept=accept,
        joined_mask=lambda a, b: _bridged(a, b, section.neck_px))


def join_unknown_neck(pieces: Pieces, joiner: Joiner, config: StateConfig) -> None:
    """Two unknown pieces, apart and thin together (a spoon's bowl and its handle, each too
    little of it to be recognised), are joined by the neck when that is an object no
    larger than one.
    """
    if joiner.size_gap is None:
        return
    section = config.join_unknown_neck
    _joined_pairs(
        pieces, joiner, "join_unknown_neck", section.gap_px,
        joinable=lambda first, second: (first.label == second.label == UNKNOWN
                                        and _thin_apart(first, second, section)),
        accept=lambda union, together, first, second: (
            together.label != UNKNOWN and joiner.one(union, together.label)),
        joined_mask=lambda a, b: _bridged(a, b, section.neck_px))


# the joins of a piece farther off (after them, what took one in is tried again)
FAR_JOINS = frozenset({"join_far_piece", "join_thin_neck", "join_unknown_neck"})

JOIN_STEPS: dict[str, Callable[[Pieces, Joiner, StateConfig], None]] = {
    "join_unknown_pairs": join_unknown_pairs,
    "join_same_object": join_same_object,
    "join_chains": join_chains,
    "join_far_piece": join_far_piece,
    "join_thin_neck": join_thin_neck,
    "join_unknown_neck": join_unknown_neck,
    "join_same_object_again": join_same_object_again,
}


def join_pieces(pieces: Pieces, joiner: Joiner, config: StateConfig | None = None) -> None:
    """Every join step of ``config.steps`` (the defaults: all), in its order."""
    config = config or StateConfig()
    for name in config.steps:
        if name in JOIN_STEPS:
            JOIN_STEPS[name](pieces, joiner, config)


_Accept = Callable[[Region, Recognition, Piece, Piece], bool]


def _rest_of_known(joiner: Joiner, slack: float, by_size: bool) -> _Accept:
    """The recognised object, nearer its views (give or take the slack), no larger than
    one, and (``by_size``) nearer one in size than the recognised piece.
    """
    size_gap = joiner.size_gap
    assert size_gap is not None

    def accept(union: Region, together: Recognition, first: Piece, second: Piece) -> bool:
        known = second if first.label == UNKNOWN else first
        return (together.label == known.label
                and together.distance < known.found.distance * (1.0 + slack)
                and joiner.one(union, known.label)
                and (not by_size or size_gap(union, known.label)
                     < size_gap(known.region, known.label)))
    return accept


def _one_known(first: Piece, second: Piece) -> bool:
    return (first.label == UNKNOWN) != (second.label == UNKNOWN)


def _same_known(first: Piece, second: Piece) -> bool:
    return first.label != UNKNOWN and first.label == second.label


def _thin_apart(first: Piece, second: Piece, section: JoinNeckConfig) -> bool:
    return (_elongated(first.region, second.region, section.thin_aspect)
            and _apart(first.region, second.region, section.apart_px))


def _joined_pairs(
    pieces: Pieces,
    joiner: Joiner,
    made_by: str,
    gap_px: int,
    joinable: Callable[[Piece, Piece], bool],
    accept: _Accept,
    joined_mask: Callable[[Region, Region], npt.NDArray[np.bool_]] | None = None,
) -> None:
    """Join, a pair at a time until none is left, the pieces within ``gap_px`` of each
    other that are ``joinable`` and whose union (or what ``joined_mask`` makes of the
    two) ``accept(union, its recognition, first, second)`` takes.
    """
    joined = True
    while joined:
        joined = False
        for i, j in combinations(range(len(pieces)), 2):
            first, second = pieces[i], pieces[j]
            if (box_gap(first.region.bbox, second.region.bbox) > gap_px
                    or not joinable(first, second)):
                continue
            mask = (first.region.mask | second.region.mask if joined_mask is None
                    else joined_mask(first.region, second.region))
            union = pieces.region(mask)
            together = joiner.recognise([union])[0]
            if accept(union, together, first, second):
                pieces.replace([i, j], [Piece(union, made_by, together)])
                joined = True
                break


def _apart(a: Region, b: Region, gap_px: int) -> bool:
    """No pixel of ``a`` lies within ``gap_px`` (chessboard distance) of one of ``b``."""
    x0 = max(min(a.bbox[0], b.bbox[0]) - gap_px, 0)
    y0 = max(min(a.bbox[1], b.bbox[1]) - gap_px, 0)
    x1 = max(a.bbox[0] + a.bbox[2], b.bbox[0] + b.bbox[2]) + gap_px
    y1 = max(a.bbox[1] + a.bbox[3], b.bbox[1] + b.bbox[3]) + gap_px
    grown = cv2.dilate(a.mask[y0:y1, x0:x1].astype(np.uint8),
                       np.ones((2 * gap_px + 1, 2 * gap_px + 1), np.uint8))
    return not bool(np.any(grown.astype(bool) & b.mask[y0:y1, x0:x1]))


def _elongated(a: Region, b: Region, thin_aspect: float) -> bool:
    """Whether the smallest rectangle enclosing both regions is ``thin_aspect`` times
    longer than wide.
    """
    x0, y0 = min(a.bbox[0], b.bbox[0]), min(a.bbox[1], b.bbox[1])
    x1 = max(a.bbox[0] + a.bbox[2], b.bbox[0] + b.bbox[2])
    y1 = max(a.bbox[1] + a.bbox[3], b.bbox[1] + b.bbox[3])
    union = a.mask[y0:y1, x0:x1] | b.mask[y0:y1, x0:x1]
    (_, (width, height), _) = cv2.minAreaRect(hull_candidates(union))
    return max(width, height) >= thin_aspect * max(min(width, height), 1.0)


def _outline(region: Region) -> npt.NDArray[np.intp]:
    """The region's outline points, full-frame px (n, 2)."""
    x, y, w, h = region.bbox
    contours, _ = cv2.findContours(region.mask[y : y + h, x : x + w].view(np.uint8),
                                   cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    return np.concatenate([c.reshape(-1, 2) for c in contours]) + (x, y)


def _bridged(a: Region, b: Region, neck_px: int) -> npt.NDArray[np.bool_]:
    """Two regions and a straight neck ``neck_px`` wide between their nearest points."""
    outline_a, outline_b = _outline(a), _outline(b)
    gaps = ((outline_a[:, None, :] - outline_b[None, :, :]) ** 2).sum(axis=2)
    i, j = np.unravel_index(int(np.argmin(gaps)), gaps.shape)
    neck = np.zeros(a.mask.shape, np.uint8)
    cv2.line(neck, (int(outline_a[i][0]), int(outline_a[i][1])),
             (int(outline_b[j][0]), int(outline_b[j][1])), 1, neck_px)
    return a.mask | b.mask | neck.view(bool)


def _hull_of(a: Region, b: Region) -> npt.NDArray[np.bool_]:
    """The filled convex hull of two regions."""
    return filled_hull(a.mask | b.mask)


def filled_hull(mask: npt.NDArray[np.bool_]) -> npt.NDArray[np.bool_]:
    """The mask and its filled convex hull."""
    mask = np.asarray(mask, bool)
    x, y, w, h = cv2.boundingRect(mask.view(np.uint8))
    points = hull_candidates(mask[y : y + h, x : x + w], (x, y))
    out = np.zeros(mask.shape, np.uint8)
    cv2.fillConvexPoly(out, cv2.convexHull(points), 1)
    return out.astype(bool) | mask


def _chains(regions: Sequence[Region], pieces: Sequence[int], gap_px: int) -> list[list[int]]:
    """The groups of three or more ``pieces`` (indices) linked by near boxes."""
    group = {i: i for i in pieces}

    def root(i: int) -> int:
        while group[i] != i:
            i = group[i]
        return i

    for i, j in combinations(pieces, 2):
        if box_gap(regions[i].bbox, regions[j].bbox) <= gap_px:
            group[root(j)] = root(i)
    members: dict[int, list[int]] = {}
    for i in pieces:
        members.setdefault(root(i), []).append(i)
    return [chain for chain in members.values() if len(chain) >= 3]

