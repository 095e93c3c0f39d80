import math

import numpy as np
import pytest

from kitchenact_cli.sources.tf import StampedTransform, TransformBuffer, matrix, transforms_in

S = 1_000_000_000  # 1 s in ns
TOL = 50_000_000


def link(parent: str, child: str, xyz, xyzw, stamp: int = 0) -> StampedTransform:
    return StampedTransform(parent.lstrip("/"), child.lstrip("/"), stamp, matrix(xyz, xyzw))


def rz(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def rx(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def q_about(axis: str, deg: float) -> tuple[float, float, float, float]:
    half = math.radians(deg) / 2
    v = [0.0, 0.0, 0.0]
    v["xyz".index(axis)] = math.sin(half)
    return (v[0], v[1], v[2], math.cos(half))  # x, y, z, w


def test_matrix_uses_xyzw_order() -> None:
    np.testing.assert_allclose(matrix((1, 2, 3), q_about("z", 90))[:3, :3], rz(90), atol=1e-12)
    np.testing.assert_allclose(matrix((1, 2, 3), q_about("z", 90))[:3, 3], (1, 2, 3))
    np.testing.assert_array_equal(matrix((0, 0, 0), (0, 0, 0, 0)), np.eye(4))  # unset field


def test_hand_in_a_sibling_frame_worked_by_hand() -> None:
    # world -> camera: camera at (1, 0, 0), turned 90 deg about z (its x is world's y)
    buffer = TransformBuffer()
    buffer.add(link("world", "camera", (1, 0, 0), q_about("z", 90)), static=True)
    buffer.add(link("/world", "/left_hand_1", (1, 1, 0), (0, 0, 0, 1), 5 * S))
    (hand,) = buffer.hands(5 * S, "camera", TOL)
    # in the camera: one metre along its x axis
    assert hand.name == "left_hand_1" and hand.frame_id == "camera"
    np.testing.assert_allclose(hand.xyz, (1.0, 0.0, 0.0), atol=1e-12)


def test_hand_composed_through_a_chain_of_frames() -> None:
    rng = np.random.default_rng(11)
    t1, t2, p = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
    buffer = TransformBuffer()
    # optical <- rgb (rx 90 + t2) <- link (rz 30 + t1) <- hand (p)
    buffer.add(link("link", "rgb", t1, q_about("z", 30)), static=True)
    buffer.add(link("rgb", "optical", t2, q_about("x", 90)), static=True)
    buffer.add(link("link", "right_hand_1", p, q_about("y", 45), 2 * S))
    (hand,) = buffer.hands(2 * S + 10, "optical", TOL)
    # p in link = rz30 (rx90 q + t2) + t1  =>  q = rx90^T (rz30^T (p - t1) - t2)
    expected = rx(90).T @ (rz(30).T @ (p - t1) - t2)
    np.testing.assert_allclose(hand.xyz, expected, atol=1e-9)
    assert hand.frame_id == "optical"


def test_hand_below_the_image_frame() -> None:
    buffer = TransformBuffer()
    buffer.add(link("cam", "wrist", (0, 0, 1), q_about("x", 90), S))
    buffer.add(link("wrist", "hand_l", (0, 1, 0), (0, 0, 0, 1), S))
    (hand,) = buffer.hands(S, "cam", TOL)
    np.testing.assert_allclose(hand.xyz, (0, 0, 2), atol=1e-12)  # rx90 maps y to z


def test_unconnected_hand_stays_in_its_parent_frame() -> None:
    buffer = TransformBuffer()
    buffer.add(link("/openni_depth_frame", "/left_hand_1", (2, 0.1, -0.3), (0, 0, 0, 1), S))
    (hand,) = buffer.hands(S, "/camera_rgb_optical_frame", TOL)
    assert hand.frame_id == "openni_depth_frame"
    assert hand.xyz == pytest.approx((2, 0.1, -0.3))
    (hand,) = buffer.hands(S, "", TOL)
    assert hand.frame_id == "openni_depth_frame"


def test_nearest_stamp_within_tolerance() -> None:
    buffer = TransformBuffer()
    for k in range(5):  # hand at x = k at k * 100 ms
        buffer.add(link("cam", "left_hand", (k, 0, 0), (0, 0, 0, 1), k * 100_000_000))
    assert buffer.hands(230_000_000, "cam", TOL)[0].xyz[0] == 2
    assert buffer.hands(260_000_000, "cam", TOL)[0].xyz[0] == 3
    assert buffer.hands(440_000_000, "cam", TOL)[0].xyz[0] == 4
    assert buffer.hands(460_000_000, "cam", TOL) == ()
    # a dynamic link of the chain out of tolerance breaks the composition too
    buffer.add(link("world", "cam", (0, 0, 1), (0, 0, 0, 1), 0))
    (hand,) = buffer.hands(400_000_000, "world", TOL)
    assert hand.frame_id == "cam"


def test_only_hand_frames_and_prune_keeps_newest() -> None:
    buffer = TransformBuffer()
    for k in range(10):
        buffer.add(link("cam", "/head_1", (0, 0, k), (0, 0, 0, 1), k * S))
        buffer.add(link("cam", "/Left_Hand_1", (k, 0, 0), (0, 0, 0, 1), k * S))
        buffer.add(link("cam", "drawer_handle", (k, 1, 0), (0, 0, 0, 1), k * S))
    assert [h.name for h in buffer.hands(3 * S, "cam", TOL)] == ["Left_Hand_1"]
    buffer.prune(20 * S)
    assert len(buffer) == 3
    assert buffer.hands(9 * S, "cam", TOL)[0].xyz[0] == 9


def test_transforms_in_every_flavour() -> None:
    class Obj:
        def __init__(self, **kw):
            self.__dict__.update(kw)

    vec = Obj(x=1.0, y=2.0, z=3.0)
    rot = Obj(x=0.0, y=0.0, z=0.0, w=1.0)
    ros = Obj(
        transforms=[
            Obj(
                header=Obj(stamp=Obj(secs=3, nsecs=5), frame_id="/base"),
                child_frame_id="/left_hand_1",
                transform=Obj(translation=vec, rotation=rot),
            )
        ]
    )
    fox = {
        "timestamp": {"sec": 3, "nsec": 5},
        "parent_frame_id": "base",
        "child_frame_id": "left_hand_1",
        "translation": {"x": 1, "y": 2, "z": 3},
        "rotation": {"x": 0, "y": 0, "z": 0, "w": 1},
    }
    for message in (ros, fox, {"transforms": [fox]}):
        (t,) = transforms_in(message)
        assert (t.parent, t.child, t.stamp_ns) == ("base", "left_hand_1", 3 * S + 5)
        np.testing.assert_allclose(t.matrix[:3, 3], (1, 2, 3))
    unstamped = dict(fox, timestamp=None)
    assert next(transforms_in(unstamped, log_ns=77)).stamp_ns == 77
