"""The 1-NN recogniser: a region gets the label of the nearest enrolled view."""

from __future__ import annotations

import math
from collections.abc import Collection, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from kitchenact_cli.config import HistogramConfig, RecognitionConfig
from kitchenact_cli.records import UNKNOWN
from kitchenact_cli.errors import ConfigError, ModelError
from kitchenact_cli.vision.recognition.descriptors import (
    METHODS,
    Descriptor,
    DescriptorParams,
    _describe_cues,
    describe,
    elongation,
    texture_of,
)
from kitchenact_cli.vision.recognition.distances import (
    ViewTable,
    _method_distances,
    distance_matrix,
)
from kitchenact_cli.vision.recognition.models import (
    MethodStats,
    ModelSet,
    check_params,
    load_models,
)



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
        # per view, its object's most elongated view (NaN: not measured)
        most = {label: obj.elongation for label, obj in models.objects.items()}
        self._table_elongation = np.array([most[label] for label, _ in models.views()],
                                          np.float64)
        self._any_elongation = bool(np.isfinite(self._table_elongation).any())
        self.threshold = self._threshold()
        self.thresholds = self._object_thresholds()

    def _object_thresholds(self) -> npt.NDArray[np.float64]:
        """Each object's unknown distance, ``(n_objects,)``, in label order.

        From the object's own views (``views_own``, ``colour+``): ``perturbed_factor``
        times its ``perturbed`` distance from the enrollment (a dark or thin object, whose
        cues move far under another exposure, noise and compression, is recognised
        farther from its views than a bright box), at least ``spread_factor`` times the
        largest distance from one of its views to its nearest other view (a spoon seen
        flat and edge-on), and never beyond ``max_unknown``: a region far from every view
        is unknown whatever the object's statistics, and one object's spread opens no
        radius round the others.
        Otherwise (``colour``, or ``views_own`` off) at least :attr:`threshold`, the
        enrollment's default for every object, and ``unknown_factor`` times the spread.
        A set ``unknown_distance`` holds for every object.
        """
        n = len(self.labels)
        if self.config.unknown_distance is not None or not math.isfinite(self.threshold):
            return np.full(n, self.threshold)
        spread = self._view_spread()
        # colour stays the thesis' colour-histogram method; its rg histogram of white objects moves so far
        # under perturbation (bowl, plate: 0.8) that the rule would accept anything
        perturbed = np.array([
            self.models.objects[label].perturbed.get(self.method, 0.0) if self.extended else 0.0
            for label in self.labels
        ])
        cfg = self.config
        if self.extended and cfg.views_own and bool(np.all(perturbed > 0)):
            own = np.maximum(cfg.perturbed_factor * perturbed, cfg.spread_factor * spread)
            return np.minimum(own, cfg.max_unknown)
        return np.maximum.reduce([
            np.full(n, self.threshold),
            cfg.unknown_factor * spread,
            cfg.perturbed_factor * perturbed,
        ])

    def _view_spread(self) -> npt.NDArray[np.float64]:
        """Per object, the largest distance from one of its views to its nearest other
        view (leave-one-view-out; 0 for a single-view object)."""
        pairs = self.models.views()
        dist = distance_matrix(
            [v.descriptor for _, v in pairs], self._table, self.method, self.config
        )
        np.fill_diagonal(dist, np.inf)
        index = self._table.label_index
        same = index[:, None] == index[None, :]
        own = np.where(same, dist, np.inf).min(axis=1)  # inf for a single-view object
        spread = np.zeros(len(self.labels))
        np.maximum.at(spread, index, np.where(np.isfinite(own), own, 0.0))
        return spread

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
        return describe(bgr, mask, self.models.params, extended=self.extended, area_mm2=area_mm2,
                        config=self.config)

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
        area_px = np.array([d.area_px for d in descriptors], np.float64)
        area_mm2 = np.array([d.area_mm2 for d in descriptors], np.float64)
        raised = self._texture_refused(busy, area_px, area_mm2) | self._shape_refused(
            np.array([d.elongation for d in descriptors], np.float64), area_px, area_mm2)
        return self._decide(plain + self.config.busy_penalty * raised, plain, raised)

    def _whole(
        self, area_px: npt.NDArray[np.float64], area_mm2: npt.NDArray[np.float64], share: float
    ) -> npt.NDArray[np.bool_]:
        """``(m, n_views)``: regions at least ``share`` of each view's object's mean area
        (mm^2 when every area is known, else px)."""
        table = self._table
        if table.all_mm2 and bool(np.all(area_mm2 > 0)):
            return np.outer(area_mm2, 1.0 / table.object_area_mm2) >= share  # type: ignore[no-any-return]
        return np.outer(area_px, 1.0 / np.maximum(table.object_area_px, 1.0)) >= share  # type: ignore[no-any-return]

    def _shape_refused(
        self,
        elongation: npt.NDArray[np.float64],
        area_px: npt.NDArray[np.float64],
        area_mm2: npt.NDArray[np.float64],
    ) -> npt.NDArray[np.bool_]:
        """``colour+``: ``(m, n_views)``, the views of objects the regions are much more
        elongated than (``elongation_margin``), for regions at least ``elongation_whole``
        of the object's area: a knife is longer and thinner than every view of a spoon."""
        cfg = self.config
        limit = self._table_elongation * (1.0 + cfg.elongation_margin)
        with np.errstate(invalid="ignore"):  # NaN (not measured) is never beyond
            beyond = elongation[:, None] > limit[None, :]
        if not self.extended or cfg.elongation_margin <= 0 or not beyond.any():
            return np.zeros(beyond.shape, bool)
        return beyond & self._whole(area_px, area_mm2, cfg.elongation_whole)  # type: ignore[no-any-return]

    def _texture_refused(
        self,
        busy: npt.NDArray[np.float64],
        area_px: npt.NDArray[np.float64],
        area_mm2: npt.NDArray[np.float64],
        held: npt.NDArray[np.bool_] | None = None,
    ) -> npt.NDArray[np.bool_]:
        """``colour+``: ``(m, n_views)``, the views of objects the regions are much busier
        than (``busy_margin``), for regions at least half as large as the object's
        views (``busy_whole``) or ``held`` to them whatever their size."""
        table, cfg = self._table, self.config
        with np.errstate(invalid="ignore"):  # NaN (not measured) is never beyond
            beyond = np.subtract.outer(busy, table.busy) > cfg.busy_margin
        if not self.extended or not beyond.any():
            return np.zeros(beyond.shape, bool)
        whole = self._whole(area_px, area_mm2, cfg.busy_whole)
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
        shaped = self.extended and self._any_elongation and self.config.elongation_margin > 0
        if self.extended and (self._table.any_busy or shaped):
            busy, extent = np.array([texture_of(bgr, mask, self.config) for bgr, mask, _ in full],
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
            if shaped:
                raised |= self._shape_refused(
                    np.array([elongation(mask) for _, mask, _ in full], np.float64),
                    cues.areas_px, cues.areas_mm2)
            return self._decide(dist + self.config.busy_penalty * raised, dist, raised)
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
    to the nearest other object's view, and at most ``other_limit`` times the distance
    between the two most alike enrolled objects: one object with views far apart (a
    spoon seen edge-on) must not open the door to every distractor. Never below
    ``min_unknown``: two alike objects (a white bowl and a milk carton) must not close it
    on the frames of a session, which always sit farther from the views than that.
    """
    midpoint = 0.5 * (stats.own_max + stats.other_min)
    spread = max(cfg.unknown_factor * stats.own_max, midpoint)
    if math.isfinite(stats.other_min):
        spread = min(spread, max(cfg.other_limit * stats.other_min, cfg.min_unknown))
    return float(spread)
