"""Frames decoded ahead on a reader thread, so decoding overlaps the analysis.

OpenCV's video decoder, ``cv2.imdecode`` and zstd release the GIL while they work, so a
reader thread decodes the next frames on the second core while the analysis of the
current one runs. At most ``depth`` decoded frames wait (bounded memory). The stream
behaves as the source's own: the same frames in the same order, the source's warnings
logged as before (from the reader thread), an exception raised to the consumer after the
frames before it, and the source closed when the consumer stops early. Work that needs a
frame alone can go with it to whichever thread has time (``prepare``).
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Callable, Iterator
from typing import Generic, TypeVar

Item = TypeVar("Item")

# decoded frames waiting at most: enough to ride out a slow frame on either side
DEPTH = 4


class _End:
    """The end of the stream; ``error`` is what ended it early, if anything."""

    def __init__(self, error: BaseException | None = None) -> None:
        self.error = error


class ReadAhead(Generic[Item]):
    """``items`` read on a thread from construction on, ``depth`` at most waiting.

    Args:
        items: the source's iterator (a generator is closed on the reader thread when the
            stream ends or :meth:`close` is called, so its ``finally`` releases the file).
        depth: items read ahead at most (>= 1).
        prepare: more work on an item that needs the item alone, done by the reader while
            it is ahead (``ahead`` items or more waiting) and else left to the consumer:
            whichever thread has time does it. It returns an item the consumer takes alike.
            Settable later (:attr:`prepare`): the items read before are not prepared.
        ahead: see ``prepare``; 2 (the consumer has the next item and one more to take
            while the reader prepares), at most ``depth``.
        name: the reader thread's name.
    """

    def __init__(
        self,
        items: Iterator[Item],
        depth: int = DEPTH,
        prepare: Callable[[Item], Item] | None = None,
        ahead: int = 2,
        name: str = "frame-reader",
    ) -> None:
        if depth < 1:
            raise ValueError(f"depth must be >= 1, got {depth}")
        self.prepare = prepare
        self._items = items
        self._depth = depth
        self._ahead = min(ahead, depth)
        self._waiting: deque[object] = deque()
        self._changed = threading.Condition()
        self._stopped = False
        self._ended = False
        self._reader = threading.Thread(target=self._read, name=name, daemon=True)
        self._reader.start()

    def waiting(self) -> int:
        """How many items are read and not taken yet."""
        return len(self._waiting)

    def _put(self, item: object, bounded: bool = True) -> bool:
        with self._changed:
            while bounded and len(self._waiting) >= self._depth and not self._stopped:
                self._changed.wait()
            if self._stopped:
                return False
            self._waiting.append(item)
            self._changed.notify_all()
            return True

    def _read(self) -> None:
        end = _End()
        try:
            for item in self._items:
                prepare = self.prepare
                if prepare is not None and len(self._waiting) >= self._ahead:
                    item = prepare(item)
                if not self._put(item):
                    return
        except BaseException as error:  # noqa: BLE001 - handed over to the consumer
            end = _End(error)
        finally:
            close = getattr(self._items, "close", None)
            if close is not None:
                close()
        self._put(end, bounded=False)

    def __iter__(self) -> ReadAhead[Item]:
        return self

    def __next__(self) -> Item:
        if self._ended:
            raise StopIteration
        with self._changed:
            while not self._waiting:
                self._changed.wait()
            item = self._waiting.popleft()
            self._changed.notify_all()
        if isinstance(item, _End):
            self._ended = True
            if item.error is not None:
                raise item.error
            raise StopIteration
        return item  # type: ignore[return-value]

    def close(self) -> None:
        """Stop reading and close the source (its thread ends before this returns)."""
        self._ended = True
        with self._changed:
            self._stopped = True
            self._waiting.clear()
            self._changed.notify_all()
        self._reader.join()


def prefetched(
    items: Iterator[Item],
    depth: int = DEPTH,
    prepare: Callable[[Item], Item] | None = None,
) -> Iterator[Item]:
    """``items`` read ahead on a thread (from the first item asked for), ``depth`` at most
    waiting; see :class:`ReadAhead`."""
    yield from drained(ReadAhead(items, depth, prepare))


def drained(stream: ReadAhead[Item]) -> Iterator[Item]:
    """The items of ``stream`` (reading already) as the consumer takes them; its reader
    stopped when the consumer stops."""
    try:
        yield from stream
    finally:
        stream.close()
