"""Depth in its own camera's frame registered to the colour image through both camera
infos and the tf between the two optical frames (sources/register.py, sources/select.py)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from kitchenact_cli.sources.base import SourceOptions
from kitchenact_cli.sources.register import (
    DepthRegistration,
    Intrinsics,
    intrinsics_from_camera_info,
    project,
)
from kitchenact_cli.sources.rotation import rigid_matrix
from kitchenact_cli.sources.select import (
    RawMessage,
    TopicMeta,
    choose_topics,
    depth_registration,
)

W, H = 160, 120
DEPTH_K = np.array([[140.0, 0, 81.5], [0, 141.0, 58.0], [0, 0, 1]])
DEPTH_D = np.array([-0.08, 0.02, 0.001, -0.0005, 0.0])
COLOUR_K = np.array([[180.0, 0, 78.0], [0, 179.0, 61.0], [0, 0, 1]])  # a longer lens
COLOUR_D = np.array([0.05, -0.01, -0.0008, 0.0006, 0.0])
# depth frame's pose in the colour frame: 25 mm to the image's left, turned 0.5 degrees
QUAT = (0.0, np.sin(np.radians(0.25)), 0.0, np.cos(np.radians(0.25)))
SHIFT = (-0.025, 0.001, 0.0)
COLOUR_FROM_DEPTH = rigid_matrix(SHIFT, QUAT)


def plane_depth(K: np.ndarray, D: np.ndarray, normal: np.ndarray, offset: float
                ) -> np.ndarray:
    """z (m) of the plane ``normal . X = offset`` (camera frame) at every pixel."""
    v, u = np.mgrid[0:H, 0:W]
    rays = cv2.undistortPoints(np.column_stack([u.ravel(), v.ravel()]).astype(float)
                               .reshape(-1, 1, 2), K, D).reshape(-1, 2)
    rays = np.column_stack([rays, np.ones(len(rays))])
    return (offset / (rays @ normal)).reshape(H, W)


def registration() -> DepthRegistration:
    return DepthRegistration(Intrinsics(W, H, DEPTH_K, DEPTH_D),
                             Intrinsics(W, H, COLOUR_K, COLOUR_D), COLOUR_FROM_DEPTH)


def test_project_is_opencvs_projection() -> None:
    rng = np.random.default_rng(1)
    points = np.column_stack([rng.uniform(-0.4, 0.4, (500, 2)), rng.uniform(0.5, 2, 500)])
    for D in (COLOUR_D, COLOUR_D[:4], np.array([0.1, -0.02, 0.001, 0.002, 0.01, 0.05, 0.01,
                                                0.003])):
        expected = cv2.projectPoints(points, np.zeros(3), np.zeros(3), COLOUR_K, D)[0]
        assert np.allclose(project(points, COLOUR_K, D), expected.reshape(-1, 2), atol=1e-9)


def test_a_tilted_plane_lands_where_the_colour_camera_sees_it() -> None:
    """A counter-like plane seen by the depth camera, registered: at every colour pixel
    the depth of the same plane as the colour camera sees it, to the millimetre."""
    normal_d = np.array([0.1, -0.3, 1.0]) / np.linalg.norm([0.1, -0.3, 1.0])
    offset_d = 0.9  # m
    depth = plane_depth(DEPTH_K, DEPTH_D, normal_d, offset_d).astype(np.float32)
    registered = registration()(depth)
    assert registered.shape == (H, W) and registered.dtype == np.float32
    # the same plane in the colour frame: n_c = R n_d, offset_c = offset_d + n_c . t
    normal_c = COLOUR_FROM_DEPTH[:3, :3] @ normal_d
    offset_c = offset_d + normal_c @ COLOUR_FROM_DEPTH[:3, 3]
    expected = plane_depth(COLOUR_K, COLOUR_D, normal_c, offset_c)
    seen = np.isfinite(registered)
    # the colour lens is narrower: all of it is covered but its rim, with no gap inside
    assert seen[10:-10, 10:-10].all()
    error = np.abs(registered[seen] - expected[seen])
    # a pixel takes the nearest reading of its block: off by less than the plane's change
    # over a pixel (2 mm here; a diagonal neighbour: 1.5 times), by half that in the median
    slope = max(np.abs(np.gradient(expected, axis=axis)).max() for axis in (0, 1))
    assert np.median(error) < 0.5 * slope and error.max() < 1.5 * slope
    # read as if registered, the same image is off by the baseline's parallax
    assert np.median(np.abs(depth - expected)) > 0.01


def test_the_nearest_reading_wins_and_the_object_moves_by_the_parallax() -> None:
    """A box 0.3 m in front of a wall at 1 m: its readings cover the wall's where both
    land, and it shows shifted by the baseline's parallax, as the colour camera sees it."""
    depth = np.full((H, W), 1.0, np.float32)
    depth[50:70, 70:90] = 0.7
    depth[0:3, :] = np.nan  # no reading stays no reading
    registered = registration()(depth)
    near = registered < 0.8
    assert near.sum() > 0.8 * 20 * 20 * (COLOUR_K[0, 0] / DEPTH_K[0, 0]) ** 2
    box_c = COLOUR_FROM_DEPTH @ np.array([*np.array([(80 - 81.5) / 140, (60 - 58) / 141]) * 0.7,
                                           0.7, 1.0])
    expected_u = project(box_c[None, :3], COLOUR_K, COLOUR_D)[0, 0]
    ys, xs = np.nonzero(near)
    assert abs(xs.mean() - expected_u) < 1.5
    wall = registered[np.isfinite(registered) & ~near]
    assert np.all(np.abs(wall - 1.0) < 0.02)  # nothing of the box's far side lost to it


