"""Recordings written by the real writers, for tests and benchmarks.

Messages are described once, writer-neutrally (:class:`ImageMsg`, :class:`TfMsg`), and
written by ``mcap_ros1.writer``, ``mcap_ros2.writer``, the foxglove SDK (protobuf),
``mcap.writer`` (Foxglove JSON) or rosbags' ROS 1 / ROS 2 writers. Message definitions
come from rosbags' type stores, not from hand-written text.

The usual entry point is :func:`write_session` (or ``write_ros1_session``...): BGR frames,
optional depth (m) and hand positions (m, in the colour camera's optical frame), stamped
``fps`` apart from ``START_NS``. Hands are published, like openni_tracker does, relative
to ``camera_link``; ``/tf_static`` links ``camera_link -> camera_rgb_frame ->
camera_rgb_optical_frame``, the image's frame, so a reader has to compose the chain.
"""

from __future__ import annotations

import base64
import json
import struct
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

START_NS = 1_700_000_000_000_000_000
LOG_LAG_NS = 3_000_000  # log time runs 3 ms behind the header stamp, as on a real robot
CAMERA_FRAME = "camera_rgb_optical_frame"
HAND_PARENT = "camera_link"
IMAGE_TOPIC_RAW = "/camera/rgb/image_color"
IMAGE_TOPIC_COMPRESSED = "/camera/rgb/image_color/compressed"
DEPTH_TOPIC = "/camera/depth_registered/image_raw"

# camera_link -> camera_rgb_frame -> camera_rgb_optical_frame (parent, child, xyz, xyzw)
STATIC_CHAIN = (
    ("camera_link", "camera_rgb_frame", (0.0, -0.045, 0.0), (0.0, 0.0, 0.0, 1.0)),
    (
        "camera_rgb_frame",
        CAMERA_FRAME,
        (0.0, 0.0, 0.0),
        tuple(Rotation.from_euler("xyz", [-90, 0, -90], degrees=True).as_quat()),
    ),
)


@dataclass(frozen=True)
class ImageMsg:
    """A raw (``encoding``) or compressed (``format``) image message."""

    stamp_ns: int
    frame_id: str
    data: bytes
    encoding: str = ""
    width: int = 0
    height: int = 0
    step: int = 0
    is_bigendian: bool = False
    format: str = ""

    @property
    def compressed(self) -> bool:
        return bool(self.format)


@dataclass(frozen=True)
class Transform:
    stamp_ns: int
    parent: str
    child: str
    xyz: tuple[float, float, float]
    xyzw: tuple[float, float, float, float]


@dataclass(frozen=True)
class TfMsg:
    transforms: tuple[Transform, ...]


Item = tuple[str, int, Any]  # topic, log time (ns), ImageMsg | TfMsg


# ---------------------------------------------------------------- pixel encoders
def bayer_mosaic(bgr: np.ndarray, pattern: str) -> np.ndarray:
    """The single-channel mosaic a ROS ``bayer_<pattern>8`` camera would send."""
    index = {"r": 2, "g": 1, "b": 0}
    out = np.empty(bgr.shape[:2], bgr.dtype)
    for k, colour in enumerate(pattern):
        dy, dx = divmod(k, 2)
        out[dy::2, dx::2] = bgr[dy::2, dx::2, index[colour]]
    return out


def pack_rows(pixels: np.ndarray, pad: int = 0, bigendian: bool = False) -> tuple[int, bytes]:
    """Rows of ``pixels`` (h, w[, c]) with ``pad`` bytes after each: (step, data)."""
    if pixels.dtype.itemsize > 1:
        pixels = pixels.astype(pixels.dtype.newbyteorder(">" if bigendian else "<"))
    rows = pixels.reshape(pixels.shape[0], -1).view(np.uint8).reshape(pixels.shape[0], -1)
    padded = np.concatenate([rows, np.full((rows.shape[0], pad), 0xEE, np.uint8)], axis=1)
    return padded.shape[1], padded.tobytes()


