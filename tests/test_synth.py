"""kitchenact synth: camera truth vs OpenCV, truth vs pixels, tf vs drawn hand, determinism."""

from __future__ import annotations

import hashlib
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from kitchenact_cli.cli import app
from kitchenact_cli.errors import SourceError
from kitchenact_cli.synth import (
    Kitchen,
    SessionRenderer,
    board_corners,
    kitchen_for,
    load_camera_truth,
    load_truth,
    plan_session,
    render_calibration,
    render_session,
    truth_camera,
)
from kitchenact_cli.synth.scenario import EPISODE_BREAK_S, Counter
from kitchenact_cli.synth.scene import Placement

SEED = 3


@pytest.fixture(scope="module")
def kitchen() -> Kitchen:
    return kitchen_for(SEED)


@pytest.fixture(scope="module")
def calib_dir(tmp_path_factory: pytest.TempPathFactory, kitchen: Kitchen) -> Path:
    out = tmp_path_factory.mktemp("calibration")
    render_calibration(out, SEED, count=8, kitchen=kitchen)
    return out


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory, kitchen: Kitchen) -> dict[str, Path]:
    """A short juice session at a low frame rate (fast, still every kind of state)."""
    out = tmp_path_factory.mktemp("session")
    return render_session(out, "juice", SEED, 40, fps=4, depth_rate=2, jpeg_quality=70)


def _corners(path: Path) -> np.ndarray | None:
    gray = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    ok, corners = cv2.findChessboardCorners(gray, (9, 6))
    if not ok:
        return None
    crit = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 40, 1e-3)
    return cv2.cornerSubPix(gray, corners, (5, 5), (-1, -1), crit)


def test_calibrate_camera_recovers_true_focal_length(calib_dir: Path) -> None:
    views = sorted(calib_dir.glob("view_*.png"))
    assert len(views) == 8
    found = [c for c in (_corners(p) for p in views) if c is not None]
    assert len(found) == len(views), "OpenCV must find the board in every rendered view"
    obj = [board_corners().astype(np.float32)] * len(found)
    rms, K, dist, _, _ = cv2.calibrateCamera(obj, found, (640, 480), None, None)
    truth = load_camera_truth(calib_dir / "camera_truth.yaml")
    assert rms < 0.5
    assert abs(K[0, 0] - truth.K[0, 0]) / truth.K[0, 0] < 0.01
    assert abs(K[1, 1] - truth.K[1, 1]) / truth.K[1, 1] < 0.01
    assert abs(K[0, 2] - truth.K[0, 2]) < 8 and abs(K[1, 2] - truth.K[1, 2]) < 8


def test_table_view_defines_the_counter_frame(calib_dir: Path) -> None:
    corners = _corners(calib_dir / "table.png")
    assert corners is not None
    truth = load_camera_truth(calib_dir / "camera_truth.yaml")
    cam = truth.model()
    # the truth homography maps the detected corners onto the board's own grid
    und = cam.undistort_pixels(corners.reshape(-1, 2))
    mm = cv2.perspectiveTransform(und.reshape(-1, 1, 2), truth.homography).reshape(-1, 2)
    assert np.abs(mm - board_corners()[:, :2]).max() < 2.0
    # and solvePnP on the detection gives the truth pose (board frame = counter frame)
    ok, rvec, tvec = cv2.solvePnP(board_corners(), corners, truth.K, truth.dist)
    assert ok
    assert np.linalg.norm(tvec.ravel() - truth.t_mm) < 5.0
    assert np.linalg.norm(cv2.Rodrigues(rvec)[0] - truth.R) < 0.01


def test_same_seed_same_truth_and_pixels(tmp_path: Path, session: dict[str, Path]) -> None:
    from kitchenact_cli.synth import api

    api._KITCHENS.clear()  # rebuild the kitchen too, not only the session
    again = render_session(tmp_path, "juice", SEED, 40, fps=4, depth_rate=2, jpeg_quality=70,
                           mp4=False)
    assert again["truth"].read_bytes() == session["truth"].read_bytes()
    digest = [hashlib.sha256(p.read_bytes()).hexdigest() for p in (again["mcap"],
                                                                  session["mcap"])]
    assert digest[0] == digest[1]
    other = render_session(tmp_path / "other", "juice", SEED + 1, 40, fps=4, depth_rate=0,
                           mp4=False, mcap=False)
    assert other["truth"].read_bytes() != session["truth"].read_bytes()


