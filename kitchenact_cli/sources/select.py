"""What MCAP files and ROS bags share: topic choice, time ranges, sync, ``info``.

A recording reader (``mcap.py``, ``rosbag.py``) only has to list its topics, give the
first and last message of a topic and stream decoded messages of some topics in log-time
order (:class:`MessageReader`). :class:`RecordingSource` builds on that:

- topic choice (:func:`choose_topics`): the colour topic is the best-scoring image topic,
  colour encodings (raw ``rgb8``/``bgr8``..., or JPEG/PNG compressed) before Bayer raw
  before mono, a name with ``color``/``rgb`` first; depth is a ``16UC1``/``32FC1``/
  ``compressedDepth`` topic (or an image topic named ``depth``), registered depth first;
  every tf topic is read (``/tf_static`` as static). ``SourceOptions.topic`` /
  ``depth_topic`` override, an unknown name raises :class:`SourceError` listing the
  topics.
- time: a message's stamp is ``header.stamp`` (Foxglove ``timestamp``), else its log
  time; ``t`` counts from the first colour message's stamp.
- sync (:func:`assemble`): depth and hands are matched to each colour frame by nearest
  stamp within ``sync_tolerance``. A colour frame waits in a small look-ahead buffer
  until depth and tf have moved past its stamp plus the tolerance, or until the log time
  has moved ``SourceOptions.max_latency`` past it, so memory stays bounded by about a
  second of frames.
"""

from __future__ import annotations

import bisect
import itertools
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, NamedTuple, Protocol

from kitchenact_cli.errors import SourceError
from kitchenact_cli.records import Frame, SourceInfo, TopicInfo
from kitchenact_cli.sources import decode
from kitchenact_cli.sources.base import SourceOptions, log, same_size
from kitchenact_cli.sources.register import (
    DepthRegistration,
    Intrinsics,
    intrinsics_from_camera_info,
)
from kitchenact_cli.sources.ros1_views import TfTransforms
from kitchenact_cli.sources.tf import TransformBuffer, transforms_in

RAW_IMAGE_SCHEMAS = frozenset(
    {
        "sensor_msgs/Image",
        "sensor_msgs/msg/Image",
        "foxglove.RawImage",
        "foxglove_msgs/RawImage",
        "foxglove_msgs/msg/RawImage",
    }
)
COMPRESSED_IMAGE_SCHEMAS = frozenset(
    {
        "sensor_msgs/CompressedImage",
        "sensor_msgs/msg/CompressedImage",
        "foxglove.CompressedImage",
        "foxglove_msgs/CompressedImage",
        "foxglove_msgs/msg/CompressedImage",
    }
)
TF_SCHEMAS = frozenset(
    {
        "tf/tfMessage",
        "tf/msg/tfMessage",
        "tf2_msgs/TFMessage",
        "tf2_msgs/msg/TFMessage",
        "foxglove.FrameTransform",
        "foxglove.FrameTransforms",
        "foxglove_msgs/FrameTransform",
        "foxglove_msgs/msg/FrameTransform",
        "foxglove_msgs/FrameTransforms",
        "foxglove_msgs/msg/FrameTransforms",
    }
)

CAMERA_INFO_SCHEMAS = frozenset(
    {
        "sensor_msgs/CameraInfo",
        "sensor_msgs/msg/CameraInfo",
        "foxglove.CameraCalibration",
        "foxglove_msgs/CameraCalibration",
        "foxglove_msgs/msg/CameraCalibration",
    }
)

_COLOUR_ENCODINGS = frozenset(
    {"rgb8", "bgr8", "rgba8", "bgra8", "8UC3", "8UC4", "yuv422", "uyvy", "yuyv", "yuv422_yuy2"}
)
_MONO_ENCODINGS = frozenset({"mono8", "8UC1", "mono16"})


def schema_kind(schema: str) -> str:
    """``raw``, ``compressed`` or ``tf`` for the schemas kitchenact reads, else ``""``."""
    if schema in RAW_IMAGE_SCHEMAS:
        return "raw"
    if schema in COMPRESSED_IMAGE_SCHEMAS:
        return "compressed"
    if schema in TF_SCHEMAS:
        return "tf"
    return ""


