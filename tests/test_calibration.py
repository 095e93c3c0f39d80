"""Calibration: boards rendered through a known camera, OpenCV's real views, the file."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from kitchenact_cli import calibration as cal
from kitchenact_cli.cli import app
from kitchenact_cli.config import CalibrationConfig
from kitchenact_cli.errors import CalibrationError

SIZE = (640, 480)
K_TRUE = np.array([[525.0, 0.0, 322.5], [0.0, 527.0, 236.0], [0.0, 0.0, 1.0]])
DIST_TRUE = np.array([-0.21, 0.09, 0.0012, -0.0008, -0.02])
BOARD = cal.BoardSpec(9, 6, 25.0)
SUPERSAMPLE = 4


def look_at(eye, target, roll_deg=0.0):
    """rvec, tvec (board -> camera) of a camera at ``eye`` looking at ``target`` (mm).

    The board frame's z points into the counter, so a camera above it has a negative z.
    """
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    forward = target - eye
    forward /= np.linalg.norm(forward)
    # image "down" is the board's -z projected, so the board is seen upright-ish
    down = np.array([0.0, 0.0, -1.0]) - forward * -forward[2]
    if np.linalg.norm(down) < 1e-6:
        down = np.array([0.0, 1.0, 0.0])
    down /= np.linalg.norm(down)
    right = np.cross(down, forward)
    roll = math.radians(roll_deg)
    right, down = (
        math.cos(roll) * right + math.sin(roll) * down,
        -math.sin(roll) * right + math.cos(roll) * down,
    )
    R = np.stack([right, down, forward])  # rows: camera axes in the board frame
    rvec, _ = cv2.Rodrigues(R)
    return rvec.reshape(3), -R @ eye


def render_board(rvec, tvec, K=K_TRUE, dist=DIST_TRUE, size=SIZE, seed=0, background=150):
    """A grey image of the board (black square diagonally outside corner 0).

    Every square's outline is projected by cv2.projectPoints (edges subdivided so that
    they bend with the distortion), filled at 4x resolution and averaged down.
    """
    s = BOARD.square_mm
    w, h = size
    big = np.full((h * SUPERSAMPLE, w * SUPERSAMPLE), background, np.uint8)

    def outline(x0, y0, x1, y1, n=12):
        t = np.linspace(0, 1, n, endpoint=False)
        edges = [
            np.column_stack([x0 + (x1 - x0) * t, np.full(n, y0)]),
            np.column_stack([np.full(n, x1), y0 + (y1 - y0) * t]),
            np.column_stack([x1 - (x1 - x0) * t, np.full(n, y1)]),
            np.column_stack([np.full(n, x0), y1 - (y1 - y0) * t]),
        ]
        pts = np.column_stack([np.concatenate(edges), np.zeros(4 * n)])
        px, _ = cv2.projectPoints(pts, rvec, tvec, K, dist)
        px = px.reshape(-1, 2) * SUPERSAMPLE + 0.5 * (SUPERSAMPLE - 1)
        return np.rint(px * 16).astype(np.int32).reshape(-1, 1, 2)

    margin = 0.6 * s
    cv2.fillPoly(
        big,
        [outline(-s - margin, -s - margin, BOARD.cols * s + margin, BOARD.rows * s + margin)],
        235,
        cv2.LINE_AA,
        shift=4,
    )
    for i in range(-1, BOARD.cols):
        for j in range(-1, BOARD.rows):
            if (i + j) % 2 == 0:
                square = outline(i * s, j * s, (i + 1) * s, (j + 1) * s)
                cv2.fillPoly(big, [square], 25, cv2.LINE_AA, shift=4)
    image = cv2.resize(big, size, interpolation=cv2.INTER_AREA)
    rng = np.random.default_rng(seed)
    noisy = image.astype(np.float64) + rng.normal(0, 1.5, image.shape)
    return cv2.cvtColor(np.clip(noisy, 0, 255).astype(np.uint8), cv2.COLOR_GRAY2BGR)


def true_corners(rvec, tvec):
    px, _ = cv2.projectPoints(BOARD.object_points(), rvec, tvec, K_TRUE, DIST_TRUE)
    return px.reshape(-1, 2)


def view_poses(count, seed, margin=12):
    """Camera poses around the board, all corners inside the image by ``margin`` px.

    The board is seen off-centre too, so that the views cover the image's corners:
    without that the distortion (k3 above all) is extrapolated there, by many px.
    """
    rng = np.random.default_rng(seed)
    centre = np.array([BOARD.cols - 1, BOARD.rows - 1, 0.0]) * BOARD.square_mm / 2
    poses = []
    while len(poses) < count:
        distance = rng.uniform(300, 550)
        tilt = math.radians(rng.uniform(15, 45))
        azimuth = rng.uniform(0, 2 * math.pi)
        eye = centre + distance * np.array(
            [
                math.sin(tilt) * math.cos(azimuth),
                math.sin(tilt) * math.sin(azimuth),
                -math.cos(tilt),
            ]
        )
        target = centre + np.array([*rng.uniform(-120, 120, 2), 0.0])
        rvec, tvec = look_at(eye, target, roll_deg=rng.uniform(-180, 180))
        px = true_corners(rvec, tvec)
        inside = px.min() > margin and np.all(px.max(axis=0) < np.array(SIZE) - margin)
        if inside:
            poses.append((rvec, tvec))
    return poses


@pytest.fixture(scope="module")
def rendered_views(tmp_path_factory):
    folder = tmp_path_factory.mktemp("views")
    poses = view_poses(9, seed=3)
    for k, (rvec, tvec) in enumerate(poses):
        cv2.imwrite(str(folder / f"view{k:02d}.png"), render_board(rvec, tvec, seed=k))
    table_pose = look_at([300, -420, -760], [110, 60, 0], roll_deg=4)
    cv2.imwrite(str(folder / "table.png"), render_board(*table_pose, seed=99))
    return folder, poses, table_pose


@pytest.fixture(scope="module")
def fitted(rendered_views):
    folder, _, _ = rendered_views
    files = sorted(folder.glob("view*.png"))
    views = cal.collect_views(files, BOARD)
    return cal.calibrate_intrinsics(views, BOARD)


def camera_from_pose(rvec, tvec, K=K_TRUE, dist=DIST_TRUE, world=None):
    return cal.CameraCalibration(
        K,
        dist,
        SIZE,
        homography=cal.homography_from_pose(K, rvec, tvec),
        world_transform=np.eye(4) if world is None else world,
        rvec=rvec,
        tvec=tvec,
    )


def counter_truth(pixels, rvec, tvec):
    """Where the true camera's rays through raw pixels meet the counter (board mm)."""
    R, _ = cv2.Rodrigues(np.asarray(rvec, float))
    normalised = cv2.undistortPoints(
        pixels.reshape(-1, 1, 2),
        K_TRUE,
        DIST_TRUE,
        criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12),
    ).reshape(-1, 2)
    rays = np.column_stack([normalised, np.ones(len(normalised))]) @ R  # board frame
    centre = -R.T @ np.asarray(tvec, float)
    scale = -centre[2] / rays[:, 2]
    return centre[:2] + rays[:, :2] * scale[:, None]