def _video_frames(path: Path) -> list[np.ndarray]:
    cap = cv2.VideoCapture(str(path))
    frames = []
    while True:
        ok, img = cap.read()
        if not ok:
            break
        frames.append(img)
    cap.release()
    return frames


def test_truth_agrees_with_pixels(session: dict[str, Path]) -> None:
    truth = load_truth(session["truth"])
    frames = _video_frames(session["mp4"])
    assert len(frames) == truth.frames == 160
    assert truth.states[0].objects == ()  # sessions start on an empty counter
    empty = frames[(truth.states[0].first_frame + truth.states[0].last_frame) // 2]
    cam = truth.camera.model()
    checked = 0
    for state in truth.states[1:]:
        img = frames[(state.first_frame + state.last_frame) // 2]
        diff = cv2.absdiff(img, empty).max(axis=2)
        for obj in state.objects:
            # the footprint centre (mm) projects inside the projected footprint polygon
            inv = np.linalg.inv(truth.camera.homography)
            und = cv2.perspectiveTransform(np.array([[[obj.x_mm, obj.y_mm]]]), inv)[0, 0]
            px = cam.project_camera(np.append((und - cam.K[:2, 2]) / cam.K[0, 0], 1.0))[0]
            poly = obj.footprint_px.astype(np.float32)
            assert cv2.pointPolygonTest(poly, (float(px[0]), float(px[1])), False) >= 0
            # and the object is drawn where its outline says: pixels changed inside
            mask = np.zeros(diff.shape, np.uint8)
            cv2.fillPoly(mask, [obj.outline.reshape(-1, 1, 2)], 1)
            mask = cv2.erode(mask, np.ones((3, 3), np.uint8))
            if mask.sum() < 30:
                continue
            inside = np.median(diff[mask > 0])
            ring = cv2.dilate(mask, np.ones((25, 25), np.uint8)) - cv2.dilate(
                mask, np.ones((13, 13), np.uint8))
            assert inside > 12, f"{obj.id} not visible at its outline in state {state.index}"
            assert np.median(diff[ring > 0]) < inside
            checked += 1
    assert checked >= 3
    labels = {o.label for s in truth.states for o in s.objects}
    assert "juice" in labels and labels & {"glass", "cup"}  # the utensil or its substitute
    assert truth.segments[0].label == "juice"
    container = next(i for i, lab in truth.labels.items() if lab in ("glass", "cup"))
    assert truth.classes[container] == "container"


def test_tf_hand_projects_onto_drawn_hand(kitchen: Kitchen) -> None:
    plan = plan_session(kitchen, "juice", SEED, 40)
    renderer = SessionRenderer(kitchen, plan, fps=4, depth_rate=0)
    hits = 0
    seen = 0
    for i in range(renderer.frames_total):
        frame = renderer.frame(i, want_mask=True)
        if frame.hand_mask is None or frame.hand_mask.sum() < 200:
            continue
        moving = {"left": "left_hand_1", "right": "right_hand_1"}[renderer._motion_at(
            frame.t).hand]
        u, v = kitchen.camera.project_camera([frame.hands[moving]])[0]
        if not (0 <= u < 640 and 0 <= v < 480):
            continue
        seen += 1
        hits += bool(frame.hand_mask[int(round(v)), int(round(u))])
    assert seen >= 10
    assert hits == seen


def test_mcap_topics_and_depth(session: dict[str, Path]) -> None:
    from mcap.reader import make_reader
    from mcap_ros1.decoder import DecoderFactory

    truth = load_truth(session["truth"])
    counts: dict[str, int] = {}
    depth = None
    children = set()
    with session["mcap"].open("rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == "/camera/depth_registered/image_raw" and depth is None:
                assert decoded.encoding == "16UC1"
                depth = np.frombuffer(decoded.data, "<u2").reshape(decoded.height,
                                                                   decoded.width)
            if schema.name == "tf/tfMessage":
                for tr in decoded.transforms:
                    assert tr.header.frame_id == "camera_rgb_optical_frame"
                    children.add(tr.child_frame_id)
            if schema.name == "sensor_msgs/CompressedImage":
                assert decoded.format == "jpeg"
                assert message.log_time == truth.stamp0_ns + round(
                    (counts[channel.topic] - 1) / truth.fps * 1e9)
    assert counts["/camera/rgb/image_color/compressed"] == truth.frames
    assert counts["/tf"] == truth.frames
    assert counts["/camera/depth_registered/image_raw"] == truth.frames // 2
    assert children == {"left_hand_1", "right_hand_1"}
    assert depth is not None and depth.shape == (480, 640)
    valid = depth[depth > 0]
    assert 0.001 < (depth == 0).mean() < 0.5  # Kinect-like dropouts
    assert 700 < np.median(valid) < 2500  # counter about 1 m away (mm)


@pytest.mark.parametrize("fmt", ["ros2", "foxglove"])
def test_other_mcap_formats_decode(tmp_path: Path, fmt: str) -> None:
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory as ProtoDecoder
    from mcap_ros2.decoder import DecoderFactory as Ros2Decoder

    from kitchenact_cli.synth.writers import McapSessionWriter

    path = tmp_path / f"x_{fmt}.mcap"
    writer = McapSessionWriter(path, fmt)
    rng = np.random.default_rng(0)
    image = rng.integers(0, 255, (48, 64, 3), dtype=np.uint8)
    writer.write_image(10, image)
    writer.write_depth(10, np.full((48, 64), 1234, np.uint16))
    writer.write_hands(10, {"right_hand_1": (0.1, 0.2, 0.9)})
    writer.close()
    seen = {}
    with path.open("rb") as fh:
        reader = make_reader(fh, decoder_factories=[Ros2Decoder(), ProtoDecoder()])
        for schema, channel, _, decoded in reader.iter_decoded_messages():
            seen[channel.topic] = (schema.name, decoded)
    assert set(seen) >= {"/tf", "/camera/depth_registered/image_raw"}
    name, depth = seen["/camera/depth_registered/image_raw"]
    assert np.frombuffer(bytes(depth.data), "<u2").max() == 1234
    if fmt == "ros2":
        name, img = seen["/camera/rgb/image_color"]
        assert img.encoding == "rgb8"
        rgb = np.frombuffer(bytes(img.data), np.uint8).reshape(48, 64, 3)
        assert np.array_equal(rgb[..., ::-1], image)
    else:
        assert seen["/tf"][0] == "foxglove.FrameTransforms"


def test_touching_placement_leaves_no_gap(kitchen: Kitchen) -> None:
    counter = Counter(kitchen, np.random.default_rng(5))
    centre = kitchen.camera.pixel_to_counter([[320, 240]])[0]
    cup = Placement("cup#1", "cup", float(centre[0]), float(centre[1]), 0.0)
    box = counter.place("milk#1", "milk", [cup], near=cup, touching=True)
    assert -0.5 <= Counter.gap(box, cup) <= 1.5


def test_bad_input_exits_2(runner, tmp_path: Path) -> None:
    result = runner.invoke(app, ["synth", "session", str(tmp_path), "--scenario", "tea"])
    assert result.exit_code == 2
    assert "unknown activity 'tea'" in result.output
    # a --duration too short is lengthened with a warning: tests/test_synth_cli.py
    bad = tmp_path / "bad.truth.yaml"
    bad.write_text(yaml.safe_dump({"states": [], "truth_version": 99}))
    with pytest.raises(SourceError, match="truth_version"):
        load_truth(bad)


def test_truth_camera_matches_kitchen_projection(kitchen: Kitchen) -> None:
    cam = truth_camera(kitchen)
    pts = np.array([[10.0, 20.0, 0.0], [150.0, -40.0, 0.0]])
    # a point on the counter (truth frame) maps back through the homography
    px = cam.project(pts)
    und = cam.undistort_pixels(px)
    mm = cv2.perspectiveTransform(und.reshape(-1, 1, 2), cam.homography).reshape(-1, 2)
    assert np.allclose(mm, pts[:, :2], atol=0.05)


def test_committed_sample_truth_is_consistent() -> None:
    """The committed seed-1 coffee truth: actions follow from the state sequence."""
    path = Path(__file__).resolve().parents[1] / "sample_videos" / "sessions" / "coffee.truth.yaml"
    if not path.is_file():
        pytest.skip("sample_videos/sessions/coffee.truth.yaml is not in this checkout")
    truth = load_truth(path)
    assert truth.states[0].objects == ()
    seen_actions = set()
    prev: dict[str, object] = {}
    for state in truth.states:
        now = state.by_id()
        for obj in state.objects:
            seen_actions.add(obj.action)
            if state.index == 0:
                assert obj.action == "UNDETERMINED"
            elif obj.id not in prev:
                assert obj.action == "ADD"
            else:
                assert obj.action in ("MOVE", "UNCHANGED")
        assert {r.id for r in state.removed} == set(prev) - set(now)
        assert state.first_frame <= state.last_frame
        prev = now
    assert {"ADD", "MOVE", "UNCHANGED"} <= seen_actions
    assert any(s.removed for s in truth.states)
    assert truth.hands_xyz.shape == (truth.frames, 6)
    kinds = {m.kind for m in truth.manipulations}
    assert {"bring", "use", "take"} <= kinds
    assert any(m.pour_into for m in truth.manipulations)
    assert any(m.stir_in for m in truth.manipulations)


def test_depth_is_registered_to_the_colour_camera(session: dict[str, Path]) -> None:
    """On the empty counter, depth (mm) matches the counter plane seen by the true camera."""
    from mcap.reader import make_reader
    from mcap_ros1.decoder import DecoderFactory

    truth = load_truth(session["truth"])
    cam = truth.camera.model()
    with session["mcap"].open("rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        msg = next(d for _, ch, _, d in reader.iter_decoded_messages(
            topics=["/camera/depth_registered/image_raw"]))
    depth = np.frombuffer(msg.data, "<u2").reshape(msg.height, msg.width).astype(float)
    assert msg.header.frame_id == "camera_rgb_optical_frame"
    rng = np.random.default_rng(0)
    px = np.column_stack([rng.uniform(20, 620, 400), rng.uniform(20, 460, 400)])
    und = cam.undistort_pixels(px)
    rays = np.column_stack([(und - cam.K[:2, 2]) / np.diag(cam.K)[:2], np.ones(len(px))])
    # counter plane z = 0 in the counter frame: n . X_cam = n . t with n = R[:, 2]
    n = cam.R[:, 2]
    z_plane = (n @ cam.t) / (rays @ n)
    measured = depth[px[:, 1].astype(int), px[:, 0].astype(int)]
    ok = measured > 0
    assert ok.mean() > 0.8
    err = np.abs(measured[ok] - z_plane[ok])
    assert np.median(err) < 6.0  # Kinect quantisation is ~3 mm at 1.2 m
    assert np.percentile(err, 95) < 25.0


def test_short_duration_keeps_the_idle_gap_between_activities(kitchen: Kitchen) -> None:
    # the pause between two activities is what ends an episode: compressing a continuous
    # session must not bring it under the episode gap (activity.episode_gap, 6 s)
    plan = plan_session(kitchen, "juice+cereal", SEED, 80)
    (_, juice_end, first), (cereal_start, _, second) = plan.segments
    assert (first, second) == ("juice", "cereal")
    moving = sorted((m.start, m.end) for m in plan.motions)
    idle = [b[0] - a[1] for a, b in zip(moving, moving[1:], strict=False)
            if juice_end - 1e-3 <= a[1] and b[0] <= cereal_start + 1e-3]  # truth rounds
    assert idle and max(idle) >= EPISODE_BREAK_S - 1e-6
    assert plan.duration == 80