@dataclass(frozen=True, slots=True)
class TopicMeta:
    """A topic as a reader sees it before decoding anything.

    Attributes:
        name: topic name.
        schema: schema (message type) name.
        encoding: message encoding (``ros1``, ``cdr``, ``protobuf``, ``json``).
        count: messages on the topic.
        readable: whether a decoder exists for it (unreadable ones were warned about).

    """

    name: str
    schema: str
    encoding: str
    count: int
    readable: bool = True

    @property
    def kind(self) -> str:
        """See :func:`schema_kind`."""
        return schema_kind(self.schema)


class RawMessage(NamedTuple):
    """A decoded message with its topic and log time (ns)."""

    topic: str
    log_ns: int
    message: Any


class MessageReader(Protocol):
    """What a recording format provides to :class:`RecordingSource`.

    ``messages`` ends early, without raising, when the recording is damaged, and then
    sets ``damage`` to a description of what went wrong.
    """

    kind: str
    damage: str

    def topics(self) -> list[TopicMeta]:
        """Every topic with its schema and count."""
        ...

    def first(self, topic: str) -> RawMessage | None:
        """The topic's first message (log time order)."""
        ...

    def last(self, topic: str) -> RawMessage | None:
        """The topic's last message (log time order)."""
        ...

    def messages(
        self, topics: Sequence[str], start_ns: int | None, end_ns: int | None
    ) -> Iterator[RawMessage]:
        """Decoded messages of ``topics`` logged in ``[start_ns, end_ns)``."""
        ...


@dataclass(frozen=True, slots=True)
class Selection:
    """The topics a run reads: colour, depth ("" for none), tf (static ones apart).

    ``unregistered``: the depth is in its own camera's frame; ``registration`` maps it
    onto the colour image (set by :class:`RecordingSource` from the camera infos and tf).
    """

    image: str
    depth: str = ""
    tf: tuple[str, ...] = ()
    tf_static: tuple[str, ...] = ()
    unregistered: bool = False
    registration: DepthRegistration | None = field(default=None, compare=False)


def message_stamp(item: RawMessage) -> int:
    """The message's own stamp (ns), else its log time."""
    return decode.stamp_ns(item.message) or item.log_ns


def _is_depth_topic(meta: TopicMeta, first: Any) -> bool:
    if first is not None and decode.is_depth_message(first):
        return True
    if "depth" not in meta.name.lower():
        return False
    if first is None:
        return True
    # a colourised depth view (rgb8 on a depth topic) is no depth
    return decode.is_compressed(first) or decode.message_encoding(first) == "mono16"


def colour_score(meta: TopicMeta, first: Any) -> tuple[float, int, str]:
    """Sort key of a colour topic candidate: highest first."""
    name = meta.name.lower()
    score = 0.0
    if first is not None:
        encoding = decode.message_encoding(first)
        if decode.is_compressed(first):
            score = 3.0
        elif encoding in _COLOUR_ENCODINGS:
            score = 3.1  # raw colour: lossless and cheapest to decode
        elif encoding.startswith("bayer_"):
            score = 2.0
        elif encoding in _MONO_ENCODINGS:
            score = 1.0
    if any(mark in name for mark in ("color", "colour", "rgb")):
        score += 0.5
    if "rect" in name:
        score += 0.2
    if any(mark in name for mark in ("mono", "/ir", "infra")):
        score -= 0.5
    return (score, meta.count, meta.name)


def depth_score(meta: TopicMeta, first: Any) -> tuple[float, int, str]:
    """Sort key of a depth topic candidate: highest first."""
    name = meta.name.lower()
    score = 1.0 if meta.kind == "raw" else 0.5
    if "registered" in name:
        score += 0.5  # aligned with the colour camera
    if first is not None and not decode.is_depth_message(first):
        score -= 0.2
    return (score, meta.count, meta.name)


def _unregistered(depth: Any, colour: Any, name: str) -> bool:
    """A depth topic in another optical frame than the colour image's (a Kinect driver's
    ``depth/image_raw``), by the frame ids of their first messages; one named
    ``registered`` is taken as aligned."""
    if depth is None or colour is None or "registered" in name.lower():
        return False
    depth_frame, colour_frame = decode.frame_id(depth), decode.frame_id(colour)
    return bool(depth_frame and colour_frame and depth_frame != colour_frame)


def _topic_list(topics: Iterable[TopicMeta]) -> str:
    return ", ".join(f"{t.name} ({t.schema})" for t in topics) or "none"


