"""The whole analysis of one session: frames in, per-frame and per-episode results out.

Per frame: motion. On each new static state: segment -> recognise -> position -> object
actions. Per frame again: activity scores. Results are written as they are produced
(``frames.jsonl`` and ``events.jsonl`` line by line, the rest atomically at the end), so an
interrupted run keeps what it finished.
"""

from __future__ import annotations

import logging
import time
from collections import Counter, defaultdict
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.state.actions import Detection, ObjectState, ObjectTracker
from kitchenact_cli.activity.scoring import ActivityScorer, Episode
from kitchenact_cli.outputs.annotate import Annotator
from kitchenact_cli.calibration import CameraCalibration
from kitchenact_cli.config import AnalysisConfig
from kitchenact_cli.errors import SourceError
from kitchenact_cli.functional.classify import FunctionalModel
from kitchenact_cli.functional.interaction import InteractionRecorder, points_in_image
from kitchenact_cli.vision.motion import MotionDetector, ReducedFrame
from kitchenact_cli.vision.position import Placing, footprints
from kitchenact_cli.activity.recipes import Recipe
from kitchenact_cli.vision.recognise import UNKNOWN, HistogramRecogniser, Recognition
from kitchenact_cli.records import Frame, HandPosition
from kitchenact_cli.outputs.results import JsonlWriter, write_json_atomic
from kitchenact_cli.outputs.results_mcap import ResultsMcap
from kitchenact_cli.vision.segment import (
    TILE_HALO_PX,
    Region,
    Segmenter,
    box_gap,
    counter_texture,
    exposure_gains,
    foreground_mask,
    match_exposure,
    region_from_mask,
    without_rim,
)
from kitchenact_cli.state.separate import (
    ColourSeparator,
    best_pair_split,
    hidden_in_part,
    is_unchanged,
    join_pieces,
    overlap,
    rejoined_over_still,
    settled_regions,
    split_by_previous,
    still_objects,
    unchanged_pixels,
    where_it_stood,
)
from kitchenact_cli.sources.base import FrameSource
from kitchenact_cli.sources.prefetch import prefetched

log = logging.getLogger("kitchenact")

# per frame, per moving frame tested for lifted objects (every other), per analysed state
STAGES = ("read", "motion", "lifted", "segment", "recognise", "position", "actions", "activity")

# An unknown region this large (px) entering from the border is an arm in a long sleeve.
ARM_AREA_PX = 6000
# A region from the border with this many skin-coloured pixels is an arm (and a hand has
# at least this many).
ARM_SKIN_PX = 200
# A hand cut off its sleeve is mostly skin: of the synth seeds' hands 0.43-0.79 of their
# regions, of the unknown regions of skin-coloured objects 0.19-0.41 (those above 0.35
# reach another side of the border than the arms').
HAND_SKIN_SHARE = 0.35

# An object counts as hidden behind others when their regions cover this share of its last
# seen region.
HIDDEN_COVER_SHARE = 0.9
# A region whose box is farther than this (px) from every other region's stands alone.
ALONE_GAP_PX = 6
# Regions farther than this share of the unknown threshold from every model are tried
# for a split into touching objects.
SPLIT_ABOVE = 0.4
# A tracked object counts as lifted when this share of its last region shows the counter
# in some frame of the movement (the counter is visible where it stood).
LIFTED_SHARE = 0.6
# the cheap pre-test of a lifted object: share of its pixels changed by this many levels
LIFT_CHANGE_LEVEL = 12
LIFT_CHANGE_SHARE = 0.3
# ... and share of its pixels within this many levels of the counter's colour
LIFT_COUNTER_LEVEL = 30
LIFT_COUNTER_SHARE = 0.45
# The lifted test looks at the object's whole last region, and at this share of it nearest
# its base on the counter.
BASE_SHARE = 0.35
# ... which counts as lifted when this share of it shows the counter (0.85 before the
# texture test below kept a hand of the counter's colour from passing for it)
LIFTED_BASE_SHARE = 0.7
# ... in this many tested frames in a row (the test runs on every other moving frame)
LIFT_FRAMES = 2
# Where the empty counter has a strong fine texture (LIFT_TEXTURE_LEVEL, see
# segment.counter_texture), a lifted object's place shows it again: when at least
# LIFT_TEXTURE_MIN_PX such pixels look like the counter but fewer than LIFT_TEXTURE_SHARE
# of them match its texture, what is there only has the counter's colour (a hand, an
# arm's shadow on a glass): no sign of a lift (the count of frames starts again).
LIFT_TEXTURE_LEVEL = 5.0
LIFT_TEXTURE_MIN_PX = 150
LIFT_TEXTURE_SHARE = 0.05
# A hand (its tf palm centre) covers this far (m) around it in the image: what shows there
# may be the hand, which can look like the counter (skin on a wooden counter)...
HAND_COVER_M = 0.06
# ... so the lifted test looks at the rest of the object's place, and waits for a later
# frame while less than this share of it is out of the hands' cover.
LIFT_UNCOVERED_SHARE = 0.5
# Of a see-through object (a glass: less than this share of its place unlike the counter
# in its snapshot, LIFT_COUNTER_LEVEL), the lifted test looks at those pixels only, its
# rim and edges: its inside shows the counter whether it stands there or not ...
SEE_THROUGH_SHARE = 0.5
# ... unless fewer than this share are (nothing to tell it by: the whole place).
SEE_THROUGH_MIN_SHARE = 0.1


