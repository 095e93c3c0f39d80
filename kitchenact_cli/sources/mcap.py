"""MCAP recordings, streamed: ROS 1, ROS 2, Foxglove protobuf and Foxglove JSON.

Messages are decoded by the mcap support packages' decoder factories (plus ``json`` for
Foxglove JSON channels), one message at a time and only for the topics in use. A channel
no factory can decode is skipped with one warning (``iter_decoded_messages`` would stop
the whole loop at it). A file without a readable footer (a recording cut short) is read
front to back with ``NonSeekingReader`` in file order; every frame before the damage is
delivered, then a warning ``truncated after N frames``.
"""

from __future__ import annotations

import heapq
import io
import json
import struct
from collections.abc import Callable, Generator, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

from mcap.data_stream import ReadDataStream
from mcap.decoder import DecoderFactory
from mcap.exceptions import EndOfFile, InvalidMagic, McapError
from mcap.reader import McapReader, NonSeekingReader, SeekingReader
from mcap.records import Channel, Chunk, ChunkIndex, Message, Schema
from mcap.stream_reader import CRCValidationError, StreamReader, breakup_chunk
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory
from mcap_ros1.decoder import DecoderFactory as Ros1DecoderFactory
from mcap_ros2.decoder import DecoderFactory as Ros2DecoderFactory

from kitchenact_cli.errors import SourceError
from kitchenact_cli.sources.base import SourceOptions, describe_damage, log
from kitchenact_cli.sources.ros1_views import Ros1ViewDecoderFactory
from kitchenact_cli.sources.select import RawMessage, RecordingSource, TopicMeta

try:  # the compressions the mcap reader uses raise their own errors on damaged chunks
    from zstandard import ZstdError
except ImportError:  # pragma: no cover - zstandard is a dependency of mcap
    ZstdError = McapError  # type: ignore[misc,assignment]

# What the readers really raise on a damaged or cut file: McapError and subclasses
# (EndOfFile, InvalidMagic, RecordLengthLimitExceeded), struct.error on a short record,
# CRCValidationError (a ValueError), ZstdError, RuntimeError from lz4, OSError/EOFError,
# KeyError from the reader for a message of a channel the file never declared (a damaged
# channel id), OverflowError for a damaged offset or length beyond what seek/read take,
# MemoryError for a chunk whose damaged uncompressed size zstd allocates up front (a
# frame without its content size).
DAMAGE_ERRORS: tuple[type[BaseException], ...] = (
    McapError,
    MemoryError,
    KeyError,
    OverflowError,
    struct.error,
    ValueError,
    ZstdError,
    RuntimeError,
    OSError,
    EOFError,
)
# No single record of a camera recording comes near this; a larger length is damage.
RECORD_SIZE_LIMIT = 1 << 30


class JsonDecoderFactory(DecoderFactory):
    """Decodes ``json`` channels (Foxglove JSON schemas) to plain dicts."""

    def decoder_for(
        self, message_encoding: str, schema: Schema | None
    ) -> Callable[[bytes], Any] | None:
        """``json.loads`` for JSON channels, None for the others."""
        if message_encoding != "json":
            return None
        return json.loads


class _CappedFile(io.BufferedReader):
    """A file whose ``read(n)`` asks for at most the file's size.

    The mcap reader reads a record's length field and then ``read(length)``: a damaged
    length would make Python allocate that many bytes first (a MemoryError, or minutes of
    paging) before finding the file shorter; capped, the short read is an EndOfFile.
    """

    def __init__(self, raw: io.FileIO) -> None:
        super().__init__(raw)
        self._size = max(1, raw.seek(0, io.SEEK_END))
        raw.seek(0)

    def read(self, size: int | None = -1) -> bytes:
        if size is not None and size > self._size:
            size = self._size
        return super().read(size)