def encode_colour(
    bgr: np.ndarray, encoding: str, pad: int = 0, bigendian: bool = False
) -> tuple[int, bytes]:
    """A BGR image in a ROS encoding: (step, data)."""
    if encoding == "bgr8":
        pixels = bgr
    elif encoding == "rgb8":
        pixels = bgr[:, :, ::-1]
    elif encoding == "bgra8":
        pixels = cv2.cvtColor(bgr, cv2.COLOR_BGR2BGRA)
    elif encoding == "rgba8":
        pixels = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGBA)
    elif encoding == "mono8":
        pixels = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
    elif encoding == "mono16":
        pixels = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY).astype(np.uint16) * 257
    elif encoding.startswith("bayer_") and encoding.endswith("8"):
        pixels = bayer_mosaic(bgr, encoding[6:10])
    else:
        raise ValueError(f"no encoder for {encoding}")
    return pack_rows(np.ascontiguousarray(pixels), pad, bigendian)


def encode_depth(
    depth_m: np.ndarray, encoding: str = "16UC1", pad: int = 0, bigendian: bool = False
) -> tuple[int, bytes]:
    """Depth in metres (NaN = none) as 16UC1 mm (0 = none) or 32FC1 m: (step, data)."""
    if encoding == "16UC1":
        mm = np.where(np.isfinite(depth_m), np.round(depth_m * 1000.0), 0).astype(np.uint16)
        return pack_rows(mm, pad, bigendian)
    return pack_rows(depth_m.astype(np.float32), pad, bigendian)


def raw_image(
    stamp_ns: int,
    pixels_bgr: np.ndarray,
    encoding: str = "bgr8",
    pad: int = 0,
    bigendian: bool = False,
    frame_id: str = CAMERA_FRAME,
) -> ImageMsg:
    step, data = encode_colour(pixels_bgr, encoding, pad, bigendian)
    h, w = pixels_bgr.shape[:2]
    return ImageMsg(stamp_ns, frame_id, data, encoding, w, h, step, bigendian)


def depth_image(
    stamp_ns: int,
    depth_m: np.ndarray,
    encoding: str = "16UC1",
    pad: int = 0,
    bigendian: bool = False,
    frame_id: str = CAMERA_FRAME,
) -> ImageMsg:
    step, data = encode_depth(depth_m, encoding, pad, bigendian)
    h, w = depth_m.shape
    return ImageMsg(stamp_ns, frame_id, data, encoding, w, h, step, bigendian)


def compressed_image(
    stamp_ns: int, bgr: np.ndarray, fmt: str = "jpeg", frame_id: str = CAMERA_FRAME
) -> ImageMsg:
    ok, buf = cv2.imencode(".jpg" if fmt == "jpeg" else ".png", bgr)
    assert ok
    ros_format = "bgr8; jpeg compressed bgr8" if fmt == "jpeg" else "bgr8; png compressed bgr8"
    return ImageMsg(stamp_ns, frame_id, buf.tobytes(), format=ros_format)


def hand_transforms(stamp_ns: int, hands: dict[str, Sequence[float]]) -> TfMsg:
    """Hands given in the optical frame, published relative to ``camera_link``."""
    link_from_optical = np.eye(4)
    for _, _, xyz, xyzw in reversed(STATIC_CHAIN):
        step = np.eye(4)
        step[:3, :3] = Rotation.from_quat(xyzw).as_matrix()
        step[:3, 3] = xyz
        link_from_optical = step @ link_from_optical
    out = []
    for name, xyz_optical in hands.items():
        p = link_from_optical @ np.array([*xyz_optical, 1.0])
        out.append(
            Transform(stamp_ns, "/" + HAND_PARENT, "/" + name, tuple(p[:3]), (0.0, 0.0, 0.0, 1.0))
        )
    return TfMsg(tuple(out))


def static_chain(stamp_ns: int) -> TfMsg:
    return TfMsg(tuple(Transform(stamp_ns, p, c, xyz, q) for p, c, xyz, q in STATIC_CHAIN))


