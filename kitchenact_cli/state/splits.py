"""Touching objects of different colours split by histogram back-projection.

Two objects that touch make one foreground region, and its histogram matches neither. Each
pixel's colour cell is scored by every enrolled object's mean histogram (Swain and
Ballard's back-projection), the scores smoothed over a small window, and each pixel given
to the best object; where two or more objects each hold a large connected part, the region
is split along those parts and each part is recognised on its own (:func:`colour_split`).

White boxes standing together (milk and sugar) are explained by several objects almost
everywhere, so the per-pixel vote of all candidates scatters. For every pair of candidates
the region is also cut in two by which of the two explains each pixel better; the pair
whose two parts are both recognised, as those two different objects and each nearer its
views than the whole region is to any, is the split (:func:`pair_split`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from itertools import combinations

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.config import (
    ColourScoresConfig,
    ColourSplitConfig,
    HistogramConfig,
    PairSplitConfig,
)
from kitchenact_cli.state.pieces import Piece, Pieces
from kitchenact_cli.vision.geometry import Region, components_with_stats
from kitchenact_cli.vision.histogram import cell_indices
from kitchenact_cli.vision.recognise import UNKNOWN, ModelSet, Recognition


class ColourSeparator:
    """Splits regions of touching objects using the enrolled models' colours.

    Args:
        models: the enrolled objects (their views' rg histograms).
        histogram: the histogram parameters the models were built with.
        min_area_px: smallest part (px) kept as an object.
        config: the smoothing window and how many objects are scored.
    """

    def __init__(self, models: ModelSet, histogram: HistogramConfig, min_area_px: int,
                 config: ColourScoresConfig | None = None) -> None:
        self.config = config or ColourScoresConfig()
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
        by (worked out once per region).
        """
        x, y, w, h = region.bbox
        mask = region.mask[y : y + h, x : x + w]
        crop = bgr[y : y + h, x : x + w].reshape(-1, 3).astype(np.int32)
        cells = cell_indices(crop, self.histogram).reshape(h, w)
        # only the objects the region's colours make likeliest can hold a part of it
        counts = np.bincount(cells[mask], minlength=self._log_p.shape[1])
        candidates = np.argsort(self._log_p @ counts)[::-1][:self.config.candidates]
        scores = self._log_p[candidates][:, cells]  # (candidates, h, w)
        weight = mask.astype(np.float32)
        window = (self.config.window_px, self.config.window_px)
        norm = cv2.boxFilter(weight, -1, window, normalize=False) + 1e-6
        smoothed = np.stack([
            cv2.boxFilter(score * weight, -1, window, normalize=False) / norm
            for score in scores
        ])
        return smoothed

    def pair_splits(
        self,
        region: Region,
        smoothed: npt.NDArray[np.float32],
        pieces: Pieces,
        min_share: float,
    ) -> list[list[Piece]]:
        """The region cut in two for every pair of its likeliest objects (``smoothed``:
        :meth:`scores`), as new pieces of ``pieces``.

        Each pixel goes to the one of the two whose colours explain it better, and each
        side keeps its largest connected part. Only cuts whose two parts both hold
        ``min_share`` of the region (and ``min_area_px``) are returned, as
        ``[part_a, part_b]``.
        """
        x, y, w, h = region.bbox
        mask = region.mask[y : y + h, x : x + w]
        minimum = max(self.min_area_px, min_share * region.area_px)
        fulls = []
        for a, b in combinations(range(len(smoothed)), 2):
            first = mask & (smoothed[a] > smoothed[b])
            parts = [_largest(first), _largest(mask & ~first)]
            if any(part is None or np.count_nonzero(part) < minimum for part in parts):
                continue
            for part in parts:
                full = np.zeros_like(region.mask)
                full[y : y + h, x : x + w] = part
                fulls.append(full)
        made = pieces.pieces(fulls, "pair_split", region.bbox)
        return [made[k : k + 2] for k in range(0, len(made), 2)]

    def split(
        self,
        region: Region,
        smoothed: npt.NDArray[np.float32],
        pieces: Pieces,
        min_share: float,
    ) -> list[Piece]:
        """The region's parts where different objects hold them (``smoothed``:
        :meth:`scores`), as new pieces of ``pieces``; none when it is one object.
        """
        x, y, w, h = region.bbox
        mask = region.mask[y : y + h, x : x + w]
        best = np.argmax(smoothed, axis=0)
        keep: list[npt.NDArray[np.bool_]] = []
        kept_labels: list[int] = []
        minimum = max(self.min_area_px, min_share * region.area_px)
        # the labels present, in order (np.unique's; a count per label costs less)
        for label in np.flatnonzero(np.bincount(best[mask])):
            part = ((best == label) & mask).astype(np.uint8)
            count, components, stats = components_with_stats(part)
            for component in range(1, count):
                if stats[component, cv2.CC_STAT_AREA] >= minimum:
                    keep.append(components == component)
                    kept_labels.append(int(label))  # index into the candidates
        if len(set(kept_labels)) < 2:
            return []
        seeds = np.zeros((h, w), np.int32)
        for index, part in enumerate(keep):
            seeds[part] = index + 1
        # pixels in no kept part: the best-scoring kept object among its labels
        free = mask & (seeds == 0)
        choice = np.argmax(np.stack([smoothed[label] for label in kept_labels]), axis=0)
        seeds[free] = choice[free] + 1
        fulls = []
        for index in range(len(keep)):
            full = np.zeros_like(region.mask)
            full[y : y + h, x : x + w] = seeds == index + 1
            if full.any():
                fulls.append(full)
        return pieces.pieces(fulls, "colour_split", region.bbox)


def best_pair_split(
    cuts: Sequence[list[Piece]],
    found: Sequence[Recognition],
    whole: Recognition,
    thresholds: dict[str, float],
) -> tuple[list[Piece], list[Recognition]] | None:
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




def _largest(mask: npt.NDArray[np.bool_]) -> npt.NDArray[np.bool_] | None:
    """The largest 8-connected part of a mask (None when it is empty)."""
    count, labels, stats = components_with_stats(mask.astype(np.uint8))
    if count <= 1:
        return None
    return labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))



