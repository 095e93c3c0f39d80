import json
import logging
import struct
from pathlib import Path

import cv2
import numpy as np
import pytest
import zstandard
from mcap.exceptions import DecoderNotFoundError
from mcap.reader import make_reader
from mcap_ros1.decoder import DecoderFactory as Ros1DecoderFactory

from kitchenact_cli.cli import app
from kitchenact_cli.errors import SourceError
from kitchenact_cli.sources import SourceOptions, open_source
from kitchenact_cli.sources.decode import BAYER_TO_OPENCV
from kitchenact_cli.sources.mcap import McapSource
from tests import mcap_fixtures as mf

N = 10
FRAMES = mf.make_frames(N)
DEPTHS = mf.make_depths(N)
HANDS = [
    {"left_hand_1": (0.05 * i, -0.1, 0.9), "right_hand_1": (-0.2, 0.02 * i, 1.1)} for i in range(N)
]
MCAP_FLAVOURS = ["ros1", "ros2", "foxglove", "json"]


def expected_bgr(bgr: np.ndarray, encoding: str) -> np.ndarray:
    if encoding.startswith("mono"):
        return cv2.cvtColor(cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY), cv2.COLOR_GRAY2BGR)
    return bgr


RAW_CASES = [
    ("rgb8", 0, False),
    ("bgr8", 3, False),
    ("rgba8", 0, False),
    ("bgra8", 2, False),
    ("mono8", 1, False),
    ("mono16", 2, False),
    ("mono16", 0, True),
]


@pytest.mark.parametrize(
    ("flavour", "encoding", "pad", "big"),
    [
        (flavour, *case)
        for flavour in MCAP_FLAVOURS
        for case in RAW_CASES
        # foxglove.RawImage has no is_bigendian field: little-endian only
        if not (case[2] and flavour in ("foxglove", "json"))
    ],
)
def test_raw_colour_round_trip(
    tmp_path: Path, flavour: str, encoding: str, pad: int, big: bool
) -> None:
    path = mf.write_session(
        tmp_path / "s.mcap",
        flavour,
        frames_bgr=FRAMES[:3],
        image="raw",
        encoding=encoding,
        pad=pad,
        bigendian=big,
    )
    frames = list(open_source(path).frames())
    assert len(frames) == 3
    for frame, original in zip(frames, FRAMES, strict=False):
        np.testing.assert_array_equal(frame.bgr, expected_bgr(original, encoding))


@pytest.mark.parametrize("pattern", sorted(BAYER_TO_OPENCV))
def test_bayer_raw_round_trip(tmp_path: Path, pattern: str) -> None:
    path = mf.write_session(
        tmp_path / "b.mcap",
        "ros1",
        frames_bgr=FRAMES[:2],
        image="raw",
        encoding=f"bayer_{pattern}8",
    )
    frames = list(open_source(path).frames())
    original = FRAMES[1]
    assert frames[1].bgr.shape == original.shape
    # demosaicing smooth frames with the right pattern is close (test_decode: exactness)
    error = np.abs(frames[1].bgr.astype(int) - original.astype(int))[2:-2, 2:-2].mean()
    assert error < 12


@pytest.mark.parametrize("flavour", MCAP_FLAVOURS)
def test_compressed_jpeg_and_png(tmp_path: Path, flavour: str) -> None:
    jpeg = list(
        open_source(
            mf.write_session(tmp_path / "j.mcap", flavour, frames_bgr=FRAMES[:3], image="jpeg")
        ).frames()
    )
    png = list(
        open_source(
            mf.write_session(tmp_path / "p.mcap", flavour, frames_bgr=FRAMES[:3], image="png")
        ).frames()
    )
    for j, p, original in zip(jpeg, png, FRAMES, strict=False):
        assert np.abs(j.bgr.astype(int) - original.astype(int)).mean() < 6
        np.testing.assert_array_equal(p.bgr, original)


