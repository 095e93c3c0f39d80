"""The steps of a static state, each a small named function of the state's work, in one
registry (:data:`STEPS`); ``state.steps`` in the config gives their order and which run.

A step reads and changes the :class:`StateWork` of the state (its pieces, what is still
since the previous state, its detections); one that returns True dismisses the state (an
arm over the counter: no static state).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import numpy.typing as npt

from kitchenact_cli.calibration import CameraCalibration
from kitchenact_cli.config import AnalysisConfig
from kitchenact_cli.records import Frame
from kitchenact_cli.state import arms, consistency, joins, splits
from kitchenact_cli.state.actions import ActionKind, Detection, ObjectState
from kitchenact_cli.state.memory import StateMemory
from kitchenact_cli.state.pieces import Pieces
from kitchenact_cli.vision.geometry import (
    Region,
    box_gap,
    region_from_mask,
    without_rim_in_box,
)
from kitchenact_cli.vision.levels import at_levels
from kitchenact_cli.vision.position import Placing, footprints
from kitchenact_cli.vision.recognise import UNKNOWN, HistogramRecogniser, Recognition
from kitchenact_cli.vision.segment import Segmenter


@dataclass(frozen=True, slots=True)
class StateTools:
    """What a session's states are analysed with (built once per session).

    Attributes:
        segmenter: the objects of a snapshot against the empty counter.
        recogniser: the enrolled object models.
        separator: the colour splits' per-pixel scores of the models.
        calibration: the camera and the counter (positions in mm).
        heights_mm: object heights for the footprint estimate, by label.
        levels: per channel (B, G, R), what brings the session's levels to the
            enrollment's before the models' colours are compared (:mod:`..vision.levels`;
            None: nothing).
    """

    segmenter: Segmenter
    recogniser: HistogramRecogniser
    separator: splits.ColourSeparator
    calibration: CameraCalibration
    heights_mm: Mapping[str, float] = field(default_factory=dict)
    levels: npt.NDArray[np.float32] | None = None

    @classmethod
    def build(cls, config: AnalysisConfig, recogniser: HistogramRecogniser,
              calibration: CameraCalibration, background: npt.NDArray[np.uint8] | None = None,
              heights_mm: Mapping[str, float] | None = None) -> StateTools:
        """The tools of a session (``background``: the empty counter, None: learnt from the
        session's first static frames).
        """
        return cls(
            Segmenter(config.segment, calibration.pixels_to_counter, background),
            recogniser,
            splits.ColourSeparator(recogniser.models, config.histogram,
                                   config.segment.min_area_px, config.state.colour_scores),
            calibration, dict(heights_mm or {}))


@dataclass(slots=True, eq=False)
class StateWork:
    """One state under analysis: what the steps read and make.

    Attributes:
        frame: the snapshot.
        memory: what is kept of the states before.
        tools, config: what it is analysed with.
        pieces: its pieces (regions and their recognitions).
        unchanged: its pixels that look as in the previous snapshot (None: the first state,
            or ``still_objects`` off).
        previous: the last state's regions by id; of an object partly hidden, what is seen.
        unchanged_ids: the previous objects whose pixels did not change.
        still: those of them not lifted during the movement.
        partly_hidden: objects partly behind a new one: their pixels still seen.
        partial: the still objects where they stood that are seen in part (now, or since):
            they keep their label.
        arm_seen: an arm was seen before the splits (they and the joins do not run).
        detections: the pieces placed on the counter, in order.
        hidden: the objects standing behind others now.
        states: the objects with their actions.
    """

    frame: Frame
    memory: StateMemory
    tools: StateTools
    config: AnalysisConfig
    pieces: Pieces
    unchanged: npt.NDArray[np.bool_] | None = None
    previous: dict[str, Region] = field(default_factory=dict)
    unchanged_ids: set[str] = field(default_factory=set)
    still: set[str] = field(default_factory=set)
    partly_hidden: dict[str, npt.NDArray[np.bool_]] = field(default_factory=dict)
    partial: set[str] = field(default_factory=set)
    arm_seen: bool = False
    detections: list[Detection] = field(default_factory=list)
    hidden: set[str] = field(default_factory=set)
    states: list[ObjectState] = field(default_factory=list)
    _at_levels: npt.NDArray[np.uint8] | None = None

    def enrolled_bgr(self) -> npt.NDArray[np.uint8]:
        """The snapshot at the enrollment's levels (``tools.levels``): what the models'
        colours are compared with."""
        if self._at_levels is None:
            self._at_levels = at_levels(self.frame.bgr, self.tools.levels)
        return self._at_levels

    def recognise(self, regions: Sequence[Region], alone: Sequence[bool] | None = None,
                  refused: frozenset[str] | None = None) -> list[Recognition]:
        """The recognitions of regions of the snapshot (``alone``: nothing beside each can
        hide part of it; ``refused``: labels the texture test refused them as).
        """
        # each region's box of the frame and its mask there, as recognise_in_frame reads
        # them, without a full-frame mask of each region without its rim
        bgr = self.enrolled_bgr()
        crops = [(bgr[y : y + h, x : x + w], without_rim_in_box(r.mask, r.bbox), r.area_mm2)
                 for r in regions for x, y, w, h in [r.bbox]]
        return self.tools.recogniser.recognise_many(
            crops, alone, None if not refused else [refused] * len(regions))

    def recognise_parts(self, regions: Sequence[Region], refused: frozenset[str] | None
                        ) -> list[Recognition]:
        """The recognitions of parts of a region the texture test ``refused`` as some
        objects."""
        return self.recognise(regions, refused=refused)

    def joiner(self) -> joins.Joiner:
        """The joins' recognition, one-object and size tests."""
        recogniser = self.tools.recogniser
        return joins.Joiner(
            lambda regions: self.recognise(regions),
            fits_one=lambda union, label: recogniser.holds_one(
                union.area_px, union.area_mm2, label),
            size_gap=lambda region, label: recogniser.size_gap(
                region.area_px, region.area_mm2, label),
            unknown_distance=self.thresholds().__getitem__)

    def thresholds(self) -> dict[str, float]:
        """Each object's unknown distance, by label."""
        recogniser = self.tools.recogniser
        return dict(zip(recogniser.labels, recogniser.thresholds.tolist(), strict=True))


# --- before recognition: the snapshot's pieces, and what is as it was ---

def segment(work: StateWork) -> None:
    """The snapshot's objects against the empty counter (vision/segment.py)."""
    regions = work.tools.segmenter.segment(work.frame.bgr)
    work.pieces = Pieces.of_regions(regions, work.tools.segmenter.to_counter)


def still_objects(work: StateWork) -> None:
    """The previous objects whose pixels did not change since (exposure drift aside) are
    still there, as they were.
    """
    memory, section = work.memory, work.config.state.still_objects
    if memory.snapshot is None:
        return
    # the new regions' boxes too: an object found now where nothing changed was there before
    boxes = ([r.bbox for r in memory.regions.values()]
             + [piece.region.bbox for piece in work.pieces])
    work.unchanged = consistency.unchanged_pixels(work.frame.bgr, memory.snapshot, boxes,
                                                  section.unchanged_level)
    work.previous = dict(memory.regions)
    work.unchanged_ids = consistency.still_objects(work.unchanged, work.previous, section)
    work.still = work.unchanged_ids - memory.lifted


def partly_hidden(work: StateWork) -> None:
    """An object partly behind one put down in front of it is still there, as much as is
    seen of it.
    """
    if work.unchanged is None:
        return
    hidden = consistency.hidden_in_part(
        work.unchanged, work.memory.regions, work.unchanged_ids, work.pieces.regions,
        work.config.segment.min_area_px, work.config.state.partly_hidden)
    if hidden:
        work.partly_hidden = hidden
        work.unchanged_ids |= hidden.keys()
        work.previous.update({
            object_id: work.pieces.region(mask, work.previous[object_id].bbox)
            for object_id, mask in hidden.items()})
        work.still = work.unchanged_ids - work.memory.lifted


def rejoin_over_still(work: StateWork) -> None:
    """Regions the waist split cut a still, recognised object into are one again (an
    unknown region is no sure object: the split may have parted what it was).
    """
    if work.unchanged is None:
        return
    recognised = {state.id for state in work.memory.tracker.objects
                  if state.id in work.unchanged_ids and state.name != UNKNOWN}
    consistency.rejoin_over_still(recognised, work.previous, work.pieces,
                                  work.config.state.rejoin_over_still)


def split_by_previous(work: StateWork) -> None:
    """A region that holds a still object is cut into it and what the person changed."""
    if work.unchanged is None:
        return
    consistency.split_by_previous(work.unchanged_ids, work.previous, work.pieces,
                                  work.config.segment.min_area_px,
                                  work.config.state.split_by_previous)


def settled(work: StateWork) -> None:
    """A region that is a still object where it stood is that object: it is not split
    again, and, seen in part (now or since), it keeps its label.
    """
    if work.unchanged is None:
        return
    consistency.settle(work.still, work.previous, work.pieces, work.config.state.settled)
    work.partial = {piece.object_id for piece in work.pieces if piece.object_id is not None
                    and (piece.object_id in work.partly_hidden
                         or piece.object_id in work.memory.partial)}


def hand_in_view(work: StateWork) -> bool:
    """Dismiss the state when some tf hand is seen in the image."""
    return arms.hand_in_view(work.frame.hands, work.tools.calibration)


def skin_from_border(work: StateWork) -> bool:
    """Dismiss the state when a region from the image border shows an arm's skin (before
    recognition: a state this dismisses costs none). Skin counts only over a counter not
    of skin colour itself: over a wooden one an arm is told by its size instead
    (``arm_in_view``).
    """
    return arms.skin_from_border(work.frame.bgr, work.pieces.regions,
                                 work.config.state.skin.arm_skin_px,
                                 work.tools.segmenter.reference)


# --- recognition, the splits and the joins ---

def _alone(index: int, regions: Sequence[Region], gap_px: int) -> bool:
    """Nothing beside the region could hide part of it: no other region near its box, not
    cut by the image border.
    """
    region = regions[index]
    return not region.touches_border and all(
        box_gap(region.bbox, other.bbox) > gap_px
        for k, other in enumerate(regions) if k != index)


def recognise(work: StateWork) -> None:
    """Each piece against the enrolled objects. One with nothing beside it is judged as
    seen whole; so is a still object where it stood that stood alone at the previous
    state (it was seen whole then, and its pixels have not changed).
    """
    regions = work.pieces.regions
    gap = work.config.state.recognise.alone_gap_px
    before_ids = list(work.memory.regions)
    before = list(work.memory.regions.values())
    alone = [
        _alone(index, regions, gap) or (
            piece.object_id is not None
            and _alone(before_ids.index(piece.object_id), before, gap))
        for index, piece in enumerate(work.pieces)]
    for piece, found in zip(work.pieces, work.recognise(regions, alone), strict=True):
        piece.recognition = found


def _arm(work: StateWork) -> bool:
    return arms.arm_in_view(
        work.frame.bgr, work.pieces.regions, work.pieces.recognitions,
        arms.entry_sides(work.memory.arm_sides), work.tools.segmenter.sides_reached,
        work.config.state.arms, work.tools.segmenter.reference)


def arm_before_splits(work: StateWork) -> None:
    """An unknown region that is an arm (``arm_in_view``) stops the splits and joins: the
    arm dismisses the state whatever they would make of the rest.
    """
    work.arm_seen = _arm(work)


def colour_split(work: StateWork) -> None:
    """A piece far from every model split where different objects' colours hold parts of
    it, if its parts match better.
    """
    recogniser = work.tools.recogniser
    splits.colour_split(work.pieces, work.enrolled_bgr(), work.tools.separator,
                        work.recognise_parts, recogniser.threshold,
                        work.config.state.colour_split)


def pair_split(work: StateWork) -> None:
    """A piece far from every model that no colour split took, cut in two by the pair of
    its likeliest objects whose two parts are both recognised, each nearer its views.
    """
    recogniser = work.tools.recogniser
    splits.pair_split(work.pieces, work.enrolled_bgr(), work.tools.separator,
                      work.recognise_parts, recogniser.threshold, work.thresholds(),
                      work.config.state.pair_split)


def _join(name: str) -> Callable[[StateWork], None]:
    def run(work: StateWork) -> None:
        joins.JOIN_STEPS[name](work.pieces, work.joiner(), work.config.state)
    run.__doc__ = joins.JOIN_STEPS[name].__doc__
    return run


def keep_partial_labels(work: StateWork) -> None:
    """The part seen of an object partly hidden (now, or since) is too little to recognise
    it again (its pixels have not changed): it keeps its label.
    """
    if not work.partial:
        return
    reported = {state.id: state for state in work.memory.tracker.objects}
    for piece in work.pieces:
        if piece.object_id in work.partial:
            kept = reported[piece.object_id]
            piece.recognition = replace(piece.found, label=kept.name, distance=kept.distance)


def skin_of_joined(work: StateWork) -> bool:
    """Dismiss the state when the pieces the splits and joins made show an arm's skin from
    the border (pieces joined can show more skin together; skin over a counter not of
    skin colour, as in ``skin_from_border``).
    """
    made = work.pieces.made_after(MADE_BY_RECOGNITION)
    return arms.skin_from_border(work.frame.bgr, [piece.region for piece in made],
                                 work.config.state.skin.arm_skin_px,
                                 work.tools.segmenter.reference)


def arm_in_view(work: StateWork) -> bool:
    """Dismiss the state when an unknown region is an arm: a long sleeve from the border,
    or a hand mostly of skin (over a counter not of skin colour) reaching the side the
    session's arms come in from.
    """
    return _arm(work)


# --- the objects of the state ---

def position(work: StateWork) -> None:
    """Where each piece stands on the counter (mm), all placed in one go."""
    models = work.tools.recogniser.models.objects
    heights = work.tools.heights_mm
    placings = []
    # an object is placed as its heights were measured at enrollment: without its own
    # shadow where that was told apart in its views (and an unknown object always)
    apart = [piece.label not in models or models[piece.label].shadow_apart
             for piece in work.pieces]
    bodies = iter(work.tools.segmenter.without_own_shadows(
        work.frame.bgr, [p.region.mask for p, a in zip(work.pieces, apart, strict=True) if a]))
    masks = [next(bodies) if a else p.region.mask
             for p, a in zip(work.pieces, apart, strict=True)]
    for piece, body in zip(work.pieces, masks, strict=True):
        region, label = piece.region, piece.label
        model = models.get(label)
        # the region's own centroid where nothing was taken away (most pieces)
        centroid = (region.centroid_px if body is region.mask
                    else region_from_mask(body, None).centroid_px)
        placings.append(Placing(
            body, centroid, heights.get(label, 0.0),
            centre_height_mm=model.centre_height_mm if model is not None else None,
            centre_from_views=model is not None and model.centre_from_views,
            shown_share=(region.area_mm2 / model.area_mm2
                         if model is not None and model.area_mm2 > 0 else None)))
    places = footprints(work.tools.calibration, placings, work.frame.depth,
                        work.config.position)
    limits = work.thresholds()
    work.detections = [
        Detection(piece.found.label, piece.found.distance, *xy, piece.region.bbox,
                  piece.region.centroid_px, limits.get(piece.found.label, math.inf))
        for piece, xy in zip(work.pieces, places, strict=True)]


def hidden_behind(work: StateWork) -> None:
    """The objects whose last seen place the recognised pieces now cover stand behind them:
    they stay, where they were.
    """
    work.hidden = consistency.covered_objects(
        work.memory.last_seen(), work.pieces.regions, work.pieces.recognitions,
        work.config.state.hidden_behind, work.config.state.settled.settled_iou)


def track(work: StateWork) -> None:
    """Each piece given its object's id and action (state/actions.py); the memory moves on
    to this state.
    """
    memory, pieces = work.memory, work.pieces
    still_share = work.config.state.still_objects.still_share
    standing = (set() if work.unchanged is None else
                {j for j, piece in enumerate(pieces)
                 if consistency.is_unchanged(work.unchanged, piece.region, still_share)})
    last_seen = memory.last_seen()
    work.states = memory.tracker.update(work.detections, memory.lifted, work.still,
                                        work.hidden, standing)
    regions: dict[str, Region] = {}
    hidden: dict[str, Region] = {}
    for state, source in zip(work.states, memory.tracker.sources, strict=True):
        if state.action is ActionKind.REMOVE:
            continue
        if source is not None:
            pieces[source].object_id = state.id
            regions[state.id] = pieces[source].region
        elif state.id in work.hidden:
            hidden[state.id] = last_seen[state.id]
    memory.advance(work.frame.bgr, regions, hidden, work.partial)


@dataclass(frozen=True, slots=True)
class Step:
    """One step of a state.

    Attributes:
        name: its name in ``state.steps``.
        phase: 0 before recognition, 1 recognition, 2 the objects (a step runs after every
            step of an earlier phase).
        run: the step; True from it dismisses the state.
        settings: the config sections (``state.NAME``, or another stage's) it reads.
        timer: the stage of the run's timing it counts in (None: not timed).
        with_arm: it runs when an arm was seen before the splits.
        dismisses: it is a test that may dismiss the state.
    """

    name: str
    phase: int
    run: Callable[[StateWork], bool | None]
    settings: tuple[str, ...] = ()
    timer: str | None = None
    with_arm: bool = True
    dismisses: bool = False

    @property
    def purpose(self) -> str:
        """What the step is for (its docstring)."""
        return " ".join((self.run.__doc__ or "").split())


_STEPS = [
    Step("segment", 0, segment, ("segment",), "segment"),
    Step("still_objects", 0, still_objects, ("state.still_objects",), "segment"),
    Step("partly_hidden", 0, partly_hidden, ("state.partly_hidden",), "segment"),
    Step("rejoin_over_still", 0, rejoin_over_still, ("state.rejoin_over_still",), "segment"),
    Step("split_by_previous", 0, split_by_previous, ("state.split_by_previous",), "segment"),
    Step("settled", 0, settled, ("state.settled",), "segment"),
    Step("hand_in_view", 0, hand_in_view, dismisses=True),
    Step("skin_from_border", 0, skin_from_border, ("state.skin",), dismisses=True),
    Step("recognise", 1, recognise, ("state.recognise", "recognition"), "recognise"),
    Step("arm_before_splits", 1, arm_before_splits, ("state.arms",), "recognise"),
    Step("colour_split", 1, colour_split, ("state.colour_split", "state.colour_scores"),
         "recognise", with_arm=False),
    Step("pair_split", 1, pair_split, ("state.pair_split", "state.colour_scores"),
         "recognise", with_arm=False),
    *(Step(name, 1, _join(name), (f"state.{name}",) if name != "join_same_object_again"
           else ("state.join_same_object",), "recognise", with_arm=False)
      for name in joins.JOIN_STEPS),
    Step("keep_partial_labels", 1, keep_partial_labels, (), "recognise"),
    Step("skin_of_joined", 1, skin_of_joined, ("state.skin",), dismisses=True),
    Step("arm_in_view", 1, arm_in_view, ("state.arms",), dismisses=True),
    Step("position", 2, position, (), "position"),
    Step("hidden_behind", 2, hidden_behind, ("state.hidden_behind", "state.settled"),
         "actions"),
    Step("track", 2, track, ("actions", "state.still_objects"), "actions"),
]
STEPS: dict[str, Step] = {step.name: step for step in _STEPS}

# the steps that make pieces after the first skin test (what skin_of_joined looks at)
MADE_BY_RECOGNITION = frozenset(
    name for name, step in STEPS.items() if step.phase == 1 and not step.with_arm)