def choose_topics(
    path: Path,
    topics: Sequence[TopicMeta],
    firsts: Mapping[str, Any],
    options: SourceOptions,
) -> Selection:
    """Pick the colour, depth and tf topics of a recording.

    Args:
        path: the recording, named in errors.
        topics: every topic.
        firsts: the first decoded message of each image topic (by name).
        options: ``topic`` / ``depth_topic`` overrides.

    Raises:
        SourceError: an override names no image topic of the file, or there is no colour
            image topic.

    """
    by_name = {t.name: t for t in topics}
    images = [t for t in topics if t.kind in ("raw", "compressed") and t.readable]
    for wanted, what in ((options.topic, "--topic"), (options.depth_topic, "--depth-topic")):
        if wanted and wanted not in by_name:
            raise SourceError(
                f"{path}: {what} {wanted} is not in this recording; "
                f"its topics: {_topic_list(topics)}"
            )
        if wanted and by_name[wanted] not in images:
            raise SourceError(
                f"{path}: {what} {wanted} is a {by_name[wanted].schema}, not a readable "
                f"image topic; image topics: {_topic_list(images)}"
            )
    depth_like = [t for t in images if _is_depth_topic(t, firsts.get(t.name))]
    if options.topic:
        image = options.topic
    else:
        colour = [t for t in images if t not in depth_like and t.count > 0]
        if not colour:
            raise SourceError(
                f"{path}: no colour image topic (sensor_msgs Image/CompressedImage, "
                f"foxglove RawImage/CompressedImage); its topics: {_topic_list(topics)}"
            )
        image = max(colour, key=lambda t: colour_score(t, firsts.get(t.name))).name
    if options.depth_topic is not None:
        depth = options.depth_topic
    else:
        candidates = [t for t in depth_like if t.name != image and t.count > 0]
        depth = (
            max(candidates, key=lambda t: depth_score(t, firsts.get(t.name))).name
            if candidates
            else ""
        )
    # read as if aligned, such depth lands beside the objects it belongs to: registered
    unregistered = bool(depth and options.depth_topic is None
                        and _unregistered(firsts.get(depth), firsts.get(image), depth))
    tf = [t.name for t in topics if t.kind == "tf" and t.readable and t.count > 0]
    static = tuple(n for n in tf if "static" in n.lower())
    return Selection(
        image=image,
        depth=depth,
        tf=tuple(n for n in tf if n not in static),
        tf_static=static,
        unregistered=unregistered,
    )


def _static_transforms(reader: MessageReader, selection: Selection) -> TransformBuffer:
    """The transforms of the first message of each tf topic, all held as static (a
    driver's camera links are published once, on ``/tf_static`` or, latched, on ``/tf``)."""
    buffer = TransformBuffer()
    for topic in (*selection.tf_static, *selection.tf):
        first = reader.first(topic)
        if first is None:
            continue
        message = first.message
        transforms = (message.stamped(first.log_ns) if isinstance(message, TfTransforms)
                      else transforms_in(message, first.log_ns))
        for transform in transforms:
            buffer.add(transform, static=True)
    return buffer


def depth_registration(path: Path, reader: MessageReader, topics: Sequence[TopicMeta],
                       firsts: Mapping[str, Any], selection: Selection
                       ) -> DepthRegistration | None:
    """The registration of ``selection.depth`` to the colour image, from the camera infos
    whose frames are the two images' and the tf between the frames; ``None``, with one
    warning naming what is missing, when a piece is not in the recording."""
    depth_frame = decode.frame_id(firsts[selection.depth])
    colour_frame = decode.frame_id(firsts[selection.image])
    infos: dict[str, Intrinsics] = {}
    for meta in topics:
        if meta.schema in CAMERA_INFO_SCHEMAS and meta.readable and meta.count > 0:
            first = reader.first(meta.name)
            found = intrinsics_from_camera_info(first.message) if first is not None else None
            if found is not None:
                infos.setdefault(found.frame_id, found)
    missing = [f"a camera_info of {frame}" for frame in (depth_frame, colour_frame)
               if frame not in infos]
    transform = _static_transforms(reader, selection).between(depth_frame, colour_frame, 0, 0)
    if transform is None:
        missing.append(f"a tf between {depth_frame} and {colour_frame}")
    if missing or transform is None:
        log.warning(
            "%s: depth %s is in its own camera's frame (%s), not the colour image's (%s), "
            "and the recording has no %s to register it; no depth used (record a "
            "depth_registered topic, or give --depth-topic to use it as it is)",
            path, selection.depth, depth_frame, colour_frame, " nor ".join(missing))
        return None
    return DepthRegistration(infos[depth_frame], infos[colour_frame], transform)


