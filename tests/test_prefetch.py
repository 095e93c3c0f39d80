"""The read-ahead thread hands over the source's stream unchanged, in bounded memory."""

from __future__ import annotations

import logging
import threading

import pytest

from kitchenact_cli.sources.prefetch import ReadAhead, prefetched


def test_same_items_in_the_same_order() -> None:
    assert list(prefetched(iter(range(100)), depth=3)) == list(range(100))


def test_an_error_comes_after_the_items_before_it() -> None:
    def damaged():
        yield from range(5)
        raise ValueError("chunk 6 is damaged")

    got = []
    with pytest.raises(ValueError, match="chunk 6"):
        for item in prefetched(damaged()):
            got.append(item)
    assert got == [0, 1, 2, 3, 4]


def test_a_warning_of_the_source_is_still_logged(caplog) -> None:
    log = logging.getLogger("kitchenact")

    def stops_early():
        yield 1
        log.warning("video stopped decoding at frame 1")

    with caplog.at_level(logging.WARNING, logger="kitchenact"):
        assert list(prefetched(stops_early())) == [1]
    assert "stopped decoding" in caplog.text


def test_reads_at_most_depth_ahead_and_closes_the_source_when_the_consumer_stops() -> None:
    produced = []
    closed = threading.Event()

    def source():
        try:
            for i in range(1000):
                produced.append(i)
                yield i
        finally:
            closed.set()

    stream = prefetched(source(), depth=2)
    assert next(stream) == 0
    # the reader fills the queue (2) and holds one more it cannot put yet
    for _ in range(200):
        if len(produced) >= 4:
            break
        threading.Event().wait(0.005)
    assert len(produced) <= 4
    stream.close()
    assert closed.wait(2.0)
    assert len(produced) <= 4


def test_depth_below_one_is_refused() -> None:
    with pytest.raises(ValueError, match="depth"):
        next(prefetched(iter([1]), depth=0))


def test_prepare_goes_to_the_reader_only_while_it_is_ahead() -> None:
    """The interleaving is forced with events (no timing): a consumer that takes an item
    only while the reader waits on a full queue, then a source that gives an item only
    once the consumer took the one before."""
    depth = 4

    def prepared(item):
        return (item[0], "reader")

    produced: list[int] = []

    def source(count):
        for i in range(count):
            produced.append(i)
            yield i, None

    got = []
    for item in prefetched(source(40), depth=depth, prepare=prepared):
        # the reader holds the next item it read and waits: the queue is full
        for _ in range(1000):
            if len(produced) >= min(40, len(got) + depth + 1):
                break
            threading.Event().wait(0.005)
        got.append(item)
    assert [i for i, _ in got] == list(range(40))
    # the first item is read with the queue empty; from the depth-th on, the reader reads
    # each with the queue holding depth - 1 or more (whether it had item 2 ready depends on
    # when the consumer took item 0)
    assert got[0][1] is None
    assert all(p == "reader" for i, p in got if i >= depth)

    taken = threading.Semaphore(0)

    def waiting_source():
        for i in range(20):
            if i:
                assert taken.acquire(timeout=5)
            yield i, None

    got = []
    for item in prefetched(waiting_source(), depth=depth, prepare=prepared):
        got.append(item)
        taken.release()
    assert [i for i, _ in got] == list(range(20))
    # the reader read every item with the queue empty: the consumer prepares them all
    assert not any(p == "reader" for _, p in got)


def _wait_until(condition, seconds: float = 5.0) -> bool:
    for _ in range(int(seconds / 0.005)):
        if condition():
            return True
        threading.Event().wait(0.005)
    return condition()


def test_read_ahead_reads_from_the_start_and_holds_at_most_depth() -> None:
    produced: list[int] = []

    def source():
        for i in range(100):
            produced.append(i)
            yield i

    stream = ReadAhead(source(), depth=10)
    try:
        # nothing taken yet: the reader fills its queue and waits
        assert _wait_until(lambda: stream.waiting() == 10)
        threading.Event().wait(0.05)
        assert stream.waiting() == 10 and len(produced) <= 11
        assert [next(stream) for _ in range(3)] == [0, 1, 2]
        assert _wait_until(lambda: stream.waiting() == 10)  # topped up, no more
        assert len(produced) <= 14
        assert list(stream) == list(range(3, 100))
    finally:
        stream.close()


def test_a_prepare_given_later_goes_to_the_items_read_after() -> None:
    stream = ReadAhead(iter(range(30)), depth=5, ahead=0)
    try:
        assert _wait_until(lambda: stream.waiting() == 5)
        stream.prepare = lambda item: item + 1000  # the reader is ahead: it prepares
        # the five waiting and the one the reader holds were read before
        assert list(stream) == [*range(6), *range(1006, 1030)]
    finally:
        stream.close()


def test_closing_read_ahead_stops_the_reader_and_closes_the_source() -> None:
    closed = threading.Event()

    def source():
        try:
            yield from range(1000)
        finally:
            closed.set()

    stream = ReadAhead(source(), depth=2)
    assert next(stream) == 0
    stream.close()
    assert closed.is_set()  # on the reader thread, before close returned
    with pytest.raises(StopIteration):
        next(stream)