@pytest.mark.parametrize("flavour", MCAP_FLAVOURS)
def test_depth_and_hands_synced_to_each_frame(tmp_path: Path, flavour: str) -> None:
    path = mf.write_session(
        tmp_path / "s.mcap", flavour, frames_bgr=FRAMES, depths_m=DEPTHS, hands=HANDS
    )
    frames = list(open_source(path).frames())
    assert [f.index for f in frames] == list(range(N))
    assert [f.t for f in frames] == pytest.approx([i / 15 for i in range(N)])
    assert frames[0].stamp_ns == mf.START_NS  # header stamp, not the later log time
    for frame in frames:
        np.testing.assert_array_equal(np.isnan(frame.depth), np.isnan(DEPTHS[frame.index]))
        np.testing.assert_allclose(frame.depth, DEPTHS[frame.index], atol=1e-6)
        by_name = {h.name: h for h in frame.hands}
        assert set(by_name) == {"left_hand_1", "right_hand_1"}
        for name, xyz in HANDS[frame.index].items():
            # published under camera_link, composed through /tf_static to the image frame
            assert by_name[name].frame_id == mf.CAMERA_FRAME
            np.testing.assert_allclose(by_name[name].xyz, xyz, atol=1e-9)


@pytest.mark.parametrize("encoding", ["16UC1", "32FC1"])
@pytest.mark.parametrize("flavour", ["ros1", "ros2"])
def test_padded_big_endian_depth(tmp_path: Path, flavour: str, encoding: str) -> None:
    path = mf.write_session(
        tmp_path / "d.mcap",
        flavour,
        frames_bgr=FRAMES[:3],
        depths_m=DEPTHS[:3],
        image="png",
        depth_encoding=encoding,
        pad=6,
        bigendian=True,
    )
    frames = list(open_source(path).frames())
    for frame in frames:
        np.testing.assert_allclose(frame.depth, DEPTHS[frame.index], atol=1e-6)
        np.testing.assert_array_equal(np.isnan(frame.depth), np.isnan(DEPTHS[frame.index]))


def test_depth_outside_tolerance_is_not_matched(tmp_path: Path) -> None:
    lag = 40_000_000
    items = mf.session_items(FRAMES, DEPTHS, fps=15, depth_offset_ns=lag)

    def frame_of(stamp: int) -> int:
        return round((stamp - mf.START_NS - lag) * 15 / 1e9)

    # depth for even frames only, 40 ms after them: an odd frame (66.7 ms on) is
    # 26.7 ms after the previous even frame's depth and 106.7 ms before the next one
    items = [it for it in items if it[0] != mf.DEPTH_TOPIC or frame_of(it[2].stamp_ns) % 2 == 0]
    path = mf.write_ros1_mcap(tmp_path / "d.mcap", items)

    def depth_source(tolerance: float) -> list[int | None]:
        out = []
        for frame in McapSource(path, SourceOptions(sync_tolerance=tolerance)).frames():
            if frame.depth is None:
                out.append(None)
                continue
            matches = [
                i for i, d in enumerate(DEPTHS) if np.allclose(frame.depth, d, equal_nan=True)
            ]
            out.append(matches[0])
        return out

    assert depth_source(0.02) == [None] * N
    assert depth_source(0.03) == [None if i % 2 == 0 else i - 1 for i in range(N)]
    assert depth_source(0.05) == [i - i % 2 for i in range(N)]


def test_hands_without_a_chain_stay_in_their_parent_frame(tmp_path: Path) -> None:
    items = [it for it in mf.session_items(FRAMES, hands=HANDS) if it[0] != "/tf_static"]
    path = mf.write_ros1_mcap(tmp_path / "h.mcap", items)
    frame = list(open_source(path).frames())[4]
    assert {h.frame_id for h in frame.hands} == {"camera_link"}
    assert {h.name for h in frame.hands} == {"left_hand_1", "right_hand_1"}


def test_time_range(tmp_path: Path) -> None:
    path = mf.write_session(tmp_path / "s.mcap", "ros2", frames_bgr=FRAMES, depths_m=DEPTHS)
    source = open_source(path, SourceOptions(start=0.2, end=0.45))
    frames = list(source.frames())
    assert [round(f.t * 15) for f in frames] == [3, 4, 5, 6]
    assert [f.index for f in frames] == [0, 1, 2, 3]
    np.testing.assert_array_equal(
        frames[0].bgr, cv2.imdecode(cv2.imencode(".jpg", FRAMES[3])[1], cv2.IMREAD_COLOR)
    )
    assert all(f.depth is not None for f in frames)
    assert source.info().frames == 4


