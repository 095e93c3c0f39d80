"""Hand-object interaction: each object's distance to the nearest hand, frame by frame.

Pieropan et al. (2013) describe an object by how the hands treat it: per frame I idle (d >= D1),
A approaching, L leaving (d < D1, getting closer or farther), C close (d < D2), U in use
(d < D2 while the object moves). d_t is the 3-D distance from the closest hand (tf, in the
camera frame) to the object, an upright segment from the counter to its height at its
counter position. Objects are known from the static states; while one is lifted (the
motion stage saw the counter where it stood) it is in the hand that carries it, so it
follows that hand until the next state shows where it was put.

Objects also have a past off the counter, filled in from one byte per frame (whether a
hand is in the camera's view, whether the scene moves), whatever the number of objects:

- an object that leaves the counter for longer (a static state sees it gone, e.g. held
  still while pouring) and comes back with its id (actions.py) gets the frames it was away
  once it is back;
- an object that first appears at a static state was carried in by the hand visit just
  before it (the last frames with a hand in view, a frame or two out of view bridged, over
  at most two movements: a hand held still while pouring or stirring makes a static state
  in between): its string starts with that visit.

Such frames count as held (d = 0: U while the scene moves, C while it is still) where a
hand is in view, idle where none is (carried out of view). An object that was not seen
lifted and is back where it stood was only hidden (an arm over it at a static state): its
frames away get the hands' distance to where it stood, from the hand positions kept per
frame (two hands, 24 bytes a frame).
"""

from __future__ import annotations

from array import array
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from kitchenact_cli.calibration import CameraCalibration
from kitchenact_cli.config import FunctionalConfig
from kitchenact_cli.functional.states import states_from_distances
from kitchenact_cli.records import Frame

# The per-frame flags an object's time off the counter is filled in from.
FRAME_MOVING, FRAME_HAND_IN_VIEW = 1, 2
# Hands kept per frame for the distances of a hidden object (the closest ones first).
HANDS_KEPT = 2


@dataclass(slots=True)
class _Trace:
    label: str
    first_frame: int
    distance: array = field(default_factory=lambda: array("f"))  # m, NaN = no hand
    moving: array = field(default_factory=lambda: array("b"))
    last: int = -1  # the recorder's frame count at the trace's last frame
    where: tuple[float, float] = (np.nan, np.nan)  # counter position (mm) at that frame


