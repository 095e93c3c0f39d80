"""The frame-source interface every recording reader implements."""

from __future__ import annotations

import logging
import math
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Protocol, runtime_checkable

from kitchenact_cli.errors import ConfigError
from kitchenact_cli.records import Frame, SourceInfo

log = logging.getLogger("kitchenact")


def describe_damage(exc: BaseException) -> str:
    """What a reader's error on damaged data says, in one line."""
    if isinstance(exc, MemoryError):
        # a damaged size field the reader (or its decompressor) allocates up front
        return "a damaged size asks for more memory than there is"
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def same_size(frames: Iterator[Frame], path: Path) -> Iterator[Frame]:
    """``frames`` without those of another size than the first, renumbered.

    A recording re-encoded part-way (an MCAP at 320x240 from frame 440, an image folder
    whose second half is smaller) would break every per-pixel stage, which keeps the
    first frame's size: such frames are skipped, with one warning when the first is met
    and their count at the end.
    """
    size: tuple[int, ...] | None = None
    delivered = skipped = 0
    try:
        for frame in frames:
            if size is None:
                size = frame.bgr.shape
            if frame.bgr.shape != size:
                if not skipped:
                    log.warning(
                        "%s: frame %d (%.2f s) is %dx%d, the frames before it %dx%d; frames "
                        "of another size than the first are skipped", path, delivered + skipped,
                        frame.t, frame.bgr.shape[1], frame.bgr.shape[0], size[1], size[0])
                skipped += 1
                continue
            yield frame if frame.index == delivered else replace(frame, index=delivered)
            delivered += 1
    finally:
        close = getattr(frames, "close", None)
        if close is not None:
            close()  # the reader's own clean-up, also when the consumer stops early
    if skipped:
        log.warning("%s: %d of %d frames skipped (another size than the first)", path,
                    skipped, skipped + delivered)


@dataclass(frozen=True, slots=True)
class SourceOptions:
    """How to read a recording.

    Attributes:
        topic: colour image topic to use (auto-detected when ``None``).
        depth_topic: depth topic to use (auto-detected when ``None``; ``""`` for none).
        fps: frame rate for sources without one (image folders).
        start: first second to deliver, from the session start (``None``: from the start).
        end: last second to deliver (``None``: to the end).
        sync_tolerance: largest stamp difference (s) at which depth and hands still count
            as belonging to a colour frame.
        max_latency: how far (s) the log time may run ahead of a waiting colour frame of a
            recording before it is delivered with whatever depth and hands have arrived:
            covers the usual transport lag between topics while holding no more than about
            this long of frames.
        window_slack: extra margin (s) on the log-time window read for a start/end
            selection of a recording: header stamps and log times differ by the transport
            lag.

    """

    topic: str | None = None
    depth_topic: str | None = None
    fps: float | None = None
    start: float | None = None
    end: float | None = None
    sync_tolerance: float = 0.1
    max_latency: float = 1.0
    window_slack: float = 2.0

    def __post_init__(self) -> None:
        for name in ("fps", "start", "end"):
            value = getattr(self, name)
            if value is not None and not math.isfinite(value):
                raise ConfigError(f"--{name} {value}: not a finite number")
        if self.fps is not None and not self.fps > 0:
            raise ConfigError(f"--fps {self.fps}: a frame rate must be > 0")
        if self.start is not None and self.start < 0:
            raise ConfigError(f"--start {self.start}: seconds from the start must be >= 0")
        if self.start is not None and self.end is not None and self.end < self.start:
            raise ConfigError(f"--end {self.end} is before --start {self.start}")

    def in_range(self, t: float) -> bool:
        """Whether a frame at ``t`` seconds from the session start is selected."""
        if self.start is not None and t < self.start:
            return False
        return not (self.end is not None and t > self.end)


@runtime_checkable
class FrameSource(Protocol):
    """A recording read as a stream of :class:`Frame` in time order.

    Opening a source reads only what it needs to answer :meth:`info` cheaply; frames are
    decoded one at a time by :meth:`frames`, so an hour of recording runs in bounded
    memory. Damage part-way through a recording ends :meth:`frames` early with a warning
    on the ``kitchenact`` logger; it does not raise.
    """

    path: Path

    def info(self) -> SourceInfo:
        """Describe the recording (topics, frames, fps, size)."""
        ...

    def frames(self) -> Iterator[Frame]:
        """Yield the selected colour frames in time order."""
        ...