def test_truncated_file_delivers_frames_before_the_cut(tmp_path: Path, caplog) -> None:
    full = mf.write_ros1_mcap(
        tmp_path / "full.mcap",
        mf.session_items(FRAMES, DEPTHS, image="raw", encoding="bgr8"),
        chunk_size=4096,
    )
    data = full.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    # the library's seeking reader cannot open it: there is no footer
    with cut.open("rb") as stream, pytest.raises(Exception):  # noqa: B017
        make_reader(stream).get_summary()
    source = open_source(cut)
    with caplog.at_level(logging.WARNING, logger="kitchenact"):
        frames = list(source.frames())
    assert 2 <= len(frames) < N
    for frame in frames:
        np.testing.assert_array_equal(frame.bgr, FRAMES[frame.index])
    assert f"truncated after {len(frames)} frames" in caplog.text
    assert source.info().frames in (len(frames), len(frames) + 1)


def _chunk_sized_past_memory(data: bytes) -> bytes | None:
    """The recording with its first chunk after the first that allows it recompressed
    without zstd's content size (a skippable frame keeps every offset) and its uncompressed
    size damaged to 1 TiB, which the reader's zstd then allocates up front."""
    out = bytearray(data)
    for body in mf.record_bodies(data, 0x06)[1:]:  # the chunks
        name_length = struct.unpack_from("<I", out, body + 28)[0]
        records_at = body + 32 + name_length + 8
        size = struct.unpack_from("<Q", out, records_at - 8)[0]
        frame = bytes(out[records_at : records_at + size])
        plain = zstandard.ZstdDecompressor().decompress(frame)
        for level in range(1, 23):
            smaller = zstandard.ZstdCompressor(level=level, write_content_size=False
                                               ).compress(plain)
            pad = len(frame) - len(smaller) - 8
            if pad >= 0:
                out[records_at : records_at + size] = (
                    smaller + struct.pack("<II", 0x184D2A50, pad) + bytes(pad))
                struct.pack_into("<Q", out, body + 16, 1 << 40)  # the uncompressed size
                struct.pack_into("<I", out, body + 24, 0)  # CRC 0: not checked
                return bytes(out)
    return None


def test_a_chunk_sized_past_memory_is_damage(tmp_path: Path, caplog) -> None:
    frames_in = mf.make_frames(12, (32, 24))
    full = mf.write_ros1_mcap(
        tmp_path / "full.mcap",
        mf.session_items(frames_in, mf.make_depths(12, (32, 24))),
        chunk_size=2000,
    )
    damaged_bytes = _chunk_sized_past_memory(full.read_bytes())
    assert damaged_bytes is not None
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(damaged_bytes)
    source = open_source(damaged)
    with caplog.at_level(logging.WARNING, logger="kitchenact"):
        frames = list(source.frames())
    assert 1 <= len(frames) < 12
    assert [f.index for f in frames] == list(range(len(frames)))
    assert "more memory than there is" in caplog.text


def test_unknown_schema_channels_skipped_with_one_warning_each(tmp_path: Path, caplog) -> None:
    extra = [
        ("/camera/rgb/image_idl", "sensor_msgs/msg/Image", "ros2idl", "cdr", b"\0" * 8),
        ("/diagnostics", "diag.Status", "flatbuffer", "flatbuffer", b"\1\2\3"),
    ]
    path = mf.write_foxglove_json_mcap(
        tmp_path / "x.mcap", mf.session_items(FRAMES[:4], image="png"), extra_channels=extra
    )
    # what the library's decoding loop does with such a file
    with path.open("rb") as stream, pytest.raises(DecoderNotFoundError):
        for _ in make_reader(
            stream, decoder_factories=[Ros1DecoderFactory()]
        ).iter_decoded_messages():
            pass
    with caplog.at_level(logging.WARNING, logger="kitchenact"):
        source = open_source(path)
        frames = list(source.frames())
        info = source.info()
    assert len(frames) == 4
    np.testing.assert_array_equal(frames[2].bgr, FRAMES[2])
    warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 2
    assert any("/camera/rgb/image_idl" in w for w in warnings)
    assert any("/diagnostics" in w for w in warnings)
    assert info.image_topic == mf.IMAGE_TOPIC_COMPRESSED