def _nearest(stamps: list[int], at: int, tolerance: int) -> int | None:
    i = bisect.bisect_left(stamps, at)
    near = [j for j in (i - 1, i) if 0 <= j < len(stamps)]
    if not near:
        return None
    best = min(near, key=lambda j: abs(stamps[j] - at))
    return best if abs(stamps[best] - at) <= tolerance else None


class _Pending(NamedTuple):
    stamp: int
    order: int
    log_ns: int
    message: Any


class _Synchroniser:
    """What :func:`assemble` keeps between messages.

    The colour frames waiting, the depth and transforms seen, the newest stamp of each
    stream.
    """

    def __init__(self, selection: Selection, t0_ns: int, options: SourceOptions) -> None:
        self.selection = selection
        self.t0_ns = t0_ns
        self.options = options
        self.tolerance = round(options.sync_tolerance * 1e9)
        self.latency = round(options.max_latency * 1e9)
        self.tf_topics = set(selection.tf) | set(selection.tf_static)
        self.pending: list[_Pending] = []
        self.depth_stamps: list[int] = []
        self.depth_messages: list[Any] = []
        self.buffer = TransformBuffer()
        self.colour_latest = self.depth_latest = self.tf_latest = -(2**63)
        self.order = itertools.count()
        self.decoded_depth: tuple[int, Any] | None = None  # (id of message, metres) of the last

    def add(self, item: RawMessage) -> None:
        """Take one message: a colour frame waits, depth and transforms are kept."""
        selection = self.selection
        stamp = message_stamp(item)
        if item.topic == selection.image:
            self.colour_latest = max(self.colour_latest, stamp)
            if self.options.in_range((stamp - self.t0_ns) / 1e9):
                bisect.insort(self.pending,
                              _Pending(stamp, next(self.order), item.log_ns, item.message))
        elif item.topic == selection.depth:
            at = bisect.bisect_right(self.depth_stamps, stamp)
            self.depth_stamps.insert(at, stamp)
            self.depth_messages.insert(at, item.message)
            self.depth_latest = max(self.depth_latest, stamp)
        elif item.topic in self.tf_topics:
            static = item.topic in selection.tf_static
            transforms = (
                item.message.stamped(item.log_ns)
                if isinstance(item.message, TfTransforms)
                else transforms_in(item.message, item.log_ns)
            )
            for transform in transforms:
                self.buffer.add(transform, static=static)
                if not static:
                    self.tf_latest = max(self.tf_latest, transform.stamp_ns)

    def ready(self, frame: _Pending, log_now: int) -> bool:
        """Whether a waiting frame has all it will get (or has waited the latency)."""
        tolerance = self.tolerance
        if log_now - frame.log_ns > tolerance + self.latency:
            return True
        depth_done = not self.selection.depth or self.depth_latest > frame.stamp + tolerance
        tf_done = not self.selection.tf or self.tf_latest > frame.stamp + tolerance
        # a colour frame stamped earlier may still arrive (stamps need not follow log
        # time): wait until the colour stream itself has moved a tolerance past
        colour_done = self.colour_latest > frame.stamp + tolerance
        return colour_done and depth_done and tf_done

    def emit(self, frame: _Pending, number: int) -> Frame | None:
        """The frame with its nearest depth and hands (``None``: its image is unreadable)."""
        selection = self.selection
        try:
            bgr = decode.to_bgr(frame.message, selection.image)
        except SourceError as exc:
            if number == 0:
                raise  # the topic cannot be read at all: say so
            log.warning("%s; frame skipped", exc)
            return None
        depth = None
        at = _nearest(self.depth_stamps, frame.stamp, self.tolerance)
        if at is not None:
            message = self.depth_messages[at]
            if self.decoded_depth is None or self.decoded_depth[0] != id(message):
                reading = decode.to_depth(message, selection.depth)
                if selection.registration is not None:
                    reading = selection.registration(reading)
                self.decoded_depth = (id(message), reading)
            depth = self.decoded_depth[1]
        hands = (
            self.buffer.hands(frame.stamp, decode.frame_id(frame.message), self.tolerance)
            if self.tf_topics
            else ()
        )
        return Frame(
            index=number,
            t=(frame.stamp - self.t0_ns) / 1e9,
            stamp_ns=frame.stamp,
            bgr=bgr,
            depth=depth,
            hands=hands,
        )

    def forget(self) -> None:
        """Drop depth and transforms no later frame can need.

        Kept: from the oldest waiting frame on, or (nothing waiting) from a latency before
        the newest colour stamp; colour stamps, not log times, as header stamps and log
        times may be years apart.
        """
        stamp = self.pending[0].stamp if self.pending else self.colour_latest - self.latency
        cut = bisect.bisect_left(self.depth_stamps, stamp - self.tolerance)
        if cut > 1:
            del self.depth_stamps[: cut - 1]
            del self.depth_messages[: cut - 1]
        self.buffer.prune(stamp - self.tolerance)