@dataclass(frozen=True, slots=True)
class Resources:
    """What a session is analysed with, loaded once for a batch.

    Attributes:
        config: every setting.
        recogniser: the enrolled object models.
        recipes: the activities to score.
        calibration: the camera and the counter (positions in mm).
        heights_mm: object heights for the footprint estimate, by label.
        background: the empty counter, BGR, instead of the session's first frames.
        functional_model: classifies the objects' interaction strings (objects.json).
    """

    config: AnalysisConfig
    recogniser: HistogramRecogniser
    recipes: Sequence[Recipe]
    calibration: CameraCalibration
    heights_mm: dict[str, float] = field(default_factory=dict)
    background: npt.NDArray[np.uint8] | None = None
    functional_model: FunctionalModel | None = None


@dataclass(frozen=True, slots=True)
class SessionReport:
    """What a finished session produced."""

    session: str
    out_dir: Path
    fps: float
    frames: int
    states: int
    episodes: tuple[Episode, ...]
    objects: tuple[ObjectState, ...]
    timing_ms: dict[str, float]
    truncated: bool = False


class _Timer:
    def __init__(self) -> None:
        self.total: dict[str, float] = defaultdict(float)
        self.count: dict[str, int] = defaultdict(int)

    def add(self, stage: str, seconds: float) -> None:
        self.total[stage] += seconds
        self.count[stage] += 1

    def means_ms(self) -> dict[str, float]:
        return {
            stage: round(1000.0 * self.total[stage] / self.count[stage], 3)
            for stage in STAGES
            if self.count[stage]
        }


@dataclass(frozen=True, slots=True)
class _LiftGrid:
    """Every ``step``-th pixel of each object's last region (``step``: a 24th of its box's
    shorter side), the points the lifted test's cheap pre-tests read, all objects in one
    array: one gather from each frame tests them all.

    Attributes:
        ids: the objects, in the order of :attr:`SessionAnalyser._previous_regions`.
        owner: each point's object (index into ``ids``).
        rows, cols: the points in the image.
        flat: the points as indices of the frame's pixels in row order (``np.take`` on them
            gathers several times faster than indexing by rows and columns).
        seen: the points the test looks at (of a see-through object, not its inside).
        base: the points nearest where the object stands (``_base_pixels``).
        whole: the points of each object.
        snapshot: the state's frame at the points, ``uint8`` (n, 3).
        reference: the empty counter at the points, ``float32`` (n, 3).
        box_seen: per object, the pixels of its box the full test looks at
            (``_seen_pixels``; None: its whole region).
        box_base: per object, the pixels of its box nearest where it stands.
    """

    ids: tuple[str, ...]
    owner: npt.NDArray[np.intp]
    rows: npt.NDArray[np.intp]
    cols: npt.NDArray[np.intp]
    flat: npt.NDArray[np.intp]
    seen: npt.NDArray[np.bool_]
    base: npt.NDArray[np.bool_]
    whole: npt.NDArray[np.intp]
    snapshot: npt.NDArray[np.uint8]
    reference: npt.NDArray[np.float32]
    box_seen: tuple[npt.NDArray[np.bool_] | None, ...]
    box_base: tuple[npt.NDArray[np.bool_], ...]