def test_auto_detection_prefers_colour_and_overrides(tmp_path: Path) -> None:
    items = mf.session_items(FRAMES[:3], DEPTHS[:3], HANDS[:3], image="jpeg")
    colour = [it for it in items if it[0] == mf.IMAGE_TOPIC_COMPRESSED]
    for topic, encoding in (
        ("/camera/rgb/image_raw", "bayer_grbg8"),
        ("/camera/ir/image", "mono8"),
    ):
        items += [
            (topic, log, mf.raw_image(msg.stamp_ns, FRAMES[i], encoding))
            for i, (_, log, msg) in enumerate(colour)
        ]
    items.sort(key=lambda it: it[1])
    path = mf.write_ros1_mcap(tmp_path / "many.mcap", items)
    info = open_source(path).info()
    assert info.image_topic == mf.IMAGE_TOPIC_COMPRESSED
    assert info.depth_topic == mf.DEPTH_TOPIC
    roles = {t.name: t.role for t in info.topics}
    assert roles["/camera/rgb/image_raw"] == "" and roles["/camera/ir/image"] == ""
    chosen = open_source(path, SourceOptions(topic="/camera/rgb/image_raw", depth_topic=""))
    assert chosen.info().image_topic == "/camera/rgb/image_raw"
    assert chosen.info().depth_topic == ""
    assert next(iter(chosen.frames())).depth is None
    with pytest.raises(
        SourceError, match=r"--topic /nope is not in this recording.*/camera/ir/image"
    ):
        open_source(path, SourceOptions(topic="/nope"))
    with pytest.raises(SourceError, match=r"not a readable image topic"):
        open_source(path, SourceOptions(depth_topic="/tf"))


def test_bayer_raw_only_is_used_when_nothing_better(tmp_path: Path) -> None:
    items = mf.session_items(
        FRAMES[:2], image="raw", encoding="bayer_rggb8", image_topic="/camera/rgb/image_raw"
    )
    items += [
        ("/camera/rgb/image_mono", log, mf.raw_image(m.stamp_ns, FRAMES[0], "mono8"))
        for _, log, m in items
    ]
    path = mf.write_ros1_mcap(tmp_path / "b.mcap", sorted(items, key=lambda it: it[1]))
    assert open_source(path).info().image_topic == "/camera/rgb/image_raw"


def test_synth_style_session(tmp_path: Path) -> None:
    """ROS 1 JPEG on /camera/rgb/image_color/compressed, 16UC1 depth, /tf hands (tf/tfMessage)."""
    path = mf.write_ros1_session(tmp_path / "synth.mcap", FRAMES, DEPTHS, HANDS, fps=15)
    source = open_source(path)
    info = source.info()
    assert (info.kind, info.frames, info.width, info.height) == ("mcap", N, 64, 48)
    assert info.fps == pytest.approx(15.0, rel=1e-6)
    assert info.duration == pytest.approx(N / 15, rel=1e-6)
    assert (info.image_topic, info.depth_topic) == (mf.IMAGE_TOPIC_COMPRESSED, mf.DEPTH_TOPIC)
    assert "/tf" in info.tf_topic
    frames = list(source.frames())
    assert len(frames) == N and all(len(f.hands) == 2 for f in frames)


def test_no_image_topic_and_not_an_mcap(tmp_path: Path) -> None:
    only_tf = [
        it for it in mf.session_items(FRAMES[:3], hands=HANDS[:3]) if it[0].startswith("/tf")
    ]
    path = mf.write_ros1_mcap(tmp_path / "tf.mcap", only_tf)
    with pytest.raises(SourceError, match="no colour image topic.*/tf"):
        open_source(path)
    text = tmp_path / "notes.mcap"
    text.write_text("hello, not a recording\n" * 10)
    with pytest.raises(SourceError, match="not an MCAP file"):
        open_source(text)
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(SourceError, match="not an MCAP file"):
        open_source(empty)


def test_cli_info_json_on_mcap(runner, tmp_path: Path) -> None:
    path = mf.write_ros1_session(tmp_path / "s.mcap", FRAMES, DEPTHS, HANDS, fps=15)
    result = runner.invoke(app, ["info", str(path), "--json"])
    assert result.exit_code == 0, result.output
    record = json.loads(result.stdout)
    assert record["kind"] == "mcap" and record["frames"] == N
    assert record["fps"] == pytest.approx(15.0)
    assert (record["width"], record["height"]) == (64, 48)
    assert record["image_topic"] == mf.IMAGE_TOPIC_COMPRESSED
    topics = {t["name"]: t for t in record["topics"]}
    assert topics[mf.IMAGE_TOPIC_COMPRESSED]["schema"] == "sensor_msgs/CompressedImage"
    assert topics[mf.IMAGE_TOPIC_COMPRESSED]["count"] == N
    assert topics[mf.DEPTH_TOPIC]["image_encoding"] == "16UC1"
    assert topics[mf.DEPTH_TOPIC]["role"] == "depth"
    assert topics["/tf"]["schema"] == "tf/tfMessage" and topics["/tf"]["role"] == "tf"
    table = runner.invoke(app, ["info", str(path)])
    assert table.exit_code == 0 and "16UC1" in table.stdout