# --------------------------------------------------------------------------- detection


def test_board_found_in_canonical_order_by_both_detectors(rendered_views) -> None:
    folder, poses, _ = rendered_views
    for k, (rvec, tvec) in enumerate(poses[:4]):
        image = cv2.imread(str(folder / f"view{k:02d}.png"))
        truth = true_corners(rvec, tvec)
        for detector in ("classic", "sb"):
            corners, used = cal.find_board(image, BOARD, detector)
            assert used == detector
            # same order as the board's object points: origin next to the black corner
            # square, z into the counter, whatever the in-plane rotation of the view
            assert np.abs(corners - truth).max() < 0.6, (k, detector)
        # which is the order findChessboardCorners reports by itself
        gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        found, raw = cv2.findChessboardCorners(gray, (9, 6))
        assert found and np.abs(raw.reshape(-1, 2) - truth).max() < 1.0


def test_no_board_in_a_blank_image() -> None:
    blank = np.full((120, 160, 3), 128, np.uint8)
    assert cal.find_board(blank, BOARD) == (None, "")


# --------------------------------------------------------------------------- intrinsics


def test_intrinsics_from_rendered_views(fitted) -> None:
    K = fitted.K
    assert K[0, 0] == pytest.approx(K_TRUE[0, 0], rel=0.005)
    assert K[1, 1] == pytest.approx(K_TRUE[1, 1], rel=0.005)
    assert abs(K[0, 2] - K_TRUE[0, 2]) < 2 and abs(K[1, 2] - K_TRUE[1, 2]) < 2
    assert abs(fitted.dist[0] - DIST_TRUE[0]) < 0.03
    assert fitted.rms < 0.2
    assert len(fitted.used) == 9 and fitted.no_board == () and fitted.outliers == ()
    assert fitted.per_view.shape == (9,) and np.all(fitted.per_view < 0.3)


def test_fix_aspect_keeps_fx_equal_fy(rendered_views) -> None:
    folder, _, _ = rendered_views
    views = cal.collect_views(sorted(folder.glob("view*.png")), BOARD)
    fit = cal.calibrate_intrinsics(views, BOARD, fix_aspect=True)
    assert fit.K[0, 0] == pytest.approx(fit.K[1, 1], rel=1e-12)
    assert fit.flags == cv2.CALIB_FIX_ASPECT_RATIO
    assert "CALIB_FIX_ASPECT_RATIO" in fit.summary()["flag_names"]


def test_outlier_view_is_flagged_and_can_be_dropped(rendered_views) -> None:
    folder, _, _ = rendered_views
    views = cal.collect_views(sorted(folder.glob("view*.png")), BOARD)
    rng = np.random.default_rng(5)
    bad = views[2]
    shaken = bad.corners + rng.normal(0, 3.0, bad.corners.shape)
    views[2] = cal.View(bad.name, bad.size, shaken, bad.detector)
    fit = cal.calibrate_intrinsics(views, BOARD)
    assert fit.outliers == (bad.name,)
    dropped = cal.calibrate_intrinsics(views, BOARD, drop_outliers=True)
    assert dropped.dropped == (bad.name,) and bad.name not in dropped.used
    assert dropped.rms < fit.rms


def test_views_from_a_video(tmp_path) -> None:
    poses = view_poses(6, seed=11)
    path = tmp_path / "board.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10, SIZE)
    assert writer.isOpened()
    for k, (rvec, tvec) in enumerate(poses):
        image = render_board(rvec, tvec, seed=k)
        writer.write(image)
        writer.write(np.full_like(image, 90))  # frames without a board in between
    writer.release()
    views = cal.collect_views([path], BOARD, every=1)
    assert len(views) == 12
    assert [v.corners is not None for v in views] == [True, False] * 6
    assert views[2].name == f"{path}#2"
    every_other = cal.collect_views([path], BOARD, every=2)
    assert len(every_other) == 6 and all(v.corners is not None for v in every_other)


def test_views_from_an_mcap(tmp_path) -> None:
    from tests.mcap_fixtures import (
        IMAGE_TOPIC_COMPRESSED,
        START_NS,
        compressed_image,
        write_ros1_mcap,
    )

    poses = view_poses(4, seed=12)
    items = []
    for k, (rvec, tvec) in enumerate(poses):
        stamp = START_NS + k * 100_000_000
        image = render_board(rvec, tvec, seed=k)
        items.append((IMAGE_TOPIC_COMPRESSED, stamp, compressed_image(stamp, image, "png")))
    path = write_ros1_mcap(tmp_path / "board.mcap", items)
    views = cal.collect_views([path], BOARD, every=1)
    assert len(views) == 4 and all(v.corners is not None for v in views)
    truth = true_corners(*poses[1])
    assert np.abs(views[1].corners - truth).max() < 0.6


