"""kitchenact synth --look second: it renders, its truth loads, its depth is unregistered;
the default look renders the very bytes it did before the look existed."""

from __future__ import annotations

import hashlib
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from kitchenact_cli.cli import app
from kitchenact_cli.synth import (
    RECIPE_OBJECTS,
    SessionRenderer,
    kitchen_for,
    load_camera_truth,
    load_truth,
    plan_session,
    render_calibration,
    render_enrollment,
    render_session,
)
from kitchenact_cli.synth.second import SecondKitchen
from kitchenact_cli.synth.views import enroll_placements, table_image

SEED = 101


@pytest.fixture(scope="module")
def kitchen() -> SecondKitchen:
    k = kitchen_for(SEED, "second")
    assert isinstance(k, SecondKitchen)
    return k


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory, kitchen: SecondKitchen,
            ) -> dict[str, Path]:
    """A juice session at 3 fps, depth at 1 Hz (fast, still every kind of state)."""
    out = tmp_path_factory.mktemp("second")
    return render_session(out, "juice", SEED, None, fps=3, depth_rate=1, jpeg_quality=60,
                          look="second")


def _messages(path: Path, topics: list[str]) -> list[tuple[str, object]]:
    from mcap.reader import make_reader
    from mcap_ros1.decoder import DecoderFactory

    with path.open("rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        return [(ch.topic, d) for _, ch, _, d in reader.iter_decoded_messages(topics=topics)]


def test_default_look_renders_the_base_code_bytes() -> None:
    """Seed 3's table view, a cup view and seven juice frames (colour, depth, hands),
    hashed as the code before the second look (commit 40208ef) rendered them."""
    k = kitchen_for(3)
    h = hashlib.sha256()
    h.update(table_image(k).tobytes())
    placement = enroll_placements(k, "cup", np.random.default_rng([3, 707, 0]))[0]
    h.update(k.finish(k.render_static([placement]).color, 0.5, 1).tobytes())
    assert h.hexdigest()[:16] == "9c9d07a4cfdc8383"
    renderer = SessionRenderer(k, plan_session(k, "juice", 3, None), 15.0, 5.0)
    h = hashlib.sha256()
    for i in (0, 45, 60, 75, 150, 300, 450):
        frame = renderer.frame(i)
        h.update(frame.bgr.tobytes())
        if frame.depth_mm is not None:
            h.update(frame.depth_mm.tobytes())
        h.update(repr(sorted(frame.hands.items())).encode())
    assert h.hexdigest()[:16] == "f1916ac82821aac5"


def test_second_look_differs_from_the_default(kitchen: SecondKitchen) -> None:
    default = kitchen_for(SEED)
    assert kitchen_for(SEED, "second") is not default
    assert kitchen.specs["milk"].height != default.specs["milk"].height
    assert set(kitchen.distractors) == {"knife", "apple", "board"}
    assert kitchen.depth_camera is not None and default.depth_camera is None
    assert len(kitchen.light.lamps) >= 1


def test_designs_vary_between_seeds() -> None:
    from kitchenact_cli.synth.second.goods import specs_for

    designs = {tuple(s.design for s in specs_for(seed).values()) for seed in range(101, 106)}
    assert len(designs) == 5


def test_second_look_calibration_and_enrollment_views(tmp_path: Path,
                                                      kitchen: SecondKitchen) -> None:
    paths = render_calibration(tmp_path / "cal", SEED, count=3, kitchen=kitchen, tables=1)
    names = {p.name for p in paths}
    assert {"table.png", "table_2.png"} <= names and len(paths) == 5
    truth = load_camera_truth(tmp_path / "cal" / "camera_truth.yaml")
    assert np.allclose(truth.K, kitchen.camera.K, atol=1e-5)
    enrolled = render_enrollment(tmp_path / "enroll", SEED, labels=("cup", "glass"),
                                 kitchen=kitchen)
    assert len(enrolled) == 11
    background = cv2.imread(str(tmp_path / "enroll" / "background.png"))
    cup = cv2.imread(str(tmp_path / "enroll" / "cup" / "view_1.png"))
    assert background.shape == cup.shape == (480, 640, 3)
    changed = np.abs(cup.astype(int) - background.astype(int)).max(axis=2) > 40
    assert 200 < changed.sum() < 40000  # the cup is in view, not the whole image


def test_truth_loads_with_the_existing_loader(session: dict[str, Path],
                                              kitchen: SecondKitchen) -> None:
    truth = load_truth(session["truth"])
    assert truth.frames > 0 and truth.states
    assert {"juice", "glass"} & set(truth.labels.values())
    assert set(truth.labels.values()) <= set(RECIPE_OBJECTS) | set(kitchen.distractors)
    assert np.allclose(truth.camera.K, kitchen.camera.K, atol=1e-5)
    raw = yaml.safe_load(session["truth"].read_text())
    assert raw["look"] == "second"
    assert raw["depth_camera"]["frame_id"] == "camera_depth_optical_frame"
    # the truth's heights are those of the second look's objects
    heights = {o.label: o.height_mm for s in truth.states for o in s.objects}
    for label, height in heights.items():
        assert height == pytest.approx(kitchen.specs[label].height, abs=0.1)


def test_mcap_depth_is_unregistered_with_both_camera_infos_and_static_tf(
        session: dict[str, Path], kitchen: SecondKitchen) -> None:
    topics = ["/camera/depth/image_raw", "/camera/depth/camera_info",
              "/camera/rgb/camera_info", "/tf_static", "/camera/depth_registered/image_raw"]
    messages = _messages(session["mcap"], topics)
    by_topic: dict[str, list] = {}
    for topic, decoded in messages:
        by_topic.setdefault(topic, []).append(decoded)
    assert "/camera/depth_registered/image_raw" not in by_topic
    truth = load_truth(session["truth"])
    assert len(by_topic["/camera/depth/image_raw"]) == int(np.ceil(truth.frames / 3))
    dcam = kitchen.depth_camera
    info = by_topic["/camera/depth/camera_info"][0]
    assert info.header.frame_id == "camera_depth_optical_frame"
    assert np.allclose(np.reshape(info.K, (3, 3)), dcam.K)
    colour = by_topic["/camera/rgb/camera_info"][0]
    assert colour.header.frame_id == "camera_rgb_optical_frame"
    assert np.allclose(np.reshape(colour.K, (3, 3)), kitchen.camera.K, atol=1e-6)
    assert not np.allclose(dcam.K, kitchen.camera.K)
    (static,) = by_topic["/tf_static"]
    (tr,) = static.transforms
    assert (tr.header.frame_id, tr.child_frame_id) == ("camera_rgb_optical_frame",
                                                       "camera_depth_optical_frame")
    offset = np.array([tr.transform.translation.x, tr.transform.translation.y,
                       tr.transform.translation.z])
    assert 0.022 < np.linalg.norm(offset) < 0.029  # the Kinect's ~25 mm
    # the first depth image (empty counter) fits the counter plane seen by the depth
    # camera through its own lens, and not the one seen by the colour camera
    msg = by_topic["/camera/depth/image_raw"][0]
    assert msg.header.frame_id == "camera_depth_optical_frame" and msg.encoding == "16UC1"
    depth = np.frombuffer(msg.data, "<u2").reshape(msg.height, msg.width).astype(float)
    rng = np.random.default_rng(0)
    px = np.column_stack([rng.uniform(20, 620, 600), rng.uniform(20, 460, 600)])
    measured = depth[px[:, 1].astype(int), px[:, 0].astype(int)]
    ok = measured > 0
    assert ok.mean() > 0.8

    def plane(cam) -> np.ndarray:
        und = cam.undistort_pixels(px)
        rays = np.column_stack([(und - cam.K[:2, 2]) / np.diag(cam.K)[:2], np.ones(len(px))])
        n = cam.R[:, 2]
        return (n @ cam.t) / (rays @ n)

    own = np.median(np.abs(measured[ok] - plane(dcam.model)[ok]))
    other = np.median(np.abs(measured[ok] - plane(kitchen.camera)[ok]))
    assert own < 6.0
    assert other > 2 * own


def test_cli_look_option(runner, tmp_path: Path) -> None:
    result = runner.invoke(app, ["synth", "enroll", str(tmp_path), "--look", "third"])
    assert result.exit_code == 2
    assert "--look 'third'" in result.output



def test_moving_arm_is_registered_through_the_documented_transform(
        kitchen: SecondKitchen) -> None:
    """Registering the depth image as docs/truth.md says (depth K, D, the static tf, colour
    K, D) lays the hand's readings onto the hand drawn in the colour image; reading the
    depth image as if it were registered does not."""
    dcam = kitchen.depth_camera
    renderer = SessionRenderer(kitchen, plan_session(kitchen, "juice", SEED, None), 15.0, 15.0)
    cam = kitchen.camera
    right = wrong = 0.0
    frames = 0
    for index in range(0, renderer.frames_total, 7):
        frame = renderer.frame(index, want_mask=True)
        if frame.hand_mask is None or frame.hand_mask.sum() < 400 or frame.depth_mm is None:
            continue
        v, u = np.nonzero(frame.depth_mm > 0)
        z = frame.depth_mm[v, u].astype(float)
        und = dcam.model.undistort_pixels(np.column_stack([u, v]))
        rays = np.column_stack([(und - dcam.K[:2, 2]) / np.diag(dcam.K)[:2], np.ones(len(u))])
        x_color = (rays * z[:, None]) @ dcam.R_in_color.T + dcam.t_in_color
        # the counter plane in the colour frame: keep readings well above it (the arm)
        n = cam.R[:, 2]
        height = (x_color @ n - n @ cam.t)  # signed distance to the plane (mm)
        near = np.abs(height) > 40
        px = cam.project_camera(x_color[near])
        mask = np.zeros(frame.hand_mask.shape, np.uint8)
        inside = (px[:, 0] >= 0) & (px[:, 0] < 640) & (px[:, 1] >= 0) & (px[:, 1] < 480)
        mask[px[inside, 1].astype(int), px[inside, 0].astype(int)] = 1
        mask = cv2.dilate(mask, np.ones((5, 5), np.uint8))
        as_is = np.zeros_like(mask)
        as_is[v[near], u[near]] = 1
        as_is = cv2.dilate(as_is, np.ones((5, 5), np.uint8))
        hand = frame.hand_mask
        right += (mask[hand] > 0).mean()
        wrong += (as_is[hand] > 0).mean()
        frames += 1
        if frames == 4:
            break
    assert frames >= 2
    assert right / frames > 0.85
    assert right / frames > wrong / frames + 0.3


def test_run_reads_the_unregistered_depth_registered_onto_the_objects(
        session: dict[str, Path]) -> None:
    """Through the source the second look's depth comes registered (its camera infos and
    /tf_static): inside each standing object's outline in the colour image it reads the
    object above the counter; read as if aligned (--depth-topic) much less of it does."""
    from kitchenact_cli.sources import open_source
    from kitchenact_cli.sources.base import SourceOptions

    truth = load_truth(session["truth"])
    R, t = truth.camera.R, truth.camera.t_mm
    state = max(truth.states, key=lambda s: sum(o.height_mm > 60 for o in s.objects))
    tall = [o for o in state.objects if o.height_mm > 60 and o.label != "glass"
            and o.outline is not None and len(o.outline) > 2]
    assert tall

    def share_above(options: SourceOptions) -> float:
        source = open_source(session["mcap"], options)
        depth = next(f.depth for f in source.frames()
                     if state.first_frame <= f.index <= state.last_frame and f.depth is not None)
        assert depth.shape == (480, 640)
        v, u = np.mgrid[0:480, 0:640]
        rays = cv2.undistortPoints(np.column_stack([u.ravel(), v.ravel()]).astype(float)
                                   .reshape(-1, 1, 2), truth.camera.K, truth.camera.dist)
        rays = np.column_stack([rays.reshape(-1, 2), np.ones(480 * 640)])
        points = rays * depth.reshape(-1, 1) * 1000.0  # mm, colour frame
        height = (-(points - t) @ R[:, 2]).reshape(480, 640)  # above the counter (z down)
        shares = []
        for obj in tall:
            mask = np.zeros((480, 640), np.uint8)
            cv2.fillPoly(mask, [np.round(obj.outline).astype(np.int32)], 1)
            mask = cv2.erode(mask, np.ones((7, 7), np.uint8)) > 0
            read = np.isfinite(height) & mask
            shares.append((height[read] > 15).mean() if read.sum() > 30 else 0.0)
        return float(np.mean(shares))

    registered = share_above(SourceOptions())
    as_is = share_above(SourceOptions(depth_topic="/camera/depth/image_raw"))
    assert registered > 0.9
    assert registered > as_is + 0.15