class McapMessages:
    """The :class:`~kitchenact_cli.sources.select.MessageReader` of one MCAP file."""

    kind = "mcap"

    def __init__(self, path: Path) -> None:
        self.path = path
        self.damage = ""
        self._factories: list[DecoderFactory] = [
            Ros1ViewDecoderFactory(),  # ROS 1 images and tf without genpy objects
            Ros1DecoderFactory(),
            Ros2DecoderFactory(),
            ProtobufDecoderFactory(),
            JsonDecoderFactory(),
        ]
        self._decoders: dict[int, Callable[[bytes], Any] | None] = {}
        self._failed: set[int] = set()
        self._seekable = False
        self._chunk_indexes: list[ChunkIndex] = []
        self._counts: dict[int, int] = {}
        self._firsts: dict[int, Message] = {}
        self._lasts: dict[int, Message] = {}
        self._read_index()
        for channel in self._channels.values():
            self._decoder(channel)

    @contextmanager
    def _file(self) -> Iterator[IO[bytes]]:
        try:
            stream = _CappedFile(io.FileIO(self.path, "rb"))
        except OSError as exc:
            raise SourceError(f"{self.path}: cannot open ({exc.strerror})") from exc
        with stream:
            yield stream

    def _read_index(self) -> None:
        """Channels, schemas and counts: from the summary, else from one scan."""
        with self._file() as stream:
            try:
                reader = SeekingReader(stream, record_size_limit=RECORD_SIZE_LIMIT)
            except DAMAGE_ERRORS as exc:
                # too short for the 8 magic bytes (struct.error, EndOfFile) or other bytes
                reason = (
                    "it does not start with the MCAP magic bytes"
                    if isinstance(exc, InvalidMagic | struct.error | EndOfFile)
                    else describe_damage(exc)
                )
                raise SourceError(
                    f"{self.path}: not an MCAP file ({reason}); "
                    "check it is a complete .mcap recording"
                ) from exc
            try:
                summary = reader.get_summary()
            except DAMAGE_ERRORS as exc:
                # a recording cut short has no footer: read it front to back instead
                log.debug("%s: no readable summary (%s)", self.path, describe_damage(exc))
                summary = None
        # the seeking reader needs chunk indexes; without them (no summary, or an
        # unchunked file) one scan gives counts and each topic's first and last message
        if summary is not None and summary.chunk_indexes:
            self._channels: dict[int, Channel] = dict(summary.channels)
            self._schemas: dict[int, Schema] = dict(summary.schemas)
            self._seekable = True
            self._chunk_indexes = list(summary.chunk_indexes)
            if summary.statistics is not None:
                self._counts = dict(summary.statistics.channel_message_counts)
                return
        self._scan()

    def _scan(self) -> None:
        """One pass through the file in file order: counts, first and last messages."""
        self._channels, self._schemas, self._counts = {}, {}, {}
        with self._file() as stream:
            try:
                for record in StreamReader(stream, record_size_limit=RECORD_SIZE_LIMIT).records:
                    if isinstance(record, Schema):
                        self._schemas[record.id] = record
                    elif isinstance(record, Channel):
                        self._channels[record.id] = record
                    elif isinstance(record, Message):
                        cid = record.channel_id
                        self._counts[cid] = self._counts.get(cid, 0) + 1
                        first = self._firsts.get(cid)
                        if first is None or record.log_time < first.log_time:
                            self._firsts[cid] = record
                        last = self._lasts.get(cid)
                        if last is None or record.log_time >= last.log_time:
                            self._lasts[cid] = record
            except DAMAGE_ERRORS as exc:
                self.damage = describe_damage(exc)
        if not self._channels and self.damage:
            raise SourceError(
                f"{self.path}: no readable MCAP records ({self.damage}); "
                "the file is empty or not an MCAP recording"
            )

    def _schema(self, channel: Channel) -> Schema | None:
        return self._schemas.get(channel.schema_id) if channel.schema_id else None

    def _decoder(self, channel: Channel) -> Callable[[bytes], Any] | None:
        if channel.id in self._decoders:
            return self._decoders[channel.id]
        schema = self._schema(channel)
        decoder, reason = None, "no decoder for this schema and message encoding"
        for factory in self._factories:
            try:
                decoder = factory.decoder_for(channel.message_encoding, schema)
            # schema text comes from the file: its parsers raise assorted errors on
            # definitions they cannot read; the channel is skipped, not the file
            except Exception as exc:  # noqa: BLE001
                reason = f"its schema cannot be parsed ({describe_damage(exc)})"
                decoder = None
            if decoder is not None:
                break
        if decoder is None:
            log.warning(
                "%s: skipping topic %s (schema %s, encoding %s): %s",
                self.path,
                channel.topic,
                schema.name if schema else "none",
                channel.message_encoding,
                reason,
            )
        self._decoders[channel.id] = decoder
        return decoder

    def _decode(self, channel: Channel, message: Message) -> Any | None:
        decoder = self._decoder(channel)
        if decoder is None:
            return None
        try:
            return decoder(message.data)
        except Exception as exc:  # noqa: BLE001 - same reason as in _decoder
            # a damaged message costs itself: the topic's later messages are still read
            if channel.id not in self._failed:
                self._failed.add(channel.id)
                log.warning(
                    "%s: topic %s: a message does not decode (%s); such messages are "
                    "skipped", self.path, channel.topic, describe_damage(exc),
                )
            return None

    def topics(self) -> list[TopicMeta]:
        """Every channel as a topic (channels of one topic are merged)."""
        merged: dict[str, TopicMeta] = {}
        for cid, channel in sorted(self._channels.items()):
            schema = self._schema(channel)
            meta = TopicMeta(
                name=channel.topic,
                schema=schema.name if schema else "",
                encoding=channel.message_encoding,
                count=self._counts.get(cid, 0),
                readable=self._decoders.get(cid) is not None,
            )
            if channel.topic in merged:
                old = merged[channel.topic]
                meta = TopicMeta(
                    old.name, old.schema, old.encoding, old.count + meta.count, old.readable
                )
            merged[channel.topic] = meta
        return list(merged.values())

    def _channel_ids(self, topic: str) -> list[int]:
        return [cid for cid, ch in self._channels.items() if ch.topic == topic]

    def _end(self, topic: str, reverse: bool) -> RawMessage | None:
        ids = self._channel_ids(topic)
        if not self._seekable:
            table = self._lasts if reverse else self._firsts
            found = [table[cid] for cid in ids if cid in table]
            if not found:
                return None
            pick = max if reverse else min
            message = pick(found, key=lambda m: m.log_time)
            decoded = self._decode(self._channels[message.channel_id], message)
            return None if decoded is None else RawMessage(topic, message.log_time, decoded)
        items = self._iterate([topic], None, None, reverse=reverse)
        try:
            return next(items, None)
        finally:
            items.close()

    def first(self, topic: str) -> RawMessage | None:
        """The topic's first decodable message."""
        return self._end(topic, reverse=False)

    def last(self, topic: str) -> RawMessage | None:
        """The topic's last message (the index lets the reader go straight to it)."""
        return self._end(topic, reverse=True)

    def messages(
        self, topics: Sequence[str], start_ns: int | None, end_ns: int | None
    ) -> Iterator[RawMessage]:
        """Decoded messages of ``topics`` logged in ``[start_ns, end_ns)``, log order.

        Without an index (a cut file) the order is the file's; damage ends the stream and
        sets ``damage``.
        """
        yield from self._iterate(topics, start_ns, end_ns, reverse=False)

    def _iterate(
        self,
        topics: Sequence[str],
        start_ns: int | None,
        end_ns: int | None,
        reverse: bool,
    ) -> Generator[RawMessage, None, None]:
        wanted = [t for t in topics if t]
        self.damage = ""
        with self._file() as stream:
            if self._seekable and not reverse:
                for channel, message in self._by_chunk(stream, wanted, start_ns, end_ns):
                    decoded = self._decode(channel, message)
                    if decoded is not None:
                        yield RawMessage(channel.topic, message.log_time, decoded)
                return
            reader: McapReader
            if self._seekable:
                reader = SeekingReader(stream, record_size_limit=RECORD_SIZE_LIMIT)
            else:
                # log_time_order=True would sort the whole file in memory
                reader = NonSeekingReader(stream, record_size_limit=RECORD_SIZE_LIMIT)
            try:
                for _, channel, message in reader.iter_messages(
                    topics=wanted,
                    log_time_order=self._seekable,
                    reverse=reverse and self._seekable,
                    starting_at=start_ns,
                    ending_before=end_ns,
                ):
                    decoded = self._decode(channel, message)
                    if decoded is not None:
                        yield RawMessage(channel.topic, message.log_time, decoded)
            except DAMAGE_ERRORS as exc:
                self.damage = describe_damage(exc)

    def _span(self, start_ns: int, end_ns: int) -> str:
        """A chunk's time span, in seconds from the recording's first message."""
        first = min(c.message_start_time for c in self._chunk_indexes)
        return f"from {(start_ns - first) / 1e9:.2f} s to {(end_ns - first) / 1e9:.2f} s"

    def _chunk_records(self, chunk: Chunk) -> list[Any]:
        """The records of a chunk.

        One whose data does not match its CRC (damaged, but it decompresses) is read as
        it is, with a warning: what of it decodes is used.
        """
        try:
            return breakup_chunk(chunk, validate_crc=True)
        except CRCValidationError:
            log.warning(
                "%s: the chunk of messages logged %s does not match its CRC (damaged "
                "data); what of it decodes is used", self.path,
                self._span(chunk.message_start_time, chunk.message_end_time),
            )
            return breakup_chunk(chunk, validate_crc=False)

    def _by_chunk(
        self, stream: IO[bytes], topics: Sequence[str], start_ns: int | None,
        end_ns: int | None,
    ) -> Iterator[tuple[Channel, Message]]:
        """Messages of ``topics`` in ``[start_ns, end_ns)``, in log-time order, chunk by chunk.

        The order of the mcap reader's own (a queue of chunks and messages by log time,
        then position in the file), but a chunk that cannot be read (damaged compressed
        data, a wrong CRC, a damaged length) costs only its own messages: it is skipped
        with a warning and every other chunk is read, the ones the reader had already
        opened around it included.
        """
        ids = {cid for topic in topics for cid in self._channel_ids(topic)} if topics else None
        queue: list[tuple[tuple[int, int, int], Any]] = []
        for chunk in self._chunk_indexes:
            if start_ns is not None and chunk.message_end_time < start_ns:
                continue
            if end_ns is not None and chunk.message_start_time >= end_ns:
                continue
            if ids is not None and chunk.message_index_offsets \
                    and not ids & chunk.message_index_offsets.keys():
                continue
            heapq.heappush(queue, ((chunk.message_start_time, chunk.chunk_start_offset, -1),
                                   chunk))
        while queue:
            _, item = heapq.heappop(queue)
            if not isinstance(item, ChunkIndex):
                yield item
                continue
            try:
                stream.seek(item.chunk_start_offset + 1 + 8)
                records = self._chunk_records(Chunk.read(ReadDataStream(stream)))
            except DAMAGE_ERRORS as exc:
                log.warning(
                    "%s: a damaged chunk (%s) skipped: its messages, logged %s, are lost; "
                    "the chunks around it are read", self.path, describe_damage(exc),
                    self._span(item.message_start_time, item.message_end_time),
                )
                continue
            for index, record in enumerate(records):
                if not isinstance(record, Message):
                    continue
                channel = self._channels.get(record.channel_id)
                if channel is None or (ids is not None and record.channel_id not in ids):
                    continue
                if (start_ns is not None and record.log_time < start_ns) or (
                        end_ns is not None and record.log_time >= end_ns):
                    continue
                heapq.heappush(queue, ((record.log_time, item.chunk_start_offset, index),
                                       (channel, record)))


class McapSource(RecordingSource):
    """An MCAP recording as a stream of frames (see :mod:`kitchenact_cli.sources.select`)."""

    def __init__(self, path: Path, options: SourceOptions | None = None) -> None:
        super().__init__(Path(path), options or SourceOptions(), McapMessages(Path(path)))