@pytest.mark.parametrize(
    ("case", "message"),
    [
        ("none", "no 9x6 chessboard found in any of the 3 images"),
        ("two", "found in only 2 of 3 images"),
        ("sizes", "images of different sizes"),
    ],
)
def test_bad_view_sets(case, message, fitted) -> None:
    corners = np.zeros((BOARD.count, 2))
    found = cal.View("a.png", SIZE, corners, "classic")
    empty = cal.View("b.png", SIZE, None)
    views = {
        "none": [empty] * 3,
        "two": [found, found, empty],
        "sizes": [found, cal.View("c.png", (320, 240), corners, "classic"), found],
    }[case]
    with pytest.raises(CalibrationError, match=message):
        cal.calibrate_intrinsics(views, BOARD)


# --------------------------------------------------------------------------- counter plane


def test_table_homography_maps_the_counter_within_a_fraction_of_a_mm(rendered_views, fitted):
    folder, _, (rvec, tvec) = rendered_views
    image = cv2.imread(str(folder / "table.png"))
    corners, _ = cal.find_board(image, BOARD)
    fit = cal.fit_table(corners, BOARD, fitted.K, fitted.dist)
    assert fit.rms_px < 0.2 and fit.rms_mm < 0.2
    camera = cal.CameraCalibration(
        fitted.K, fitted.dist, SIZE, homography=fit.homography, rvec=fit.rvec, tvec=fit.tvec
    )
    # the whole visible counter, not only the board: a grid of pixels over the image
    u, v = np.meshgrid(np.linspace(5, SIZE[0] - 5, 25), np.linspace(5, SIZE[1] - 5, 19))
    pixels = np.column_stack([u.ravel(), v.ravel()])
    truth = counter_truth(pixels, rvec, tvec)
    error = np.linalg.norm(camera.pixels_to_counter(pixels) - truth, axis=1)
    # up to 1.1 m from the board at the far image corners, where 1 px is 5 mm
    assert np.median(error) < 0.5 and error.max() < 3.0
    # origin at the first inner corner, x along the 9-corner direction
    assert np.allclose(camera.pixels_to_counter(corners[:1]), 0, atol=0.3)
    assert np.allclose(camera.pixels_to_counter(corners[8:9]), [[200, 0]], atol=0.3)
    assert np.allclose(camera.pixels_to_counter(corners[45:46]), [[0, 125]], atol=0.3)
    height = camera.camera_to_counter(np.zeros((1, 3)))[0, 2]
    true_height = -(-cv2.Rodrigues(rvec)[0].T @ tvec)[2]
    assert height == pytest.approx(true_height, rel=0.01) and height > 0


def _moved_board(rvec, tvec, x, y, yaw_deg):
    """Pose of the board moved by (x, y) mm and turned by yaw in the plane of (rvec, tvec)."""
    R0, _ = cv2.Rodrigues(np.asarray(rvec, float))
    a = math.radians(yaw_deg)
    turn = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    return cv2.Rodrigues(R0 @ turn)[0].reshape(3), np.asarray(tvec, float) + R0 @ [x, y, 0.0]


def test_table_boards_at_several_places_fit_one_plane(rendered_views) -> None:
    _, _, (rvec, tvec) = rendered_views
    placements = [(0, 0, 0), (-380, 260, 25), (420, 240, -20), (60, 520, 170)]
    poses = [_moved_board(rvec, tvec, *p) for p in placements]
    exact = [true_corners(*pose) for pose in poses]
    for corners in exact:
        assert corners.min() > 5 and np.all(corners.max(axis=0) < np.array(SIZE) - 5)
    fit = cal.fit_table(exact, BOARD, K_TRUE, DIST_TRUE)
    assert fit.boards == 4 and len(fit.corners) == 4 * BOARD.count
    assert fit.rms_px < 1e-3 and fit.residuals_mm.max() < 1e-2
    # the first board defines the counter frame
    assert np.allclose(fit.rvec, rvec, atol=1e-6) and np.allclose(fit.tvec, tvec, atol=1e-3)
    # with corner noise, the far counter comes out better from all boards than from one
    u, v = np.meshgrid(np.linspace(5, SIZE[0] - 5, 25), np.linspace(5, SIZE[1] - 5, 19))
    pixels = np.column_stack([u.ravel(), v.ravel()])
    truth = counter_truth(pixels, rvec, tvec)
    rng = np.random.default_rng(7)
    worst = {1: [], 4: []}
    for _ in range(12):
        noisy = [c + rng.normal(0, 0.08, c.shape) for c in exact]
        for n in worst:
            plane = cal.fit_table(noisy[:n], BOARD, K_TRUE, DIST_TRUE)
            camera = cal.CameraCalibration(K_TRUE, DIST_TRUE, SIZE, homography=plane.homography)
            error = np.linalg.norm(camera.pixels_to_counter(pixels) - truth, axis=1)
            worst[n].append(error.max())
    assert np.median(worst[4]) < 0.6 * np.median(worst[1])


def test_a_table_board_off_the_plane_is_refused(rendered_views) -> None:
    _, _, (rvec, tvec) = rendered_views
    R0, _ = cv2.Rodrigues(np.asarray(rvec, float))
    # the second board lies 60 mm above the counter (on a box, say)
    lifted = (np.asarray(rvec, float), np.asarray(tvec, float) + R0 @ [200.0, 150.0, -60.0])
    corners = [true_corners(rvec, tvec), true_corners(*lifted)]
    with pytest.raises(CalibrationError, match="table_2.png: the board is -60 mm off"):
        cal.fit_table(corners, BOARD, K_TRUE, DIST_TRUE, names=["table.png", "table_2.png"])


