"""ROS 1 images and tf read from their bytes give what mcap_ros1's genpy objects give."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros1.decoder import DecoderFactory as Ros1DecoderFactory
from scipy.spatial.transform import Rotation

from kitchenact_cli.sources import decode
from kitchenact_cli.sources.ros1_views import Ros1ViewDecoderFactory, TfTransforms
from kitchenact_cli.sources.rotation import rigid_matrix
from kitchenact_cli.sources.tf import transforms_in

SAMPLE = Path(__file__).resolve().parents[1] / "sample_videos" / "sessions" / "coffee.mcap"


def test_rigid_matrix_is_scipy_to_the_bit() -> None:
    rng = np.random.default_rng(3)
    quaternions = rng.normal(size=(3000, 4))
    quaternions[:1000] *= 1e-4  # far from unit length: normalised first
    translations = rng.normal(size=(3000, 3))
    for t, q in zip(translations, quaternions, strict=True):
        expected = np.eye(4)
        expected[:3, :3] = Rotation.from_quat(q).as_matrix()
        expected[:3, 3] = t
        assert np.array_equal(rigid_matrix(t, q), expected)
    assert np.array_equal(rigid_matrix([1.0, 2.0, 3.0], [0.0, 0.0, 0.0, 0.0])[:3, :3], np.eye(3))


def _messages(per_topic: int = 5):
    """``(schema, channel, message)`` of the first messages of every topic of the sample."""
    seen: dict[str, int] = {}
    with SAMPLE.open("rb") as stream:
        for schema, channel, message in make_reader(stream).iter_messages():
            if seen.get(channel.topic, 0) < per_topic:
                seen[channel.topic] = seen.get(channel.topic, 0) + 1
                yield schema, channel, message


@pytest.mark.skipif(not SAMPLE.is_file(), reason="sample MCAP absent")
def test_views_read_what_genpy_reads() -> None:
    views, genpy = Ros1ViewDecoderFactory(), Ros1DecoderFactory()
    kinds = set()
    for schema, channel, message in _messages():
        view = views.decoder_for(channel.message_encoding, schema)
        if schema.name == "sensor_msgs/CameraInfo":
            assert view is None  # left to the next factory
            continue
        ours = view(message.data)
        theirs = genpy.decoder_for(channel.message_encoding, schema)(message.data)
        kinds.add(type(ours).__name__)
        if isinstance(ours, TfTransforms):
            for a, b in zip(ours.stamped(message.log_time),
                            transforms_in(theirs, message.log_time), strict=True):
                assert (a.parent, a.child, a.stamp_ns) == (b.parent, b.child, b.stamp_ns)
                assert np.array_equal(a.matrix, b.matrix)
            continue
        assert decode.stamp_ns(ours) == decode.stamp_ns(theirs)
        assert decode.frame_id(ours) == decode.frame_id(theirs)
        assert bytes(ours.data) == bytes(theirs.data)
        if decode.is_compressed(theirs):
            assert np.array_equal(decode.to_bgr(ours), decode.to_bgr(theirs))
        else:
            assert decode.image_fields(ours)[:5] == decode.image_fields(theirs)[:5]
            assert np.array_equal(decode.to_depth(ours), decode.to_depth(theirs),
                                  equal_nan=True)
    assert kinds == {"CompressedImage", "Image", "TfTransforms"}


@pytest.mark.skipif(not SAMPLE.is_file(), reason="sample MCAP absent")
def test_a_record_off_the_standard_layout_goes_to_genpy() -> None:
    views = Ros1ViewDecoderFactory()
    for schema, channel, message in _messages(1):
        if schema.name == "sensor_msgs/CompressedImage":
            decoder = views.decoder_for(channel.message_encoding, schema)
            longer = decoder(message.data + b"\0\0")  # genpy ignores what follows
            assert type(longer).__name__ != "CompressedImage"
            assert longer.format == decoder(message.data).format
            return
    pytest.fail("no compressed image in the sample")
