"""Object actions: the object list of a static state against the previous one.

REMOVE: at t-1, not at t. ADD: at t, not at t-1. MOVE: matched and displaced more than
``move_mm``, or lifted during the movement and put back. UNCHANGED: matched and still,
reported where it was put (its estimate when added or moved).
Objects of the first analysed state have no previous state: they are UNDETERMINED.
Objects keep an id (``cup#1``, ``cup#2``) for the whole session; same-label objects are
told apart by position (optimal assignment). An object that was removed and later comes
back (an ADD of a label last seen as REMOVE) gets its old id again: the milk carried off to
pour and put down elsewhere is still ``milk#1``. An object recognised under another label
where it stood (a plate with cereal in it taken for a bowl) is the same object, named by
the label it was recognised nearest as, while at least half of its last five recognitions
gave a label (``known_share``, ``known_window``), or one was well inside its object's
unknown distance (``sure_share``): an apple once taken for the cup, unknown since, is
unknown.
"""

from __future__ import annotations

import math
from collections import Counter, deque
from collections.abc import Collection, Sequence
from dataclasses import dataclass, field, replace
from enum import Enum

import numpy as np
from kitchenact_cli.state.assignment import linear_sum_assignment

from kitchenact_cli.config import ActionConfig
from kitchenact_cli.vision.geometry import box_gap
from kitchenact_cli.vision.recognise import UNKNOWN


class ActionKind(str, Enum):
    """What happened to an object since the previous static state."""

    ADD = "ADD"
    REMOVE = "REMOVE"
    MOVE = "MOVE"
    UNCHANGED = "UNCHANGED"
    UNDETERMINED = "UNDETERMINED"


@dataclass(frozen=True, slots=True)
class Detection:
    """A recognised object region of one static state.

    Attributes:
        label: recognised object name, or ``unknown``.
        distance: Bhattacharyya distance to the nearest enrolled view (0..1).
        x_mm, y_mm: footprint centre on the counter (mm, world frame).
        bbox: ``(x, y, w, h)`` in image px.
        centroid_px: the region's centroid in image px; when it moved less than
            ``still_px`` (config) the object stayed where it was (its mm estimate only jittered).
        limit: the unknown distance of the object it was recognised as (inf: not known,
            the recognition counts as sure: ``sure_share``).
    """

    label: str
    distance: float
    x_mm: float
    y_mm: float
    bbox: tuple[int, int, int, int]
    centroid_px: tuple[float, float] | None = None
    limit: float = math.inf


@dataclass(frozen=True, slots=True)
class ObjectState:
    """An object of a static state with its id and action (an ``events.jsonl`` entry).

    ``label`` is what is reported; ``name`` the label it was recognised nearest as, which
    the analysis of the next state goes on with (``label`` may be unknown where too few of
    its last recognitions gave one).
    """

    id: str
    label: str
    distance: float
    x_mm: float
    y_mm: float
    bbox: tuple[int, int, int, int]
    action: ActionKind
    name: str

    def to_json(self) -> dict[str, object]:
        """The ``events.jsonl`` object record."""
        return {
            "id": self.id,
            "label": self.label,
            "distance": round(self.distance, 4),
            "x_mm": round(self.x_mm, 1),
            "y_mm": round(self.y_mm, 1),
            "bbox": list(self.bbox),
            "action": self.action.value,
        }


@dataclass(slots=True)
class _Track:
    id: str
    detection: Detection
    # known_share, known_window, sure_share: when it is reported by its label
    config: ActionConfig
    # one recognition was within sure_share of its object's unknown distance
    sure: bool = False
    # the nearest each label was recognised (distance to its views), unknown left out
    nearest: dict[str, float] = field(default_factory=dict)
    # whether each of its last known_window recognitions gave a label
    recent: deque[bool] = field(default_factory=deque)
    # where the object was put (its estimate when added or moved): reported while it stays
    placed: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        self.recent = deque(maxlen=self.config.known_window)
        self.put(self.detection)

    def put(self, detection: Detection) -> None:
        """The object is (again) where ``detection`` places it."""
        self.placed = (detection.x_mm, detection.y_mm)

    @property
    def name(self) -> str:
        """The label it was recognised nearest as (its detection's, never recognised): which
        object it is, for matching it to the next state's detections."""
        if not self.nearest:
            return self.detection.label
        return min(self.nearest.items(), key=lambda item: (item[1], item[0]))[0]

    @property
    def label(self) -> str:
        """The label reported: its :attr:`name`, while enough of its last recognitions
        (``known_share`` of ``known_window``) gave a label or one was sure; otherwise
        unknown."""
        if self.nearest and not self.sure and (
                sum(self.recent) < self.config.known_share * len(self.recent)):
            return UNKNOWN
        return self.name

    def seen(self, detection: Detection) -> None:
        """One more recognition of the object: its label, if the nearest so far, names it;
        an unknown one counts against any label."""
        self.recent.append(detection.label != UNKNOWN)
        if detection.label == UNKNOWN:
            return
        self.sure |= detection.distance <= self.config.sure_share * detection.limit
        known = self.nearest.get(detection.label, math.inf)
        self.nearest[detection.label] = min(known, detection.distance)


