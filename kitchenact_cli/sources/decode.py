"""Message fields to images: pure functions shared by the MCAP and ROS bag readers.

The same field names serve every flavour a recording can hold: ROS 1 messages decoded by
``mcap_ros1`` (genpy objects), ROS 2 messages from ``mcap_ros2``, rosbags' dataclasses,
Foxglove protobuf messages and Foxglove JSON (plain dicts, ``data`` in base64). Colour
comes out as BGR ``uint8`` of shape ``(h, w, 3)``, depth as ``float32`` metres of shape
``(h, w)`` with NaN where the sensor has no reading.

ROS encodings follow ``sensor_msgs/image_encodings.h``. OpenCV names its Bayer
conversions after the second row of the pattern, so ROS ``bayer_rggb8`` is
``COLOR_BayerBG2BGR``, ``bayer_grbg8`` is ``COLOR_BayerGB2BGR`` and so on
(``BAYER_TO_OPENCV``).
"""

from __future__ import annotations

import base64
import struct
from typing import Any, NamedTuple, cast

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.errors import SourceError
from kitchenact_cli.user_files import library_messages

_U8 = npt.NDArray[np.uint8]

# ROS pattern (first two pixels of the first two rows) -> OpenCV's conversion code.
BAYER_TO_OPENCV: dict[str, int] = {
    "rggb": cv2.COLOR_BayerBG2BGR,
    "bggr": cv2.COLOR_BayerRG2BGR,
    "gbrg": cv2.COLOR_BayerGR2BGR,
    "grbg": cv2.COLOR_BayerGB2BGR,
}

# encoding -> (numpy kind and byte size, channels)
_LAYOUT: dict[str, tuple[str, int]] = {
    "rgb8": ("u1", 3),
    "bgr8": ("u1", 3),
    "rgba8": ("u1", 4),
    "bgra8": ("u1", 4),
    "mono8": ("u1", 1),
    "8UC1": ("u1", 1),
    "8UC3": ("u1", 3),
    "8UC4": ("u1", 4),
    "mono16": ("u2", 1),
    "16UC1": ("u2", 1),
    "32FC1": ("f4", 1),
    "yuv422": ("u1", 2),  # UYVY
    "uyvy": ("u1", 2),
    "yuyv": ("u1", 2),
    "yuv422_yuy2": ("u1", 2),
    **{f"bayer_{p}8": ("u1", 1) for p in BAYER_TO_OPENCV},
    **{f"bayer_{p}16": ("u2", 1) for p in BAYER_TO_OPENCV},
}

# mono16 is read as depth (mm) on a depth topic and as grey elsewhere
DEPTH_ENCODINGS = frozenset({"16UC1", "32FC1", "mono16"})

# compressedDepth: a 12-byte ConfigHeader (int32 format, float32 depthParam[2]) then PNG
_COMPRESSED_DEPTH_HEADER = struct.Struct("<iff")


class ImageFields(NamedTuple):
    """The fields of a raw image message (sensor_msgs/Image, foxglove.RawImage)."""

    encoding: str
    width: int
    height: int
    step: int
    is_bigendian: bool
    data: bytes | memoryview | npt.NDArray[np.uint8]
    frame_id: str


def field(message: Any, name: str, default: Any = None) -> Any:
    """A message field by name, whether the message is an object or a JSON dict."""
    if isinstance(message, dict):
        return message.get(name, default)
    return getattr(message, name, default)


def _as_bytes(data: Any) -> Any:
    """The buffer of a ``uint8[]`` / ``bytes`` field (Foxglove JSON sends base64 text)."""
    if isinstance(data, str):
        return base64.b64decode(data)
    if isinstance(data, list | tuple):
        return bytes(data)
    return data


def time_ns(stamp: Any) -> int:
    """A time value in ns (0 when absent).

    Reads ROS 1 (secs/nsecs), ROS 2 (sec/nanosec), protobuf Timestamp (seconds/nanos)
    and Foxglove JSON (sec/nsec) times.
    """
    if stamp is None:
        return 0
    for sec_name, nsec_name in (
        ("sec", "nanosec"),
        ("secs", "nsecs"),
        ("seconds", "nanos"),
        ("sec", "nsec"),
    ):
        sec = field(stamp, sec_name)
        nsec = field(stamp, nsec_name)
        if sec is not None and nsec is not None:
            return int(sec) * 1_000_000_000 + int(nsec)
    return 0


def stamp_ns(message: Any) -> int:
    """The message's own stamp (ns): ``header.stamp`` or ``timestamp``; 0 when absent."""
    header = field(message, "header")
    if header is not None:
        return time_ns(field(header, "stamp"))
    return time_ns(field(message, "timestamp"))


def frame_id(message: Any) -> str:
    """The coordinate frame of a message, without a leading ``/``."""
    header = field(message, "header")
    name = field(header, "frame_id") if header is not None else field(message, "frame_id")
    return str(name or "").lstrip("/")