def test_a_depth_image_of_another_size_than_its_camera_info_gives_no_depth(caplog) -> None:
    register = registration()
    for _ in range(3):
        out = register(np.ones((H // 2, W // 2), np.float32))
        assert out.shape == (H, W) and np.isnan(out).all()
    assert caplog.text.count("their camera_info says 160x120") == 1


def test_camera_info_of_ros1_ros2_and_unusable_ones() -> None:
    header = {"frame_id": "/camera_depth_optical_frame"}
    ros1 = {"header": header, "width": W, "height": H, "distortion_model": "plumb_bob",
            "K": list(DEPTH_K.ravel()), "D": list(DEPTH_D)}
    found = intrinsics_from_camera_info(ros1)
    assert found is not None and found.frame_id == "camera_depth_optical_frame"
    assert np.allclose(found.K, DEPTH_K) and np.allclose(found.D, DEPTH_D)
    ros2 = {"header": header, "width": W, "height": H, "distortion_model": "plumb_bob",
            "k": list(DEPTH_K.ravel()), "d": []}
    no_lens = intrinsics_from_camera_info(ros2)
    assert no_lens is not None and not no_lens.D.any()
    assert intrinsics_from_camera_info(dict(ros1, distortion_model="equidistant")) is None
    assert intrinsics_from_camera_info(dict(ros1, K=[0.0] * 9)) is None


class FakeReader:
    """The first message of each topic, as a recording reader gives it."""

    kind, damage = "mcap", ""

    def __init__(self, firsts: dict[str, object]) -> None:
        self._firsts = firsts

    def first(self, topic: str) -> RawMessage | None:
        message = self._firsts.get(topic)
        return None if message is None else RawMessage(topic, 0, message)


def kinect(drop: str = "") -> tuple[list[TopicMeta], dict[str, object]]:
    def info(K, D, frame):
        return {"header": {"frame_id": frame}, "width": W, "height": H,
                "distortion_model": "plumb_bob", "K": list(K.ravel()), "D": list(D)}

    xyz = dict(zip("xyz", SHIFT, strict=True))
    rotation = dict(zip("xyzw", QUAT, strict=True))
    messages = {
        "/camera/rgb/image_color": {"header": {"frame_id": "camera_rgb_optical_frame"},
                                    "encoding": "rgb8"},
        "/camera/depth/image_raw": {"header": {"frame_id": "camera_depth_optical_frame"},
                                    "encoding": "16UC1"},
        "/camera/rgb/camera_info": info(COLOUR_K, COLOUR_D, "camera_rgb_optical_frame"),
        "/camera/depth/camera_info": info(DEPTH_K, DEPTH_D, "camera_depth_optical_frame"),
        # a driver's tree: both optical frames hang below camera_link
        "/tf_static": {"transforms": [
            {"header": {"frame_id": "camera_link"}, "child_frame_id": "camera_rgb_optical_frame",
             "transform": {"translation": {"x": 0.0, "y": 0.0, "z": 0.0},
                           "rotation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}},
            {"header": {"frame_id": "camera_link"},
             "child_frame_id": "camera_depth_optical_frame",
             "transform": {"translation": xyz, "rotation": rotation}}]},
    }
    schemas = {"/camera/rgb/image_color": "sensor_msgs/Image",
               "/camera/depth/image_raw": "sensor_msgs/Image",
               "/camera/rgb/camera_info": "sensor_msgs/CameraInfo",
               "/camera/depth/camera_info": "sensor_msgs/CameraInfo",
               "/tf_static": "tf2_msgs/TFMessage"}
    topics = [TopicMeta(name, schema, "ros1", 3) for name, schema in schemas.items()
              if name != drop]
    return topics, {k: v for k, v in messages.items() if k != drop}


def test_a_recording_with_both_camera_infos_and_the_tf_is_registered(caplog) -> None:
    topics, messages = kinect()
    path = Path("kinect.mcap")
    selection = choose_topics(path, topics, messages, SourceOptions())
    assert selection.depth == "/camera/depth/image_raw" and selection.unregistered
    found = depth_registration(path, FakeReader(messages), topics, messages, selection)
    assert found is not None and not caplog.text
    assert np.allclose(found.rotation, COLOUR_FROM_DEPTH[:3, :3])
    assert np.allclose(found.translation, SHIFT)
    assert np.allclose(found.depth.K, DEPTH_K) and np.allclose(found.colour.K, COLOUR_K)


@pytest.mark.parametrize(("drop", "named"), [
    ("/camera/depth/camera_info", "a camera_info of camera_depth_optical_frame"),
    ("/camera/rgb/camera_info", "a camera_info of camera_rgb_optical_frame"),
    ("/tf_static", "a tf between camera_depth_optical_frame and camera_rgb_optical_frame"),
])
def test_a_missing_piece_means_no_depth_with_one_warning(caplog, drop: str, named: str
                                                         ) -> None:
    topics, messages = kinect(drop)
    path = Path("kinect.mcap")
    selection = choose_topics(path, topics, messages, SourceOptions())
    assert depth_registration(path, FakeReader(messages), topics, messages, selection) is None
    assert caplog.text.count("no depth used") == 1 and named in caplog.text

