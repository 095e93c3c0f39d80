"""results.mcap: written by `run --mcap`, read back with the mcap readers and decoders."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import cv2
import numpy as np
import pytest
from mcap.decoder import DecoderFactory as McapDecoderFactory
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from kitchenact_cli.calibration import load_calibration
from kitchenact_cli.records import Frame
from kitchenact_cli.outputs.results import read_jsonl
from kitchenact_cli.outputs.results_mcap import TOPICS, ResultsMcap, camera_pose, outline
from tests.scene import SHORT, H, W, enroll_and_run, make_scene

EXPECTED_SCHEMAS = {
    TOPICS["image"]: ("foxglove.CompressedImage", "protobuf", "protobuf"),
    TOPICS["calibration"]: ("foxglove.CameraCalibration", "protobuf", "protobuf"),
    TOPICS["objects"]: ("foxglove.ImageAnnotations", "protobuf", "protobuf"),
    TOPICS["counter"]: ("foxglove.SceneUpdate", "protobuf", "protobuf"),
    TOPICS["tf"]: ("foxglove.FrameTransforms", "protobuf", "protobuf"),
    TOPICS["scores"]: ("kitchenact.Scores", "jsonschema", "json"),
}


class JsonDecoders(McapDecoderFactory):
    """JSON messages decoded with their JSON schema (the mcap reader's extension point)."""

    def decoder_for(self, message_encoding, schema):
        if message_encoding == "json" and schema is not None and schema.encoding == "jsonschema":
            return json.loads
        return None


def _read(path: Path) -> tuple[dict, list[tuple[str, object, object]]]:
    """Schemas by topic and every decoded message (topic, mcap message, decoded)."""
    with path.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory(), JsonDecoders()])
        summary = reader.get_summary()
        assert summary is not None, "the file has its summary (finished properly)"
        schemas = {
            channel.topic: (summary.schemas[channel.schema_id].name,
                            summary.schemas[channel.schema_id].encoding,
                            channel.message_encoding)
            for channel in summary.channels.values()
        }
        messages = [(channel.topic, message, decoded)
                    for _, channel, message, decoded in reader.iter_decoded_messages()]
    return schemas, messages


@pytest.fixture(scope="module")
def session(tmp_path_factory) -> Path:
    scene = make_scene(tmp_path_factory.mktemp("mcap_scene"), sessions=[("short", SHORT)])
    out = enroll_and_run(scene, ["short"], scene["root"] / "results", "--mcap")
    return out / "short"


def test_run_mcap_has_every_topic_schema_valid(session: Path) -> None:
    schemas, messages = _read(session / "results.mcap")
    assert schemas == EXPECTED_SCHEMAS
    frames = list(read_jsonl(session / "frames.jsonl"))
    events = list(read_jsonl(session / "events.jsonl"))
    counts = Counter(topic for topic, _, _ in messages)
    assert counts == {
        TOPICS["image"]: len(frames), TOPICS["objects"]: len(frames),
        TOPICS["scores"]: len(frames), TOPICS["counter"]: len(events),
        TOPICS["calibration"]: 1, TOPICS["tf"]: 1,
    }
    # the scores topic is the frames.jsonl record, one number per activity
    scores = [decoded for topic, _, decoded in messages if topic == TOPICS["scores"]]
    assert scores == frames
    schema = json.loads(next(
        s.data for s in make_reader((session / "results.mcap").open("rb"))
        .get_summary().schemas.values() if s.name == "kitchenact.Scores"))
    assert set(schema["properties"]["instant"]["properties"]) == set(frames[0]["instant"])
    # images decode to the session's size (320 px wide: below the downscale limit)
    image = next(decoded for topic, _, decoded in messages if topic == TOPICS["image"])
    assert image.format == "jpeg"
    picture = cv2.imdecode(np.frombuffer(image.data, np.uint8), cv2.IMREAD_COLOR)
    assert picture.shape == (H, W, 3)