def test_a_table_board_on_the_plane_but_with_a_tilted_pose_is_left_out(rendered_views,
                                                                       caplog) -> None:
    _, _, (rvec, tvec) = rendered_views
    R0, _ = cv2.Rodrigues(np.asarray(rvec, float))
    second = _moved_board(rvec, tvec, -300, 200, 20)
    # a third board where the lens model is off: its pose tilted 5 degrees about its centre
    tilt = cv2.Rodrigues(np.array([math.radians(5.0), 0.0, 0.0]))[0]
    r3, t3 = _moved_board(rvec, tvec, 350, 220, -15)
    R3 = cv2.Rodrigues(np.asarray(r3, float))[0]
    centre = np.array([BOARD.cols - 1, BOARD.rows - 1, 0.0]) * BOARD.square_mm / 2
    tilted = (cv2.Rodrigues(R3 @ tilt)[0].reshape(3), t3 + R3 @ centre - R3 @ tilt @ centre)
    corners = [true_corners(rvec, tvec), true_corners(*second), true_corners(*tilted)]
    with caplog.at_level("WARNING", logger="kitchenact"):
        fit = cal.fit_table(corners, BOARD, K_TRUE, DIST_TRUE,
                            names=["table.png", "table_2.png", "table_3.png"])
    assert fit.boards == 2
    assert "table_3.png" in caplog.text and "left out" in caplog.text
    both = cal.fit_table(corners[:2], BOARD, K_TRUE, DIST_TRUE)
    assert np.allclose(fit.homography, both.homography)


def test_small_board_corners_are_relocated_on_an_upsampled_crop() -> None:
    # a board 2 m away: corners about 6.5 px apart
    rvec, tvec = look_at([150, -900, -1800], [100, 60, 0], roll_deg=3)
    image = render_board(rvec, tvec, seed=5)
    truth = true_corners(rvec, tvec)
    refined, _ = cal.find_board(image, BOARD)
    plain, _ = cal.find_board(image, BOARD, window=cal.subpix_window(refined, BOARD))
    assert refined is not None and plain is not None
    spacing = np.median(np.linalg.norm(np.diff(truth.reshape(6, 9, 2), axis=1), axis=2))
    assert spacing < CalibrationConfig().small_square_px
    error = np.linalg.norm(refined - truth, axis=1)
    plain_error = np.linalg.norm(plain - truth, axis=1)
    assert error.mean() < 0.8 * plain_error.mean() and error.max() < 0.3


def test_pixel_mm_pixel_round_trip_below_a_hundredth_of_a_pixel(rendered_views) -> None:
    _, _, (rvec, tvec) = rendered_views
    world = cal.world_transform_from_origin(40.0, -30.0, 25.0)
    camera = camera_from_pose(rvec, tvec, world=world)
    rng = np.random.default_rng(1)
    pixels = rng.uniform([0, 0], SIZE, (500, 2))
    mm = camera.pixels_to_counter(pixels)
    assert np.all(np.isfinite(mm))
    back = camera.counter_to_pixels(mm)
    assert np.abs(back - pixels).max() < 0.01


def test_3d_helpers_agree_with_the_plane(rendered_views) -> None:
    _, _, (rvec, tvec) = rendered_views
    camera = camera_from_pose(rvec, tvec, world=cal.world_transform_from_origin(10, 20, 90))
    rng = np.random.default_rng(2)
    mm = rng.uniform([-100, -100], [300, 200], (50, 2))
    heights = rng.uniform(0, 80, 50)
    xyz_m = camera.counter_to_camera(mm, heights)
    back = camera.camera_to_counter(xyz_m)
    assert np.allclose(back[:, :2], mm, atol=1e-9) and np.allclose(back[:, 2], heights, atol=1e-9)
    # a counter point seen at its pixel: the ray through it, the 3-D point on the plane
    on_counter = camera.counter_to_camera(mm)
    pixels = camera.counter_to_pixels(mm)
    rays = camera.rays(pixels)
    unit = on_counter / np.linalg.norm(on_counter, axis=1, keepdims=True)
    assert np.abs(rays - unit).max() < 1e-6
    assert np.abs(camera.pixels_to_camera(pixels) - on_counter).max() < 1e-6


def test_world_origin_moves_and_turns_the_axes() -> None:
    T = cal.world_transform_from_origin(100.0, 50.0, 90.0)
    board = np.array([[100.0, 50.0, 0.0, 1.0], [100.0, 60.0, 0.0, 1.0], [90.0, 50.0, 0.0, 1.0]])
    counter = (board @ T.T)[:, :3]
    assert np.allclose(counter, [[0, 0, 0], [10, 0, 0], [0, 10, 0]], atol=1e-12)
    assert np.allclose(cal.parse_world_origin("100,50,90"), T)


def test_world_transform_from_a_file(tmp_path) -> None:
    T = cal.world_transform_from_origin(-20.0, 5.0, 30.0)
    path = tmp_path / "world.yaml"
    path.write_text(yaml.safe_dump({"world_transform": T.tolist()}))
    assert np.allclose(cal.parse_world_origin(str(path)), T)
    tilted = T.copy()
    tilted[:3, :3] = cv2.Rodrigues(np.array([0.3, 0.0, 0.0]))[0]
    path.write_text(yaml.safe_dump({"world_transform": tilted.tolist()}))
    with pytest.raises(CalibrationError, match="only turn about the counter's normal"):
        cal.parse_world_origin(str(path))
    with pytest.raises(CalibrationError, match="expected X,Y,YAW"):
        cal.parse_world_origin("1,2")


def _true_pairs(rvec, tvec, count, seed):
    rng = np.random.default_rng(seed)
    mm = rng.uniform([-150, -100], [350, 250], (count, 2))
    px, _ = cv2.projectPoints(np.column_stack([mm, np.zeros(count)]), rvec, tvec, K_TRUE, DIST_TRUE)
    return px.reshape(-1, 2), mm


