"""ROS 1 images and tf read straight from their bytes, without a generated message class.

``mcap_ros1`` deserialises a message field by field into Python objects (genpy): the
pixels of a colour or depth image are copied out of the record, every transform of a tf
message becomes nested objects whose quaternion :mod:`~kitchenact_cli.sources.tf` then
turns into a matrix one at a time. Here a ``sensor_msgs/CompressedImage`` or
``sensor_msgs/Image`` keeps its pixels as a ``memoryview`` of the record (decoded by
OpenCV or viewed by numpy only when a frame is delivered) and a ``tf/tfMessage`` gives
its transforms straight from the record's doubles
(:func:`~kitchenact_cli.sources.rotation.rigid_matrix`). The objects carry the
field names :mod:`~kitchenact_cli.sources.decode` reads, so the rest of the reader does
not tell them from genpy's.

A message whose bytes do not match its standard layout (a custom definition under a
standard name, a damaged record) goes to ``mcap_ros1``'s decoder instead.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt
from mcap.decoder import DecoderFactory
from mcap.records import Schema
from mcap_ros1.decoder import DecoderFactory as Ros1DecoderFactory

from kitchenact_cli.sources.rotation import rigid_matrix
from kitchenact_cli.sources.tf import StampedTransform

_U32 = struct.Struct("<I")
_HEADER = struct.Struct("<III")  # seq, stamp secs, stamp nsecs
_IMAGE_SIZE = struct.Struct("<II")  # height, width
_IMAGE_LAYOUT = struct.Struct("<BI")  # is_bigendian, step
_POSE = struct.Struct("<7d")  # translation xyz, rotation xyzw

TF_SCHEMAS = frozenset({"tf/tfMessage", "tf2_msgs/TFMessage"})


class Stamp(NamedTuple):
    """``time``, as ROS 1 names its fields."""

    secs: int
    nsecs: int


class Header(NamedTuple):
    """``std_msgs/Header``."""

    seq: int
    stamp: Stamp
    frame_id: str


class CompressedImage(NamedTuple):
    """``sensor_msgs/CompressedImage``; ``data`` a view of the record."""

    header: Header
    format: str
    data: memoryview


class Image(NamedTuple):
    """``sensor_msgs/Image``; ``data`` a view of the record."""

    header: Header
    height: int
    width: int
    encoding: str
    is_bigendian: int
    step: int
    data: memoryview


class TfTransforms(NamedTuple):
    """The transforms of one ``tf/tfMessage``: ``(parent, child, stamp ns, matrix)`` each."""

    transforms: tuple[tuple[str, str, int, npt.NDArray[np.float64]], ...]

    def stamped(self, log_ns: int = 0) -> list[StampedTransform]:
        """As :func:`~kitchenact_cli.sources.tf.transforms_in` gives them."""
        return [
            StampedTransform(parent, child, stamp or log_ns, matrix)
            for parent, child, stamp, matrix in self.transforms
        ]


class _Cursor:
    """Reads the fields of one ROS 1 record in order."""

    __slots__ = ("at", "data")

    def __init__(self, data: bytes | memoryview) -> None:
        self.data = memoryview(data)
        self.at = 0

    def unpack(self, layout: struct.Struct) -> tuple[Any, ...]:
        values = layout.unpack_from(self.data, self.at)
        self.at += layout.size
        return values

    def string(self) -> str:
        return bytes(self.block()).decode("utf-8")

    def block(self) -> memoryview:
        (length,) = self.unpack(_U32)
        if self.at + length > len(self.data):
            raise ValueError("a field runs past the end of the record")
        view = self.data[self.at : self.at + length]
        self.at += length
        return view

    def header(self) -> Header:
        seq, secs, nsecs = self.unpack(_HEADER)
        return Header(seq, Stamp(secs, nsecs), self.string())

    def done(self) -> None:
        if self.at != len(self.data):
            raise ValueError("the record is longer than its standard layout")


def compressed_image(data: bytes) -> CompressedImage:
    """A ``sensor_msgs/CompressedImage`` record."""
    cursor = _Cursor(data)
    message = CompressedImage(cursor.header(), cursor.string(), cursor.block())
    cursor.done()
    return message


def image(data: bytes) -> Image:
    """A ``sensor_msgs/Image`` record."""
    cursor = _Cursor(data)
    header = cursor.header()
    height, width = cursor.unpack(_IMAGE_SIZE)
    encoding = cursor.string()
    is_bigendian, step = cursor.unpack(_IMAGE_LAYOUT)
    message = Image(header, height, width, encoding, is_bigendian, step, cursor.block())
    cursor.done()
    return message


def tf_transforms(data: bytes) -> TfTransforms:
    """A ``tf/tfMessage`` (or ``tf2_msgs/TFMessage``) record, names without a leading ``/``."""
    cursor = _Cursor(data)
    (count,) = cursor.unpack(_U32)
    transforms = []
    for _ in range(count):
        header = cursor.header()
        child = cursor.string()
        pose = cursor.unpack(_POSE)
        transforms.append((
            header.frame_id.lstrip("/"),
            child.lstrip("/"),
            header.stamp.secs * 1_000_000_000 + header.stamp.nsecs,
            rigid_matrix(pose[:3], pose[3:]),
        ))
    cursor.done()
    return TfTransforms(tuple(transforms))


_READERS: dict[str, Callable[[bytes], Any]] = {
    "sensor_msgs/CompressedImage": compressed_image,
    "sensor_msgs/Image": image,
    **{name: tf_transforms for name in TF_SCHEMAS},
}


class Ros1ViewDecoderFactory(DecoderFactory):
    """Decoders for the ROS 1 images and tf; other schemas are left to the next factory."""

    def __init__(self) -> None:
        self._fallback = Ros1DecoderFactory()

    def decoder_for(
        self, message_encoding: str, schema: Schema | None
    ) -> Callable[[bytes], Any] | None:
        """A decoder for a ROS 1 image or tf channel; None for any other."""
        if message_encoding != "ros1" or schema is None or schema.encoding != "ros1msg":
            return None
        read = _READERS.get(schema.name)
        if read is None:
            return None
        fallback = self._fallback.decoder_for(message_encoding, schema)

        def decode(data: bytes) -> Any:
            try:
                return read(data)
            except (ValueError, struct.error, UnicodeDecodeError):
                if fallback is None:
                    raise
                return fallback(data)  # not the standard layout: genpy reads it

        return decode
