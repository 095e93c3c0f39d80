import json
import logging
import struct
from pathlib import Path

import numpy as np
import pytest

from kitchenact_cli.cli import app
from kitchenact_cli.errors import SourceError
from kitchenact_cli.sources import SourceOptions, open_source
from kitchenact_cli.sources.mcap import McapSource
from kitchenact_cli.sources.rosbag import RosbagSource
from tests import mcap_fixtures as mf

N = 8
FRAMES = mf.make_frames(N, seed=21)
DEPTHS = mf.make_depths(N, seed=22)
HANDS = [{"left_hand_1": (0.1, 0.03 * i, 0.8), "right_hand_1": (-0.1, 0.0, 1.0)} for i in range(N)]


def bag_path(tmp_path: Path, flavour: str, storage: str = "sqlite3") -> Path:
    return tmp_path / ("session.bag" if flavour == "bag" else f"session_{storage}")


def write(tmp_path: Path, flavour: str, storage: str = "sqlite3", **session) -> Path:
    path = bag_path(tmp_path, flavour, storage)
    items = mf.session_items(**session)
    if flavour == "bag":
        return mf.write_rosbag1(path, items)
    return mf.write_rosbag2(path, items, storage=storage)


CASES = [("bag", "sqlite3"), ("rosbag2", "sqlite3"), ("rosbag2", "mcap")]


@pytest.mark.parametrize(("flavour", "storage"), CASES)
def test_bag_round_trip_with_depth_and_hands(tmp_path: Path, flavour: str, storage: str) -> None:
    path = write(
        tmp_path,
        flavour,
        storage,
        frames_bgr=FRAMES,
        depths_m=DEPTHS,
        hands=HANDS,
        image="raw",
        encoding="rgb8",
        pad=2,
    )
    source = open_source(path)
    assert isinstance(source, RosbagSource)
    info = source.info()
    assert info.kind == ("rosbag1" if flavour == "bag" else "rosbag2")
    assert (info.frames, info.width, info.height) == (N, 64, 48)
    assert info.fps == pytest.approx(15.0, rel=1e-6)
    assert (info.image_topic, info.depth_topic) == (mf.IMAGE_TOPIC_RAW, mf.DEPTH_TOPIC)
    frames = list(source.frames())
    assert [f.index for f in frames] == list(range(N))
    for frame in frames:
        np.testing.assert_array_equal(frame.bgr, FRAMES[frame.index])
        np.testing.assert_allclose(frame.depth, DEPTHS[frame.index], atol=1e-6)
        by_name = {h.name: h for h in frame.hands}
        for name, xyz in HANDS[frame.index].items():
            assert by_name[name].frame_id == mf.CAMERA_FRAME
            np.testing.assert_allclose(by_name[name].xyz, xyz, atol=1e-9)


@pytest.mark.parametrize(("flavour", "storage"), CASES)
def test_bag_compressed_and_time_range(tmp_path: Path, flavour: str, storage: str) -> None:
    path = write(tmp_path, flavour, storage, frames_bgr=FRAMES, image="png")
    source = open_source(path, SourceOptions(start=0.1, end=0.3))
    frames = list(source.frames())
    assert [round(f.t * 15) for f in frames] == [2, 3, 4]
    for frame, i in zip(frames, (2, 3, 4), strict=True):
        np.testing.assert_array_equal(frame.bgr, FRAMES[i])
    assert source.info().frames == 3


def test_big_endian_32fc1_depth_in_a_bag(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        "bag",
        frames_bgr=FRAMES[:3],
        depths_m=DEPTHS[:3],
        image="jpeg",
        depth_encoding="32FC1",
        bigendian=True,
        pad=4,
    )
    frames = list(open_source(path).frames())
    for frame in frames:
        np.testing.assert_allclose(frame.depth, DEPTHS[frame.index], atol=1e-6)
        assert np.abs(frame.bgr.astype(int) - FRAMES[frame.index].astype(int)).mean() < 6


def test_rosbag2_mcap_storage_file_reads_as_mcap_too(tmp_path: Path) -> None:
    folder = write(tmp_path, "rosbag2", "mcap", frames_bgr=FRAMES[:4], image="jpeg")
    (inner,) = folder.glob("*.mcap")
    direct = list(McapSource(inner).frames())
    via_bag = list(open_source(folder).frames())
    assert len(direct) == len(via_bag) == 4
    for a, b in zip(direct, via_bag, strict=True):
        np.testing.assert_array_equal(a.bgr, b.bgr)
        assert a.stamp_ns == b.stamp_ns


