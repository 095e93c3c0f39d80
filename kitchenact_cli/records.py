"""Small typed records passed between the pipeline stages.

Conventions: images are numpy arrays in OpenCV's row-major layout; BGR colour images are
``uint8`` of shape ``(height, width, 3)``; depth images are ``float32`` of shape
``(height, width)`` in metres with NaN where the sensor has no reading. 3-D positions are
in metres in the camera's optical frame (x right, y down, z forward) unless a name says
otherwise. Times are seconds from the start of the session, stamps int nanoseconds.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

UNKNOWN = "unknown"
"""The label of a region no enrolled object matches (it counts for no recipe)."""


@dataclass(frozen=True, slots=True)
class HandPosition:
    """A hand's position at a frame's time.

    Attributes:
        name: the tf child frame, without a leading ``/`` (e.g. ``left_hand_1``).
        xyz: position (m) in ``frame_id``, shape ``(3,)``.
        frame_id: the frame ``xyz`` is expressed in (the image's frame where the tf tree
            allowed composing to it, else the transform's own parent).
    """

    name: str
    xyz: tuple[float, float, float]
    frame_id: str = ""


@dataclass(frozen=True, slots=True)
class Frame:
    """One colour frame of a session with what was recorded at its time.

    Attributes:
        index: 0-based position in the stream delivered (after any time range selection).
        t: time (s) from the session's first frame.
        stamp_ns: the frame's own stamp (ns): header.stamp, else log time, else derived
            from fps for containers without stamps.
        bgr: colour image, ``uint8``, shape ``(h, w, 3)``, BGR order.
        depth: depth (m), ``float32``, shape ``(h', w')``, NaN = no reading; ``None`` when
            the recording has no depth near this frame's stamp.
        hands: hand positions near this frame's stamp (empty when none are known).
    """

    index: int
    t: float
    stamp_ns: int
    bgr: npt.NDArray[np.uint8]
    depth: npt.NDArray[np.float32] | None = None
    hands: tuple[HandPosition, ...] = ()

    def __post_init__(self) -> None:
        if self.bgr.ndim != 3 or self.bgr.shape[2] != 3 or self.bgr.dtype != np.uint8:
            raise ValueError(
                f"Frame.bgr must be uint8 (h, w, 3), got {self.bgr.dtype} {self.bgr.shape}"
            )
        if self.depth is not None and (self.depth.ndim != 2 or self.depth.dtype != np.float32):
            raise ValueError(
                f"Frame.depth must be float32 (h, w), got {self.depth.dtype} {self.depth.shape}"
            )


@dataclass(frozen=True, slots=True)
class TopicInfo:
    """One topic (or stream) of a recording, as ``kitchenact info`` lists it."""

    name: str
    schema: str
    encoding: str
    count: int
    role: str = ""  # "image", "depth", "tf" or "" (not used)
    image_encoding: str = ""
    width: int = 0
    height: int = 0


@dataclass(frozen=True, slots=True)
class SourceInfo:
    """What a recording holds and which of it ``run`` would use.

    Attributes:
        path: the recording.
        kind: ``video``, ``images``, ``mcap``, ``rosbag1`` or ``rosbag2``.
        frames: colour frames available (after any time range).
        fps: frames per second (from the container, or from the stamps).
        duration: seconds from the first to the last colour frame plus one frame period.
        width, height: colour image size in pixels.
        image_topic, depth_topic, tf_topic: what ``run`` would read ("" when absent).
        topics: every topic or stream of the recording.
    """

    path: Path
    kind: str
    frames: int
    fps: float
    duration: float
    width: int
    height: int
    image_topic: str = ""
    depth_topic: str = ""
    tf_topic: str = ""
    topics: tuple[TopicInfo, ...] = field(default_factory=tuple)