def test_points_give_the_homography_and_ransac_drops_a_wrong_pair(rendered_views) -> None:
    _, _, (rvec, tvec) = rendered_views
    pixels, mm = _true_pairs(rvec, tvec, 12, seed=4)
    pixels = pixels + np.random.default_rng(6).normal(0, 0.2, pixels.shape)
    mm[3] += [40.0, -25.0]  # a mistyped position
    fit = cal.fit_points(pixels, mm, K_TRUE, DIST_TRUE)
    assert not fit.inliers[3] and fit.inliers.sum() == 11
    assert fit.residuals_mm[3] > 30 and fit.rms_mm < 1.0
    camera = cal.CameraCalibration(
        K_TRUE, DIST_TRUE, SIZE, homography=fit.homography, rvec=fit.rvec, tvec=fit.tvec
    )
    # over the part of the counter the points span
    check_px, check_mm = _true_pairs(rvec, tvec, 200, seed=9)
    error = np.linalg.norm(camera.pixels_to_counter(check_px) - check_mm, axis=1)
    assert np.median(error) < 0.8 and error.max() < 2.0  # clicks 0.2 px off, 1 px ~ 3 mm
    assert np.linalg.norm(fit.tvec - tvec) < 10.0


@pytest.mark.parametrize(
    ("pixels", "mm", "message"),
    [
        ([[0, 0], [10, 10], [20, 20], [30, 30.0]], [[0, 0], [1, 1], [2, 2], [3, 3.0]], "collinear"),
        ([[0, 0], [100, 0], [0, 100.0]], [[0, 0], [10, 0], [0, 10.0]], "at least 4"),
        (
            [[0, 0], [100, 0], [0, 100], [100, np.nan]],
            [[0, 0], [10, 0], [0, 10], [10, 10.0]],
            "non-finite",
        ),
        ([[0, 0], [100, 0], [0, 100], [100, 100.0]], [[5, 5]] * 4, "collinear"),
    ],
)
def test_degenerate_points(pixels, mm, message) -> None:
    with pytest.raises(CalibrationError, match=message):
        cal.fit_points(np.array(pixels, float), np.array(mm, float), K_TRUE, DIST_TRUE)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("points:\n  - {pixel: [1, 2]}\n", "point 0 needs the keys 'pixel' and 'mm'"),
        ("points:\n  - {pixel: [1, .nan], mm: [0, 0]}\n", "point 0 pixel is not finite"),
        ("points:\n  - {pixel: [1, 2, 3], mm: [0, 0]}\n", r"point 0 pixel: expected \[x, y\]"),
        ("points: 3\n", "expected a list under 'points:'"),
        ("points: [\n", "not valid YAML"),
    ],
)
def test_bad_points_files(tmp_path, text, message) -> None:
    path = tmp_path / "points.yaml"
    path.write_text(text)
    with pytest.raises(CalibrationError, match=message):
        cal.load_points(path)


# --------------------------------------------------------------------------- file


def test_file_reads_back_in_ros_layout_and_with_filestorage(tmp_path, rendered_views, fitted):
    _, _, (rvec, tvec) = rendered_views
    camera = camera_from_pose(
        rvec, tvec, K=fitted.K, dist=fitted.dist, world=cal.world_transform_from_origin(5, 6, 7)
    )
    path = cal.save_calibration(
        tmp_path / "calib" / "camera.yaml", camera, calibration=fitted.summary(), table={"rms": 0.1}
    )
    data = yaml.safe_load(path.read_text())
    shapes = {
        "camera_matrix": (3, 3),
        "distortion_coefficients": (1, 5),
        "rectification_matrix": (3, 3),
        "projection_matrix": (3, 4),
    }
    assert data["image_width"] == 640 and data["image_height"] == 480
    assert isinstance(data["camera_name"], str) and data["distortion_model"] == "plumb_bob"
    for key, (rows, cols) in shapes.items():
        assert set(data[key]) == {"rows", "cols", "data"}
        assert (data[key]["rows"], data[key]["cols"]) == (rows, cols)
        assert len(data[key]["data"]) == rows * cols
    assert np.allclose(np.reshape(data["projection_matrix"]["data"], (3, 4))[:, :3], fitted.K)
    assert data["calibration"]["views_used"] == 9 and data["calibration"]["board"] == "9x6"
    assert set(data["table"]) >= {"rvec", "tvec", "homography", "world_transform", "rms"}

    storage = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    assert storage.isOpened()
    node = storage.getNode("camera_matrix").getNode("data")
    K = np.array([node.at(i).real() for i in range(node.size())]).reshape(3, 3)
    assert np.allclose(K, fitted.K)
    assert storage.getNode("image_width").real() == 640
    storage.release()

    loaded = cal.load_calibration(path)
    assert np.array_equal(loaded.K, camera.K) and np.array_equal(loaded.dist, camera.dist)
    assert np.array_equal(loaded.homography, camera.homography)
    assert np.array_equal(loaded.world_transform, camera.world_transform)
    pixels = np.array([[100.0, 400.0], [320.0, 240.0], [600.0, 300.0]])
    assert np.array_equal(loaded.pixels_to_counter(pixels), camera.pixels_to_counter(pixels))
    assert not path.with_name(".camera.yaml.tmp").exists()
    assert [p.name for p in path.parent.iterdir()] == ["camera.yaml"]