def test_unknown_topic_and_not_a_bag(tmp_path: Path) -> None:
    path = write(tmp_path, "bag", frames_bgr=FRAMES[:2], image="jpeg")
    with pytest.raises(SourceError, match=r"--topic /x is not in this recording.*compressed"):
        open_source(path, SourceOptions(topic="/x"))
    fake = tmp_path / "fake.bag"
    fake.write_text("not a bag at all")
    with pytest.raises(SourceError, match="cannot read this bag.*not a ROS 1 bag"):
        open_source(fake)


def test_cut_bag_is_a_clean_error(tmp_path: Path) -> None:
    path = write(tmp_path, "bag", frames_bgr=FRAMES, image="raw")
    data = path.read_bytes()
    cut = tmp_path / "cut.bag"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(SourceError, match="rosbag reindex"):
        open_source(cut)


def test_cli_info_json_on_a_ros2_folder(runner, tmp_path: Path) -> None:
    path = write(tmp_path, "rosbag2", frames_bgr=FRAMES, depths_m=DEPTHS, image="jpeg")
    result = runner.invoke(app, ["info", str(path), "--json"])
    assert result.exit_code == 0, result.output
    record = json.loads(result.stdout)
    assert record["kind"] == "rosbag2" and record["frames"] == N
    topics = {t["name"]: t for t in record["topics"]}
    assert topics[mf.DEPTH_TOPIC]["role"] == "depth"
    assert topics[mf.IMAGE_TOPIC_COMPRESSED]["schema"] == "sensor_msgs/msg/CompressedImage"


def test_bag_converted_by_rosbags_convert(tmp_path: Path) -> None:
    """A .bag turned into a ROS 2 bag (mcap storage) the way users do it: rosbags-convert."""
    from rosbags.convert import convert

    bag = write(tmp_path, "bag", frames_bgr=FRAMES, depths_m=DEPTHS, hands=HANDS, image="jpeg")
    out = tmp_path / "converted"
    convert(
        srcs=[bag],
        dst=out,
        dst_storage="mcap",
        dst_version=9,
        compress=None,
        compress_mode="file",
        default_typestore=None,
        typestore=None,
        exclude_topics=[],
        include_topics=[],
        exclude_msgtypes=[],
        include_msgtypes=[],
    )
    original = list(open_source(bag).frames())
    for converted in (
        list(open_source(out).frames()),
        list(McapSource(next(out.glob("*.mcap"))).frames()),
    ):
        assert len(converted) == len(original) == N
        for a, b in zip(original, converted, strict=True):
            np.testing.assert_array_equal(a.bgr, b.bgr)
            np.testing.assert_array_equal(a.depth, b.depth)
            assert a.stamp_ns == b.stamp_ns
            assert [(h.name, h.frame_id) for h in a.hands] == [
                (h.name, h.frame_id) for h in b.hands
            ]
            np.testing.assert_allclose([h.xyz for h in a.hands], [h.xyz for h in b.hands])


def _last_chunk_sized_past_memory(mcap: Path) -> None:
    """Set the compressed size in the file's last chunk index record to 1 TiB."""
    data = bytearray(mcap.read_bytes())
    last = mf.record_bodies(data, 0x08)[-1]  # the chunk indexes
    # chunk index: 4 u64, the message index offsets map (u32 length), u64, the compression
    # string (u32 length), then the compressed size
    at = last + 32
    at += 4 + struct.unpack_from("<I", data, at)[0] + 8
    at += 4 + struct.unpack_from("<I", data, at)[0]
    struct.pack_into("<Q", data, at, 1 << 40)
    mcap.write_bytes(bytes(data))


def test_a_ros2_chunk_sized_past_memory_is_damage(tmp_path: Path, caplog) -> None:
    # raw frames of this size fill rosbags' 1 MiB chunks every few frames
    frames_in = mf.make_frames(12, (320, 240), seed=3)
    path = write(tmp_path, "rosbag2", "mcap", frames_bgr=frames_in, image="raw")
    _last_chunk_sized_past_memory(next(path.glob("*.mcap")))
    source = open_source(path)
    with caplog.at_level(logging.WARNING, logger="kitchenact"):
        frames = list(source.frames())
    assert 1 <= len(frames) < 12
    for frame in frames:
        np.testing.assert_array_equal(frame.bgr, frames_in[frame.index])
    assert "more memory than there is" in caplog.text


def test_a_bag_damaged_before_its_first_frame_says_so(tmp_path: Path) -> None:
    path = write(tmp_path, "rosbag2", "mcap", frames_bgr=FRAMES, image="raw")
    _last_chunk_sized_past_memory(next(path.glob("*.mcap")))  # the bag's one chunk
    with pytest.raises(SourceError, match="damaged before its first frame"):
        open_source(path)
