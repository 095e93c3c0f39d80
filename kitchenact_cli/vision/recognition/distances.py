"""Distances between region descriptors and enrolled views (Bhattacharyya, area)."""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from kitchenact_cli.config import RecognitionConfig
from kitchenact_cli.vision.recognition.descriptors import EXTENDED_CUES, METHODS, Descriptor, _Cues
from kitchenact_cli.vision.recognition.models import ModelSet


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