def test_cli_not_an_mcap_is_one_line_exit_2(runner, tmp_path: Path) -> None:
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"PK\x03\x04 zip, not mcap" * 4)
    result = runner.invoke(app, ["info", str(bad)])
    assert result.exit_code == 2
    assert "not an MCAP file" in result.output
    assert "Traceback" not in result.output
    assert len(result.output.strip().splitlines()) == 1


@pytest.mark.parametrize("fmt", ["ros1", "ros2", "foxglove"])
def test_sessions_of_the_synth_writer_read_back(tmp_path: Path, fmt: str) -> None:
    writers = pytest.importorskip("kitchenact_cli.synth.writers")
    rng = np.random.default_rng(5)
    path = tmp_path / f"synth_{fmt}.mcap"
    writer = writers.McapSessionWriter(path, fmt)
    depth_mm = [rng.integers(0, 3000, size=(48, 64)).astype(np.uint16) for _ in range(5)]
    for i in range(5):
        stamp = mf.START_NS + i * 66_666_667
        writer.write_image(stamp, FRAMES[i])
        writer.write_depth(stamp, depth_mm[i])
        writer.write_hands(stamp, {"left_hand_1": (0.1 * i, 0.2, 1.0)})
    writer.close()
    frames = list(open_source(path).frames())
    assert len(frames) == 5
    for frame in frames:
        original = FRAMES[frame.index]
        if fmt == "ros2":  # raw rgb8
            np.testing.assert_array_equal(frame.bgr, original)
        else:  # JPEG
            assert np.abs(frame.bgr.astype(int) - original.astype(int)).mean() < 8
        mm = depth_mm[frame.index]
        np.testing.assert_array_equal(np.isnan(frame.depth), mm == 0)
        np.testing.assert_allclose(frame.depth[mm > 0], mm[mm > 0] / 1000.0, rtol=1e-6)
        (hand,) = frame.hands
        assert hand.name == "left_hand_1"
        assert hand.xyz == pytest.approx((0.1 * frame.index, 0.2, 1.0))


def test_unchunked_file_is_read_by_a_scan(tmp_path: Path) -> None:
    items = mf.session_items(FRAMES[:5], DEPTHS[:5], HANDS[:5], image="png")
    path = mf.write_foxglove_json_mcap(tmp_path / "flat.mcap", items, chunked=False)
    with path.open("rb") as stream:
        assert not make_reader(stream).get_summary().chunk_indexes
    source = open_source(path)
    info = source.info()
    assert (info.frames, info.depth_topic) == (5, mf.DEPTH_TOPIC)
    frames = list(source.frames())
    assert [f.index for f in frames] == list(range(5))
    for frame in frames:
        np.testing.assert_array_equal(frame.bgr, FRAMES[frame.index])
        assert len(frame.hands) == 2


def test_log_times_years_after_the_stamps(tmp_path: Path) -> None:
    """A re-recorded replay: header stamps from the original session, log times of today."""
    later = 10 * 365 * 86400 * 10**9
    items = [
        (topic, log + later, msg)
        for topic, log, msg in mf.session_items(FRAMES, DEPTHS, HANDS, image="png")
    ]
    path = mf.write_ros1_mcap(tmp_path / "replay.mcap", items)
    frames = list(open_source(path).frames())
    assert len(frames) == N and frames[0].stamp_ns == mf.START_NS
    assert all(f.depth is not None and len(f.hands) == 2 for f in frames)
    ranged = list(open_source(path, SourceOptions(start=0.3, end=0.5)).frames())
    assert [round(f.t * 15) for f in ranged] == [5, 6, 7]
    assert all(f.depth is not None and len(f.hands) == 2 for f in ranged)