# recognitions of regions (``refused``: labels the texture test refused the whole as)
RecogniseParts = Callable[[Sequence[Region], frozenset[str] | None], list[Recognition]]


def split_candidate(piece: Piece, threshold: float, above: float) -> bool:
    """Whether a piece is tried for a split: no still object where it stood, and farther
    than ``above`` x ``threshold`` (the unknown distance) from every model.
    """
    return piece.object_id is None and piece.found.distance > above * threshold


def colour_scores(separator: ColourSeparator, bgr: npt.NDArray[np.uint8], piece: Piece
                  ) -> npt.NDArray[np.float32]:
    """The piece's colour scores (:meth:`ColourSeparator.scores`), worked out once."""
    if piece.colour_scores is None:
        piece.colour_scores = separator.scores(bgr, piece.region)
    return piece.colour_scores


def colour_split(
    pieces: Pieces, bgr: npt.NDArray[np.uint8], separator: ColourSeparator,
    recognise: RecogniseParts, threshold: float, config: ColourSplitConfig,
) -> None:
    """Each candidate piece (:func:`split_candidate`) split by all its likeliest objects'
    colours at once (:meth:`ColourSeparator.split`), in place, when its parts are as many
    different objects, each nearer its views than the whole piece. A part is not what the
    texture test refused the whole region as, whatever its size.
    """
    out: list[Piece] = []
    for piece in pieces:
        if split_candidate(piece, threshold, config.above):
            whole = piece.found
            parts = separator.split(piece.region, colour_scores(separator, bgr, piece), pieces,
                                    config.min_share)
            if len(parts) > 1:
                found = recognise([part.region for part in parts], whole.refused)
                if (len({f.label for f in found}) == len(parts)
                        and all(f.distance < whole.distance for f in found)):
                    for part, recognition in zip(parts, found, strict=True):
                        part.recognition = recognition
                    out.extend(parts)
                    continue
        out.append(piece)
    pieces.set_all(out)


def pair_split(
    pieces: Pieces, bgr: npt.NDArray[np.uint8], separator: ColourSeparator,
    recognise: RecogniseParts, threshold: float, thresholds: dict[str, float],
    config: PairSplitConfig,
) -> None:
    """Each candidate piece (:func:`split_candidate`) that no colour split made, cut in two
    by the best pair of its likeliest objects (:func:`best_pair_split`), in place.
    """
    out: list[Piece] = []
    for piece in pieces:
        if piece.made_by != "colour_split" and split_candidate(piece, threshold, config.above):
            whole = piece.found
            cuts = separator.pair_splits(piece.region, colour_scores(separator, bgr, piece),
                                         pieces, config.min_share)
            if cuts:
                found = recognise([part.region for cut in cuts for part in cut], whole.refused)
                pair = best_pair_split(cuts, found, whole, thresholds)
                if pair is not None:
                    for part, recognition in zip(*pair, strict=True):
                        part.recognition = recognition
                    out.extend(pair[0])
                    continue
        out.append(piece)
    pieces.set_all(out)