def _good_file(tmp_path, rendered_views) -> tuple[Path, dict]:
    _, _, (rvec, tvec) = rendered_views
    path = cal.save_calibration(tmp_path / "good.yaml", camera_from_pose(rvec, tvec))
    return path, yaml.safe_load(path.read_text())


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d.pop("camera_matrix"), "missing key 'camera_matrix'"),
        (lambda d: d["camera_matrix"]["data"].__setitem__(0, float("nan")), "NaN"),
        (lambda d: d["camera_matrix"].update(rows=2), "expected 3x3"),
        (lambda d: d["table"]["homography"].update(data=[1, 2, 3, 2, 4, 6, 0, 0, 1]), "singular"),
        (lambda d: d["table"].pop("homography"), "needs a 'homography'"),
        (lambda d: d["table"]["tvec"].pop("data"), "missing key 'data'"),
        (lambda d: d.update(distortion_model="equidistant"), "only plumb_bob"),
        (lambda d: d["table"]["world_transform"]["data"].__setitem__(0, 2.0), "rigid"),
    ],
)
def test_bad_calibration_files(tmp_path, rendered_views, change, message) -> None:
    path, data = _good_file(tmp_path, rendered_views)
    change(data)
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(CalibrationError, match=message):
        cal.load_calibration(path)


ROS_CAMERA_INFO = """\
image_width: 640
image_height: 480
camera_name: narrow_stereo
camera_matrix:
  rows: 3
  cols: 3
  data: [414.287922, 0.000000, 382.549277, 0.000000, 414.306025, 230.875011, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.278580, 0.072239, 0.000119, 0.000390, 0.000000]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [297.9, 0.0, 384.3, 0.0, 0.0, 345.1, 227.3, 0.0, 0.0, 0.0, 1.0, 0.0]
"""


def test_reads_a_file_written_by_ros_camera_calibration(tmp_path) -> None:
    path = tmp_path / "ost.yaml"
    path.write_text(ROS_CAMERA_INFO)
    camera = cal.load_calibration(path)
    assert camera.camera_name == "narrow_stereo" and camera.size == (640, 480)
    assert camera.K[0, 0] == 414.287922 and camera.dist[0] == -0.278580
    assert camera.homography is None
    path.write_text(ROS_CAMERA_INFO.replace("plumb_bob", "rational_polynomial"))
    with pytest.raises(CalibrationError, match="only plumb_bob"):
        cal.load_calibration(path)


def test_a_file_without_table_cannot_map_pixels(tmp_path) -> None:
    path = cal.save_calibration(tmp_path / "k.yaml", cal.CameraCalibration(K_TRUE, DIST_TRUE, SIZE))
    camera = cal.load_calibration(path)
    assert camera.homography is None and "table" not in yaml.safe_load(path.read_text())
    with pytest.raises(CalibrationError, match="no counter plane"):
        camera.pixels_to_counter([[1.0, 2.0]])


# --------------------------------------------------------------------------- command line


def test_cli_writes_calibration_and_preview(runner, tmp_path, rendered_views) -> None:
    folder, _, (rvec, tvec) = rendered_views
    out = tmp_path / "camera.yaml"
    preview = tmp_path / "preview.png"
    result = runner.invoke(
        app,
        [
            "calibrate",
            str(folder),
            "--board",
            "9x6",
            "--square-mm",
            "25",
            "--table",
            str(folder / "table.png"),
            "--preview",
            str(preview),
            "--out",
            str(out),
        ],
    )
    assert result.exit_code == 0, result.output
    assert "calibration views" in result.stdout and "counter plane" in result.stdout
    data = yaml.safe_load(out.read_text())
    # the table image in the same folder is not used as a calibration view
    assert data["calibration"]["views_used"] == 9
    assert all("table" not in v["view"] for v in data["calibration"]["per_view"])
    assert data["table"]["source"] == "board" and data["table"]["rms_mm"] < 0.2
    image = cv2.imread(str(preview))
    assert image.shape == (480, 640, 3)
    # the x axis is drawn red from the origin's pixel
    origin = true_corners(rvec, tvec)[0]
    x_end = cv2.projectPoints(np.array([[60.0, 0, 0]]), rvec, tvec, K_TRUE, DIST_TRUE)[0][0, 0]
    u, v = np.rint((origin + x_end) / 2).astype(int)
    patch = image[v - 2 : v + 3, u - 2 : u + 3].reshape(-1, 3)
    assert np.any((patch[:, 2] > 200) & (patch[:, 1] < 80))


def test_cli_fits_the_counter_to_several_table_images(runner, tmp_path, rendered_views) -> None:
    folder, _, (rvec, tvec) = rendered_views
    second = tmp_path / "table_2.png"
    cv2.imwrite(str(second), render_board(*_moved_board(rvec, tvec, -380, 260, 25), seed=98))
    out = tmp_path / "camera.yaml"
    result = runner.invoke(
        app,
        ["calibrate", str(folder), "--table", str(folder / "table.png"), "--table", str(second)]
        + ["--out", str(out)],
    )
    assert result.exit_code == 0, result.output
    assert "table boards fitted together" in result.stdout
    data = yaml.safe_load(out.read_text())
    assert data["table"]["boards"] == 2 and data["table"]["points"] == 2 * BOARD.count
    assert data["table"]["rms_mm"] < 0.2
    camera = cal.load_calibration(out)
    # the origin stays at the first image's board
    assert np.allclose(camera.pixels_to_counter(true_corners(rvec, tvec)[:1]), 0, atol=0.3)


def test_cli_config_sets_how_far_a_table_board_may_tilt(runner, tmp_path, rendered_views) -> None:
    # the same two boards; a config allowing no tilt at all leaves the second one out
    folder, _, (rvec, tvec) = rendered_views
    second = tmp_path / "table_2.png"
    cv2.imwrite(str(second), render_board(*_moved_board(rvec, tvec, -380, 260, 25), seed=98))
    config = tmp_path / "config.yaml"
    config.write_text("calibration:\n  table_plane_deg: 0.0\n")
    out = tmp_path / "camera.yaml"
    result = runner.invoke(
        app,
        ["calibrate", str(folder), "--table", str(folder / "table.png"), "--table", str(second)]
        + ["--out", str(out), "--config", str(config)],
    )
    assert result.exit_code == 0, result.output
    assert "left out of the counter plane" in result.output
    assert yaml.safe_load(out.read_text())["table"]["boards"] == 1