def image_fields(message: Any) -> ImageFields:
    """The raw-image fields of any flavour of image message."""
    return ImageFields(
        encoding=str(field(message, "encoding", "")),
        width=int(field(message, "width", 0)),
        height=int(field(message, "height", 0)),
        step=int(field(message, "step", 0)),
        is_bigendian=bool(field(message, "is_bigendian", False)),
        data=_as_bytes(field(message, "data", b"")),
        frame_id=frame_id(message),
    )


def raw_array(image: ImageFields, topic: str = "") -> npt.NDArray[Any]:
    """The pixels of a raw image as an array in native byte order.

    Args:
        image: the message fields; rows are ``step`` bytes apart (padding is dropped) and
            multi-byte values are big-endian when ``is_bigendian``.
        topic: named in errors.

    Returns:
        shape ``(height, width, channels)``, dtype ``uint8``, ``uint16`` or ``float32``
        according to the encoding.

    Raises:
        SourceError: unknown encoding, or data shorter than the size says.

    """
    layout = _LAYOUT.get(image.encoding)
    if layout is None:
        known = ", ".join(sorted(_LAYOUT))
        raise SourceError(
            f"topic {topic or '?'}: image encoding {image.encoding!r} is not supported "
            f"(supported: {known})"
        )
    kind, channels = layout
    dtype = np.dtype(kind).newbyteorder(">" if image.is_bigendian else "<")
    row_bytes = image.width * channels * dtype.itemsize
    step = image.step or row_bytes
    buf = np.frombuffer(image.data, np.uint8)
    needed = step * (image.height - 1) + row_bytes if image.height else 0
    if step < row_bytes or buf.size < needed:
        raise SourceError(
            f"topic {topic or '?'}: {image.encoding} image {image.width}x{image.height} "
            f"with step {step} needs {needed} bytes, the message has {buf.size}"
        )
    # rows `step` bytes apart, each `row_bytes` long; the last row may lack its padding
    rows = np.lib.stride_tricks.as_strided(
        buf, shape=(image.height, row_bytes), strides=(step, 1), writeable=False
    )
    pixels = np.ascontiguousarray(rows).view(dtype)
    native = dtype.newbyteorder("=")
    return pixels.reshape(image.height, image.width, channels).astype(native, copy=False)


def raw_to_bgr(image: ImageFields, topic: str = "") -> npt.NDArray[np.uint8]:
    """A raw colour, mono or Bayer image as BGR ``uint8`` ``(h, w, 3)``.

    Raises:
        SourceError: a depth or unsupported encoding.

    """
    encoding = image.encoding
    if encoding in ("16UC1", "32FC1"):
        raise SourceError(
            f"topic {topic or '?'}: {encoding} is a depth encoding; "
            "pass this topic as --depth-topic and choose a colour --topic"
        )
    pixels = raw_array(image, topic)
    if pixels.dtype == np.uint16:
        pixels = (pixels >> 8).astype(np.uint8)  # 16-bit mono/Bayer: keep the high byte
    if encoding.startswith("bayer_"):
        pattern = encoding[len("bayer_") : len("bayer_") + 4]
        return cast(_U8, cv2.cvtColor(pixels[:, :, 0], BAYER_TO_OPENCV[pattern]))
    conversion = {
        "rgb8": cv2.COLOR_RGB2BGR,
        "rgba8": cv2.COLOR_RGBA2BGR,
        "bgra8": cv2.COLOR_BGRA2BGR,
        "8UC4": cv2.COLOR_BGRA2BGR,
        "mono8": cv2.COLOR_GRAY2BGR,
        "8UC1": cv2.COLOR_GRAY2BGR,
        "mono16": cv2.COLOR_GRAY2BGR,
        "yuv422": cv2.COLOR_YUV2BGR_UYVY,
        "uyvy": cv2.COLOR_YUV2BGR_UYVY,
        "yuyv": cv2.COLOR_YUV2BGR_YUYV,
        "yuv422_yuy2": cv2.COLOR_YUV2BGR_YUYV,
    }.get(encoding)
    if conversion is None:  # bgr8, 8UC3
        return np.ascontiguousarray(pixels)
    return cast(_U8, cv2.cvtColor(np.ascontiguousarray(pixels), conversion))


def raw_to_depth(image: ImageFields, topic: str = "") -> npt.NDArray[np.float32]:
    """A raw depth image as metres, ``float32`` ``(h, w)``, NaN = no reading.

    ``16UC1`` and ``mono16`` are millimetres (0 = no reading); ``32FC1`` is metres
    (0, NaN or inf = no reading).

    Raises:
        SourceError: not a depth encoding.

    """
    if image.encoding not in DEPTH_ENCODINGS:
        raise SourceError(
            f"topic {topic or '?'}: image encoding {image.encoding!r} is not a depth "
            "encoding (16UC1 mm, 32FC1 m); choose another --depth-topic"
        )
    pixels = raw_array(image, topic)[:, :, 0]
    return _depth_to_metres(pixels)


