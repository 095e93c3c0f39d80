"""ROS 1 ``.bag`` files and ROS 2 bag folders (sqlite3 or mcap storage), via rosbags.

``rosbags.highlevel.AnyReader`` reads both and deserialises with the type definitions
the bag carries; a ROS 2 bag without them falls back to the ``ROS2_HUMBLE`` type store.
Topic choice, sync, time range and ``info`` are shared with the MCAP reader
(:mod:`kitchenact_cli.sources.select`).
"""

from __future__ import annotations

import functools
import sqlite3
import struct
from collections.abc import Generator, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.interfaces import Connection
from rosbags.rosbag1 import ReaderError as Rosbag1Error
from rosbags.rosbag2 import ReaderError as Rosbag2Error
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

from kitchenact_cli.errors import SourceError
from kitchenact_cli.sources.base import SourceOptions, describe_damage, log
from kitchenact_cli.sources.select import RawMessage, RecordingSource, TopicMeta

# What rosbags and its storage layers raise on damaged data part-way through a bag:
# MemoryError and OverflowError when a damaged chunk size in a ROS 2 bag's MCAP index is
# read(size) at once.
DAMAGE_ERRORS: tuple[type[BaseException], ...] = (
    AnyReaderError,
    MemoryError,
    OverflowError,
    Rosbag1Error,
    Rosbag2Error,
    sqlite3.Error,
    struct.error,
    OSError,
    EOFError,
    ValueError,
    RuntimeError,  # lz4 on a damaged chunk
)

# rosbags raises KeyError too when a bag names a storage plugin it does not know
OPEN_ERRORS: tuple[type[BaseException], ...] = (*DAMAGE_ERRORS, KeyError)


@functools.cache
def _default_typestore() -> Typestore:
    """Types for ROS 2 bags that carry no definitions (built once: it takes a while)."""
    return get_typestore(Stores.ROS2_HUMBLE)


class RosbagMessages:
    """The :class:`~kitchenact_cli.sources.select.MessageReader` of a bag."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.damage = ""
        self._failed: set[str] = set()
        with self._open() as reader:
            self.kind = "rosbag2" if reader.is2 else "rosbag1"
            self._start, self._end = reader.start_time, reader.end_time
            known = set(reader.typestore.fielddefs)
            self._topics = []
            for name, topic in sorted(reader.topics.items()):
                connection = topic.connections[0]
                encoding = (
                    getattr(connection.ext, "serialization_format", "cdr") if reader.is2 else "ros1"
                )
                self._topics.append(
                    TopicMeta(
                        name=name,
                        schema=topic.msgtype or "",
                        encoding=encoding,
                        count=topic.msgcount,
                        readable=topic.msgtype in known,
                    )
                )
                if topic.msgtype not in known:
                    log.warning(
                        "%s: skipping topic %s (type %s): no definition for it in the bag",
                        path,
                        name,
                        topic.msgtype,
                    )

    @contextmanager
    def _open(self) -> Iterator[AnyReader]:
        try:
            reader = AnyReader([self.path], default_typestore=_default_typestore())
            reader.open()
        except OPEN_ERRORS as exc:
            if self.path.suffix != ".bag":
                hint = "check it is a complete ROS 2 bag folder (metadata.yaml and storage)"
            elif "magic" in str(exc).lower():
                hint = "this is not a ROS 1 bag file"
            else:
                hint = "a .bag cut short loses its index: run `rosbag reindex` on it"
            raise SourceError(
                f"{self.path}: cannot read this bag ({describe_damage(exc)}); {hint}"
            ) from exc
        try:
            yield reader
        finally:
            reader.close()

    def topics(self) -> list[TopicMeta]:
        """Every topic with its type and count."""
        return list(self._topics)

    def _deserialize(self, reader: AnyReader, connection: Connection, raw: bytes) -> Any:
        if connection.topic in self._failed:
            return None
        try:
            return reader.deserialize(raw, connection.msgtype)
        except (AnyReaderError, SerdeError, ValueError, KeyError, struct.error) as exc:
            self._failed.add(connection.topic)
            log.warning(
                "%s: skipping topic %s: a message does not deserialise (%s)",
                self.path,
                connection.topic,
                exc,
            )
            return None

    def _iterate(
        self, topics: Sequence[str], start_ns: int | None, end_ns: int | None
    ) -> Generator[RawMessage, None, None]:
        self.damage = ""
        with self._open() as reader:
            wanted = [c for c in reader.connections if c.topic in set(topics)]
            if not wanted:
                return
            try:
                for connection, log_ns, raw in reader.messages(
                    connections=wanted, start=start_ns, stop=end_ns
                ):
                    message = self._deserialize(reader, connection, raw)
                    if message is not None:
                        yield RawMessage(connection.topic, log_ns, message)
            except DAMAGE_ERRORS as exc:
                self.damage = describe_damage(exc)

    def first(self, topic: str) -> RawMessage | None:
        """The topic's first message."""
        items = self._iterate([topic], None, None)
        try:
            return next(items, None)
        finally:
            items.close()

    def last(self, topic: str, window_ns: int = 5_000_000_000) -> RawMessage | None:
        """The topic's last message: searched in a window of ``window_ns`` before the end,
        widening eightfold until it holds one (the same message whatever the window)."""
        window = window_ns
        while True:
            start = max(self._end - window, self._start)
            found = None
            for found in self._iterate([topic], start, None):  # noqa: B007 - keep the last
                pass
            if found is not None or start <= self._start:
                return found
            window *= 8

    def messages(
        self, topics: Sequence[str], start_ns: int | None, end_ns: int | None
    ) -> Iterator[RawMessage]:
        """Deserialised messages of ``topics`` logged in ``[start_ns, end_ns)``."""
        yield from self._iterate(topics, start_ns, end_ns)


class RosbagSource(RecordingSource):
    """A ROS 1 .bag or ROS 2 bag folder as a stream of frames."""

    def __init__(self, path: Path, options: SourceOptions | None = None) -> None:
        super().__init__(Path(path), options or SourceOptions(), RosbagMessages(Path(path)))
