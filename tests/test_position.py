from dataclasses import replace

import numpy as np
import pytest

from kitchenact_cli.calibration import CameraCalibration
from kitchenact_cli.config import EnrollConfig, PositionConfig
from kitchenact_cli.vision.position import (
    Placing,
    at_height,
    centre_height,
    footprint,
    footprint_at_height,
    footprint_from_depth,
    footprints,
)

FLAT = EnrollConfig().flat_tolerance


@pytest.fixture
def tilted() -> CameraCalibration:
    return tilted_camera()


def tilted_camera() -> CameraCalibration:
    """A camera 1 m above the counter, tilted 30 degrees, board frame z into the counter."""
    import cv2

    centre = np.array([0.0, -350.0, -1000.0])  # above the counter: up is -z (board frame)
    forward = -centre / np.linalg.norm(centre)  # looking at the origin, 19 deg off vertical
    right = np.cross(forward, [0.0, 0.0, -1.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    R = np.vstack([right, down, forward])  # board -> camera
    rvec = cv2.Rodrigues(R)[0].ravel()
    tvec = -R @ centre
    K = np.array([[525.0, 0, 320], [0, 525.0, 240], [0, 0, 1]])
    H = np.linalg.inv(K @ np.column_stack([R[:, 0], R[:, 1], tvec]))
    return CameraCalibration(K=K, dist=np.zeros(5), size=(640, 480), homography=H / H[2, 2],
                             rvec=rvec, tvec=tvec)


def project(calibration: CameraCalibration, xyz_up: np.ndarray) -> np.ndarray:
    import cv2

    board = xyz_up * np.array([1, 1, -1.0])  # height up is -z in the board frame
    px, _ = cv2.projectPoints(board, calibration.rvec, calibration.tvec, calibration.K,
                              calibration.dist)
    return px.reshape(-1, 2)


def test_rays_meet_the_plane_at_the_right_height(tilted) -> None:
    points = np.array([[100.0, 50.0, 0.0], [-80.0, 120.0, 120.0], [10.0, -30.0, 240.0]])
    for point in points:
        px = project(tilted, point[None])
        assert at_height(tilted, px, point[2])[0] == pytest.approx(point[:2], abs=1e-6)


def seen(calibration: CameraCalibration) -> tuple[float, float]:
    """The counter point at the image centre."""
    x, y = at_height(calibration, [[320.0, 240.0]], 0.0)[0]
    return float(x), float(y)


def test_tall_object_is_placed_where_it_stands_not_where_the_homography_says(tilted) -> None:
    # the visible surface of a 200 mm box: its centre at mid-height
    cx, cy = seen(tilted)
    centroid = tuple(project(tilted, np.array([[cx, cy, 100.0]]))[0])
    flat = footprint_at_height(tilted, centroid, 0.0)
    placed = footprint_at_height(tilted, centroid, 200.0)
    assert np.hypot(flat[0] - cx, flat[1] - cy) > 25  # the seed's plain centroid
    assert placed == pytest.approx((cx, cy), abs=1e-6)


def test_centre_height_is_where_the_centroids_rays_pass_above_the_footprints(tilted) -> None:
    # a bowl: its visible centre near the rim, 45 of its 62 mm, seen at five places
    rng = np.random.default_rng(3)
    footprints = rng.uniform(-150, 150, (5, 2))
    centroids = project(tilted, np.column_stack([footprints, np.full(5, 45.0)]))
    centroids += rng.normal(0, 0.3, centroids.shape)  # the views' centroids are not exact
    assert centre_height(tilted, centroids, footprints) == pytest.approx(45.0, abs=3.0)
    # run then places it where it stands; half its height would put it off
    cx, cy = seen(tilted)
    centroid = tuple(project(tilted, np.array([[cx, cy, 45.0]]))[0])
    assert footprint_at_height(tilted, centroid, 62.0, 45.0) == pytest.approx((cx, cy), abs=1e-6)
    half = footprint_at_height(tilted, centroid, 62.0)
    assert np.hypot(half[0] - cx, half[1] - cy) > 4
    # a measured centre height places even an object missing from heights.yaml
    assert footprint_at_height(tilted, centroid, 0.0, 45.0) == pytest.approx((cx, cy), abs=1e-6)


def test_depth_top_face_gives_the_footprint_and_glass_falls_back(tilted) -> None:
    height, width = 480, 640
    depth = np.full((height, width), np.nan, np.float32)
    mask = np.zeros((height, width), bool)
    # a 200 mm tall box: its top face (60 x 60 mm) seen at known depths
    cx, cy = seen(tilted)
    xs, ys = np.meshgrid(np.linspace(cx - 30, cx + 30, 30), np.linspace(cy - 30, cy + 30, 30))
    top = np.column_stack([xs.ravel(), ys.ravel(), np.full(xs.size, 200.0)])
    px = np.round(project(tilted, top)).astype(int)
    assert (px >= 0).all() and (px[:, 0] < width).all() and (px[:, 1] < height).all()
    camera = (top * np.array([1, 1, -1.0])) @ __import__("cv2").Rodrigues(tilted.rvec)[0].T \
        + tilted.tvec
    depth[px[:, 1], px[:, 0]] = camera[:, 2] / 1000.0
    # the region: the box's outline in the image (its top and the sides in view)
    square = np.array([[-30.0, -30.0], [30.0, -30.0], [30.0, 30.0], [-30.0, 30.0]])
    mask = _upright(tilted, np.array([cx, cy]) + square, 200.0)
    mask[px[:, 1], px[:, 0]] = True
    # pixels are whole: each reading sits up to half a pixel (about 1.5 mm) off its ray
    assert footprint_from_depth(tilted, mask, depth) == pytest.approx((cx, cy), abs=3.0)
    # the same pixels reading something 500 mm up (a hand, a carried box, a neighbour's
    # readings): their footprint is not inside the region, so depth does not agree
    lifted = tilted.counter_to_camera(at_height(tilted, px.astype(np.float64), 500.0), 500.0)
    high = depth.copy()
    high[px[:, 1], px[:, 0]] = lifted[:, 2]  # m
    assert footprint_from_depth(tilted, mask, high) is None
    # the readings counted against the config's least: too few of them, no estimate
    few = PositionConfig(min_depth_points=int(mask.sum()) + 1)
    assert footprint_from_depth(tilted, mask, depth, few) is None
    # a glass: depth sees the counter through it, so no estimate from depth
    behind = at_height(tilted, px.astype(np.float64), 0.0)
    counter = tilted.counter_to_camera(behind, 0.0)  # m
    depth[px[:, 1], px[:, 0]] = counter[:, 2]
    assert footprint_from_depth(tilted, mask, depth) is None


def test_a_whole_region_is_placed_by_its_centre_height_a_piece_by_depth(tilted) -> None:
    height, width = 480, 640
    cx, cy = seen(tilted)
    # a 200 mm box whose depth readings of its top face (60 x 60 mm) lie 8 mm to one side,
    # as a Kinect's do where they drop out along the face's edges
    xs, ys = np.meshgrid(np.linspace(cx - 22, cx + 38, 30), np.linspace(cy - 30, cy + 30, 30))
    top = np.column_stack([xs.ravel(), ys.ravel(), np.full(xs.size, 200.0)])
    px = np.round(project(tilted, top)).astype(int)
    camera = (top * np.array([1, 1, -1.0])) @ __import__("cv2").Rodrigues(tilted.rvec)[0].T \
        + tilted.tvec
    depth = np.full((height, width), np.nan, np.float32)
    depth[px[:, 1], px[:, 0]] = camera[:, 2] / 1000.0
    square = np.array([[-30.0, -30.0], [30.0, -30.0], [30.0, 30.0], [-30.0, 30.0]])
    mask = _upright(tilted, np.array([cx, cy]) + square, 200.0)
    mask[px[:, 1], px[:, 0]] = True
    by_depth = footprint_from_depth(tilted, mask, depth)
    assert by_depth is not None and by_depth[0] - cx == pytest.approx(8.0, abs=3.0)
    # the whole box in view: its centroid lies on the ray through its visible centre
    centroid = tuple(project(tilted, np.array([[cx, cy, 110.0]]))[0])
    whole = footprint(tilted, mask, centroid, 200.0, centre_height_mm=110.0, depth_m=depth,
                      shown_share=0.9)
    assert whole == pytest.approx((cx, cy), abs=1e-6)
    # a piece of it (a third of its area): the centroid is not the box's, depth places it
    piece = footprint(tilted, mask, centroid, 200.0, centre_height_mm=110.0, depth_m=depth,
                      shown_share=0.35)
    assert piece == pytest.approx(by_depth)
    # no measured centre height: depth, which beats half the height
    assert footprint(tilted, mask, centroid, 200.0, depth_m=depth, shown_share=0.9) == \
        pytest.approx(by_depth)
    # without depth the height model, whatever the share
    assert footprint(tilted, mask, centroid, 200.0, centre_height_mm=110.0,
                     shown_share=0.35) == pytest.approx((cx, cy), abs=1e-6)
    # a centre height measured from the views' outlines (not --positions): depth first,
    # unless position.views_centre_before_depth; without depth that height places it
    measured = [Placing(mask, centroid, 200.0, 110.0, 0.9, centre_from_views=True)]
    assert footprints(tilted, measured, depth)[0] == pytest.approx(by_depth)
    before = PositionConfig(views_centre_before_depth=True)
    assert footprints(tilted, measured, depth, before)[0] == pytest.approx((cx, cy), abs=1e-6)
    assert footprints(tilted, measured)[0] == pytest.approx((cx, cy), abs=1e-6)


def test_a_states_regions_placed_at_once_stand_where_each_stands(tilted) -> None:
    # objects of different heights (one flat, one with a measured centre height) standing
    # at known places: placed in one go, each is where it stands
    rng = np.random.default_rng(5)
    standing = rng.uniform(-150, 150, (4, 2))
    heights = [0.0, 62.0, 200.0, 95.0]
    centres = [None, 45.0, None, 60.0]
    seen_at = [0.0, 45.0, 100.0, 60.0]  # the flat one at the counter, else the centre
    centroids = project(tilted, np.column_stack([standing, seen_at]))
    mask = np.zeros((480, 640), bool)
    placed = footprints(tilted, [Placing(mask, tuple(c), h, centre_height_mm=m)
                                 for c, h, m in zip(centroids, heights, centres, strict=True)])
    assert np.allclose(placed, standing, atol=1e-6)
    # and as each alone
    for centroid, height, centre, xy in zip(centroids, heights, centres, placed, strict=True):
        assert footprint_at_height(tilted, tuple(centroid), height, centre) == \
            pytest.approx(xy, abs=1e-9)


def _upright(calibration: CameraCalibration, footprint_xy: np.ndarray,
             height_mm: float) -> np.ndarray:
    """The mask of an upright prism over a footprint outline (counter mm), 0 to height_mm."""
    import cv2

    mask = np.zeros((480, 640), np.uint8)
    for z in np.linspace(0.0, height_mm, 40):
        ring = np.column_stack([footprint_xy, np.full(len(footprint_xy), z)])
        cv2.fillPoly(mask, [np.round(project(calibration, ring)).astype(np.int32)], 1)
    return mask.astype(bool)


def test_an_upright_objects_height_and_footprint_come_from_its_outline(tilted) -> None:
    from kitchenact_cli.vision.position import measure_view_height

    angles = np.linspace(0.0, 2 * np.pi, 120, endpoint=False)
    circle = np.column_stack([np.cos(angles), np.sin(angles)])
    square = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    cx, cy = seen(tilted)
    for outline, (dx, dy, size, height) in (
        (circle, (0.0, 0.0, 40.0, 100.0)), (circle, (-150.0, 60.0, 30.0, 220.0)),
        (square, (120.0, -40.0, 35.0, 150.0)), (circle, (60.0, 90.0, 120.0, 0.0)),
    ):
        centre = np.array([cx + dx, cy + dy])
        found = measure_view_height(tilted, _upright(tilted, centre + size * outline, height),
                                    flat_tolerance=FLAT)
        assert found is not None
        assert found.height_mm == pytest.approx(height, abs=0.04 * height + 3.0)
        assert found.footprint_mm == pytest.approx(tuple(centre), abs=3.0)
    # a long box seen along its length breaks the assumption (as deep as wide): too tall
    box = np.array([[-20.0, -90.0], [20.0, -90.0], [20.0, 90.0], [-20.0, 90.0]])
    found = measure_view_height(tilted, _upright(tilted, np.array([cx, cy]) + box, 100.0),
                                flat_tolerance=FLAT)
    assert found is not None and abs(found.height_mm - 100.0) > 20.0
    # turned across the line of sight its outline is deeper across than along: it is
    # not measured (before, read as flat: 0 mm), while a flat disc there still reads 0
    nadir = tilted.camera_to_counter([[0.0, 0.0, 0.0]])[0][:2]
    along = (np.array([cx, cy]) - nadir) / np.linalg.norm(np.array([cx, cy]) - nadir)
    across = np.array([-along[1], along[0]])
    turned = box @ np.array([along, across])  # its 40 mm along the line of sight
    for height in (60.0, 150.0):
        assert measure_view_height(tilted, _upright(tilted, np.array([cx, cy]) + turned,
                                                    height), flat_tolerance=FLAT) is None
    flat = measure_view_height(tilted, _upright(tilted, np.array([cx, cy]) + 80 * circle, 0.0),
                               flat_tolerance=FLAT)
    assert flat is not None and flat.height_mm < 3.0
    # no counter pose, no measurement
    from dataclasses import replace

    assert measure_view_height(replace(tilted, rvec=None, tvec=None),
                               _upright(tilted, centre + 30 * circle, 80.0),
                               flat_tolerance=FLAT) is None


def _views_of(calibration: CameraCalibration, footprints_mm: list[np.ndarray],
              height_mm: float) -> list:
    """Enrolled views of a red prism on a grey counter, one per footprint."""
    from pathlib import Path

    from kitchenact_cli.vision.enroll import EnrolledView

    background = np.full((480, 640, 3), 128, np.uint8)
    views = []
    for index, foot in enumerate(footprints_mm):
        mask = _upright(calibration, foot, height_mm)
        image = background.copy()
        image[mask] = (40, 40, 200)
        views.append(EnrolledView("box", Path(f"view_{index}.png"), image, mask, None))
    return views


def _tin_and_places(calibration: CameraCalibration) -> tuple[np.ndarray, list[np.ndarray]]:
    """A tin's round footprint (35 mm radius, counter mm about its centre) and five places
    around the one the camera sees (the views' places)."""
    cx, cy = seen(calibration)
    angles = np.linspace(0.0, 2 * np.pi, 120, endpoint=False)
    tin = 35.0 * np.column_stack([np.cos(angles), np.sin(angles)])
    places = [np.array([cx + dx, cy + dy]) for dx, dy in
              ((-120.0, 0.0), (0.0, 80.0), (120.0, 20.0), (60.0, -90.0), (-60.0, 120.0))]
    return tin, places


def _turned(places: list[np.ndarray], footprint: np.ndarray) -> list[np.ndarray]:
    """A footprint (counter mm about its centre) at each place, turned differently."""
    return [p + footprint @ np.array([[np.cos(t), np.sin(t)], [-np.sin(t), np.cos(t)]])
            for p, t in zip(places, (0.2, 0.5, 0.9, 1.3, 2.6))]


def test_views_read_alone_that_disagree_give_a_rough_height_the_median_of_those_measured(
    tilted,
) -> None:
    from kitchenact_cli.vision.enroll import measure_height
    from kitchenact_cli.vision.position import measure_view_height

    config = EnrollConfig(height_fit_together=False)
    tin, places = _tin_and_places(tilted)
    # a tin: its views agree, the centre height comes from their footprints
    views = _views_of(tilted, [p + tin for p in places], 150.0)
    agreed = measure_height(views, tilted, config)
    assert agreed is not None and not agreed.rough
    assert agreed.height_mm == pytest.approx(150.0, abs=9.0)
    assert agreed.centre_height_mm is not None
    # a long box turned differently in each view: along the line of sight it reads too tall,
    # across it not at all, so fewer than height_min_views agree
    def measured_views(views: list) -> list[float]:
        each = [measure_view_height(tilted, v.standing, flat_tolerance=config.flat_tolerance)
                for v in views]
        return [m.height_mm for m in each if m is not None]

    box = np.array([[-30.0, -75.0], [30.0, -75.0], [30.0, 75.0], [-30.0, 75.0]])
    views = _views_of(tilted, _turned(places, box), 150.0)
    heights = measured_views(views)
    assert len(heights) >= config.height_min_views
    rough = measure_height(views, tilted, config)
    assert rough is not None and rough.rough and rough.centre_height_mm is None
    assert rough.views < config.height_min_views
    assert rough.height_mm == pytest.approx(float(np.median(heights)))
    assert rough.spread_mm == pytest.approx(max(abs(h - rough.height_mm) for h in heights))
    # off, or with too few views measured, it is left unmeasured
    assert measure_height(views, tilted, replace(config, height_rough=False)) is None
    assert measure_height(views[:2], tilted, config) is None
    # a spoon, long and low: its views along its length read tall, one across it shows it
    spoon = np.array([[-15.0, -95.0], [15.0, -95.0], [15.0, 95.0], [-15.0, 95.0]])
    views = _views_of(tilted, _turned(places, spoon), 6.0)
    assert len(measured_views(views)) >= config.height_min_views
    assert max(measured_views(views)) > 30.0
    assert measure_height(views, tilted, config) is None
    loose = measure_height(views, tilted, replace(config, height_rough_across=100.0))
    assert loose is not None and loose.rough and loose.height_mm > 30.0


def test_views_fitted_together_tell_a_long_box_from_a_tall_one(tilted) -> None:
    """Read alone, a long box turned along the line of sight reads too tall and turned
    across it is not measured; one upright object fitted to all its views at once has its
    height, its footprint's shape and where it stood in each view."""
    from kitchenact_cli.vision.enroll import measure_height
    from kitchenact_cli.vision.position import outline_on_counter
    from kitchenact_cli.vision.upright import fit_upright

    config = EnrollConfig()
    assert config.height_fit_together
    tin, places = _tin_and_places(tilted)
    box = np.array([[-30.0, -75.0], [30.0, -75.0], [30.0, 75.0], [-30.0, 75.0]])
    for outline, height, shape, sizes in ((box, 150.0, "rectangle", (75.0, 30.0)),
                                          (box, 60.0, "rectangle", (75.0, 30.0)),
                                          (tin, 150.0, "circle", (35.0,))):
        feet = _turned(places, outline)
        views = _views_of(tilted, feet, height)
        fitted = fit_upright([outline_on_counter(tilted, v.standing) for v in views], config)
        assert fitted is not None and fitted.shape == shape
        assert fitted.height_mm == pytest.approx(height, abs=4.0)
        assert fitted.half_sizes_mm == pytest.approx(sizes, abs=3.0)
        assert np.allclose(fitted.footprints_mm, [f.mean(axis=0) for f in feet], atol=3.0)
        assert max(abs(h - height) for h in fitted.view_heights_mm) < 8.0
        measured = measure_height(views, tilted, config)
        assert measured is not None and not measured.rough
        assert measured.height_mm == pytest.approx(fitted.height_mm)
        assert measured.centre_height_mm is not None and measured.views == len(views)
    # read alone, the same box is rough and far off
    alone = measure_height(_views_of(tilted, _turned(places, box), 150.0), tilted,
                           replace(config, height_fit_together=False))
    assert alone is not None and alone.rough and abs(alone.height_mm - 150.0) > 20.0
    # a spoon, long and low, reads low; a flat disc flat
    spoon = np.array([[-15.0, -95.0], [15.0, -95.0], [15.0, 95.0], [-15.0, 95.0]])
    low = measure_height(_views_of(tilted, _turned(places, spoon), 6.0), tilted, config)
    assert low is not None and low.height_mm < 12.0
    disc = measure_height(_views_of(tilted, [p + 3.0 * tin for p in places], 0.0), tilted,
                          config)
    assert disc is not None and disc.height_mm < 4.0
    # fewer outlines than height_min_views: nothing to fit
    views = _views_of(tilted, _turned(places, box), 150.0)[:2]
    assert fit_upright([outline_on_counter(tilted, v.standing) for v in views], config) is None
    assert measure_height(views, tilted, config) is None


def test_heights_are_read_without_the_objects_own_shadow_where_it_was_told_apart(
    tilted,
) -> None:
    """A tin's views whose regions carry its shadow on the counter read it too short or
    not at all (the shadow moves the outline's near or far edge); read on the regions
    without it (``EnrolledView.body``) they give its height. ``shadow_apart`` says which."""
    from pathlib import Path

    import cv2

    from kitchenact_cli.vision.enroll import EnrolledView, measure_height, shadow_apart

    config = EnrollConfig()
    tin, places = _tin_and_places(tilted)
    # the shadow of a low lamp: the tin's footprint drawn out 140 mm along the counter
    cast = np.array([-140.0, -60.0])
    views = []
    for index, place in enumerate(places):
        body = _upright(tilted, place + tin, 150.0)
        both = np.concatenate([place + tin, place + tin + cast]).astype(np.float32)
        shadow = _upright(tilted, cv2.convexHull(both).reshape(-1, 2).astype(np.float64), 0.0)
        views.append(EnrolledView("tin", Path(f"view_{index}.png"), None, body | shadow,
                                  None, body))
    assert shadow_apart(views, config.shadow_apart_share)
    apart = measure_height(views, tilted, config)
    assert apart is not None and apart.height_mm == pytest.approx(150.0, abs=9.0)
    whole = [replace(v, body=None) for v in views]
    assert not shadow_apart(whole, config.shadow_apart_share)
    with_shadow = measure_height(whole, tilted, config)
    assert with_shadow is None or abs(with_shadow.height_mm - 150.0) > 30.0