def _depth_to_metres(pixels: npt.NDArray[Any]) -> npt.NDArray[np.float32]:
    if pixels.dtype == np.uint16:
        metres = pixels.astype(np.float32) / np.float32(1000.0)
        metres[pixels == 0] = np.nan
        return metres
    metres = pixels.astype(np.float32, copy=True)
    metres[~np.isfinite(metres) | (metres <= 0)] = np.nan
    return metres


def _imdecode(data: Any, flags: int, topic: str, fmt: str) -> npt.NDArray[Any]:
    buf = np.frombuffer(_as_bytes(data), np.uint8)
    with library_messages(f"topic {topic or '?'}"):  # libjpeg's own lines, as ours
        image = cv2.imdecode(buf, flags) if buf.size else None
    if image is None:
        raise SourceError(
            f"topic {topic or '?'}: cannot decode compressed image (format {fmt!r}, "
            f"{buf.size} bytes); OpenCV reads jpeg, png and webp"
        )
    return image


def compressed_to_bgr(data: Any, fmt: str, topic: str = "") -> npt.NDArray[np.uint8]:
    """A compressed colour image (JPEG, PNG...) as BGR ``uint8`` ``(h, w, 3)``.

    Raises:
        SourceError: a compressedDepth payload or bytes OpenCV cannot decode.

    """
    if "compresseddepth" in fmt.lower():
        raise SourceError(
            f"topic {topic or '?'}: format {fmt!r} is compressed depth; "
            "pass this topic as --depth-topic and choose a colour --topic"
        )
    image = _imdecode(data, cv2.IMREAD_COLOR, topic, fmt)
    return image.astype(np.uint8, copy=False)


def compressed_to_depth(data: Any, fmt: str, topic: str = "") -> npt.NDArray[np.float32]:
    """A compressed depth image as metres, ``float32`` ``(h, w)``, NaN = no reading.

    ``compressedDepth`` (image_transport): a 12-byte header, then a 16-bit PNG holding
    millimetres for ``16UC1`` or, for ``32FC1``, quantised inverse depth
    ``d = A / (v - B)`` with ``A, B`` from the header. A plain 16-bit PNG holds mm.

    Raises:
        SourceError: an undecodable payload or a compression other than PNG.

    """
    raw = _as_bytes(data)
    lowered = fmt.lower()
    if "compresseddepth" in lowered:
        if "rvl" in lowered:
            raise SourceError(
                f"topic {topic or '?'}: compressedDepth RVL is not supported, only PNG"
            )
        if len(raw) < _COMPRESSED_DEPTH_HEADER.size:
            raise SourceError(f"topic {topic or '?'}: compressedDepth message too short")
        _, quant_a, quant_b = _COMPRESSED_DEPTH_HEADER.unpack_from(bytes(raw[:12]))
        pixels = _imdecode(raw[12:], cv2.IMREAD_UNCHANGED, topic, fmt)
        if lowered.startswith("32fc1"):
            values = pixels.astype(np.float32)
            with np.errstate(divide="ignore", invalid="ignore"):
                metres = np.float32(quant_a) / (values - np.float32(quant_b))
            metres[pixels == 0] = np.nan
            return _depth_to_metres(metres.astype(np.float32))
        return _depth_to_metres(pixels.astype(np.uint16, copy=False))
    pixels = _imdecode(raw, cv2.IMREAD_UNCHANGED, topic, fmt)
    if pixels.ndim != 2 or pixels.dtype != np.uint16:
        raise SourceError(
            f"topic {topic or '?'}: compressed depth (format {fmt!r}) must be a 16-bit "
            f"single-channel image in mm, got {pixels.dtype} {pixels.shape}"
        )
    return _depth_to_metres(pixels)


def is_compressed(message: Any) -> bool:
    """Whether an image message is compressed (has ``format``, no ``encoding``)."""
    return field(message, "format") is not None and field(message, "encoding") is None


def message_encoding(message: Any) -> str:
    """The pixel encoding of a raw image or the format of a compressed one."""
    if is_compressed(message):
        return str(field(message, "format", ""))
    return str(field(message, "encoding", ""))


def to_bgr(message: Any, topic: str = "") -> npt.NDArray[np.uint8]:
    """Any colour image message (raw or compressed, any flavour) as BGR ``(h, w, 3)``."""
    if is_compressed(message):
        return compressed_to_bgr(field(message, "data", b""), str(field(message, "format")), topic)
    return raw_to_bgr(image_fields(message), topic)


def to_depth(message: Any, topic: str = "") -> npt.NDArray[np.float32]:
    """Any depth image message as metres ``(h, w)``, NaN = no reading."""
    if is_compressed(message):
        return compressed_to_depth(
            field(message, "data", b""), str(field(message, "format")), topic
        )
    return raw_to_depth(image_fields(message), topic)


def is_depth_message(message: Any) -> bool:
    """Whether an image message carries depth (by its encoding or format)."""
    if is_compressed(message):
        return "compresseddepth" in str(field(message, "format", "")).lower()
    return str(field(message, "encoding", "")) in ("16UC1", "32FC1")