def _holds(outer: tuple[int, int, int, int], inner: tuple[int, int, int, int], margin: int
           ) -> bool:
    """Box ``outer`` holds box ``inner`` (``(x, y, w, h)``) to ``margin`` px."""
    ox, oy, ow, oh = outer
    ix, iy, iw, ih = inner
    return (ix >= ox - margin and iy >= oy - margin
            and ix + iw <= ox + ow + margin and iy + ih <= oy + oh + margin)


def _gone_unknown(track: _Track, detection: Detection) -> bool:
    """A recognised object's detection that is unknown (the object gone unknown, if in
    place: ``same_place_px``).
    """
    return track.name != UNKNOWN and detection.label == UNKNOWN


def _still(before: Detection, after: Detection, still_px: float) -> bool:
    if before.centroid_px is None or after.centroid_px is None:
        return False
    shift = np.hypot(after.centroid_px[0] - before.centroid_px[0],
                     after.centroid_px[1] - before.centroid_px[1])
    return bool(shift < still_px)


class ObjectTracker:
    """Assigns ids and actions to the objects of successive static states."""

    def __init__(self, config: ActionConfig | None = None) -> None:
        self.config = config or ActionConfig()
        self._tracks: list[_Track] = []
        self._removed: dict[str, _Track] = {}  # id -> track, oldest removal first
        self._next_number: Counter[str] = Counter()
        self._first = True
        self._last: list[ObjectState] = []
        self._sources: list[int | None] = []

    @property
    def objects(self) -> list[ObjectState]:
        """The objects on the counter after the last update (action as last reported)."""
        return list(self._last)

    @property
    def sources(self) -> list[int | None]:
        """For each object of the last update (:attr:`objects`' order), the index of the
        detection it is; None for one kept unseen (hidden) or removed.
        """
        return list(self._sources)

    def positions(self) -> dict[str, tuple[float, float, tuple[int, int, int, int]]]:
        """Current objects by id: ``(x_mm, y_mm, bbox)``."""
        return {t.id: (t.detection.x_mm, t.detection.y_mm, t.detection.bbox) for t in self._tracks}

    def present(self) -> dict[str, tuple[str, float, float]]:
        """Objects on the counter after the last update: ``id -> (label, x_mm, y_mm)``."""
        return {t.id: (t.label, t.detection.x_mm, t.detection.y_mm) for t in self._tracks}

    def _new_id(self, label: str) -> str:
        self._next_number[label] += 1
        return f"{label}#{self._next_number[label]}"

    def update(
        self,
        detections: Sequence[Detection],
        lifted: Collection[str] = (),
        still: Collection[str] = (),
        hidden: Collection[str] = (),
        standing: Collection[int] = (),
    ) -> list[ObjectState]:
        """The object list of a new static state.

        Args:
            detections: the recognised regions of the state.
            lifted: ids of objects the motion stage saw lifted off the counter during the
                movement that just ended (counter visible where they stood).
            still: ids of objects whose pixels did not change since the previous state:
                matched (only to a region over their old box), they are UNCHANGED where
                they were, whatever a neighbour did to their region; unmatched (no region
                of theirs found this time), they stay, UNCHANGED where they were.
            hidden: ids of objects not lifted whose last place the state's regions now
                cover (another object stands in front of them): unmatched, they stay,
                UNCHANGED where they were, rather than REMOVE.
            standing: indices of detections whose pixels did not change since the previous
                state: unmatched, they were there unseen (part of another region, or
                missed), so they are UNCHANGED, not ADD.

        Returns:
            Every object now on the counter with its action, then the removed ones (at their
            last position) with REMOVE.
        """
        old = self._tracks
        pairs = self._match(old, detections, still)
        matched_old = {i for i, _ in pairs}
        matched_new = {j for _, j in pairs}
        states: list[ObjectState] = []
        sources: list[int | None] = []
        tracks: list[_Track] = []
        for i, j in pairs:
            track, detection = old[i], detections[j]
            before = track.detection
            named_as = track.name
            track.seen(detection)
            placing = detection  # placed by the height of its own label
            if ((track.id in still and track.id not in lifted)
                    or _still(before, detection, self.config.still_px)
                    or (_gone_unknown(track, detection) and track.id not in lifted)):
                detection = replace(detection, x_mm=before.x_mm, y_mm=before.y_mm)
            shift = float(np.hypot(detection.x_mm - before.x_mm, detection.y_mm - before.y_mm))
            # a region grown around its old box is the object filled or uncovered in place;
            # one shrunk inside it, the object partly hidden, or no longer joined by a
            # neighbour's pixels, in place
            in_place = (_holds(detection.bbox, before.bbox, self.config.grown_margin_px)
                        or _holds(before.bbox, detection.bbox, self.config.grown_margin_px))
            moved = (shift > self.config.move_mm and not in_place) or track.id in lifted
            track.detection = detection
            action = ActionKind.MOVE if moved else ActionKind.UNCHANGED
            if self._first:
                action = ActionKind.UNDETERMINED
            if action != ActionKind.UNCHANGED:
                track.put(detection)
            elif track.name != named_as:
                # named anew where it stood (its nearest recognition so far): placed again
                # by the new name's height, without having moved
                track.put(placing)
            tracks.append(track)
            states.append(self._state(track, action))
            sources.append(j)
        for j, detection in enumerate(detections):
            if j in matched_new:
                continue
            track = self._returning(detection) or _Track(
                self._new_id(detection.label), detection, self.config)
            track.seen(detection)
            track.put(detection)
            tracks.append(track)
            if self._first:
                action = ActionKind.UNDETERMINED
            else:
                action = ActionKind.UNCHANGED if j in standing else ActionKind.ADD
            states.append(self._state(track, action))
            sources.append(j)
        removed: list[ObjectState] = []
        for i, track in enumerate(old):
            if i in matched_old:
                continue
            if (track.id in hidden or track.id in still) and track.id not in lifted:
                tracks.append(track)
                states.append(self._state(track, ActionKind.UNCHANGED))
                sources.append(None)
                continue
            removed.append(self._state(track, ActionKind.REMOVE))
            self._removed[track.id] = track
            if len(self._removed) > self.config.removed_kept:
                del self._removed[next(iter(self._removed))]
        states.extend(removed)
        sources.extend([None] * len(removed))
        self._tracks = tracks
        self._sources = sources
        self._first = False
        self._last = states
        return states

    def _returning(self, detection: Detection) -> _Track | None:
        """The removed object of the detection's label nearest to it, back on the counter."""
        if detection.label == UNKNOWN:
            return None
        candidates = [t for t in self._removed.values() if t.name == detection.label]
        if not candidates:
            return None
        track = min(candidates, key=lambda t: np.hypot(t.detection.x_mm - detection.x_mm,
                                                       t.detection.y_mm - detection.y_mm))
        del self._removed[track.id]
        track.detection = detection
        return track

    @staticmethod
    def _state(track: _Track, action: ActionKind) -> ObjectState:
        # An object that stayed is reported where it was put: its later estimates move only
        # with what stands around it (a neighbour hiding part of it or joined to its
        # region). Matching goes on with each state's own estimate.
        d = track.detection
        x_mm, y_mm = track.placed
        return ObjectState(track.id, track.label, d.distance, x_mm, y_mm, d.bbox, action,
                           track.name)

    def _match(
        self, old: Sequence[_Track], new: Sequence[Detection], still: Collection[str] = ()
    ) -> list[tuple[int, int]]:
        if not old or not new:
            return []
        old_xy = np.array([[t.detection.x_mm, t.detection.y_mm] for t in old])
        new_xy = np.array([[d.x_mm, d.y_mm] for d in new])
        distance = np.linalg.norm(old_xy[:, None, :] - new_xy[None, :, :], axis=2)
        same_label = np.array([[t.name == d.label for d in new] for t in old])
        same_place = distance < self.config.same_place_mm
        # a recognised object seen under another label where it stood (gone unknown, or a
        # plate with cereal in it taken for a bowl): its mm estimate moves with the label's
        # height, its centroid does not
        relabelled = np.array([[t.name != UNKNOWN and d.label != t.name for d in new]
                               for t in old])
        if relabelled.any():
            old_px = np.array([t.detection.centroid_px or (np.nan, np.nan) for t in old], float)
            new_px = np.array([d.centroid_px or (np.nan, np.nan) for d in new], float)
            px = np.linalg.norm(old_px[:, None, :] - new_px[None, :, :], axis=2)
            same_place |= relabelled & (px < self.config.same_place_px)
        # same label first (an unknown region within reach); otherwise only an object in
        # the same place
        unmoved = np.array([t.id in still for t in old])[:, None]
        anywhere = np.array([t.name != UNKNOWN for t in old])[:, None] & ~unmoved
        # an object whose pixels did not change is where it was: only a region over its
        # old box is it
        over_box = np.array([[box_gap(t.detection.bbox, d.bbox) == 0 for d in new]
                             for t in old])
        near = (distance < self.config.max_match_mm) & (~unmoved | over_box)
        allowed = (same_label & (anywhere | near)) | same_place
        relabel_cost = np.where(same_label, 0.0, self.config.same_place_mm)
        cost = np.where(allowed, distance + relabel_cost, 1e9)
        rows, cols = linear_sum_assignment(cost)
        return [(int(i), int(j)) for i, j in zip(rows, cols, strict=True) if allowed[i, j]]