def test_cli_points_with_existing_intrinsics(runner, tmp_path, rendered_views) -> None:
    _, _, (rvec, tvec) = rendered_views
    intrinsics = cal.save_calibration(
        tmp_path / "k.yaml", cal.CameraCalibration(K_TRUE, DIST_TRUE, SIZE)
    )
    pixels, mm = _true_pairs(rvec, tvec, 6, seed=8)
    points = tmp_path / "points.yaml"
    points.write_text(
        yaml.safe_dump(
            {
                "points": [
                    {"pixel": p.tolist(), "mm": m.tolist()} for p, m in zip(pixels, mm, strict=True)
                ]
            }
        )
    )
    out = tmp_path / "camera.yaml"
    result = runner.invoke(
        app,
        [
            "calibrate",
            "--calib",
            str(intrinsics),
            "--points",
            str(points),
            "--world-origin",
            "10,20,0",
            "--out",
            str(out),
        ],
    )
    assert result.exit_code == 0, result.output
    assert "points through the homography" in result.stdout
    camera = cal.load_calibration(out)
    assert np.allclose(camera.pixels_to_counter(pixels), mm - [10, 20], atol=0.05)


@pytest.mark.parametrize(
    ("setup", "message"),
    [
        ("blank", "no 9x6 chessboard found in any of the 3 images"),
        ("few", "found in only 2 of 3 images"),
        ("sizes", "images of different sizes"),
        ("collinear", "collinear"),
        ("nothing", "no calibration images"),
        ("board", "--board '9by6'"),
    ],
)
def test_cli_bad_input_is_one_line_exit_2(runner, tmp_path, rendered_views, setup, message):
    folder, _, _ = rendered_views
    blank = np.full((480, 640, 3), 128, np.uint8)
    args: list[str] = []
    if setup in ("blank", "few", "sizes"):
        views = tmp_path / "views"
        views.mkdir()
        for k in range(3):
            image = blank
            if setup == "few" and k < 2 or setup == "sizes":
                image = cv2.imread(str(folder / f"view{k:02d}.png"))
            if setup == "sizes" and k == 2:
                image = cv2.resize(image, (320, 240))
            cv2.imwrite(str(views / f"v{k}.png"), image)
        args = [str(views)]
    elif setup == "collinear":
        intrinsics = cal.save_calibration(
            tmp_path / "k.yaml", cal.CameraCalibration(K_TRUE, DIST_TRUE, SIZE)
        )
        points = tmp_path / "p.yaml"
        points.write_text(
            yaml.safe_dump(
                {
                    "points": [
                        {"pixel": [10.0 * i, 5.0 * i], "mm": [float(i), 0.0]} for i in range(5)
                    ]
                }
            )
        )
        args = ["--calib", str(intrinsics), "--points", str(points)]
    elif setup == "board":
        args = [str(folder), "--board", "9by6"]
    result = runner.invoke(app, ["calibrate", *args, "--out", str(tmp_path / "o.yaml")])
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert "Traceback" not in result.output
    assert not (tmp_path / "o.yaml").exists()


# --------------------------------------------------------------------------- real views


def test_reproduces_opencv_published_calibration(shared_data) -> None:
    folder = shared_data / "calibration" / "opencv_left"
    if not folder.is_dir():
        pytest.skip(f"{folder} is absent")
    views = cal.collect_views([folder], BOARD)
    fit = cal.calibrate_intrinsics(views, BOARD, fix_aspect=True)
    assert len(fit.used) == 13
    assert fit.K[0, 0] == pytest.approx(535.92, rel=0.005)
    assert fit.K[1, 1] == pytest.approx(535.92, rel=0.005)
    assert abs(fit.K[0, 2] - 342.28) < 2 and abs(fit.K[1, 2] - 235.57) < 2
    assert abs(fit.rms - 0.3926) < 0.02
    # OpenCV's own per-view errors single out left02 the same way
    assert fit.outliers == (str(folder / "left02.jpg"),)


def test_coverage_is_the_share_of_the_image_under_the_boards() -> None:
    w, h = SIZE
    square = np.array([[0, 0], [w / 2, 0], [w / 2, h / 2], [0, h / 2]], float)
    views = [cal.View("a", SIZE, square), cal.View("b", SIZE, square + [w / 2, h / 2])]
    assert cal.image_coverage(views, SIZE) == pytest.approx(0.5, abs=0.01)
    assert cal.image_coverage([cal.View("c", SIZE, None)], SIZE) == 0.0


# --------------------------------------------------------------------------- synth sample

SAMPLE = Path(__file__).resolve().parents[1] / "sample_videos" / "calibration"


def test_committed_calibration_matches_the_sample_camera_truth() -> None:
    truth_path = SAMPLE / "camera_truth.yaml"
    calib_path = SAMPLE.parents[1] / "calib" / "camera.yaml"
    if not truth_path.is_file() or not calib_path.is_file():
        pytest.skip("no rendered sample calibration views or no calib/camera.yaml")
    truth = yaml.safe_load(truth_path.read_text())["camera"]
    camera = cal.load_calibration(calib_path)
    K = np.array(truth["camera_matrix"], float)
    assert np.allclose(np.diag(camera.K)[:2] / np.diag(K)[:2], 1.0, atol=0.01)
    assert np.abs(camera.K[:2, 2] - K[:2, 2]).max() < 2.0
    # counter positions of a pixel grid over the whole image against the true homography
    dist = np.array(truth["distortion_coefficients"], float)
    u, v = np.meshgrid(np.linspace(2, 637, 64), np.linspace(2, 477, 48))
    pixels = np.column_stack([u.ravel(), v.ravel()])
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)
    und = cv2.undistortPoints(pixels.reshape(-1, 1, 2), K, dist, P=K, criteria=criteria)
    true_mm = cv2.perspectiveTransform(
        und.reshape(-1, 1, 2), np.array(truth["homography_px_to_mm"], float)
    ).reshape(-1, 2)
    error = np.linalg.norm(camera.pixels_to_counter(pixels) - true_mm, axis=1)
    # the whole visible counter, out to the far image corners 1.6 m from the board
    # (measured 0.16 mm median, 0.77 mm worst: bench/bench_calibration.py)
    assert np.median(error) < 0.5 and error.max() < 2.0


