"""Session writers: mp4 through OpenCV and MCAP through the mcap support packages.

Three MCAP flavours (``--format``):

- ``ros1``: ``sensor_msgs/CompressedImage`` (JPEG) on ``/camera/rgb/image_color/compressed``,
  ``sensor_msgs/Image`` 16UC1 (mm) on ``/camera/depth_registered/image_raw``,
  ``tf/tfMessage`` on ``/tf``, ``sensor_msgs/CameraInfo`` on ``/camera/rgb/camera_info``.
- ``ros2``: raw ``sensor_msgs/msg/Image`` rgb8 on ``/camera/rgb/image_color``, depth as
  ``sensor_msgs/msg/Image`` 16UC1, ``tf2_msgs/msg/TFMessage`` on ``/tf``,
  ``sensor_msgs/msg/CameraInfo``.
- ``foxglove``: protobuf ``foxglove.CompressedImage`` (JPEG), ``foxglove.RawImage``
  16UC1 and ``foxglove.FrameTransforms`` on the ROS 1 topic names.

Every file is written to a temporary name in its folder and renamed when complete.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

COLOR_FRAME = "camera_rgb_optical_frame"
RGB_COMPRESSED_TOPIC = "/camera/rgb/image_color/compressed"
RGB_RAW_TOPIC = "/camera/rgb/image_color"
DEPTH_TOPIC = "/camera/depth_registered/image_raw"
TF_TOPIC = "/tf"
INFO_TOPIC = "/camera/rgb/camera_info"
# unregistered depth as a Kinect driver publishes it (``synth --look second``)
DEPTH_FRAME = "camera_depth_optical_frame"
DEPTH_RAW_TOPIC = "/camera/depth/image_raw"
DEPTH_INFO_TOPIC = "/camera/depth/camera_info"
TF_STATIC_TOPIC = "/tf_static"
FORMATS = ("ros1", "ros2", "foxglove")

_SEP = "=" * 80 + "\n"

ROS1_HEADER = "uint32 seq\ntime stamp\nstring frame_id\n"
ROS1_DEFS = {
    "sensor_msgs/CompressedImage": "Header header\nstring format\nuint8[] data\n"
    + _SEP + "MSG: std_msgs/Header\n" + ROS1_HEADER,
    "sensor_msgs/Image": "Header header\nuint32 height\nuint32 width\nstring encoding\n"
    "uint8 is_bigendian\nuint32 step\nuint8[] data\n" + _SEP + "MSG: std_msgs/Header\n"
    + ROS1_HEADER,
    "tf/tfMessage": "geometry_msgs/TransformStamped[] transforms\n" + _SEP
    + "MSG: geometry_msgs/TransformStamped\nHeader header\nstring child_frame_id\n"
    "Transform transform\n" + _SEP + "MSG: std_msgs/Header\n" + ROS1_HEADER + _SEP
    + "MSG: geometry_msgs/Transform\nVector3 translation\nQuaternion rotation\n" + _SEP
    + "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n" + _SEP
    + "MSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w\n",
    "sensor_msgs/CameraInfo": "Header header\nuint32 height\nuint32 width\n"
    "string distortion_model\nfloat64[] D\nfloat64[9] K\nfloat64[9] R\nfloat64[12] P\n"
    "uint32 binning_x\nuint32 binning_y\nRegionOfInterest roi\n" + _SEP
    + "MSG: std_msgs/Header\n" + ROS1_HEADER + _SEP + "MSG: sensor_msgs/RegionOfInterest\n"
    "uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n",
}

ROS2_HEADER = (_SEP + "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
               + _SEP + "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n")
ROS2_DEFS = {
    "sensor_msgs/msg/Image": "std_msgs/Header header\nuint32 height\nuint32 width\n"
    "string encoding\nuint8 is_bigendian\nuint32 step\nuint8[] data\n" + ROS2_HEADER,
    "tf2_msgs/msg/TFMessage": "geometry_msgs/TransformStamped[] transforms\n" + _SEP
    + "MSG: geometry_msgs/TransformStamped\nstd_msgs/Header header\nstring child_frame_id\n"
    "Transform transform\n" + _SEP
    + "MSG: geometry_msgs/Transform\nVector3 translation\nQuaternion rotation\n" + _SEP
    + "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n" + _SEP
    + "MSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w\n"
    + ROS2_HEADER,
    "sensor_msgs/msg/CameraInfo": "std_msgs/Header header\nuint32 height\nuint32 width\n"
    "string distortion_model\nfloat64[] d\nfloat64[9] k\nfloat64[9] r\nfloat64[12] p\n"
    "uint32 binning_x\nuint32 binning_y\nRegionOfInterest roi\n" + _SEP
    + "MSG: sensor_msgs/RegionOfInterest\nuint32 x_offset\nuint32 y_offset\nuint32 height\n"
    "uint32 width\nbool do_rectify\n" + ROS2_HEADER,
}


def file_mode() -> int:
    """Permissions of a new file under the current umask (mkstemp makes them 0600)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


