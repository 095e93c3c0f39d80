"""``run --mcap``: the session's results as an MCAP file that Foxglove opens.

Written frame by frame while the session is analysed (bounded memory), with the mcap
writer and the Foxglove protobuf schemas (``foxglove_schemas_protobuf``), so every
message is schema-valid. Topics (all message times are the frame's stamp):

================================  ==========================  ===============================
topic                             schema                      what
================================  ==========================  ===============================
``/kitchenact/image``             foxglove.CompressedImage    the frame, downscaled, JPEG
``/kitchenact/calibration``       foxglove.CameraCalibration  K, D of the downscaled image
``/kitchenact/objects``           foxglove.ImageAnnotations   each object of the last state:
                                                              outline, id, distance, action
``/kitchenact/scores``            JSON (``kitchenact.Scores``) the ``frames.jsonl`` record:
                                                              ``instant.<activity>``,
                                                              ``accumulated.<activity>``
``/kitchenact/counter``           foxglove.SceneUpdate        objects on the counter (m) in
                                                              the ``counter`` frame
``/tf``                           foxglove.FrameTransforms    ``counter`` -> ``camera`` pose
================================  ==========================  ===============================

The image, annotations and scores have one message per frame (the annotations repeat the
last analysed state, so Foxglove's image panel shows them on every frame); the scene has
one per analysed state; calibration and transform one each, at the first frame.
In Foxglove: an Image panel on ``/kitchenact/image`` with the ``/kitchenact/objects``
annotations; a Plot panel on ``/kitchenact/scores.instant.coffee`` and the like; a 3D panel
with the ``counter`` display frame.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt
from foxglove_schemas_protobuf.CameraCalibration_pb2 import CameraCalibration as CalibrationMsg
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
from foxglove_schemas_protobuf.CubePrimitive_pb2 import CubePrimitive
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.ImageAnnotations_pb2 import ImageAnnotations
from foxglove_schemas_protobuf.Point2_pb2 import Point2
from foxglove_schemas_protobuf.PointsAnnotation_pb2 import PointsAnnotation
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneEntityDeletion_pb2 import SceneEntityDeletion
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.TextAnnotation_pb2 import TextAnnotation
from foxglove_schemas_protobuf.TextPrimitive_pb2 import TextPrimitive
from google.protobuf.message import Message
from google.protobuf.timestamp_pb2 import Timestamp
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from mcap_protobuf.schema import register_schema
from scipy.spatial.transform import Rotation

from kitchenact_cli.outputs.annotate import ACTION_COLOURS
from kitchenact_cli.calibration import CameraCalibration
from kitchenact_cli.errors import SourceError
from kitchenact_cli.records import Frame

TOPICS = {
    "image": "/kitchenact/image",
    "calibration": "/kitchenact/calibration",
    "objects": "/kitchenact/objects",
    "scores": "/kitchenact/scores",
    "counter": "/kitchenact/counter",
    "tf": "/tf",
}
CAMERA_FRAME = "camera"
COUNTER_FRAME = "counter"
SCORES_SCHEMA = "kitchenact.Scores"


def scores_schema(activities: Sequence[str]) -> dict[str, Any]:
    """Return the JSON schema of a ``frames.jsonl`` record, a number per activity."""
    per_activity = {
        "type": "object",
        "properties": {name: {"type": "number"} for name in activities},
    }
    return {
        "title": SCORES_SCHEMA,
        "type": "object",
        "properties": {
            "frame": {"type": "integer"},
            "t": {"type": "number", "description": "s from the session start"},
            "motion": {"type": "string", "enum": ["moving", "static"]},
            "episode": {"type": ["integer", "null"]},
            "activity": {"type": ["string", "null"]},
            "instant": per_activity,
            "accumulated": per_activity,
        },
    }


def _stamp(ns: int) -> Timestamp:
    return Timestamp(seconds=ns // 1_000_000_000, nanos=ns % 1_000_000_000)


def _colour(action: str, alpha: float = 1.0) -> Color:
    b, g, r = ACTION_COLOURS.get(action, (255, 255, 255))
    return Color(r=r / 255.0, g=g / 255.0, b=b / 255.0, a=alpha)


def outline(mask: npt.NDArray[np.bool_], tolerance_px: float = 1.5) -> npt.NDArray[np.float64]:
    """Trace the outer outline of a mask's largest region, simplified.

    Args:
        mask: ``bool (h, w)``, image pixels.
        tolerance_px: the largest distance (px) of the simplified outline from the exact one.

    Returns:
        ``float64 (n, 2)`` pixel points (x, y), ``n = 0`` for an empty mask.

    """
    found, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL,
                                cv2.CHAIN_APPROX_SIMPLE)
    if not found:
        return np.zeros((0, 2))
    contour = cv2.approxPolyDP(max(found, key=cv2.contourArea), tolerance_px, True)
    return contour.reshape(-1, 2).astype(np.float64)


def camera_pose(calibration: CameraCalibration) -> tuple[npt.NDArray[np.float64],
                                                         npt.NDArray[np.float64]] | None:
    """Return the camera's pose in the counter frame.

    Returns:
        translation (m, ``(3,)``) and quaternion ``(x, y, z, w)``; ``None`` when the
        calibration has no counter pose.

    """
    if calibration.rvec is None or calibration.tvec is None:
        return None
    rotation, _ = cv2.Rodrigues(calibration.rvec)
    board_from_camera = np.eye(4)
    board_from_camera[:3, :3] = rotation.T
    board_from_camera[:3, 3] = -rotation.T @ calibration.tvec
    counter_from_camera = calibration.world_transform @ board_from_camera
    quaternion = Rotation.from_matrix(counter_from_camera[:3, :3]).as_quat()
    return counter_from_camera[:3, 3] / 1000.0, quaternion


class ResultsMcap:
    """Writes ``results.mcap`` of one session, frame by frame.

    The file is written under a temporary name in the same folder and moved into place by
    :meth:`close`, so a reader never sees a half-written file under the real name.

    Args:
        path: the MCAP file to write.
        size: ``(width, height)`` of the session's frames (px).
        calibration: the camera (its K is scaled to the downscaled image).
        activities: the recipe names (the fields of the scores topic).
        max_width: images wider than this (px) are downscaled to it.
        jpeg_quality: 0-100.
        marker_height_mm: height of an object's marker on the counter (mm): the footprint
            is known, the height often not.

    """

    def __init__(self, path: Path, size: tuple[int, int], calibration: CameraCalibration,
                 activities: Sequence[str], max_width: int = 640, jpeg_quality: int = 80,
                 marker_height_mm: float = 20.0) -> None:
        self.path = path
        self.marker_height_mm = marker_height_mm
        self.calibration = calibration
        self.activities = list(activities)
        self.scale = min(1.0, max_width / size[0])
        self.image_size = (round(size[0] * self.scale), round(size[1] * self.scale))
        self.jpeg_quality = jpeg_quality
        self.counts: dict[str, int] = dict.fromkeys(TOPICS.values(), 0)
        self._tmp = path.with_name(f".{path.name}.tmp")
        try:
            self._stream = self._tmp.open("wb")
        except OSError as exc:
            raise SourceError(f"{path}: cannot write the results MCAP ({exc.strerror})") from exc
        self._writer = McapWriter(self._stream, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library="kitchenact")
        self._channels: dict[str, int] = {}
        self._register_protobuf("image", CompressedImage)
        self._register_protobuf("calibration", CalibrationMsg)
        self._register_protobuf("objects", ImageAnnotations)
        self._register_protobuf("counter", SceneUpdate)
        self._register_protobuf("tf", FrameTransforms)
        schema_id = self._writer.register_schema(
            name=SCORES_SCHEMA, encoding=SchemaEncoding.JSONSchema,
            data=json.dumps(scores_schema(self.activities)).encode(),
        )
        self._channels["scores"] = self._writer.register_channel(
            topic=TOPICS["scores"], message_encoding=MessageEncoding.JSON, schema_id=schema_id
        )
        # the last analysed state's annotations in downscaled pixels, redrawn every frame
        self._points: list[PointsAnnotation] = []
        self._texts: list[TextAnnotation] = []
        self._first = True

    def _register_protobuf(self, key: str, message_class: type[Message]) -> None:
        schema_id = register_schema(self._writer, message_class)
        self._channels[key] = self._writer.register_channel(
            topic=TOPICS[key], message_encoding=MessageEncoding.Protobuf, schema_id=schema_id
        )

    def _write(self, key: str, stamp_ns: int, data: bytes) -> None:
        topic = TOPICS[key]
        self._writer.add_message(
            channel_id=self._channels[key], log_time=stamp_ns, publish_time=stamp_ns,
            data=data, sequence=self.counts[topic],
        )
        self.counts[topic] += 1

    def frame(self, frame: Frame, record: dict[str, Any], event: dict[str, Any] | None = None,
              masks: dict[str, npt.NDArray[np.bool_]] | None = None) -> None:
        """One analysed frame.

        Args:
            frame: the frame (its image and stamp).
            record: its ``frames.jsonl`` record.
            event: its ``events.jsonl`` record, at a new analysed state.
            masks: the state's full-frame object masks by id (``bool (h, w)``, image px).

        """
        stamp = frame.stamp_ns
        if self._first:
            self._first = False
            self._write_calibration(stamp)
        if event is not None:
            self._state(event, masks or {}, stamp)
        image = frame.bgr
        if self.scale < 1.0:
            image = np.asarray(cv2.resize(image, self.image_size, interpolation=cv2.INTER_AREA),
                               np.uint8)
        ok, jpeg = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality])
        if not ok:
            raise ValueError("OpenCV could not encode the frame as JPEG")
        self._write("image", stamp, CompressedImage(
            timestamp=_stamp(stamp), frame_id=CAMERA_FRAME, data=jpeg.tobytes(), format="jpeg",
        ).SerializeToString())
        annotations = ImageAnnotations(points=self._points, texts=[
            *self._texts,
            TextAnnotation(
                timestamp=_stamp(stamp), position=Point2(x=6, y=14),
                text=f"t {record['t']:.1f} s {record['motion']}"
                     f"  episode {record.get('episode')}: {record.get('activity') or '-'}",
                font_size=11, text_color=Color(r=1, g=1, b=1, a=1),
                background_color=Color(r=0, g=0, b=0, a=0.6),
            ),
        ])
        for item in (*annotations.points, *annotations.texts):
            item.timestamp.CopyFrom(_stamp(stamp))
        self._write("objects", stamp, annotations.SerializeToString())
        self._write("scores", stamp, json.dumps(record, separators=(",", ":")).encode())

    def _state(self, event: dict[str, Any], masks: dict[str, npt.NDArray[np.bool_]],
               stamp: int) -> None:
        self._points, self._texts = [], []
        entities = []
        for obj in event["objects"]:
            if obj["action"] == "REMOVE":
                continue  # gone from the counter: nothing to draw
            colour = _colour(obj["action"])
            mask = masks.get(obj["id"])
            points = outline(mask) if mask is not None else np.zeros((0, 2))
            if len(points) < 3:
                x, y, w, h = obj["bbox"]
                points = np.array([[x, y], [x + w, y], [x + w, y + h], [x, y + h]], np.float64)
            points = points * self.scale
            self._points.append(PointsAnnotation(
                type=PointsAnnotation.LINE_LOOP,
                points=[Point2(x=float(px), y=float(py)) for px, py in points],
                outline_color=colour, thickness=2,
            ))
            x, y = obj["bbox"][0] * self.scale, obj["bbox"][1] * self.scale
            distance = obj.get("distance")
            self._texts.append(TextAnnotation(
                position=Point2(x=float(x), y=float(max(10.0, y - 3))),
                text=f"{obj['id']} {distance:.2f} {obj['action']}" if distance is not None
                else f"{obj['id']} {obj['action']}",
                font_size=10, text_color=colour, background_color=Color(r=0, g=0, b=0, a=0.5),
            ))
            if obj.get("x_mm") is not None and obj.get("y_mm") is not None:
                entities.append(self._entity(obj, stamp))
        update = SceneUpdate(
            deletions=[SceneEntityDeletion(timestamp=_stamp(stamp),
                                           type=SceneEntityDeletion.ALL)],
            entities=entities,
        )
        self._write("counter", stamp, update.SerializeToString())

    def _entity(self, obj: dict[str, Any], stamp: int) -> SceneEntity:
        """Make a box for an object on the counter, its footprint from the bbox corners."""
        x, y, w, h = obj["bbox"]
        corners = self.calibration.pixels_to_counter(
            [[x, y], [x + w, y], [x + w, y + h], [x, y + h]]
        )
        extent = np.nanmax(corners, axis=0) - np.nanmin(corners, axis=0) \
            if np.isfinite(corners).any() else np.array([50.0, 50.0])
        centre = (obj["x_mm"] / 1000.0, obj["y_mm"] / 1000.0)
        colour = _colour(obj["action"], 0.7)
        cube = CubePrimitive(color=colour)
        cube.pose.position.x, cube.pose.position.y = centre
        cube.pose.orientation.w = 1.0
        cube.size.x, cube.size.y = (float(v) / 1000.0 for v in extent)
        cube.size.z = self.marker_height_mm / 1000.0
        text = TextPrimitive(text=f"{obj['id']} {obj['action']}", billboard=True,
                             font_size=14, scale_invariant=True, color=_colour(obj["action"]))
        text.pose.position.x, text.pose.position.y = centre
        text.pose.position.z = 2 * self.marker_height_mm / 1000.0
        text.pose.orientation.w = 1.0
        return SceneEntity(timestamp=_stamp(stamp), frame_id=COUNTER_FRAME, id=obj["id"],
                           cubes=[cube], texts=[text])

    def _write_calibration(self, stamp: int) -> None:
        calibration = self.calibration
        K = calibration.K.copy()
        K[:2] *= self.scale  # fx, cx, fy, cy scale with the image; distortion does not
        P = np.zeros((3, 4))
        P[:, :3] = K
        message = CalibrationMsg(
            timestamp=_stamp(stamp), frame_id=CAMERA_FRAME,
            width=self.image_size[0], height=self.image_size[1],
            distortion_model="plumb_bob", D=[float(v) for v in calibration.dist],
            K=[float(v) for v in K.ravel()], R=[float(v) for v in np.eye(3).ravel()],
            P=[float(v) for v in P.ravel()],
        )
        self._write("calibration", stamp, message.SerializeToString())
        pose = camera_pose(calibration)
        if pose is None:
            return
        translation, quaternion = pose
        transform = FrameTransform(timestamp=_stamp(stamp), parent_frame_id=COUNTER_FRAME,
                                   child_frame_id=CAMERA_FRAME)
        transform.translation.x, transform.translation.y, transform.translation.z = (
            float(v) for v in translation)
        (transform.rotation.x, transform.rotation.y, transform.rotation.z,
         transform.rotation.w) = (float(v) for v in quaternion)
        self._write("tf", stamp, FrameTransforms(transforms=[transform]).SerializeToString())

    def close(self) -> None:
        """Write the index and footer and move the file into place."""
        if self._stream.closed:
            return
        self._writer.finish()
        self._stream.flush()
        os.fsync(self._stream.fileno())
        self._stream.close()
        os.replace(self._tmp, self.path)