class InteractionRecorder:
    """Collects every object's hand distance per frame (compact arrays: an hour is fine).

    Args:
        calibration: the camera and the counter (object positions to the camera frame).
        heights_mm: object heights by label (0: flat).
        config: D1 and D2.
    """

    def __init__(self, calibration: CameraCalibration, heights_mm: Mapping[str, float],
                 config: FunctionalConfig) -> None:
        self.calibration = calibration
        self.heights_mm = heights_mm
        self.config = config
        self._traces: dict[str, _Trace] = {}
        self._axes: dict[tuple[str, float, float], tuple[np.ndarray, np.ndarray]] = {}
        self._flags = array("b")  # per frame: FRAME_MOVING | FRAME_HAND_IN_VIEW
        self._hands = array("f")  # per frame: HANDS_KEPT x (x, y, z) m, NaN when absent
        self.hands_seen = False

    def update(
        self,
        frame: Frame,
        objects: Mapping[str, tuple[str, float, float]],
        carried: Collection[str],
        moving: bool = False,
    ) -> None:
        """Record one frame.

        Args:
            frame: the frame, with its hands (m, camera frame).
            objects: the objects on the counter now, ``id -> (label, x_mm, y_mm)``.
            carried: ids of the objects lifted during the current movement.
            moving: the scene moves in this frame (an object held away is then in use).
        """
        hands = np.array([h.xyz for h in frame.hands], np.float64).reshape(-1, 3)
        self.hands_seen |= len(hands) > 0
        count = len(self._flags)
        in_view = len(hands) > 0 and self._in_view(hands)  # most recordings carry no hands
        self._flags.append(FRAME_MOVING * bool(moving) + FRAME_HAND_IN_VIEW * in_view)
        kept = np.full((HANDS_KEPT, 3), np.nan, np.float32)
        kept[: min(len(hands), HANDS_KEPT)] = hands[:HANDS_KEPT]
        self._hands.frombytes(kept.tobytes())
        near: list[tuple[_Trace, tuple[str, float, float]]] = []  # measured below, at once
        for object_id, (label, x_mm, y_mm) in objects.items():
            trace = self._traces.get(object_id)
            if trace is None:
                start = self._carried_in_from(count)
                trace = self._traces[object_id] = _Trace(label, frame.index - (count - start))
                self._fill_away(trace, start, count)
            elif trace.last < count - 1:
                hidden = not trace.moving[-1] and bool(np.hypot(
                    x_mm - trace.where[0], y_mm - trace.where[1]) < self.config.back_in_place_mm)
                if hidden:
                    self._fill_hidden(trace, trace.last + 1, count)
                else:
                    self._fill_away(trace, trace.last + 1, count)
            trace.last = count
            trace.where = (x_mm, y_mm)
            held = object_id in carried
            trace.moving.append(held)
            if len(hands) == 0:
                trace.distance.append(float("nan"))
            elif held:
                trace.distance.append(0.0)  # in the hand that carries it
            else:
                near.append((trace, (label, x_mm, y_mm)))
        if near:
            nearest = self._gaps_many(hands, [where for _, where in near]).min(axis=1)
            for (trace, _), distance in zip(near, nearest.tolist(), strict=True):
                trace.distance.append(distance)

    def _carried_in_from(self, stop: int) -> int:
        """The first frame of the hand visit that brought in an object first seen at ``stop``.

        The last run of frames with a hand in view (out of view for at most
        ``functional.hand_gap_frames`` counts as in view), back to at most the movement before the
        last one (a hand held still in view, pouring or stirring, splits one visit into two
        movements); ``stop`` when nothing moved before (the object was there from the start).
        """
        flags = np.frombuffer(self._flags, np.int8)[:stop]
        moving = (flags & FRAME_MOVING) > 0
        last_movement = _last_run_start(moving, stop)
        in_view = _short_gaps_filled((flags & FRAME_HAND_IN_VIEW) > 0, self.config.hand_gap_frames)
        visit = _last_run_start(in_view, stop)
        if last_movement is None or visit is None:
            return stop
        before = _last_run_start(moving, last_movement)
        return max(visit, last_movement if before is None else before)

    def _fill_hidden(self, trace: _Trace, start: int, stop: int) -> None:
        """Frames ``start:stop`` of an object hidden where it stood: the hands' distance."""
        hands = np.frombuffer(self._hands, np.float32).reshape(-1, 3)
        hands = hands[start * HANDS_KEPT : stop * HANDS_KEPT].astype(np.float64)
        known = np.isfinite(hands[:, 0])
        gaps = np.full(len(hands), np.inf)
        if known.any():
            gaps[known] = self._gaps(hands[known], trace.label, *trace.where)
        nearest = gaps.reshape(-1, HANDS_KEPT).min(axis=1)
        distance = np.where(np.isfinite(nearest), nearest, np.nan).astype(np.float32)
        trace.distance.frombytes(distance.tobytes())
        trace.moving.frombytes(np.zeros(stop - start, np.int8).tobytes())

    def _fill_away(self, trace: _Trace, start: int, stop: int) -> None:
        """Frames ``start:stop`` off the counter: held where a hand is in view."""
        flags = np.frombuffer(self._flags, np.int8)[start:stop]
        in_view = _short_gaps_filled((flags & FRAME_HAND_IN_VIEW) > 0, self.config.hand_gap_frames)
        distance = np.where(in_view, 0.0, np.nan).astype(np.float32)
        trace.distance.frombytes(distance.tobytes())
        trace.moving.frombytes((in_view & ((flags & FRAME_MOVING) > 0)).astype(np.int8).tobytes())

    def _in_view(self, hands: np.ndarray) -> bool:
        """Some hand projects into the image (in front of the camera, inside its frame)."""
        px, _ = points_in_image(self.calibration, hands)
        width, height = self.calibration.size
        return bool(np.any((px[:, 0] >= 0) & (px[:, 0] < width)
                           & (px[:, 1] >= 0) & (px[:, 1] < height)))

    def _axis(self, label: str, x_mm: float, y_mm: float) -> tuple[np.ndarray, np.ndarray]:
        # objects stay put between static states: their axes are worked out once
        key = (label, x_mm, y_mm)
        found = self._axes.get(key)
        if found is None:
            if len(self._axes) >= self.config.axes_kept:
                self._axes.clear()
            height = self.heights_mm.get(label.split("#", 1)[0], 0.0)
            base, top = self.calibration.counter_to_camera(
                [[x_mm, y_mm], [x_mm, y_mm]], np.array([0.0, height]))  # m
            found = self._axes[key] = (base, top - base)
        return found

    def _gaps(self, hands: np.ndarray, label: str, x_mm: float, y_mm: float) -> np.ndarray:
        """Each hand's distance (m) to the object standing at ``x_mm, y_mm``."""
        return self._gaps_many(hands, [(label, x_mm, y_mm)])[0]

    def _gaps_many(self, hands: np.ndarray, objects: Sequence[tuple[str, float, float]]
                   ) -> np.ndarray:
        """``(objects, hands)``: each hand's distance (m) to each object ``(label, x_mm,
        y_mm)``, the object a segment from its base to its top, ``object_radius_m`` thick."""
        bases, axes = zip(*(self._axis(*where) for where in objects), strict=True)
        base, axis = np.array(bases), np.array(axes)  # (objects, 3)
        length = (axis * axis).sum(axis=1)
        upright = length > 0  # a flat object is its base point
        along = np.clip(((hands[None, :, :] - base[:, None, :]) * axis[:, None, :]).sum(axis=2)
                        / np.where(upright, length, 1.0)[:, None], 0.0, 1.0) * upright[:, None]
        apart = hands[None, :, :] - (base[:, None, :] + along[:, :, None] * axis[:, None, :])
        return np.maximum(np.sqrt((apart * apart).sum(axis=2)) - self.config.object_radius_m,
                          0.0)

    def strings(self) -> dict[str, tuple[str, str]]:
        """Every object's ``(label, state string)`` over the frames it was on the counter."""
        cfg = self.config
        return {
            object_id: (
                trace.label,
                states_from_distances(np.frombuffer(trace.distance, np.float32), cfg.d1,
                                      cfg.d2, np.frombuffer(trace.moving, np.int8) > 0),
            )
            for object_id, trace in self._traces.items()
        }


