"""Moving/static detection: only static snapshots of the counter are analysed.

The thesis' rule on a reduced frame: a frame is *moving* when the changed area against t-1
or t-2 exceeds a threshold; the scene is *static* again when t against every one of
t-2 ... t-N stays below it. MOG2 runs on the same reduced frames and its foreground, summed
over a moving period, tells which part of the counter the person covered (the object
actions use it to tell a picked-up-and-put-back object from one left alone).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.config import MotionConfig
from kitchenact_cli.vision.geometry import border_sides
from kitchenact_cli.vision.reduce import reduce_to_width


@dataclass(frozen=True, slots=True)
class MotionUpdate:
    """What the detector says about one frame.

    Attributes:
        moving: the scene is moving at this frame.
        became_static: this frame ends a moving period (or is the first static frame of the
            session): a new static state to analyse.
        changed: share of the reduced frame changed against t-1 (0..1).
    """

    moving: bool
    became_static: bool
    changed: float


@dataclass(frozen=True, slots=True)
class ReducedFrame:
    """A frame as the detector reads it (:meth:`MotionDetector.prepare`).

    Attributes:
        grey: the reduced frame's grey levels, ``int16`` (h', width).
        mog: MOG2's input, the colour frame at a quarter of that width, ``uint8``.
    """

    grey: npt.NDArray[np.int16]
    mog: npt.NDArray[np.uint8]


class MotionDetector:
    """Moving/static state of a stream of frames.

    Args:
        config: thresholds and the reduced frame width.
    """

    def __init__(self, config: MotionConfig | None = None) -> None:
        self.config = config or MotionConfig()
        # holds t-N ... t-1
        self._history: deque[npt.NDArray[np.int16]] = deque(maxlen=self.config.static_window)
        self._mog = cv2.createBackgroundSubtractorMOG2(
            history=self.config.history,
            varThreshold=self.config.var_threshold,
            detectShadows=True,
        )
        self._moving = False
        self._seen_static = False
        self._covered: npt.NDArray[np.uint16] | None = None

    @property
    def moving(self) -> bool:
        """Whether the last frame was moving."""
        return self._moving

    def reduce(self, bgr: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
        """The reduced colour frame the detector works on, ``uint8`` (h', width, 3)."""
        return reduce_to_width(bgr, self.config.width)

    def _mog_frame(self, small: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
        # MOG2 needs colour (on grey every darker object is its "shadow") but not detail:
        # a quarter of the detector's width, averaged (sampled pixels are noisier, which
        # makes MOG2 keep more modes and run slower)
        return reduce_to_width(small, max(8, self.config.width // 4))

    def _changed(self, a: npt.NDArray[np.int16], b: npt.NDArray[np.int16]) -> float:
        diff = cv2.subtract(a, b)
        # remove the global brightness step (exposure drift); the mean is as good as the
        # median while the changed area is small, which is all this test needs to tell
        offset = round(cv2.mean(diff)[0])
        beyond = cv2.compare(cv2.absdiff(diff, offset), self.config.pixel_threshold,
                             cv2.CMP_GT)
        return cv2.countNonZero(beyond) / diff.size

    def prepare(self, bgr: npt.NDArray[np.uint8]) -> ReducedFrame:
        """The frame's reduced images: most of the per-frame cost, and a function of the frame
        alone (no state), so the thread that decodes the frames can do it."""
        small = self.reduce(bgr)
        return ReducedFrame(cv2.cvtColor(small, cv2.COLOR_BGR2GRAY).astype(np.int16),
                            self._mog_frame(small))

    def update(
        self, bgr: npt.NDArray[np.uint8], reduced: ReducedFrame | None = None
    ) -> MotionUpdate:
        """Feed the next frame (BGR, full size) and get its motion state.

        Args:
            bgr: the frame.
            reduced: its :meth:`prepare`, when done already.
        """
        if reduced is None:
            reduced = self.prepare(bgr)
        grey = reduced.grey
        foreground = self._mog.apply(reduced.mog)
        history = self._history
        threshold = self.config.moving_fraction
        changed = self._changed(grey, history[-1]) if history else 0.0
        became_static = False
        if not self._moving:
            recent = [changed]
            if len(history) >= 2:
                recent.append(self._changed(grey, history[-2]))
            if max(recent) > threshold:
                self._moving = True
                self._covered = np.zeros(foreground.shape, np.uint16)
        else:
            window = list(history)[:-1]  # t-2 ... t-N
            if len(window) >= self.config.static_window - 1 and all(
                self._changed(grey, old) <= threshold for old in window
            ):
                self._moving = False
                became_static = True
        if not self._moving and not self._seen_static and len(history) >= 2:
            # the first static frame of the session is a state to analyse as well
            self._seen_static = True
            became_static = True
        if self._moving and self._covered is not None:
            self._covered += foreground == 255  # shadows (127) do not count as covered
        history.append(grey)
        return MotionUpdate(moving=self._moving, became_static=became_static, changed=changed)

    def covered_sides(self) -> frozenset[str]:
        """The sides of the frame (``geometry.SIDES``) the movement just ended covered.

        That is where the arm came in from. Call it when the scene becomes static.
        """
        if self._covered is None:
            return frozenset()
        return border_sides(self._covered > 0)

    def covered_mask(self, shape: tuple[int, int]) -> npt.NDArray[np.bool_]:
        """Pixels (full size ``shape`` = (h, w)) foreground at least once while moving.

        Call it when the scene becomes static; it covers the moving period just ended.
        """
        if self._covered is None:
            return np.zeros(shape, bool)
        covered = (self._covered > 0).astype(np.uint8)
        return cv2.resize(covered, (shape[1], shape[0]), interpolation=cv2.INTER_NEAREST) > 0
