import struct

import cv2
import numpy as np
import pytest

from kitchenact_cli.errors import SourceError
from kitchenact_cli.sources import decode
from kitchenact_cli.sources.decode import ImageFields
from tests.mcap_fixtures import bayer_mosaic, encode_colour, encode_depth, make_depths, make_frames


def fields(encoding: str, w: int, h: int, step: int, data: bytes, big: bool = False):
    return ImageFields(encoding, w, h, step, big, data, "cam")


def expected_bgr(bgr: np.ndarray, encoding: str) -> np.ndarray:
    if encoding.startswith("mono"):
        return cv2.cvtColor(cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY), cv2.COLOR_GRAY2BGR)
    return bgr


@pytest.mark.parametrize("encoding", ["rgb8", "bgr8", "rgba8", "bgra8", "mono8", "mono16"])
@pytest.mark.parametrize("pad", [0, 5])
@pytest.mark.parametrize("big", [False, True])
def test_raw_colour_round_trip_exact(encoding: str, pad: int, big: bool) -> None:
    bgr = make_frames(1, size=(13, 7), seed=3)[0]  # odd width: padding really matters
    step, data = encode_colour(bgr, encoding, pad, big)
    out = decode.raw_to_bgr(fields(encoding, 13, 7, step, data, big), "/cam")
    assert out.dtype == np.uint8 and out.shape == (7, 13, 3)
    np.testing.assert_array_equal(out, expected_bgr(bgr, encoding))


def test_padding_bytes_are_not_read_as_pixels() -> None:
    bgr = np.zeros((4, 3, 3), np.uint8)
    step, data = encode_colour(bgr, "bgr8", pad=7)  # pad bytes are 0xEE
    out = decode.raw_to_bgr(fields("bgr8", 3, 4, step, data), "/cam")
    assert step == 16 and out.max() == 0


def test_last_row_without_padding_is_accepted() -> None:
    bgr = make_frames(1, size=(8, 6), seed=4)[0]
    step, data = encode_colour(bgr, "bgr8", pad=4)
    short = data[: step * 5 + 8 * 3]
    np.testing.assert_array_equal(decode.raw_to_bgr(fields("bgr8", 8, 6, step, short)), bgr)


# ROS pattern -> the colour the reader must give back for a flat B=30, G=120, R=220 image
@pytest.mark.parametrize("pattern", ["rggb", "bggr", "gbrg", "grbg"])
def test_bayer_patterns_give_the_right_colour(pattern: str) -> None:
    flat = np.empty((16, 16, 3), np.uint8)
    flat[:] = (30, 120, 220)
    mosaic = bayer_mosaic(flat, pattern)
    step, data = mosaic.shape[1], mosaic.tobytes()
    out = decode.raw_to_bgr(fields(f"bayer_{pattern}8", 16, 16, step, data), "/cam")
    np.testing.assert_array_equal(out[2:-2, 2:-2], flat[2:-2, 2:-2])
    # OpenCV's code of the same name swaps red and blue: the mapping is not the identity
    naive = getattr(cv2, f"COLOR_Bayer{pattern[:2].upper()}2BGR")
    wrong = cv2.cvtColor(mosaic, naive)
    assert np.abs(wrong[2:-2, 2:-2].astype(int) - flat[2:-2, 2:-2]).max() > 100


def test_bayer_grbg_is_opencv_gb() -> None:
    assert decode.BAYER_TO_OPENCV["grbg"] == cv2.COLOR_BayerGB2BGR


@pytest.mark.parametrize("big", [False, True])
@pytest.mark.parametrize("pad", [0, 6])
def test_16uc1_depth_mm_to_metres(pad: int, big: bool) -> None:
    depth = make_depths(1, size=(9, 5))[0]
    step, data = encode_depth(depth, "16UC1", pad, big)
    out = decode.raw_to_depth(fields("16UC1", 9, 5, step, data, big), "/depth")
    assert out.dtype == np.float32 and out.shape == (5, 9)
    np.testing.assert_array_equal(np.isnan(out), np.isnan(depth))
    np.testing.assert_allclose(out, depth, atol=1e-6)


@pytest.mark.parametrize("big", [False, True])
def test_32fc1_depth_no_reading_is_nan(big: bool) -> None:
    depth = np.array([[1.25, 0.0, np.nan], [np.inf, 2.5, 0.75]], np.float32)
    step, data = encode_depth(depth, "32FC1", 4, big)
    out = decode.raw_to_depth(fields("32FC1", 3, 2, step, data, big), "/depth")
    expected = np.array([[1.25, np.nan, np.nan], [np.nan, 2.5, 0.75]], np.float32)
    np.testing.assert_array_equal(out, expected)


def test_jpeg_approximate_png_exact() -> None:
    bgr = make_frames(1, size=(40, 30), seed=5)[0]
    jpeg = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, 95])[1].tobytes()
    png = cv2.imencode(".png", bgr)[1].tobytes()
    out = decode.compressed_to_bgr(jpeg, "rgb8; jpeg compressed bgr8", "/c")
    assert out.shape == bgr.shape
    assert np.abs(out.astype(int) - bgr.astype(int)).mean() < 4
    np.testing.assert_array_equal(decode.compressed_to_bgr(png, "png", "/c"), bgr)


