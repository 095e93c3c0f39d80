"""A session's recording opened and read before its turn.

``kitchenact run`` opens the first session as soon as its arguments are parsed and OpenCV
is loaded, and its frames decode on the reader thread while the analysis loads (its
modules, the models, calibration and recipes); in a batch read one session at a time, the
next session's frames decode while the one before writes its plot. Nothing of it shows
before its turn: a recording that cannot be opened raises its one line where the session
would have opened it, and what the reader logs meanwhile is held until then (dropped when
the session never comes, as when the models cannot be read).
"""

from __future__ import annotations

import itertools
import logging
import threading
from collections.abc import Iterator
from pathlib import Path

from kitchenact_cli.records import Frame, SourceInfo
from kitchenact_cli.sources import FrameSource, SourceOptions, open_source
from kitchenact_cli.sources.prefetch import DEPTH, ReadAhead
from kitchenact_cli.user_files import forget_library_reports

log = logging.getLogger("kitchenact")

_names = itertools.count(1)


def frames_ahead(info: SourceInfo, budget: int = 32 * 2**20) -> int:
    """How many decoded colour frames of ``info``'s size fit in ``budget`` bytes, at least
    :data:`~kitchenact_cli.sources.prefetch.DEPTH`: by default 32 MiB, 36 frames of 640x480,
    5 of 1920x1080.

    A reader holds as many while the analysis loads and while it runs: during a state
    (38 ms on the analysis thread) the reader goes on decoding, and makes the frames'
    motion images, which the analysis then need not make. Against the 4 frames of before,
    the coffee mp4 ran 1.33 against 1.43 s (8 runs in turns, load 2.1), the MCAP 1.80
    against 1.85 s, for 11-19 MiB more peak memory; a 64 MiB bound at the start took 43
    MiB more for no more time.
    """
    frame_bytes = max(1, info.width * info.height * 3)
    return max(DEPTH, budget // frame_bytes)


def unreduced(frames: Iterator[Frame]) -> Iterator[tuple[Frame, object]]:
    """Each frame, its motion detector's reduced images not made yet; the source closed at
    the end (also when the consumer stops early)."""
    try:
        for frame in frames:
            yield frame, None
    finally:
        close = getattr(frames, "close", None)
        if close is not None:
            close()


class _Held(logging.Filter):
    """Holds the records of some threads back (from the logger's handlers) until released."""

    def __init__(self) -> None:
        super().__init__()
        self.threads: set[str] = set()
        self.records: list[logging.LogRecord] = []
        self._lock = threading.Lock()

    def filter(self, record: logging.LogRecord) -> bool:
        if record.threadName not in self.threads:
            return True
        with self._lock:
            self.records.append(record)
        return False

    def detach(self) -> list[logging.LogRecord]:
        """Stop holding; the records held so far, in order."""
        with self._lock:
            log.removeFilter(self)
            records, self.records = self.records, []
        return records


class OpenedAhead:
    """``path`` opened with ``options`` and read on a thread of its own, until
    :meth:`take` hands it to its session (or :meth:`close` drops it).

    Opening is done here, on the calling thread: its records are held too.

    The reader holds at most :func:`frames_ahead` of ``budget`` bytes of frames.
    """

    def __init__(self, path: Path, options: SourceOptions,
                 budget: int | None = None) -> None:
        self.path = path
        self.options = options
        self.source: FrameSource | None = None
        self.info: SourceInfo | None = None
        self.frames: ReadAhead[tuple[Frame, object]] | None = None
        self.error: Exception | None = None
        self._taken = False
        self._held = _Held()
        self._reader_name = f"frame-reader-ahead-{next(_names)}"
        opener = threading.current_thread().name
        self._held.threads = {opener, self._reader_name}
        log.addFilter(self._held)
        try:
            forget_library_reports(path)  # its session's own warnings, once
            self.source = open_source(path, options)
            self.info = self.source.info()
            self.frames = ReadAhead(
                unreduced(self.source.frames()),
                depth=frames_ahead(self.info) if budget is None else frames_ahead(
                    self.info, budget),
                name=self._reader_name)
        except Exception as exc:  # noqa: BLE001 - raised at the session's turn (take)
            self.error = exc
        finally:
            self._held.threads.discard(opener)

    def is_for(self, path: Path, options: SourceOptions) -> bool:
        """Whether this is the recording a session of ``path`` and ``options`` reads."""
        return path == self.path and options == self.options

    def take(self) -> tuple[FrameSource, SourceInfo, ReadAhead[tuple[Frame, object]]]:
        """The opened source, its info and its frames read so far and from now on; what was
        held is logged now.

        Raises:
            Exception: what opening the recording raised (a SourceError...).
        """
        self._taken = True
        for record in self._held.detach():
            log.handle(record)
        if self.error is not None:
            error, self.error = self.error, None
            raise error
        assert self.source is not None and self.info is not None and self.frames is not None
        return self.source, self.info, self.frames

    def close(self) -> None:
        """Drop what was not taken: the reader stopped, the source closed, what it held
        not shown."""
        self._held.detach()
        if self.frames is not None and not self._taken:
            self.frames.close()