class SessionAnalyser:
    """The stages of one session, fed frame by frame (bounded memory)."""

    def __init__(self, resources: Resources, fps: float) -> None:
        self.resources = resources
        cfg = resources.config
        self.motion = MotionDetector(cfg.motion)
        self.segmenter = Segmenter(
            cfg.segment, resources.calibration.pixels_to_counter, resources.background
        )
        self.tracker = ObjectTracker(cfg.actions)
        self.separator = ColourSeparator(
            resources.recogniser.models, cfg.histogram, cfg.segment.min_area_px
        )
        self.static_confirm = cfg.motion.static_window / fps
        self.scorer = ActivityScorer(resources.recipes, cfg.activity, fps, self.static_confirm)
        self.timer = _Timer()
        self.interaction = InteractionRecorder(
            resources.calibration, resources.heights_mm, cfg.functional
        )
        self._present: dict[str, tuple[str, float, float]] = {}
        self.states = 0
        self._lifted: set[str] = set()
        self._lift_gains: npt.NDArray[np.float32] | None = None
        self._lift_grid_cached: _LiftGrid | None = None
        # tested frames in a row that showed the counter at each object's place
        self._lift_streak: dict[str, int] = {}
        self._pending_first = resources.background is None
        self._previous_regions: dict[str, Region] = {}
        # the objects whose previous region is what another in front of them leaves seen
        self._partial: set[str] = set()
        # objects kept behind what stands in front of them: their last seen region
        self._hidden_regions: dict[str, Region] = {}
        self._previous_bgr: npt.NDArray[np.uint8] | None = None
        # how many of the movements so far covered each side of the frame
        self._arm_sides: Counter[str] = Counter()

    def feed(
        self, frame: Frame, reduced: ReducedFrame | None = None
    ) -> tuple[dict[str, object], dict[str, object] | None]:
        """Analyse one frame: its ``frames.jsonl`` record and, at a new static state, its
        ``events.jsonl`` record. ``reduced``: the motion detector's
        :meth:`~MotionDetector.prepare` of the frame, when the reader did it."""
        clock = time.perf_counter()
        update = self.motion.update(frame.bgr, reduced)
        self.timer.add("motion", time.perf_counter() - clock)
        event = None
        analyse = update.became_static
        if update.became_static:
            self._arm_sides.update(self.motion.covered_sides())
        if self._pending_first:
            # the reference of the empty counter: the first static frames of the session
            if not update.moving and not self.segmenter.ready:
                self.segmenter.learn(frame.bgr)
                analyse = self.segmenter.ready
            else:
                analyse = analyse and self.segmenter.ready
            if self.segmenter.ready:
                self._pending_first = False
        if update.moving and self._previous_regions and frame.index % 2 == 0:
            clock = time.perf_counter()
            self._check_lifted(frame.bgr, frame.hands)
            self.timer.add("lifted", time.perf_counter() - clock)
        if analyse and self.segmenter.ready and not update.moving:
            event = self._analyse_state(frame)
        self.interaction.update(
            frame, self._present, self._lifted if update.moving else (), update.moving
        )
        if event is not None:
            self._present = self.tracker.present()
        clock = time.perf_counter()
        score = self.scorer.update(frame.index, frame.t, update.moving, event)
        self.timer.add("activity", time.perf_counter() - clock)
        return score.to_record(), event

    def _check_lifted(
        self, bgr: npt.NDArray[np.uint8], hands: Sequence[HandPosition] = ()
    ) -> None:
        reference = self.segmenter.reference
        assert reference is not None
        grid = self._lift_grid()
        palms = self._palms_px(hands)
        # Two cheap tests on a sparse grid of every object's place before the full one, all
        # objects in one go: most of a lifted object's pixels have changed since its
        # snapshot (not so for an object the arm is nowhere near), and many look like the
        # counter again (not so while the arm only covers it). The hands' cover is tested
        # on the grid too.
        count = len(grid.ids)

        def per_object(points: npt.NDArray[np.bool_]) -> npt.NDArray[np.intp]:
            return np.bincount(grid.owner[points], minlength=count)

        uncovered, inside = grid.whole, grid.seen
        if len(palms):
            covered = np.zeros(len(grid.owner), bool)
            for u, v, radius in palms:
                columns, rows = grid.cols - u, grid.rows - v
                covered |= columns * columns + rows * rows <= radius * radius
            uncovered, inside = per_object(~covered), grid.seen & ~covered
        sample = np.take(bgr.reshape(-1, 3), grid.flat, axis=0)
        changed = _channel_max(cv2.absdiff(sample, grid.snapshot)) > LIFT_CHANGE_LEVEL
        inside_count, changed_count = per_object(inside), per_object(inside & changed)
        # of the inside points near the counter's colour, at the base, at the base and near;
        # once some object passed the change test
        counts: tuple[npt.NDArray[np.intp], ...] | None = None
        for index, object_id in enumerate(grid.ids):
            if object_id in self._lifted:
                continue
            streak = self._lift_streak.pop(object_id, 0)
            if uncovered[index] < LIFT_UNCOVERED_SHARE * grid.whole[index]:
                self._lift_streak[object_id] = streak  # not seen: no evidence either way
                continue
            if not inside_count[index] or (
                    changed_count[index] / inside_count[index] < LIFT_CHANGE_SHARE):
                continue
            if self._lift_gains is None:
                # exposure hardly drifts within one movement: the gains are found once
                self._lift_gains = exposure_gains(bgr, reference, stride=8)
            if counts is None:
                counter = grid.reference * self._lift_gains
                near = _channel_max(np.abs(sample - counter)) <= LIFT_COUNTER_LEVEL
                base_inside = inside & grid.base
                counts = (per_object(inside & near), per_object(base_inside),
                          per_object(base_inside & near))
            near_count, base_count, base_near_count = counts
            if near_count[index] / inside_count[index] < LIFT_COUNTER_SHARE and (
                    not base_count[index]
                    or base_near_count[index] / base_count[index] < LIFT_COUNTER_SHARE):
                continue
            region = self._previous_regions[object_id]
            x, y, w, h = region.bbox
            crop = foreground_mask(
                bgr[y : y + h, x : x + w], reference[y : y + h, x : x + w],
                self.resources.config.segment, self._lift_gains,
            )
            mask = region.mask[y : y + h, x : x + w]
            in_hand = _covered(palms, region.bbox)
            if in_hand is not None:
                mask = mask & ~in_hand
            seen = grid.box_seen[index]
            if seen is not None:
                mask = mask & seen
            counter_share = 1.0 - crop[mask].mean() if mask.any() else 0.0
            # lifted a hand's breadth, an object still covers most of its old image, but
            # not where it stood: the counter shows at its base
            base = grid.box_base[index] & mask
            base_share = 1.0 - crop[base].mean() if base.any() else 0.0
            if counter_share >= LIFTED_SHARE or base_share >= LIFTED_BASE_SHARE:
                if not self._counter_texture_shows(bgr, region.bbox, mask & ~crop):
                    continue
                # a hand passing over can look like the counter for a frame (skin on
                # wood); a lifted object leaves its place bare for longer
                if streak + 1 >= LIFT_FRAMES:
                    self._lifted.add(object_id)
                else:
                    self._lift_streak[object_id] = streak + 1

    def _lift_grid(self) -> _LiftGrid:
        """The lifted test's sparse grid (:class:`_LiftGrid`) of the last state's objects
        (one at least); built once per static state."""
        if self._lift_grid_cached is not None:
            return self._lift_grid_cached
        reference, snapshot = self.segmenter.reference, self._previous_bgr
        assert reference is not None and snapshot is not None
        gains = exposure_gains(snapshot, reference, stride=8)
        box_seen = [self._seen_pixels(region, gains) for region in self._previous_regions.values()]
        box_base = [self._base_pixels(object_id, region)
                    for object_id, region in self._previous_regions.items()]
        parts: list[tuple[np.ndarray, ...]] = []  # rows, cols, seen, base
        for region, seen, base in zip(self._previous_regions.values(), box_seen, box_base,
                                      strict=True):
            x, y, w, h = region.bbox
            step = max(1, min(w, h) // 24)
            on_grid = (slice(None, None, step), slice(None, None, step))
            rows, cols = np.nonzero(region.mask[y : y + h : step, x : x + w : step])
            parts.append((
                rows * step + y, cols * step + x,
                np.ones(len(rows), bool) if seen is None else seen[on_grid][rows, cols],
                base[on_grid][rows, cols],
            ))
        rows, cols, seen, base = (np.concatenate(column) for column in zip(*parts, strict=True))
        owner = np.repeat(np.arange(len(parts)), [len(part[0]) for part in parts])
        self._lift_grid_cached = _LiftGrid(
            ids=tuple(self._previous_regions), owner=owner, rows=rows, cols=cols,
            flat=rows * snapshot.shape[1] + cols, seen=seen, base=base,
            whole=np.bincount(owner, minlength=len(parts)),
            snapshot=snapshot[rows, cols], reference=reference[rows, cols],
            box_seen=tuple(box_seen), box_base=tuple(box_base),
        )
        return self._lift_grid_cached

    def _counter_texture_shows(
        self, bgr: npt.NDArray[np.uint8], bbox: tuple[int, int, int, int],
        counter_like: npt.NDArray[np.bool_],
    ) -> bool:
        """Whether what looks like the counter in the box shows its grain, where it has one.

        ``counter_like``: the box's pixels that pass the colour tests; skin or a carton on
        a wooden counter can, not the grain. True when too few of them lie where the
        empty counter has a strong texture (a plain counter, a small object).
        """
        x, y, w, h = bbox
        height, width = bgr.shape[:2]
        halo = TILE_HALO_PX
        x0, y0 = max(0, x - halo), max(0, y - halo)
        x1, y1 = min(width, x + w + halo), min(height, y + h + halo)
        reference = self.segmenter.reference
        assert reference is not None and self._lift_gains is not None
        ncc, strength = counter_texture(bgr[y0:y1, x0:x1], reference[y0:y1, x0:x1],
                                        self._lift_gains)
        inner = (slice(y - y0, y - y0 + h), slice(x - x0, x - x0 + w))
        telling = counter_like & (strength[inner] >= LIFT_TEXTURE_LEVEL)
        if np.count_nonzero(telling) < LIFT_TEXTURE_MIN_PX:
            return True
        agree = ncc[inner][telling] >= self.resources.config.segment.texture_ncc
        return bool(np.mean(agree) >= LIFT_TEXTURE_SHARE)

    def _base_pixels(self, object_id: str, region: Region) -> npt.NDArray[np.bool_]:
        """The pixels of the region's box (its mask) nearest where the object stands on the
        counter: the :data:`BASE_SHARE` of them farthest along the image direction from its
        top down to its base (the camera sees a standing object from above and aside)."""
        x, y, w, h = region.bbox
        mask = region.mask[y : y + h, x : x + w]
        where = self.tracker.positions().get(object_id)
        calibration = self.resources.calibration
        base = np.zeros_like(mask)
        if where is not None and mask.any():
            ends = calibration.counter_to_camera([where[:2], where[:2]], np.array([0.0, 100.0]))
            ends_px, _ = points_in_image(calibration, ends)
            if len(ends_px) == 2:
                down = ends_px[0] - ends_px[1]
                rows, cols = np.nonzero(mask)
                along = cols * down[0] + rows * down[1]
                base[rows, cols] = along >= np.quantile(along, 1.0 - BASE_SHARE)
        return base

    def _seen_pixels(
        self, region: Region, gains: npt.NDArray[np.float32]
    ) -> npt.NDArray[np.bool_] | None:
        """The pixels of the region's box the lifted test looks at: of a see-through object
        those unlike the counter in the snapshot (:data:`SEE_THROUGH_SHARE`; ``gains``:
        the snapshot's exposure gains), else None (the whole region)."""
        reference, snapshot = self.segmenter.reference, self._previous_bgr
        assert reference is not None and snapshot is not None
        x, y, w, h = region.bbox
        mask = region.mask[y : y + h, x : x + w]
        crop = snapshot[y : y + h, x : x + w]
        counter = match_exposure(crop, reference[y : y + h, x : x + w], gains)
        seen = mask & (_channel_max(np.abs(crop - counter)) > LIFT_COUNTER_LEVEL)
        share = np.count_nonzero(seen) / max(region.area_px, 1)
        return seen if SEE_THROUGH_MIN_SHARE <= share < SEE_THROUGH_SHARE else None

    def _palms_px(self, hands: Sequence[HandPosition]) -> npt.NDArray[np.float64]:
        """The hands in the image: ``(n, 3)`` rows of column, row and the radius (px) they
        cover (:data:`HAND_COVER_M`); the hands in front of the camera only
        (:func:`~kitchenact_cli.functional.interaction.points_in_image`)."""
        if not hands:
            return np.zeros((0, 3))  # most recordings carry no hands
        xyz = np.array([hand.xyz for hand in hands], np.float64).reshape(-1, 3)
        calibration = self.resources.calibration
        pixels, depth = points_in_image(calibration, xyz)
        return np.column_stack([pixels, calibration.K[0, 0] * HAND_COVER_M / depth])

    def _recognise(
        self, bgr: npt.NDArray[np.uint8], regions: list[Region],
        settled: Mapping[int, str] | None = None,
    ) -> tuple[list[Region], list[Recognition]]:
        """Recognise the regions; one that matches no model well is split by colour where
        touching objects make it, if its parts match better: by all its likeliest objects'
        colours at once, else in two by the best pair of them. A part is not what the texture
        test refused the whole region as, whatever its size. The ``settled`` regions (indices:
        still objects where they stood, with their ids) are not split, and one that stood
        alone at the previous state counts as alone still: it was seen whole then, and
        its pixels have not changed."""
        settled = settled or {}
        previous = list(self._previous_regions.values())
        recogniser = self.resources.recogniser

        def recognise(
            parts: Sequence[Region],
            alone: Sequence[bool] | None = None,
            refused: frozenset[str] | None = None,
        ) -> list[Recognition]:
            return recogniser.recognise_in_frame(
                bgr, [without_rim(r.mask, r.bbox) for r in parts], [r.bbox for r in parts],
                [r.area_mm2 for r in parts], alone,
                None if not refused else [refused] * len(parts),
            )

        found = recognise(regions, [
            _alone(region, regions) or (
                index in settled and _alone(self._previous_regions[settled[index]], previous))
            for index, region in enumerate(regions)])
        if self._arm_in_view(bgr, regions, found):
            # an arm dismisses the state whatever splits would make of the rest
            return regions, found
        thresholds = dict(zip(recogniser.labels, recogniser.thresholds.tolist(), strict=True))
        out_regions: list[Region] = []
        out_found: list[Recognition] = []
        for index, (region, recognition) in enumerate(zip(regions, found, strict=True)):
            if (index not in settled
                    and recognition.distance > SPLIT_ABOVE * recogniser.threshold):
                scores = self.separator.scores(bgr, region)
                parts = self.separator.split(region, scores, self.segmenter.to_counter)
                if len(parts) > 1:
                    part_found = recognise(parts, refused=recognition.refused)
                    labels = {p.label for p in part_found}
                    if len(labels) == len(parts) and all(
                        p.distance < recognition.distance for p in part_found
                    ):
                        out_regions.extend(parts)
                        out_found.extend(part_found)
                        continue
                cuts = self.separator.pair_splits(region, scores, self.segmenter.to_counter)
                if cuts:
                    pair = best_pair_split(
                        cuts, recognise([part for parts in cuts for part in parts],
                                        refused=recognition.refused),
                        recognition, thresholds,
                    )
                    if pair is not None:
                        out_regions.extend(pair[0])
                        out_found.extend(pair[1])
                        continue
            out_regions.append(region)
            out_found.append(recognition)
        return join_pieces(
            out_regions, out_found, recognise, self.segmenter.to_counter,
            fits_one=lambda union, label: recogniser.holds_one(
                union.area_px, union.area_mm2, label),
            size_gap=lambda region, label: recogniser.size_gap(
                region.area_px, region.area_mm2, label))

    def _hand_in_view(self, frame: Frame) -> bool:
        """Some hand of the frame projects into the image."""
        calibration = self.resources.calibration
        width, height = calibration.size
        for hand in frame.hands:
            x, y, z = hand.xyz
            if z <= 0:
                continue
            px, _ = cv2.projectPoints(np.array([[x, y, z]], np.float64), np.zeros(3),
                                      np.zeros(3), calibration.K, calibration.dist)
            u, v = px.reshape(2)
            if 0 <= u < width and 0 <= v < height:
                return True
        return False

    def _analyse_state(self, frame: Frame) -> dict[str, object] | None:
        timer = self.timer
        clock = time.perf_counter()
        regions = self.segmenter.segment(frame.bgr)
        still: set[str] = set()
        settled: dict[int, str] = {}
        partly_hidden: dict[str, npt.NDArray[np.bool_]] = {}
        unchanged = None
        if self._previous_bgr is not None:
            # the new regions' boxes too: an object found now where nothing changed was
            # there before
            boxes = [r.bbox for r in self._previous_regions.values()] + [r.bbox for r in regions]
            unchanged = unchanged_pixels(frame.bgr, self._previous_bgr, boxes)
            previous = self._previous_regions
            unchanged_ids = still_objects(unchanged, previous)
            min_area_px = self.resources.config.segment.min_area_px
            # an object partly behind one put down in front of it: still, as much as is seen
            partly_hidden = hidden_in_part(
                unchanged, previous, unchanged_ids, regions, min_area_px)
            if partly_hidden:
                unchanged_ids |= partly_hidden.keys()
                previous = {**previous, **{
                    object_id: region_from_mask(mask, self.segmenter.to_counter,
                                                previous[object_id].bbox)
                    for object_id, mask in partly_hidden.items()}}
            still = unchanged_ids - self._lifted
            # an unknown region is no sure object: the split may have parted what it was
            recognised = {state.id for state in self.tracker.objects
                          if state.id in unchanged_ids and state.label != UNKNOWN}
            regions = rejoined_over_still(
                recognised, previous, regions, self.segmenter.to_counter)
            regions = split_by_previous(
                unchanged_ids, previous, regions, self.segmenter.to_counter, min_area_px,
            )
            settled = settled_regions(still, previous, regions)
        timer.add("segment", time.perf_counter() - clock)

        # a pause with the arm still over the counter is no static state: no object is
        # analysed while a hand may cover it. The tests that need no recognition come
        # first, so a state they dismiss costs none.
        if self._hand_in_view(frame) or _skin_from_border(frame.bgr, regions):
            return None
        tested = {id(region) for region in regions}
        # the part seen of an object partly hidden (now, or since) is too little to
        # recognise it again (its pixels have not changed): it keeps its label
        partial = {object_id for object_id in settled.values()
                   if object_id in partly_hidden or object_id in self._partial}
        reported = {state.id: state for state in self.tracker.objects} if partial else {}
        kept_labels = {id(regions[index]): reported[object_id]
                       for index, object_id in settled.items() if object_id in partial}
        clock = time.perf_counter()
        regions, recognitions = self._recognise(frame.bgr, regions, settled)
        recognitions = [
            replace(found, label=kept_labels[id(region)].label,
                    distance=kept_labels[id(region)].distance)
            if id(region) in kept_labels else found
            for region, found in zip(regions, recognitions, strict=True)]
        timer.add("recognise", time.perf_counter() - clock)
        # the skin test on the regions recognition made: pieces it joined can show more
        # skin together; the arm's test on all of them (recognition returns the regions as
        # they were when its own test found an arm, and splits can leave a hand unknown)
        made = [region for region in regions if id(region) not in tested]
        if _skin_from_border(frame.bgr, made) or self._arm_in_view(frame.bgr, regions,
                                                                    recognitions):
            return None

        clock = time.perf_counter()
        places = self._positions(regions, recognitions, frame)
        detections = [
            Detection(rec.label, rec.distance, *xy, region.bbox, region.centroid_px)
            for region, rec, xy in zip(regions, recognitions, places, strict=True)
        ]
        timer.add("position", time.perf_counter() - clock)

        clock = time.perf_counter()
        last_seen = {**self._hidden_regions, **self._previous_regions}
        hidden = covered_objects(last_seen, regions, recognitions)
        standing = (set() if unchanged is None else
                    {j for j, region in enumerate(regions) if is_unchanged(unchanged, region)})
        states = self.tracker.update(detections, self._lifted, still, hidden, standing)
        self._lifted = set()
        self._lift_gains = None
        self._lift_grid_cached = None
        self._lift_streak = {}
        self._previous_regions = {}
        self._partial = partial
        self._hidden_regions = {}
        self._previous_bgr = frame.bgr
        by_bbox = {r.bbox: r for r in regions}
        for state in states:
            if state.action.value == "REMOVE":
                continue
            region = by_bbox.get(state.bbox)
            if region is not None:
                self._previous_regions[state.id] = region
            elif state.id in hidden:
                self._hidden_regions[state.id] = last_seen[state.id]
        timer.add("actions", time.perf_counter() - clock)
        self.states += 1
        return {
            "frame": frame.index,
            "t": round(frame.t, 4),
            "objects": [s.to_json() for s in states],
        }

    def _arm_in_view(
        self, bgr: npt.NDArray[np.uint8], regions: Sequence[Region],
        recognitions: Sequence[Recognition],
    ) -> bool:
        """Whether an unknown region is an arm (then the state is no static state).

        A large unknown region from the image border is an arm in a long sleeve. So is an
        unknown hand, mostly skin, whose changed area (shadows included) reaches the
        border where the session's arms come in (the side its movements covered most
        often): its sleeve has the counter's colour, and the segmentation took it for
        shadow.
        """
        most = max(self._arm_sides.values(), default=0)
        entry = {side for side, count in self._arm_sides.items() if count == most}
        for region, recognition in zip(regions, recognitions, strict=True):
            if recognition.label != UNKNOWN:
                continue
            if region.touches_border and region.area_px >= ARM_AREA_PX:
                return True
            if entry and not region.touches_border:
                skin = skin_pixels(bgr, region)
                if (skin >= ARM_SKIN_PX and skin >= HAND_SKIN_SHARE * region.area_px
                        and entry & self.segmenter.sides_reached(region)):
                    return True
        return False

    def _positions(
        self, regions: Sequence[Region], recognitions: Sequence[Recognition], frame: Frame
    ) -> list[tuple[float, float]]:
        """Where each recognised region stands (counter mm), all placed in one go."""
        models = self.resources.recogniser.models.objects
        placings = []
        for region, recognition in zip(regions, recognitions, strict=True):
            model = models.get(recognition.label)
            placings.append(Placing(
                region.mask, region.centroid_px,
                self.resources.heights_mm.get(recognition.label, 0.0),
                centre_height_mm=model.centre_height_mm if model is not None else None,
                shown_share=(region.area_mm2 / model.area_mm2
                             if model is not None and model.area_mm2 > 0 else None)))
        return footprints(self.resources.calibration, placings, frame.depth)

    def last_masks(self) -> dict[str, npt.NDArray[np.bool_]]:
        """Full-frame masks of the last analysed state's objects, by id."""
        return {object_id: r.mask for object_id, r in self._previous_regions.items()}

    def finish(self) -> tuple[Episode, ...]:
        """Close the last episode."""
        return self.scorer.finish()


def analyse(
    source: FrameSource,
    resources: Resources,
    out_dir: Path,
    progress: Callable[[int], None] | None = None,
    video: bool = False,
    mcap: bool = False,
    read_ahead: bool = True,
) -> SessionReport:
    """Run one session through the pipeline and write its results into ``out_dir``.

    Args:
        source: the opened recording.
        resources: models, recipes, calibration, config.
        out_dir: the session's result folder (created).
        progress: called with the number of frames done, now and then.
        video: also write ``annotated.mp4`` (objects and scores drawn on every frame).
        mcap: also write ``results.mcap`` (images, annotations, scores for Foxglove).
        read_ahead: decode the next frames on a reader thread while this one is analysed
            (False: on this thread, one after the other; the same results).

    Raises:
        SourceError: the recording holds no frame at all.
    """
    info = source.info()
    out_dir.mkdir(parents=True, exist_ok=True)
    analyser = SessionAnalyser(resources, info.fps)
    annotator = (
        Annotator(out_dir / "annotated.mp4", info.fps, (info.width, info.height),
                  [r.name for r in resources.recipes])
        if video else None
    )
    results_mcap = (
        ResultsMcap(out_dir / "results.mcap", (info.width, info.height), resources.calibration,
                    [r.name for r in resources.recipes])
        if mcap else None
    )
    frames = 0
    read_clock = time.perf_counter()
    try:
        with JsonlWriter(out_dir / "frames.jsonl") as frame_lines, JsonlWriter(
            out_dir / "events.jsonl"
        ) as event_lines:
            stream = motion_stream(source.frames(), analyser.motion, read_ahead)
            for frame, reduced in stream:
                analyser.timer.add("read", time.perf_counter() - read_clock)
                record, event = analyser.feed(frame, reduced)
                frame_lines.write(record)
                if event is not None:
                    event_lines.write(event)
                if annotator is not None:
                    if event is not None:
                        annotator.state(event, analyser.last_masks())
                    annotator.frame(frame.bgr, record)
                if results_mcap is not None:
                    results_mcap.frame(frame, record, event,
                                       analyser.last_masks() if event is not None else None)
                frames += 1
                if progress is not None and frames % 10 == 0:
                    progress(frames)
                read_clock = time.perf_counter()
    finally:
        # an interrupted run keeps a valid video and MCAP of what it did analyse
        if annotator is not None:
            annotator.close()
        if results_mcap is not None:
            results_mcap.close()
    if frames == 0:
        raise SourceError(
            f"{source.path}: the recording holds no colour frame (empty, or --start/--end "
            "outside it); check the file and the time range"
        )
    episodes = analyser.finish()
    timing = analyser.timer.means_ms()
    report = SessionReport(
        session=out_dir.name,
        out_dir=out_dir,
        fps=info.fps,
        frames=frames,
        states=analyser.states,
        episodes=episodes,
        objects=tuple(analyser.tracker.objects),
        timing_ms=timing,
        truncated=frames < info.frames,
    )
    if analyser.interaction.hands_seen:
        write_json_atomic(out_dir / "objects.json",
                          objects_record(analyser.interaction, resources.functional_model))
    write_json_atomic(
        out_dir / "activities.json",
        {
            "session": report.session,
            "fps": round(report.fps, 6),  # a rate from stamps: 15.000000000084842 says 15
            "frames": report.frames,
            "episodes": [e.to_record() for e in episodes],
            "timing_ms": timing,
            "static_confirm_s": round(analyser.static_confirm, 6),
        },
    )
    return report


def motion_stream(
    frames: Iterator[Frame], motion: MotionDetector, read_ahead: bool = True
) -> Iterator[tuple[Frame, ReducedFrame | None]]:
    """Each frame with its motion detector's reduced images (None: not made yet).

    :meth:`MotionDetector.update` makes what is missing. Read ahead, decoding the next
    frames overlaps the analysis of this one, and reducing a frame for the motion test goes
    to the reader while it is ahead, else to the analysis.
    """
    stream = _unreduced(frames)
    if not read_ahead:
        return stream
    return prefetched(stream, prepare=lambda item: (item[0], motion.prepare(item[0].bgr)))


def _unreduced(frames: Iterator[Frame]) -> Iterator[tuple[Frame, ReducedFrame | None]]:
    """Each frame, its motion detector's reduced images not made yet; the source closed at
    the end (also when the consumer stops early)."""
    try:
        for frame in frames:
            yield frame, None
    finally:
        close = getattr(frames, "close", None)
        if close is not None:
            close()


def objects_record(
    interaction: InteractionRecorder, model: FunctionalModel | None
) -> dict[str, object]:
    """``objects.json``: each object's interaction string and, with a model, its class."""
    strings = interaction.strings()
    classes = model.predict([s for _, s in strings.values()]) if model is not None else []
    objects = []
    for k, (object_id, (label, string)) in enumerate(strings.items()):
        objects.append({
            "id": object_id, "label": label, "string": string,
            "functional_class": classes[k] if classes else None,
        })
    return {"objects": objects}


def _alone(region: Region, regions: Sequence[Region]) -> bool:
    """Nothing beside the region could hide part of it: no other region near its box, not
    cut by the image border."""
    return not region.touches_border and all(
        box_gap(region.bbox, other.bbox) > ALONE_GAP_PX for other in regions if other is not region
    )


def _covered(palms: npt.NDArray[np.float64], bbox: tuple[int, int, int, int]
             ) -> npt.NDArray[np.bool_] | None:
    """The pixels of the box ``(x, y, w, h)`` that the hands (:meth:`_palms_px`) cover;
    None when no hand reaches into it."""
    x, y, w, h = bbox
    covered = None
    for u, v, radius in palms:
        if u + radius < x or u - radius >= x + w or v + radius < y or v - radius >= y + h:
            continue
        columns = np.arange(x, x + w, dtype=np.float64)[None, :] - u
        rows = np.arange(y, y + h, dtype=np.float64)[:, None] - v
        disc = columns * columns + rows * rows <= radius * radius
        covered = disc if covered is None else covered | disc
    return covered


def _channel_max(image: npt.NDArray[np.generic]) -> npt.NDArray[np.generic]:
    # numpy's max over a short last axis is slow; three slices are not
    return np.maximum(np.maximum(image[..., 0], image[..., 1]), image[..., 2])


def covered_objects(
    last_seen: dict[str, Region], regions: Sequence[Region], recognitions: Sequence[Recognition]
) -> set[str]:
    """Ids of the objects whose last seen region the new regions of recognised objects cover
    (:data:`HIDDEN_COVER_SHARE`): something now stands in front of them (the cereal box put
    down before the bowl), so they may still be there. Not an object that one new region
    covers where it stood (``separate.where_it_stood``): that is the object itself, seen
    under another label (an unknown cup recognised now, a plate with cereal in it taken for
    a bowl), with nothing in front of it; kept, it would be reported twice at one place."""
    known = [region for region, found in zip(regions, recognitions, strict=True)
             if found.label != UNKNOWN]
    return {
        object_id for object_id, old in last_seen.items()
        if not any(where_it_stood(old, region) for region in known)
        and sum(overlap(old, region) for region in known) >= HIDDEN_COVER_SHARE * old.area_px
    }


def _skin_from_border(bgr: npt.NDArray[np.uint8], regions: Sequence[Region]) -> bool:
    """A region from the image border shows an arm's skin (:data:`ARM_SKIN_PX`)."""
    return any(region.touches_border and skin_pixels(bgr, region) >= ARM_SKIN_PX
               for region in regions)


def skin_pixels(bgr: npt.NDArray[np.uint8], region: Region) -> int:
    """Skin-coloured pixels of a region (YCrCb box of Chai and Ngan, 1999)."""
    x, y, w, h = region.bbox
    crop = cv2.cvtColor(bgr[y : y + h, x : x + w], cv2.COLOR_BGR2YCrCb)
    skin = cv2.inRange(crop, (40, 135, 85), (255, 175, 130)) > 0
    return int(np.count_nonzero(skin & region.mask[y : y + h, x : x + w]))