def points_in_image(
    calibration: CameraCalibration, points_m: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The points in front of the camera (camera frame, m, ``(n, 3)``: hands, an object's
    ends) in the image: pixels ``(k, 2)`` through the pinhole (no lens distortion: what
    they are used for is coarse) and their depths ``(k,)``."""
    ahead = points_m[points_m[:, 2] > 0]
    return (ahead / ahead[:, 2:3]) @ calibration.K.T[:, :2], ahead[:, 2]


def _short_gaps_filled(mask: np.ndarray, gap: int) -> np.ndarray:
    """``mask`` with every run of False of at most ``gap`` between two Trues made True."""
    true = np.flatnonzero(mask)
    steps = np.diff(true)
    short = np.flatnonzero((steps > 1) & (steps <= gap + 1))
    if len(short) == 0:
        return mask
    filled = mask.copy()
    for k in short:
        filled[true[k] + 1 : true[k + 1]] = True
    return filled


def _last_run_start(mask: np.ndarray, stop: int) -> int | None:
    """Start of the last run of True in ``mask[:stop]``, None when there is none."""
    true = np.flatnonzero(mask[:stop])
    if len(true) == 0:
        return None
    false = np.flatnonzero(~mask[: true[-1]])
    return int(false[-1]) + 1 if len(false) else 0