class _Atomic:
    """A temporary path next to ``path`` that replaces it on ``commit``."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.stem}.", suffix=self.path.suffix,
                                   dir=self.path.parent)
        os.close(fd)
        self.tmp = Path(tmp)

    def commit(self) -> None:
        os.chmod(self.tmp, file_mode())
        os.replace(self.tmp, self.path)

    def abort(self) -> None:
        self.tmp.unlink(missing_ok=True)


class Mp4Writer:
    """BGR frames to an mp4 (``mp4v``) through ``cv2.VideoWriter``.

    ``kbps`` sets the encoder's target bit rate (kbit/s); ``None`` keeps OpenCV's default
    (about 380 kbit/s for these scenes).
    """

    def __init__(self, path: Path, fps: float, size: tuple[int, int],
                 kbps: int | None = None) -> None:
        self._file = _Atomic(path)
        params = [] if kbps is None else [cv2.VIDEOWRITER_PROP_BITRATE, int(kbps * 1000)]
        self._writer = cv2.VideoWriter(str(self._file.tmp), cv2.CAP_FFMPEG,
                                       cv2.VideoWriter_fourcc(*"mp4v"), fps, size, params)
        if not self._writer.isOpened():
            self._file.abort()
            raise OSError(f"{path}: OpenCV cannot write mp4v video here")

    def write(self, bgr: npt.NDArray[np.uint8]) -> None:
        """Append one frame, ``(h, w, 3)`` uint8 BGR."""
        self._writer.write(bgr)

    def close(self, ok: bool = True) -> None:
        """Finish the file (``ok``) or drop it."""
        self._writer.release()
        self._file.commit() if ok else self._file.abort()


def _quat_identity() -> tuple[float, float, float, float]:
    return (0.0, 0.0, 0.0, 1.0)


class McapSessionWriter:
    """Colour, depth, hand transforms and camera info of a session into one MCAP file.

    Args:
        path: the ``.mcap`` to write.
        fmt: ``ros1``, ``ros2`` or ``foxglove``.
        jpeg_quality: JPEG quality of compressed colour images.
        compression: MCAP chunk compression, ``zstd``, ``lz4`` or ``none``.
    """

    def __init__(self, path: Path, fmt: str = "ros1", jpeg_quality: int = 80,
                 compression: str = "zstd") -> None:
        from mcap.writer import CompressionType

        if fmt not in FORMATS:
            raise ValueError(f"format must be one of {FORMATS}, got {fmt!r}")
        self.fmt = fmt
        self.jpeg_quality = jpeg_quality
        self._file = _Atomic(path)
        self._stream = open(self._file.tmp, "wb")  # noqa: SIM115 (closed in close())
        comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                "none": CompressionType.NONE}[compression]
        self._seq: dict[str, int] = {}
        if fmt == "ros1":
            from mcap_ros1._vendor.genpy import dynamic
            from mcap_ros1.writer import Writer

            self._w: Any = Writer(self._stream, chunk_size=4 * 1024 * 1024, compression=comp)
            self._types = {
                name: dynamic.generate_dynamic(name, text)[name]
                for name, text in ROS1_DEFS.items()
            }
        elif fmt == "ros2":
            from mcap_ros2.writer import Writer

            self._w = Writer(self._stream, chunk_size=4 * 1024 * 1024, compression=comp)
            self._schemas = {name: self._w.register_msgdef(name, text)
                             for name, text in ROS2_DEFS.items()}
        else:
            from mcap_protobuf.writer import Writer

            self._w = Writer(self._stream, chunk_size=4 * 1024 * 1024, compression=comp)

    # ------------------------------------------------------------ helpers

    def _next(self, topic: str) -> int:
        n = self._seq.get(topic, 0)
        self._seq[topic] = n + 1
        return n

    def _ros1_header(self, topic: str, stamp_ns: int, frame: str = COLOR_FRAME) -> Any:
        from mcap_ros1._vendor.genpy.rostime import Time

        header = self._types["sensor_msgs/Image"]().header
        header.seq = self._seq.get(topic, 0)
        header.stamp = Time(stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000)
        header.frame_id = frame
        return header

    @staticmethod
    def _ros2_header(stamp_ns: int, frame: str = COLOR_FRAME) -> dict[str, Any]:
        return {"stamp": {"sec": stamp_ns // 1_000_000_000,
                          "nanosec": stamp_ns % 1_000_000_000}, "frame_id": frame}

    @staticmethod
    def _fox_time(stamp_ns: int) -> Any:
        from google.protobuf.timestamp_pb2 import Timestamp

        ts = Timestamp()
        ts.seconds, ts.nanos = stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000
        return ts

    # ------------------------------------------------------------ messages

    def write_image(self, stamp_ns: int, bgr: npt.NDArray[np.uint8]) -> None:
        """A colour frame (BGR uint8 ``(h, w, 3)``): JPEG for ros1/foxglove, rgb8 for ros2."""
        if self.fmt == "ros2":
            h, w = bgr.shape[:2]
            rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
            msg = {"header": self._ros2_header(stamp_ns), "height": h, "width": w,
                   "encoding": "rgb8", "is_bigendian": 0, "step": 3 * w,
                   "data": rgb.tobytes()}
            self._w.write_message(RGB_RAW_TOPIC, self._schemas["sensor_msgs/msg/Image"], msg,
                                  log_time=stamp_ns, publish_time=stamp_ns,
                                  sequence=self._next(RGB_RAW_TOPIC))
            return
        ok, jpeg = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality])
        if not ok:
            raise ValueError("JPEG encoding failed")
        topic = RGB_COMPRESSED_TOPIC
        if self.fmt == "ros1":
            msg = self._types["sensor_msgs/CompressedImage"]()
            msg.header = self._ros1_header(topic, stamp_ns)
            msg.format = "jpeg"
            msg.data = jpeg.tobytes()
            self._w.write_message(topic, msg, log_time=stamp_ns, publish_time=stamp_ns,
                                  sequence=self._next(topic))
        else:
            from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage

            msg = CompressedImage(timestamp=self._fox_time(stamp_ns), frame_id=COLOR_FRAME,
                                  data=jpeg.tobytes(), format="jpeg")
            self._w.write_message(topic, msg, log_time=stamp_ns, publish_time=stamp_ns,
                                  sequence=self._next(topic))

    def write_depth(self, stamp_ns: int, depth_mm: npt.NDArray[np.uint16],
                    topic: str = DEPTH_TOPIC, frame: str = COLOR_FRAME) -> None:
        """A depth image, 16UC1 (mm, 0 = no reading), ``(h, w)``, in ``frame``."""
        h, w = depth_mm.shape
        data = depth_mm.astype("<u2").tobytes()
        if self.fmt == "ros1":
            msg = self._types["sensor_msgs/Image"]()
            msg.header = self._ros1_header(topic, stamp_ns, frame)
            msg.height, msg.width, msg.encoding = h, w, "16UC1"
            msg.is_bigendian, msg.step, msg.data = 0, 2 * w, data
            self._w.write_message(topic, msg, log_time=stamp_ns, publish_time=stamp_ns,
                                  sequence=self._next(topic))
        elif self.fmt == "ros2":
            msg = {"header": self._ros2_header(stamp_ns, frame), "height": h, "width": w,
                   "encoding": "16UC1", "is_bigendian": 0, "step": 2 * w, "data": data}
            self._w.write_message(topic, self._schemas["sensor_msgs/msg/Image"], msg,
                                  log_time=stamp_ns, publish_time=stamp_ns,
                                  sequence=self._next(topic))
        else:
            from foxglove_schemas_protobuf.RawImage_pb2 import RawImage

            msg = RawImage(timestamp=self._fox_time(stamp_ns), frame_id=frame, width=w,
                           height=h, encoding="16UC1", step=2 * w, data=data)
            self._w.write_message(topic, msg, log_time=stamp_ns, publish_time=stamp_ns,
                                  sequence=self._next(topic))

    def write_hands(self, stamp_ns: int, hands: dict[str, tuple[float, float, float]]) -> None:
        """Hand positions (m, camera optical frame) as tf children of the colour frame."""
        topic = TF_TOPIC
        if self.fmt == "ros1":
            tf_type = self._types["tf/tfMessage"]
            msg = tf_type()
            for name, xyz in hands.items():
                item = _ros1_transform_stamped(self._types)
                item.header = self._ros1_header(topic, stamp_ns)
                item.child_frame_id = name
                item.transform.translation.x, item.transform.translation.y, \
                    item.transform.translation.z = map(float, xyz)
                item.transform.rotation.x, item.transform.rotation.y, \
                    item.transform.rotation.z, item.transform.rotation.w = _quat_identity()
                msg.transforms.append(item)
            self._w.write_message(topic, msg, log_time=stamp_ns, publish_time=stamp_ns,
                                  sequence=self._next(topic))
        elif self.fmt == "ros2":
            x, y, z, w = _quat_identity()
            msg = {"transforms": [
                {"header": self._ros2_header(stamp_ns), "child_frame_id": name,
                 "transform": {"translation": {"x": float(p[0]), "y": float(p[1]),
                                               "z": float(p[2])},
                               "rotation": {"x": x, "y": y, "z": z, "w": w}}}
                for name, p in hands.items()]}
            self._w.write_message(topic, self._schemas["tf2_msgs/msg/TFMessage"], msg,
                                  log_time=stamp_ns, publish_time=stamp_ns,
                                  sequence=self._next(topic))
        else:
            from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
            from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
            from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
            from foxglove_schemas_protobuf.Vector3_pb2 import Vector3

            msg = FrameTransforms(transforms=[
                FrameTransform(timestamp=self._fox_time(stamp_ns), parent_frame_id=COLOR_FRAME,
                               child_frame_id=name,
                               translation=Vector3(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                               rotation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0))
                for name, p in hands.items()])
            self._w.write_message(topic, msg, log_time=stamp_ns, publish_time=stamp_ns,
                                  sequence=self._next(topic))

    def write_static_tf(self, stamp_ns: int, parent: str, child: str,
                        xyz_m: tuple[float, float, float],
                        quat_xyzw: tuple[float, float, float, float]) -> None:
        """One fixed transform on ``/tf_static``: ``child``'s pose in ``parent`` (m)."""
        topic = TF_STATIC_TOPIC
        if self.fmt == "ros1":
            msg = self._types["tf/tfMessage"]()
            item = _ros1_transform_stamped(self._types)
            item.header = self._ros1_header(topic, stamp_ns, parent)
            item.child_frame_id = child
            tr, rot = item.transform.translation, item.transform.rotation
            tr.x, tr.y, tr.z = map(float, xyz_m)
            rot.x, rot.y, rot.z, rot.w = map(float, quat_xyzw)
            msg.transforms.append(item)
            self._w.write_message(topic, msg, log_time=stamp_ns, publish_time=stamp_ns,
                                  sequence=self._next(topic))
        elif self.fmt == "ros2":
            x, y, z, w = map(float, quat_xyzw)
            msg = {"transforms": [
                {"header": self._ros2_header(stamp_ns, parent), "child_frame_id": child,
                 "transform": {"translation": dict(zip("xyz", map(float, xyz_m), strict=True)),
                               "rotation": {"x": x, "y": y, "z": z, "w": w}}}]}
            self._w.write_message(topic, self._schemas["tf2_msgs/msg/TFMessage"], msg,
                                  log_time=stamp_ns, publish_time=stamp_ns,
                                  sequence=self._next(topic))
        else:
            from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
            from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
            from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
            from foxglove_schemas_protobuf.Vector3_pb2 import Vector3

            x, y, z, w = map(float, quat_xyzw)
            msg = FrameTransforms(transforms=[FrameTransform(
                timestamp=self._fox_time(stamp_ns), parent_frame_id=parent,
                child_frame_id=child, translation=Vector3(**dict(zip("xyz", map(
                    float, xyz_m), strict=True))), rotation=Quaternion(x=x, y=y, z=z, w=w))])
            self._w.write_message(topic, msg, log_time=stamp_ns, publish_time=stamp_ns,
                                  sequence=self._next(topic))

    def write_camera_info(self, stamp_ns: int, K: npt.NDArray[np.float64],
                          dist: npt.NDArray[np.float64], size: tuple[int, int],
                          topic: str = INFO_TOPIC, frame: str = COLOR_FRAME) -> None:
        """A camera's calibration, the colour one by default (ros1/ros2; foxglove none)."""
        w, h = size
        P = np.hstack([K, np.zeros((3, 1))])
        if self.fmt == "ros1":
            msg = self._types["sensor_msgs/CameraInfo"]()
            msg.header = self._ros1_header(topic, stamp_ns, frame)
            msg.height, msg.width, msg.distortion_model = h, w, "plumb_bob"
            msg.D = [float(v) for v in dist]
            msg.K = [float(v) for v in K.ravel()]
            msg.R = [float(v) for v in np.eye(3).ravel()]
            msg.P = [float(v) for v in P.ravel()]
            self._w.write_message(topic, msg, log_time=stamp_ns, publish_time=stamp_ns,
                                  sequence=self._next(topic))
        elif self.fmt == "ros2":
            msg = {"header": self._ros2_header(stamp_ns, frame), "height": h, "width": w,
                   "distortion_model": "plumb_bob", "d": [float(v) for v in dist],
                   "k": [float(v) for v in K.ravel()], "r": [float(v) for v in np.eye(3).ravel()],
                   "p": [float(v) for v in P.ravel()], "binning_x": 0, "binning_y": 0,
                   "roi": {"x_offset": 0, "y_offset": 0, "height": 0, "width": 0,
                           "do_rectify": False}}
            self._w.write_message(topic, self._schemas["sensor_msgs/msg/CameraInfo"], msg,
                                  log_time=stamp_ns, publish_time=stamp_ns,
                                  sequence=self._next(topic))

    def close(self, ok: bool = True) -> None:
        """Finish the MCAP (summary, index) and move it into place, or drop it."""
        try:
            if ok:
                self._w.finish()
        finally:
            self._stream.close()
        self._file.commit() if ok else self._file.abort()


def _ros1_transform_stamped(types: dict[str, Any]) -> Any:
    """A fresh ``geometry_msgs/TransformStamped`` of the dynamically generated ROS 1 types."""
    from mcap_ros1._vendor.genpy import dynamic

    cls = types.get("geometry_msgs/TransformStamped")
    if cls is None:
        generated = dynamic.generate_dynamic("tf/tfMessage", ROS1_DEFS["tf/tfMessage"])
        cls = generated["geometry_msgs/TransformStamped"]
        types["geometry_msgs/TransformStamped"] = cls
    return cls()