def test_annotations_and_scene_follow_the_events(session: Path) -> None:
    _, messages = _read(session / "results.mcap")
    events = list(read_jsonl(session / "events.jsonl"))
    last = events[-1]
    present = [o for o in last["objects"] if o["action"] != "REMOVE"]
    assert [o["id"] for o in present] == ["red#1"] and present[0]["action"] == "MOVE"
    annotations = [d for t, _, d in messages if t == TOPICS["objects"]][-1]
    assert len(annotations.points) == len(present)
    points = np.array([[p.x, p.y] for p in annotations.points[0].points])
    x, y, w, h = present[0]["bbox"]
    assert points[:, 0].min() >= x - 1 and points[:, 0].max() <= x + w + 1
    assert points[:, 1].min() >= y - 1 and points[:, 1].max() <= y + h + 1
    assert any("red#1" in text.text and "MOVE" in text.text for text in annotations.texts)
    # the scene at the last state: one box where events.jsonl places the block (m)
    update = [d for t, _, d in messages if t == TOPICS["counter"]][-1]
    assert [e.id for e in update.entities] == ["red#1"]
    entity = update.entities[0]
    assert entity.frame_id == "counter"
    assert entity.cubes[0].pose.position.x == pytest.approx(present[0]["x_mm"] / 1000)
    assert entity.cubes[0].pose.position.y == pytest.approx(present[0]["y_mm"] / 1000)
    # a 40 x 30 px block at 2 mm/px
    assert entity.cubes[0].size.x == pytest.approx(0.080, abs=0.012)
    assert entity.cubes[0].size.y == pytest.approx(0.060, abs=0.012)
    # messages are stamped with their frame: annotations and images share stamps
    stamps = {t: [m.log_time for tt, m, _ in messages if tt == t]
              for t in (TOPICS["image"], TOPICS["objects"])}
    assert stamps[TOPICS["image"]] == stamps[TOPICS["objects"]]
    assert stamps[TOPICS["image"]] == sorted(stamps[TOPICS["image"]])


def test_downscaled_image_scales_calibration_and_outlines(session: Path, tmp_path: Path) -> None:
    calibration = load_calibration(session.parents[1] / "camera.yaml")
    path = tmp_path / "small.mcap"
    writer = ResultsMcap(path, (W, H), calibration, ["redblue", "greens"], max_width=160)
    rng = np.random.default_rng(3)
    mask = np.zeros((H, W), bool)
    mask[100:140, 60:120] = True
    record = {"frame": 0, "t": 0.0, "motion": "static", "episode": None, "activity": None,
              "instant": {"redblue": 0.0, "greens": 0.0},
              "accumulated": {"redblue": 0.0, "greens": 0.0}}
    event = {"frame": 0, "t": 0.0, "objects": [
        {"id": "red#1", "label": "red", "distance": 0.1, "x_mm": 180.0, "y_mm": 240.0,
         "bbox": [60, 100, 60, 40], "action": "ADD"}]}
    for index in range(3):
        bgr = rng.integers(0, 255, (H, W, 3), dtype=np.uint8)
        writer.frame(Frame(index, index / 15, index * 66_666_667, bgr), record,
                     event if index == 0 else None, {"red#1": mask} if index == 0 else None)
    writer.close()
    assert not list(tmp_path.glob(".*tmp")), "the temporary file is moved into place"
    _, messages = _read(path)
    image = next(d for t, _, d in messages if t == TOPICS["image"])
    assert cv2.imdecode(np.frombuffer(image.data, np.uint8), cv2.IMREAD_COLOR).shape == (
        H // 2, W // 2, 3)
    info = next(d for t, _, d in messages if t == TOPICS["calibration"])
    assert (info.width, info.height) == (W // 2, H // 2)
    assert np.allclose(np.reshape(info.K, (3, 3))[:2], calibration.K[:2] / 2)
    annotations = [d for t, _, d in messages if t == TOPICS["objects"]]
    assert len(annotations) == 3 and all(len(a.points) == 1 for a in annotations)
    points = np.array([[p.x, p.y] for p in annotations[-1].points[0].points])
    assert points.min(axis=0) == pytest.approx([30, 50], abs=0.6)
    assert points.max(axis=0) == pytest.approx([59.5, 69.5], abs=0.6)


def test_outline_and_camera_pose(session: Path) -> None:
    mask = np.zeros((50, 60), bool)
    assert outline(mask).shape == (0, 2)
    cv2.circle(mask.view(np.uint8), (30, 25), 15, 1, -1)
    points = outline(mask)
    radius = np.linalg.norm(points - [30, 25], axis=1)
    assert 8 <= len(points) <= 40 and np.all(np.abs(radius - 15) < 2.0)
    # the test camera is 1 m from the board plane, above pixel (160, 120) = (320, 240) mm
    translation, quaternion = camera_pose(load_calibration(session.parents[1] / "camera.yaml"))
    assert translation == pytest.approx([0.32, 0.24, -1.0], abs=1e-9)
    assert quaternion == pytest.approx([0, 0, 0, 1], abs=1e-9)