def test_the_counter_plane_from_depth_is_the_boards_and_ignores_what_stands_on_it() -> None:
    import cv2
    import numpy as np

    from kitchenact_cli.calibration.depth_plane import plane_error, table_from_depth
    from kitchenact_cli.calibration.planes import TableFit
    from kitchenact_cli.errors import CalibrationError
    from tests.test_position import tilted_camera

    camera = tilted_camera()
    R = cv2.Rodrigues(camera.rvec)[0]
    normal, distance = R[:, 2], float(R[:, 2] @ camera.tvec)  # board z into the counter
    ys, xs = np.mgrid[0:480, 0:640]
    rays = np.stack([(xs - camera.K[0, 2]) / camera.K[0, 0], (ys - camera.K[1, 2]) / camera.K[1, 1],
                     np.ones_like(xs, float)], axis=-1)
    z_mm = distance / (rays @ normal)  # depth along the optical axis
    rng = np.random.default_rng(3)
    depths = []
    for _ in range(3):
        depth = (z_mm / 1000.0 + rng.normal(0, 0.001, z_mm.shape)).astype(np.float32)
        depth[200:300, 250:400] -= 0.15  # a box standing on the counter
        depth[:40, :] = np.nan  # no readings
        depths.append(depth)
    fit = table_from_depth(depths, camera.K, camera.dist)
    angle, offset = plane_error(fit, rvec=camera.rvec, tvec=camera.tvec)
    assert angle < 0.1 and offset < 1.0
    assert 0.8 < fit.inliers.mean() < 0.97  # the box's readings are no counter
    # the pixels through its homography land on the true plane
    board = TableFit("board", camera.rvec, camera.tvec, camera.homography, 0.0,
                     np.zeros(1), np.ones(1, bool), np.zeros((0, 2)))
    assert plane_error(fit, board) == pytest.approx((angle, offset))
    with pytest.raises(CalibrationError, match="no plane holds"):
        table_from_depth([rng.uniform(0.5, 2.0, (480, 640)).astype(np.float32)],
                         camera.K, camera.dist)


def test_plane_from_depth_of_a_recording_without_depth_is_one_line_exit_2(runner) -> None:
    from kitchenact_cli.cli import app

    root = Path(__file__).resolve().parents[1]
    video = root / "sample_videos" / "sessions" / "juice.mp4"
    result = runner.invoke(app, ["calibrate", "--calib", str(root / "calib" / "camera.yaml"),
                                 "--plane-from-depth", str(video), "--out", "x.yaml"])
    assert result.exit_code == 2
    assert "no depth registered to the colour image" in result.output
    assert "Traceback" not in result.output
    both = runner.invoke(app, ["calibrate", "--calib", str(root / "calib" / "camera.yaml"),
                               "--plane-from-depth", str(video), "--points", "p.yaml"])
    assert both.exit_code == 2 and "pass one" in both.output


def test_a_point_far_outside_the_field_does_not_fold_into_the_image() -> None:
    # a lens with a negative k2: its polynomial turns over past the image corners, and
    # cv2.projectPoints puts a point far to the side (a hand resting beside the counter)
    # into the image
    K = np.array([[501.7, 0.0, 327.5], [0.0, 502.1, 232.6], [0.0, 0.0, 1.0]])
    dist = np.array([0.0421, -0.0771, 0.0, 0.0, 0.0])
    camera = cal.CameraCalibration(K, dist, (640, 480))
    beside = np.array([[-0.315, 0.578, 0.32]])  # m, camera frame
    folded, _ = cv2.projectPoints(beside, np.zeros(3), np.zeros(3), K, dist)
    u, v = folded.reshape(2)
    assert 0 <= u < 640 and 0 <= v < 480  # the polynomial's answer: inside
    seen = np.array([[0.05, -0.03, 0.8], [-0.2, 0.1, 0.5]])
    pixels = camera.camera_to_pixels(np.vstack([beside, seen, [[0.0, 0.0, -1.0]]]))
    assert np.isnan(pixels[0]).all() and np.isnan(pixels[3]).all()  # beside, behind
    expected, _ = cv2.projectPoints(seen, np.zeros(3), np.zeros(3), K, dist)
    np.testing.assert_allclose(pixels[1:3], expected.reshape(-1, 2))
    # an image corner's own ray is still in the field
    corner = camera.rays([[0.0, 0.0]])
    np.testing.assert_allclose(camera.camera_to_pixels(corner), [[0.0, 0.0]], atol=1e-6)


def test_a_tf_hand_beside_the_counter_is_not_in_view() -> None:
    from kitchenact_cli.records import HandPosition
    from kitchenact_cli.state.arms import hand_in_view

    K = np.array([[501.7, 0.0, 327.5], [0.0, 502.1, 232.6], [0.0, 0.0, 1.0]])
    camera = cal.CameraCalibration(K, np.array([0.0421, -0.0771, 0.0, 0.0, 0.0]), (640, 480))
    beside = HandPosition("left_hand", (-0.315, 0.578, 0.32))
    over = HandPosition("right_hand", (0.05, 0.02, 0.7))
    assert not hand_in_view([beside], camera)
    assert hand_in_view([beside, over], camera)
    assert not hand_in_view([], camera)