# ---------------------------------------------------------------- sessions
def iter_session_items(
    frames_bgr: Iterable[np.ndarray],
    depths_m: Iterable[np.ndarray] | None = None,
    hands: Iterable[dict[str, Sequence[float]]] | None = None,
    fps: float = 15.0,
    image: str = "jpeg",
    encoding: str = "bgr8",
    pad: int = 0,
    bigendian: bool = False,
    depth_encoding: str = "16UC1",
    depth_offset_ns: int = 10_000_000,
    image_topic: str | None = None,
    depth_topic: str = DEPTH_TOPIC,
    tf_topic: str = "/tf",
) -> Iterator[Item]:
    """The messages of a session, one frame at a time, log-time ordered.

    Args:
        frames_bgr: colour frames, BGR uint8 (h, w, 3).
        depths_m: depth per frame (m, float32 (h, w), NaN = none), stamped
            ``depth_offset_ns`` after its frame.
        hands: per frame, hand name -> position (m) in the optical frame.
        fps: frame rate of the stamps.
        image: ``jpeg``, ``png`` (compressed) or ``raw`` (``encoding``, ``pad``,
            ``bigendian``).
        encoding, pad, bigendian: raw colour encoding, bytes of padding after each row,
            byte order of 16-bit and float pixels (colour and depth).
        depth_encoding: ``16UC1`` (mm) or ``32FC1`` (m).
        image_topic, depth_topic, tf_topic: where the messages go.
    """
    if image_topic is None:
        image_topic = IMAGE_TOPIC_RAW if image == "raw" else IMAGE_TOPIC_COMPRESSED
    if hands is not None:
        yield ("/tf_static", START_NS, static_chain(START_NS))
    depth_iter = iter(depths_m) if depths_m is not None else None
    hand_iter = iter(hands) if hands is not None else None
    for i, bgr in enumerate(frames_bgr):
        stamp = START_NS + round(i * 1e9 / fps)
        if image == "raw":
            msg = raw_image(stamp, bgr, encoding, pad, bigendian)
        else:
            msg = compressed_image(stamp, bgr, image)
        items: list[Item] = [(image_topic, stamp + LOG_LAG_NS, msg)]
        if depth_iter is not None:
            depth_stamp = stamp + depth_offset_ns
            depth = depth_image(depth_stamp, next(depth_iter), depth_encoding, pad, bigendian)
            items.append((depth_topic, depth_stamp + LOG_LAG_NS, depth))
        if hand_iter is not None and (frame_hands := next(hand_iter)):
            items.append((tf_topic, stamp + 1_000_000, hand_transforms(stamp, frame_hands)))
        # every offset is below a frame period: sorting each frame sorts the session
        yield from sorted(items, key=lambda item: item[1])


def session_items(
    frames_bgr: Sequence[np.ndarray],
    depths_m: Sequence[np.ndarray] | None = None,
    hands: Sequence[dict[str, Sequence[float]]] | None = None,
    **options: Any,
) -> list[Item]:
    """:func:`iter_session_items` as a list (tests edit it before writing)."""
    return list(iter_session_items(frames_bgr, depths_m, hands, **options))


# ---------------------------------------------------------------- ROS 1 MCAP
def _ros1_classes() -> dict[str, Any]:
    from mcap_ros1._vendor.genpy import dynamic
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    sep = "=" * 80 + "\n"
    classes: dict[str, Any] = {}
    for name in ("sensor_msgs/Image", "sensor_msgs/CompressedImage"):
        text = store.generate_msgdef(name.replace("/", "/msg/"), ros_version=1)[0]
        classes.update(dynamic.generate_dynamic(name, text))
    # noetic's store has no tf messages; tf/tfMessage is TransformStamped[] transforms
    stamped = store.generate_msgdef("geometry_msgs/msg/TransformStamped", ros_version=1)[0]
    tf_text = (
        "geometry_msgs/TransformStamped[] transforms\n"
        f"{sep}MSG: geometry_msgs/TransformStamped\n{stamped}"
    )
    for name in ("tf/tfMessage", "tf2_msgs/TFMessage"):
        classes.update(dynamic.generate_dynamic(name, tf_text))
    return classes