def assemble(
    items: Iterable[RawMessage],
    selection: Selection,
    t0_ns: int,
    options: SourceOptions,
) -> Iterator[Frame]:
    """Turn a log-time ordered message stream into synchronised frames.

    Args:
        items: decoded messages of the selected topics in log-time order.
        selection: which topic is colour, depth, tf.
        t0_ns: the stamp (ns) that is ``t = 0``.
        options: time range, sync tolerance and latency.

    Yields:
        frames in stamp order, indexed from 0, with the nearest depth and hands within
        ``options.sync_tolerance``.

    """
    sync = _Synchroniser(selection, t0_ns, options)
    pending = sync.pending
    delivered = 0
    for item in items:
        sync.add(item)
        while pending and sync.ready(pending[0], item.log_ns):
            frame = sync.emit(pending.pop(0), delivered)
            if frame is not None:
                delivered += 1
                yield frame
        sync.forget()
    for waiting in pending:
        frame = sync.emit(waiting, delivered)
        if frame is not None:
            delivered += 1
            yield frame


class RecordingSource:
    """A :class:`~kitchenact_cli.sources.base.FrameSource` over a :class:`MessageReader`.

    Subclasses set up the reader (MCAP, rosbags); everything else is here.
    """

    def __init__(self, path: Path, options: SourceOptions, reader: MessageReader) -> None:
        self.path = Path(path)
        self.options = options
        self._reader = reader
        self._topics = reader.topics()
        self._firsts: dict[str, RawMessage] = {}
        for meta in self._topics:
            if meta.kind in ("raw", "compressed") and meta.readable and meta.count > 0:
                first = reader.first(meta.name)
                if first is not None:
                    self._firsts[meta.name] = first
        self.selection = choose_topics(
            self.path,
            self._topics,
            {name: item.message for name, item in self._firsts.items()},
            options,
        )
        if self.selection.unregistered:
            registration = depth_registration(
                self.path, reader, self._topics,
                {name: item.message for name, item in self._firsts.items()}, self.selection)
            self.selection = (replace(self.selection, registration=registration)
                              if registration is not None
                              else replace(self.selection, depth="", unregistered=False))
        start = self._firsts.get(self.selection.image)
        if start is None:
            # read again: ``damage`` tells of the last read, which may be another topic's
            if reader.first(self.selection.image) is None and reader.damage:
                raise SourceError(
                    f"{self.path}: no message of topic {self.selection.image} can be read "
                    f"({reader.damage}); the recording is damaged before its first frame"
                )
            raise SourceError(f"{self.path}: topic {self.selection.image} has no messages")
        self._t0_ns = message_stamp(start)
        # log time minus stamp of the first frame: maps a stamp window to a log window
        self._log_offset = start.log_ns - self._t0_ns

    def _log_window(self) -> tuple[int | None, int | None]:
        margin = round(self.options.sync_tolerance * 1e9) + round(self.options.window_slack * 1e9)
        lo = hi = None
        if self.options.start is not None:
            lo = self._t0_ns + round(self.options.start * 1e9) + self._log_offset - margin
        if self.options.end is not None:
            hi = self._t0_ns + round(self.options.end * 1e9) + self._log_offset + margin
        return lo, hi

    def used_topics(self) -> list[str]:
        """The topics :meth:`frames` reads: colour, tf, static tf, depth."""
        selection = self.selection
        topics = [selection.image, *selection.tf, *selection.tf_static]
        if selection.depth:
            topics.append(selection.depth)
        return topics

    def frames(self) -> Iterator[Frame]:
        """Yield the selected colour frames in stamp order, with depth and hands.

        Damage part-way through ends the stream after the frames before it, with the
        warning ``truncated after N frames``.
        """
        lo, hi = self._log_window()
        # static transforms are published once at the start: read them whatever the range
        items: Iterable[RawMessage] = self._reader.messages(self.used_topics(), lo, hi)
        if lo is not None and self.selection.tf_static:
            statics = list(self._reader.messages(list(self.selection.tf_static), None, lo))
            items = itertools.chain(statics, items)
        delivered = 0
        try:
            for frame in same_size(
                    assemble(items, self.selection, self._t0_ns, self.options), self.path):
                delivered += 1
                yield frame
        except SourceError as exc:
            raise self._in_file(exc) from exc
        if self._reader.damage:
            log.warning(
                "%s: the recording is cut short or damaged (%s); truncated after %d frames",
                self.path,
                self._reader.damage,
                delivered,
            )

    def _in_file(self, exc: SourceError) -> SourceError:
        """``exc`` naming this recording (the decoders know the topic, not the file)."""
        if str(exc).startswith(str(self.path)):
            return exc
        return SourceError(f"{self.path}: {exc}; choose another topic (--topic, --depth-topic)")

    def _count_in_range(self) -> tuple[int, int, int]:
        """Frames in the time range, with their first and last stamps (a scan)."""
        lo, hi = self._log_window()
        count, first, last = 0, 0, 0
        for item in self._reader.messages([self.selection.image], lo, hi):
            stamp = message_stamp(item)
            if self.options.in_range((stamp - self._t0_ns) / 1e9):
                count += 1
                first = stamp if count == 1 else min(first, stamp)
                last = max(last, stamp)
        return count, first, last

    def _topic_info(self, meta: TopicMeta) -> TopicInfo:
        selection = self.selection
        role = ""
        if meta.name == selection.image:
            role = "image"
        elif meta.name == selection.depth:
            role = "depth"
        elif meta.name in selection.tf or meta.name in selection.tf_static:
            role = "tf"
        encoding, width, height = "", 0, 0
        first = self._firsts.get(meta.name)
        if first is not None:
            encoding = decode.message_encoding(first.message)
            try:
                if role == "image":
                    height, width = decode.to_bgr(first.message, meta.name).shape[:2]
                elif role == "depth":
                    height, width = decode.to_depth(first.message, meta.name).shape[:2]
                elif not decode.is_compressed(first.message):
                    fields = decode.image_fields(first.message)
                    width, height = fields.width, fields.height
            except SourceError as exc:
                raise self._in_file(exc) from exc
        return TopicInfo(
            name=meta.name,
            schema=meta.schema,
            encoding=meta.encoding,
            count=meta.count,
            role=role,
            image_encoding=encoding,
            width=width,
            height=height,
        )

    def info(self) -> SourceInfo:
        """Describe the recording: topics, counts, image size, fps and duration.

        Raises:
            SourceError: the chosen colour or depth topic has an unsupported encoding.

        """
        if self._reader.damage:
            log.warning(
                "%s: the recording is cut short or damaged (%s); counts cover what comes "
                "before the damage",
                self.path,
                self._reader.damage,
            )
        topics = tuple(self._topic_info(meta) for meta in self._topics)
        image = next(t for t in topics if t.role == "image")
        if self.options.start is None and self.options.end is None:
            frames = image.count
            first = self._t0_ns
            last_item = self._reader.last(self.selection.image)
            last = message_stamp(last_item) if last_item is not None else first
        else:
            frames, first, last = self._count_in_range()
        span = max(last - first, 0) / 1e9
        fps = (frames - 1) / span if frames > 1 and span > 0 else 0.0
        duration = span + (1.0 / fps if fps > 0 else 0.0)
        return SourceInfo(
            path=self.path,
            kind=self._reader.kind,
            frames=frames,
            fps=fps,
            duration=duration,
            width=image.width,
            height=image.height,
            image_topic=self.selection.image,
            depth_topic=self.selection.depth,
            tf_topic=", ".join((*self.selection.tf, *self.selection.tf_static)),
            topics=topics,
        )