def test_compressed_depth_16uc1_skips_header() -> None:
    depth = make_depths(1, size=(12, 8))[0]
    mm = np.where(np.isfinite(depth), np.round(depth * 1000), 0).astype(np.uint16)
    payload = struct.pack("<iff", 0, 0.0, 0.0) + cv2.imencode(".png", mm)[1].tobytes()
    out = decode.compressed_to_depth(payload, "16UC1; compressedDepth png", "/d")
    np.testing.assert_array_equal(np.isnan(out), np.isnan(depth))
    np.testing.assert_allclose(out, depth, atol=1e-6)


def test_compressed_depth_32fc1_inverse_quantisation() -> None:
    rng = np.random.default_rng(7)
    depth = rng.uniform(0.5, 4.0, size=(6, 10)).astype(np.float32)
    # image_transport: A = q (q + 1), B = 1 - A / depth_max, with q = 100, depth_max = 10 m
    quant_a = 100.0 * 101.0
    quant_b = 1.0 - quant_a / 10.0
    values = np.round(quant_a / depth + quant_b).astype(np.uint16)
    values[0, 0] = 0  # no reading
    payload = struct.pack("<iff", 0, quant_a, quant_b) + cv2.imencode(".png", values)[1].tobytes()
    out = decode.compressed_to_depth(payload, "32FC1; compressedDepth png", "/d")
    assert np.isnan(out[0, 0])
    np.testing.assert_allclose(out.ravel()[1:], depth.ravel()[1:], rtol=3e-3)


def test_plain_16bit_png_depth() -> None:
    mm = np.array([[0, 1000], [2500, 65535]], np.uint16)
    out = decode.compressed_to_depth(cv2.imencode(".png", mm)[1].tobytes(), "png", "/d")
    np.testing.assert_array_equal(out, np.array([[np.nan, 1.0], [2.5, 65.535]], np.float32))


def test_unsupported_encoding_names_topic_and_encoding() -> None:
    with pytest.raises(SourceError, match=r"/cam/x.*'nv21'"):
        decode.raw_to_bgr(fields("nv21", 2, 2, 2, b"\0" * 8), "/cam/x")
    with pytest.raises(SourceError, match=r"/cam/d.*depth-topic"):
        decode.raw_to_bgr(fields("16UC1", 2, 2, 4, b"\0" * 8), "/cam/d")
    with pytest.raises(SourceError, match=r"/cam.*not a depth encoding"):
        decode.raw_to_depth(fields("rgb8", 2, 2, 6, b"\0" * 12), "/cam")
    with pytest.raises(SourceError, match=r"needs 12 bytes, the message has 11"):
        decode.raw_to_bgr(fields("rgb8", 2, 2, 6, b"\0" * 11), "/cam")
    with pytest.raises(SourceError, match=r"/c.*cannot decode"):
        decode.compressed_to_bgr(b"not a jpeg", "jpeg", "/c")


def test_stamps_of_every_flavour() -> None:
    class Obj:
        def __init__(self, **kw):
            self.__dict__.update(kw)

    ns = 1_700_000_001_250_000_000
    ros1 = Obj(header=Obj(stamp=Obj(secs=1_700_000_001, nsecs=250_000_000), frame_id="/cam"))
    ros2 = Obj(header=Obj(stamp=Obj(sec=1_700_000_001, nanosec=250_000_000), frame_id="cam"))
    proto = Obj(timestamp=Obj(seconds=1_700_000_001, nanos=250_000_000), frame_id="cam")
    as_json = {"timestamp": {"sec": 1_700_000_001, "nsec": 250_000_000}, "frame_id": "cam"}
    for message in (ros1, ros2, proto, as_json):
        assert decode.stamp_ns(message) == ns
        assert decode.frame_id(message) == "cam"
    assert decode.stamp_ns({"data": ""}) == 0


@pytest.mark.parametrize("encoding", ["yuyv", "uyvy"])
def test_packed_yuv_422(encoding: str) -> None:
    bgr = np.empty((4, 6, 3), np.uint8)
    bgr[:] = (40, 160, 200)
    yuv = cv2.cvtColor(bgr, cv2.COLOR_BGR2YUV)[0, 0].astype(int)  # full-range Y, U, V
    y, u, v = yuv
    quad = [y, u, y, v] if encoding == "yuyv" else [u, y, v, y]
    data = bytes(quad * (4 * 6 // 2))
    out = decode.raw_to_bgr(fields(encoding, 6, 4, 12, data), "/cam")
    # OpenCV's 4:2:2 conversions use video-range coefficients: close, not exact (the
    # other byte order gives about (123, 27, 111))
    assert out.shape == (4, 6, 3)
    assert np.abs(out.astype(int) - bgr.astype(int)).max() < 30
    assert np.ptp(out.reshape(-1, 3), axis=0).max() == 0  # a flat image stays flat