def _ros1_message(classes: dict[str, Any], msg: Any, tf_type: str, seq: int) -> Any:
    from mcap_ros1._vendor.genpy.rostime import Time

    def header(stamp_ns: int, frame_id: str) -> Any:
        return classes["std_msgs/Header"](
            seq=seq, stamp=Time(stamp_ns // 10**9, stamp_ns % 10**9), frame_id=frame_id
        )

    if isinstance(msg, ImageMsg) and msg.compressed:
        return classes["sensor_msgs/CompressedImage"](
            header=header(msg.stamp_ns, msg.frame_id), format=msg.format, data=msg.data
        )
    if isinstance(msg, ImageMsg):
        return classes["sensor_msgs/Image"](
            header=header(msg.stamp_ns, msg.frame_id),
            height=msg.height,
            width=msg.width,
            encoding=msg.encoding,
            is_bigendian=int(msg.is_bigendian),
            step=msg.step,
            data=msg.data,
        )
    return classes[tf_type](
        transforms=[
            classes["geometry_msgs/TransformStamped"](
                header=header(t.stamp_ns, t.parent),
                child_frame_id=t.child,
                transform=classes["geometry_msgs/Transform"](
                    translation=classes["geometry_msgs/Vector3"](*t.xyz),
                    rotation=classes["geometry_msgs/Quaternion"](*t.xyzw),
                ),
            )
            for t in msg.transforms
        ]
    )


def write_ros1_mcap(
    path: Path, items: Iterable[Item], tf_type: str = "tf/tfMessage", chunk_size: int = 1 << 20
) -> Path:
    """ROS 1 (``ros1msg``) MCAP through ``mcap_ros1.writer.Writer``."""
    from mcap_ros1.writer import Writer

    classes = _ros1_classes()
    with path.open("wb") as stream:
        writer = Writer(stream, chunk_size=chunk_size)
        for seq, (topic, log_ns, msg) in enumerate(items):
            writer.write_message(topic, _ros1_message(classes, msg, tf_type, seq), log_time=log_ns)
        writer.finish()
    return path


# ---------------------------------------------------------------- ROS 2 MCAP
def _ros2_dict(msg: Any) -> dict[str, Any]:
    def header(stamp_ns: int, frame_id: str) -> dict[str, Any]:
        return {
            "stamp": {"sec": stamp_ns // 10**9, "nanosec": stamp_ns % 10**9},
            "frame_id": frame_id,
        }

    if isinstance(msg, ImageMsg) and msg.compressed:
        return {
            "header": header(msg.stamp_ns, msg.frame_id),
            "format": msg.format,
            "data": msg.data,
        }
    if isinstance(msg, ImageMsg):
        return {
            "header": header(msg.stamp_ns, msg.frame_id),
            "height": msg.height,
            "width": msg.width,
            "encoding": msg.encoding,
            "is_bigendian": int(msg.is_bigendian),
            "step": msg.step,
            "data": msg.data,
        }
    return {
        "transforms": [
            {
                "header": header(t.stamp_ns, t.parent.lstrip("/")),
                "child_frame_id": t.child.lstrip("/"),
                "transform": {
                    "translation": dict(zip("xyz", t.xyz, strict=True)),
                    "rotation": dict(zip("xyzw", t.xyzw, strict=True)),
                },
            }
            for t in msg.transforms
        ]
    }


def _ros2_type(msg: Any) -> str:
    if isinstance(msg, ImageMsg):
        return "sensor_msgs/msg/CompressedImage" if msg.compressed else "sensor_msgs/msg/Image"
    return "tf2_msgs/msg/TFMessage"


def write_ros2_mcap(path: Path, items: Iterable[Item], chunk_size: int = 1 << 20) -> Path:
    """ROS 2 (``cdr``) MCAP through ``mcap_ros2.writer.Writer``."""
    from mcap_ros2.writer import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    schemas: dict[str, Any] = {}
    with path.open("wb") as stream:
        writer = Writer(stream, chunk_size=chunk_size)
        for topic, log_ns, msg in items:
            name = _ros2_type(msg)
            if name not in schemas:
                schemas[name] = writer.register_msgdef(
                    name, store.generate_msgdef(name, ros_version=2)[0]
                )
            writer.write_message(topic, schemas[name], _ros2_dict(msg), log_time=log_ns)
        writer.finish()
    return path


# ---------------------------------------------------------------- Foxglove
def write_foxglove_mcap(path: Path, items: Iterable[Item]) -> Path:
    """Foxglove protobuf MCAP through the foxglove SDK (RawImage, CompressedImage,
    FrameTransforms)."""
    import foxglove
    from foxglove.channels import (
        CompressedImageChannel,
        FrameTransformsChannel,
        RawImageChannel,
    )
    from foxglove.messages import (
        CompressedImage,
        FrameTransform,
        FrameTransforms,
        Quaternion,
        RawImage,
        Timestamp,
        Vector3,
    )

    def ts(ns: int) -> Timestamp:
        return Timestamp(sec=ns // 10**9, nsec=ns % 10**9)

    context = foxglove.Context()
    channels: dict[str, Any] = {}
    with foxglove.open_mcap(str(path), allow_overwrite=True, context=context):
        for topic, log_ns, msg in items:
            if isinstance(msg, ImageMsg) and msg.compressed:
                kind, out = (
                    CompressedImageChannel,
                    CompressedImage(
                        timestamp=ts(msg.stamp_ns),
                        frame_id=msg.frame_id,
                        data=msg.data,
                        format="jpeg" if "jpeg" in msg.format else "png",
                    ),
                )
            elif isinstance(msg, ImageMsg):
                kind, out = (
                    RawImageChannel,
                    RawImage(
                        timestamp=ts(msg.stamp_ns),
                        frame_id=msg.frame_id,
                        width=msg.width,
                        height=msg.height,
                        encoding=msg.encoding,
                        step=msg.step,
                        data=msg.data,
                    ),
                )
            else:
                kind, out = (
                    FrameTransformsChannel,
                    FrameTransforms(
                        transforms=[
                            FrameTransform(
                                timestamp=ts(t.stamp_ns),
                                parent_frame_id=t.parent.lstrip("/"),
                                child_frame_id=t.child.lstrip("/"),
                                translation=Vector3(x=t.xyz[0], y=t.xyz[1], z=t.xyz[2]),
                                rotation=Quaternion(
                                    x=t.xyzw[0], y=t.xyzw[1], z=t.xyzw[2], w=t.xyzw[3]
                                ),
                            )
                            for t in msg.transforms
                        ]
                    ),
                )
            if topic not in channels:
                channels[topic] = kind(topic, context=context)
            channels[topic].log(out, log_time=log_ns)
    return path


def write_foxglove_json_mcap(
    path: Path,
    items: Iterable[Item],
    extra_channels: Sequence[tuple[str, str, str, str, bytes]] = (),
    chunked: bool = True,
) -> Path:
    """Foxglove JSON MCAP through ``mcap.writer.Writer`` (``jsonschema`` schemas).

    Args:
        path: the file.
        items: the session's messages.
        extra_channels: further channels, one message each at the start:
            (topic, schema name, schema encoding, message encoding, message bytes).
        chunked: ``False`` writes messages outside chunks (no chunk index to seek by).
    """
    from mcap.writer import Writer

    ids: dict[str, int] = {}
    with path.open("wb") as stream:
        writer = Writer(stream, use_chunking=chunked)
        writer.start(profile="", library="kitchenact tests")
        schemas: dict[str, int] = {}
        for topic, name, schema_encoding, message_encoding, payload in extra_channels:
            sid = writer.register_schema(name=name, encoding=schema_encoding, data=b"table X {}")
            cid = writer.register_channel(
                topic=topic, message_encoding=message_encoding, schema_id=sid
            )
            writer.add_message(cid, log_time=START_NS, publish_time=START_NS, data=payload)
        for topic, log_ns, msg in items:
            t = (
                {"sec": msg.stamp_ns // 10**9, "nsec": msg.stamp_ns % 10**9}
                if isinstance(msg, ImageMsg)
                else None
            )
            if isinstance(msg, ImageMsg) and msg.compressed:
                name = "foxglove.CompressedImage"
                body = {
                    "timestamp": t,
                    "frame_id": msg.frame_id,
                    "format": "jpeg" if "jpeg" in msg.format else "png",
                    "data": base64.b64encode(msg.data).decode(),
                }
            elif isinstance(msg, ImageMsg):
                name = "foxglove.RawImage"
                body = {
                    "timestamp": t,
                    "frame_id": msg.frame_id,
                    "width": msg.width,
                    "height": msg.height,
                    "encoding": msg.encoding,
                    "step": msg.step,
                    "data": base64.b64encode(msg.data).decode(),
                }
            else:
                name = "foxglove.FrameTransforms"
                body = {
                    "transforms": [
                        {
                            "timestamp": {"sec": x.stamp_ns // 10**9, "nsec": x.stamp_ns % 10**9},
                            "parent_frame_id": x.parent.lstrip("/"),
                            "child_frame_id": x.child.lstrip("/"),
                            "translation": dict(zip("xyz", x.xyz, strict=True)),
                            "rotation": dict(zip("xyzw", x.xyzw, strict=True)),
                        }
                        for x in msg.transforms
                    ]
                }
            if name not in schemas:
                schemas[name] = writer.register_schema(
                    name=name, encoding="jsonschema", data=json.dumps({"type": "object"}).encode()
                )
            if topic not in ids:
                ids[topic] = writer.register_channel(
                    topic=topic, message_encoding="json", schema_id=schemas[name]
                )
            writer.add_message(
                ids[topic], log_time=log_ns, publish_time=log_ns, data=json.dumps(body).encode()
            )
        writer.finish()
    return path


# ---------------------------------------------------------------- rosbags
def _rosbags_message(store: Any, msg: Any, ros1: bool, seq: int) -> tuple[str, Any]:
    types = store.types
    Time = types["builtin_interfaces/msg/Time"]
    Header = types["std_msgs/msg/Header"]

    def header(stamp_ns: int, frame_id: str) -> Any:
        stamp = Time(sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)
        if ros1:
            return Header(seq=seq, stamp=stamp, frame_id=frame_id)
        return Header(stamp=stamp, frame_id=frame_id.lstrip("/"))

    data = np.frombuffer(msg.data, np.uint8) if isinstance(msg, ImageMsg) else None
    if isinstance(msg, ImageMsg) and msg.compressed:
        name = "sensor_msgs/msg/CompressedImage"
        return name, types[name](
            header=header(msg.stamp_ns, msg.frame_id), format=msg.format, data=data
        )
    if isinstance(msg, ImageMsg):
        name = "sensor_msgs/msg/Image"
        return name, types[name](
            header=header(msg.stamp_ns, msg.frame_id),
            height=msg.height,
            width=msg.width,
            encoding=msg.encoding,
            is_bigendian=int(msg.is_bigendian),
            step=msg.step,
            data=data,
        )
    name = "tf2_msgs/msg/TFMessage"
    g = "geometry_msgs/msg/"
    return name, types[name](
        transforms=[
            types[g + "TransformStamped"](
                header=header(t.stamp_ns, t.parent),
                child_frame_id=t.child if ros1 else t.child.lstrip("/"),
                transform=types[g + "Transform"](
                    translation=types[g + "Vector3"](*t.xyz),
                    rotation=types[g + "Quaternion"](*t.xyzw),
                ),
            )
            for t in msg.transforms
        ]
    )


def write_rosbag1(path: Path, items: Iterable[Item]) -> Path:
    """A ROS 1 ``.bag`` through ``rosbags.rosbag1.Writer``."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    store.register(
        get_types_from_msg("geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage")
    )
    connections: dict[str, Any] = {}
    with Writer(path) as writer:
        for seq, (topic, log_ns, msg) in enumerate(items):
            name, obj = _rosbags_message(store, msg, True, seq)
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, name, typestore=store)
            writer.write(connections[topic], log_ns, store.serialize_ros1(obj, name))
    return path


def write_rosbag2(path: Path, items: Iterable[Item], storage: str = "sqlite3") -> Path:
    """A ROS 2 bag folder through ``rosbags.rosbag2.Writer`` (``sqlite3`` or ``mcap``)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    connections: dict[str, Any] = {}
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        for topic, log_ns, msg in items:
            name, obj = _rosbags_message(store, msg, False, 0)
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, name, typestore=store)
            writer.write(connections[topic], log_ns, store.serialize_cdr(obj, name))
    return path


WRITERS = {
    "ros1": write_ros1_mcap,
    "ros2": write_ros2_mcap,
    "foxglove": write_foxglove_mcap,
    "json": write_foxglove_json_mcap,
    "bag": write_rosbag1,
    "rosbag2": write_rosbag2,
}


def write_session(path: Path, flavour: str = "ros1", **session: Any) -> Path:
    """Write :func:`session_items` (``session`` are its arguments) as ``flavour``."""
    return WRITERS[flavour](path, session_items(**session))


def write_ros1_session(
    path: Path,
    frames_bgr: Sequence[np.ndarray],
    depths_m: Sequence[np.ndarray] | None = None,
    hands: Sequence[dict[str, Sequence[float]]] | None = None,
    fps: float = 15.0,
    **options: Any,
) -> Path:
    """A ROS 1 MCAP session: JPEG colour, 16UC1 depth, tf hands (see module doc)."""
    return write_session(
        path, "ros1", frames_bgr=frames_bgr, depths_m=depths_m, hands=hands, fps=fps, **options
    )


# ---------------------------------------------------------------- content
def record_bodies(data: bytes, opcode: int) -> list[int]:
    """Offsets of the bodies of an MCAP file's top-level records with ``opcode``, in file
    order: the data section's and the summary's, up to the footer (opcode 0x02)."""
    position, bodies = 8, []  # after the magic: opcode u8, length u64, body
    while position + 9 <= len(data) and data[position] != 0x02:
        if data[position] == opcode:
            bodies.append(position + 9)
        position += 9 + struct.unpack_from("<Q", data, position + 1)[0]
    return bodies


def make_frames(count: int, size: tuple[int, int] = (64, 48), seed: int = 0) -> list[np.ndarray]:
    """Smooth random colour frames (JPEG-friendly), BGR uint8 (h, w, 3)."""
    rng = np.random.default_rng(seed)
    width, height = size
    frames = []
    for i in range(count):
        small = rng.integers(0, 256, size=(height // 8 + 1, width // 8 + 1, 3), dtype=np.uint8)
        image = cv2.resize(small, (width, height), interpolation=cv2.INTER_LINEAR)
        cv2.putText(image, str(i), (2, height - 4), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255))
        frames.append(image)
    return frames


def make_depths(count: int, size: tuple[int, int] = (64, 48), seed: int = 1) -> list[np.ndarray]:
    """Depth maps (m, whole mm), float32 (h, w), with a few NaN holes."""
    rng = np.random.default_rng(seed)
    width, height = size
    out = []
    for _ in range(count):
        depth = rng.integers(500, 4000, size=(height, width)).astype(np.float32) / 1000.0
        depth[rng.random((height, width)) < 0.05] = np.nan
        out.append(depth)
    return out
