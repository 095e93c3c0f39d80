"""Frames decoded ahead on a reader thread, so decoding overlaps the analysis.

OpenCV's video decoder, ``cv2.imdecode`` and zstd release the GIL while they work, so a
reader thread decodes the next frames on the second core while the analysis of the
current one runs. At most ``depth`` decoded frames wait in the queue (bounded memory).
The stream behaves as the source's own: the same frames in the same order, the source's
warnings logged as before (from the reader thread), an exception raised to the consumer
after the frames before it, and the source closed when the consumer stops early. Work that
needs a frame alone can go with it to whichever thread has time (``prepare``).
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable, Iterator
from typing import TypeVar

Item = TypeVar("Item")

# decoded frames waiting at most: enough to ride out a slow frame on either side
DEPTH = 4


class _End:
    """The end of the stream; ``error`` is what ended it early, if anything."""

    def __init__(self, error: BaseException | None = None) -> None:
        self.error = error


def prefetched(
    items: Iterator[Item],
    depth: int = DEPTH,
    prepare: Callable[[Item], Item] | None = None,
) -> Iterator[Item]:
    """``items`` read ahead on a thread, ``depth`` at most waiting.

    Args:
        items: the source's iterator (a generator is closed on the reader thread when the
            stream ends or the consumer stops, so its ``finally`` releases the file).
        depth: items decoded ahead at most (>= 1).
        prepare: more work on an item that needs the item alone, done by the reader while
            it is ahead (half the queue or more waiting) and else left to the consumer:
            whichever thread has time does it. It returns an item the consumer takes alike.
    """
    if depth < 1:
        raise ValueError(f"depth must be >= 1, got {depth}")
    ahead = max(1, depth // 2)
    waiting: queue.Queue[object] = queue.Queue(maxsize=depth)
    stop = threading.Event()

    def put(item: object) -> bool:
        # every 0.05 s a reader blocked on a full queue looks whether the consumer stopped
        while not stop.is_set():
            try:
                waiting.put(item, timeout=0.05)
                return True
            except queue.Full:
                continue
        return False

    def read() -> None:
        end = _End()
        try:
            for item in items:
                if prepare is not None and waiting.qsize() >= ahead:
                    item = prepare(item)
                if not put(item):
                    return
        except BaseException as error:  # noqa: BLE001 - handed over to the consumer
            end = _End(error)
        finally:
            close = getattr(items, "close", None)
            if close is not None:
                close()
        put(end)

    reader = threading.Thread(target=read, name="frame-reader", daemon=True)
    reader.start()
    try:
        while True:
            item = waiting.get()
            if isinstance(item, _End):
                if item.error is not None:
                    raise item.error
                return
            yield item  # type: ignore[misc]
    finally:
        stop.set()
        reader.join()
