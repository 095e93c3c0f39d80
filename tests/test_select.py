import base64
from pathlib import Path

import cv2
import numpy as np
import pytest

from kitchenact_cli.errors import SourceError
from kitchenact_cli.sources.base import SourceOptions
from kitchenact_cli.sources.select import (
    RawMessage,
    Selection,
    TopicMeta,
    assemble,
    choose_topics,
)

FPS = 30
PERIOD = 1_000_000_000 // FPS
PNG = base64.b64encode(cv2.imencode(".png", np.zeros((2, 2, 3), np.uint8))[1].tobytes()).decode()


def stamp(ns: int) -> dict:
    return {"sec": ns // 10**9, "nsec": ns % 10**9}


def colour(i: int) -> dict:
    return {"timestamp": stamp(i * PERIOD), "frame_id": "cam", "format": "png", "data": PNG}


def depth(ns: int) -> dict:
    raw = base64.b64encode(np.full((2, 2), 1000, "<u2").tobytes()).decode()
    return {
        "timestamp": stamp(ns),
        "frame_id": "cam",
        "width": 2,
        "height": 2,
        "encoding": "16UC1",
        "step": 4,
        "data": raw,
    }


def test_frames_stream_out_with_a_bounded_look_ahead() -> None:
    """Depth stops after 2 s: frames must still come out about a second behind the input."""
    consumed = []

    def items():
        for i in range(30 * FPS):
            consumed.append(i)
            yield RawMessage("/c", i * PERIOD + 1000, colour(i))
            if i < 2 * FPS:
                yield RawMessage("/d", i * PERIOD + 2000, depth(i * PERIOD + 5_000_000))

    selection = Selection(image="/c", depth="/d")
    lags = []
    options = SourceOptions(sync_tolerance=0.02)
    for frame in assemble(items(), selection, 0, options):
        lags.append(consumed[-1] - frame.index)
        assert (frame.depth is not None) == (frame.index < 2 * FPS)
    assert len(lags) == 30 * FPS
    # while depth flows a frame leaves once depth passed it; after, the latency bound holds
    assert max(lags[: 2 * FPS - 2]) <= 2
    assert max(lags) <= (round(options.max_latency * 1e9) + 20_000_000) // PERIOD + 2


def test_out_of_order_stamps_come_out_sorted() -> None:
    order = [0, 2, 1, 3, 5, 4, 6]
    items = [RawMessage("/c", k * PERIOD, colour(i)) for k, i in enumerate(order)]
    frames = list(assemble(items, Selection(image="/c"), 0, SourceOptions()))
    assert [f.stamp_ns for f in frames] == [i * PERIOD for i in range(7)]
    assert [f.index for f in frames] == list(range(7))


def test_a_broken_frame_later_on_is_skipped_not_fatal(caplog) -> None:
    broken = base64.b64encode(b"xx").decode()
    items = [RawMessage("/c", i * PERIOD, colour(i)) for i in range(4)]
    items[2] = RawMessage("/c", 2 * PERIOD, dict(colour(2), data=broken))
    frames = list(assemble(items, Selection(image="/c"), 0, SourceOptions()))
    assert [f.stamp_ns // PERIOD for f in frames] == [0, 1, 3]
    assert [f.index for f in frames] == [0, 1, 2]
    assert "frame skipped" in caplog.text
    # the first frame undecodable: the topic cannot be read, say so
    items[0] = RawMessage("/c", 0, dict(colour(0), data=broken))
    with pytest.raises(SourceError, match="cannot decode"):
        list(assemble(items, Selection(image="/c"), 0, SourceOptions()))


def meta(name: str, schema: str, count: int = 5) -> TopicMeta:
    return TopicMeta(name, schema, "ros1", count)


def raw(encoding: str) -> dict:
    return {"encoding": encoding, "width": 2, "height": 2, "step": 6, "data": b""}


def test_choose_topics_ranking() -> None:
    topics = [
        meta("/camera/rgb/image_raw", "sensor_msgs/Image"),
        meta("/camera/rgb/image_mono", "sensor_msgs/Image"),
        meta("/camera/rgb/image_color", "sensor_msgs/Image"),
        meta("/camera/rgb/image_color/compressed", "sensor_msgs/CompressedImage"),
        meta("/camera/depth/image_raw", "sensor_msgs/Image"),
        meta("/camera/depth_registered/image_raw", "sensor_msgs/Image"),
        meta("/camera/depth/image_raw/compressedDepth", "sensor_msgs/CompressedImage"),
        meta("/tf", "tf/tfMessage"),
        meta("/tf_static", "tf2_msgs/TFMessage"),
        meta("/rosout", "rosgraph_msgs/Log"),
    ]
    firsts = {
        "/camera/rgb/image_raw": raw("bayer_grbg8"),
        "/camera/rgb/image_mono": raw("mono8"),
        "/camera/rgb/image_color": raw("rgb8"),
        "/camera/rgb/image_color/compressed": {"format": "jpeg", "data": b""},
        "/camera/depth/image_raw": raw("16UC1"),
        "/camera/depth_registered/image_raw": raw("16UC1"),
        "/camera/depth/image_raw/compressedDepth": {"format": "16UC1; compressedDepth"},
    }
    path = Path("x.mcap")
    chosen = choose_topics(path, topics, firsts, SourceOptions())
    assert chosen == Selection(
        image="/camera/rgb/image_color",
        depth="/camera/depth_registered/image_raw",
        tf=("/tf",),
        tf_static=("/tf_static",),
    )
    # without raw colour: compressed colour, then Bayer, then mono
    for gone, expected in (
        ("/camera/rgb/image_color", "/camera/rgb/image_color/compressed"),
        ("/camera/rgb/image_color/compressed", "/camera/rgb/image_raw"),
        ("/camera/rgb/image_raw", "/camera/rgb/image_mono"),
    ):
        topics = [t for t in topics if t.name != gone]
        assert choose_topics(path, topics, firsts, SourceOptions()).image == expected
    only_depth = [t for t in topics if "depth" in t.name]
    with pytest.raises(SourceError, match="no colour image topic"):
        choose_topics(path, only_depth, firsts, SourceOptions())


def test_depth_in_its_own_cameras_frame_is_marked_for_registration() -> None:
    def framed(message: dict, frame: str) -> dict:
        return dict(message, header={"frame_id": frame, "stamp": {"secs": 0, "nsecs": 0}})

    topics = [meta("/camera/rgb/image_color", "sensor_msgs/Image"),
              meta("/camera/depth/image_raw", "sensor_msgs/Image"),
              meta("/camera/depth/camera_info", "sensor_msgs/CameraInfo")]
    firsts = {"/camera/rgb/image_color": framed(raw("rgb8"), "camera_rgb_optical_frame"),
              "/camera/depth/image_raw": framed(raw("16UC1"), "camera_depth_optical_frame")}
    path = Path("kinect.mcap")
    chosen = choose_topics(path, topics, firsts, SourceOptions())
    # registered before use (tests/test_register.py), never read as if aligned
    assert chosen.depth == "/camera/depth/image_raw" and chosen.unregistered
    # in the colour camera's frame it is aligned; --depth-topic uses it as it is
    aligned = dict(firsts, **{"/camera/depth/image_raw": framed(
        raw("16UC1"), "camera_rgb_optical_frame")})
    chosen = choose_topics(path, topics, aligned, SourceOptions())
    assert chosen.depth == "/camera/depth/image_raw" and not chosen.unregistered
    forced = SourceOptions(depth_topic="/camera/depth/image_raw")
    chosen = choose_topics(path, topics, firsts, forced)
    assert chosen.depth == "/camera/depth/image_raw" and not chosen.unregistered
