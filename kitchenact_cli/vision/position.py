"""Where an object stands on the counter, in mm.

The homography assumes a flat object: for a tall box seen by a tilted camera, the visible
centroid lies tens of mm from where the box stands. Estimates:

1. depth: the region's 3-D points; the highest quarter of them (the top face, straight
   above the footprint) projected down onto the counter;
2. the object's height: the centroid's viewing ray met with the plane at the height where
   the centre of its visible surface lies, measured at enrollment (``centre_height_mm``),
   else half the object's height (heights.yaml);
3. the thesis' plain centroid through the homography (flat objects, or no counter pose).

:func:`footprint` takes 2 with a measured centre height for a region that shows the whole
object, else 1 where there is depth, else 2 or 3.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.calibration import CameraCalibration
from kitchenact_cli.config import PositionConfig
from kitchenact_cli.vision.geometry import median, quantile


def footprint(
    calibration: CameraCalibration,
    mask: npt.NDArray[np.bool_],
    centroid_px: tuple[float, float],
    height_mm: float,
    centre_height_mm: float | None = None,
    depth_m: npt.NDArray[np.float32] | None = None,
    shown_share: float | None = None,
    config: PositionConfig | None = None,
) -> tuple[float, float]:
    """Footprint centre (counter mm) of a region, by the best estimate it has.

    The measured centre height places a region that shows the whole object within a few
    mm, depth's top points 5-12 mm off (a Kinect's readings drop out unevenly along a near
    surface's edges, and the top quarter takes in the upper band of the side facing the
    camera); a piece of the object (a white carton found in part) moves the centroid, not
    its 3-D points.

    Args:
        calibration: camera and counter pose.
        mask: ``bool`` (h, w) region.
        centroid_px: the region's centroid, raw px.
        height_mm: the object's height (0: flat or not known).
        centre_height_mm: the height of its visible centre, measured at enrollment.
        depth_m: registered depth (m) of the frame, or ``None``.
        shown_share: the region's area over the object's in its enrolled views
            (``position.whole_share``), ``None`` when not known.
        config: the depth tests and the whole-object share; None: the defaults.
    """
    return footprints(calibration, [Placing(mask, centroid_px, height_mm, centre_height_mm,
                                            shown_share)], depth_m, config)[0]


@dataclass(frozen=True, slots=True)
class Placing:
    """What :func:`footprints` places one region by (the arguments of :func:`footprint`)."""

    mask: npt.NDArray[np.bool_]
    centroid_px: tuple[float, float]
    height_mm: float
    centre_height_mm: float | None = None
    shown_share: float | None = None
    # the centre height was measured from the enrolled views' outlines, not --positions
    centre_from_views: bool = False


def footprints(
    calibration: CameraCalibration,
    placings: Sequence[Placing],
    depth_m: npt.NDArray[np.float32] | None = None,
    config: PositionConfig | None = None,
) -> list[tuple[float, float]]:
    """:func:`footprint` of each of a frame's regions; those placed by their height in one
    go (the rays' undistortion and the counter transform cost per call, not per point)."""
    config = config or PositionConfig()
    out: list[tuple[float, float] | None] = [None] * len(placings)
    by_height: list[int] = []
    for index, placing in enumerate(placings):
        whole = (placing.centre_height_mm is not None and placing.shown_share is not None
                 and placing.shown_share >= config.whole_share
                 and (config.views_centre_before_depth or not placing.centre_from_views))
        if depth_m is not None and not whole:
            out[index] = footprint_from_depth(calibration, placing.mask, depth_m, config)
        if out[index] is None:
            by_height.append(index)
    placed = iter(footprints_at_height(
        calibration, [placings[i].centroid_px for i in by_height],
        [placings[i].height_mm for i in by_height],
        [placings[i].centre_height_mm for i in by_height]))
    return [next(placed) if xy is None else xy for xy in out]


def footprint_from_depth(
    calibration: CameraCalibration,
    mask: npt.NDArray[np.bool_],
    depth_m: npt.NDArray[np.float32],
    config: PositionConfig | None = None,
) -> tuple[float, float] | None:
    """Footprint centre (counter mm) from the region's depth, or ``None`` without readings
    or where depth does not agree with the colour region: an upright object's footprint
    centre, seen on the counter, lies inside its outline (the region's convex hull), so
    a footprint from depth outside it comes from readings that are not this object's (the
    counter seen past an edge, a neighbour's, a registration off by a few pixels).

    Args:
        calibration: camera and counter pose.
        mask: ``bool`` (h, w) region in the colour image.
        depth_m: depth registered to the colour image (m), ``float32`` (h, w), NaN = none.
        config: how many readings are needed (``min_depth_points``), the share of the
            highest points taken as the top face (``top_share``) and how high the top must
            be (``min_top_mm``); None: the defaults.
    """
    config = config or PositionConfig()
    if depth_m.shape != mask.shape or calibration.rvec is None:
        return None
    # the mask's pixels found in its box: np.nonzero over a whole frame costs far more
    x0, y0, w, h = cv2.boundingRect(mask.view(np.uint8))
    ys, xs = np.nonzero(mask[y0 : y0 + h, x0 : x0 + w])
    ys, xs = ys + y0, xs + x0
    z = depth_m[ys, xs].astype(np.float64)
    valid = np.isfinite(z) & (z > 0)
    if valid.sum() < config.min_depth_points:
        return None
    rays = calibration.rays(np.column_stack([xs[valid], ys[valid]]))
    points = rays / rays[:, 2:3] * z[valid, None]  # depth is along the optical axis
    counter = calibration.camera_to_counter(points)
    cut = quantile(counter[:, 2], 1.0 - config.top_share)
    if cut < config.min_top_mm:
        return None  # depth sees through it (glass) or only the counter around it
    top = counter[counter[:, 2] >= cut]
    foot = median(top[:, 0]), median(top[:, 1])
    seen_at = calibration.counter_to_pixels([foot])[0]
    hull = cv2.convexHull(np.column_stack([xs, ys]).astype(np.int32))
    if cv2.pointPolygonTest(hull, (float(seen_at[0]), float(seen_at[1])), False) < 0:
        return None
    return foot


# The planes met by at_height, by calibration and height: a state positions each of its
# objects at one of a few heights, so each plane is worked out once. The entry holds its
# calibration, so the id in the key cannot be reused while it is kept.
_PLANES: dict[
    tuple[int, float],
    tuple[CameraCalibration, npt.NDArray[np.float64], npt.NDArray[np.float64]],
] = {}
_MAX_PLANES = 64


def _plane(
    calibration: CameraCalibration, height_mm: float
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """A point (camera frame) of the plane ``height_mm`` above the counter, and its unit
    normal."""
    key = (id(calibration), float(height_mm))
    entry = _PLANES.get(key)
    if entry is not None and entry[0] is calibration:
        return entry[1], entry[2]
    origin = calibration.counter_to_camera([[0.0, 0.0]], height_mm)[0]
    normal = calibration.counter_to_camera([[0.0, 0.0]], height_mm + 1.0)[0] - origin
    normal /= np.linalg.norm(normal)
    if len(_PLANES) >= _MAX_PLANES:
        _PLANES.clear()
    _PLANES[key] = (calibration, origin, normal)
    return origin, normal


def at_height(
    calibration: CameraCalibration, pixels: npt.ArrayLike, height_mm: float
) -> npt.NDArray[np.float64]:
    """Counter mm (n, 2) where the rays of raw pixels (n, 2) meet the plane ``height_mm``
    above the counter."""
    origin, normal = _plane(calibration, height_mm)
    rays = calibration.rays(pixels)
    points = rays * (float(normal @ origin) / (rays @ normal))[:, None]
    return calibration.camera_to_counter(points)[:, :2]


def footprint_at_height(
    calibration: CameraCalibration,
    centroid_px: tuple[float, float],
    height_mm: float,
    centre_height_mm: float | None = None,
) -> tuple[float, float]:
    """Footprint centre (counter mm) of an upright object of known height.

    The centroid's ray met with the plane at the height where the centre of the visible
    surface lies: the object's measured ``centre_height_mm`` (:func:`centre_height`), else
    half its height. (Halfway between the outline's nearest base point and farthest top
    point is exact for a clean cylinder, but a neighbour's pixels in the region throw it
    off by tens of mm; the centroid is robust to them.) Flat objects, or a calibration
    without the counter's pose, use the plain centroid.
    """
    return footprints_at_height(calibration, [centroid_px], [height_mm], [centre_height_mm])[0]


def footprints_at_height(
    calibration: CameraCalibration,
    centroids_px: Sequence[tuple[float, float]],
    heights_mm: Sequence[float],
    centre_heights_mm: Sequence[float | None],
) -> list[tuple[float, float]]:
    """:func:`footprint_at_height` of several regions, each plane's points in one go."""
    out: list[tuple[float, float]] = [(0.0, 0.0)] * len(centroids_px)
    flat, raised, planes = [], [], []
    for index, (height, centre) in enumerate(zip(heights_mm, centre_heights_mm, strict=True)):
        if calibration.rvec is None or (height <= 0 and centre is None):
            flat.append(index)
        else:
            raised.append(index)
            planes.append(_plane(calibration, height / 2.0 if centre is None else centre))
    if flat:
        xy = calibration.pixels_to_counter([centroids_px[i] for i in flat])
        for index, (x, y) in zip(flat, xy, strict=True):
            out[index] = (float(x), float(y))
    if raised:
        # every ray met with its own plane: one undistortion and one transform for all
        origins = np.array([origin for origin, _ in planes])
        normals = np.array([normal for _, normal in planes])
        rays = calibration.rays([centroids_px[i] for i in raised])
        scale = np.einsum("ij,ij->i", normals, origins) / np.einsum("ij,ij->i", rays, normals)
        xy = calibration.camera_to_counter(rays * scale[:, None])[:, :2]
        for index, (x, y) in zip(raised, xy, strict=True):
            out[index] = (float(x), float(y))
    return out


def centre_height(
    calibration: CameraCalibration,
    centroids_px: npt.ArrayLike,
    footprints_mm: npt.ArrayLike,
) -> float:
    """The height (mm) at which the visible centroid's ray passes above the footprint.

    A shape's visible centre is not at half its height: a bowl's lies near its rim, a
    bottle's below the middle, and perspective lifts a tall box's. From views whose
    footprint centres are known, each centroid's ray is met, in the least-squares sense,
    with the vertical line above its footprint; the median of those heights is returned.

    Args:
        calibration: camera and counter pose.
        centroids_px: the views' region centroids, raw pixels ``(n, 2)``.
        footprints_mm: where the object stood in each view, counter mm ``(n, 2)``.
    """
    centroids = np.asarray(centroids_px, np.float64).reshape(-1, 2)
    footprints = np.asarray(footprints_mm, np.float64).reshape(-1, 2)
    # along one ray the counter position is linear in the height
    base = at_height(calibration, centroids, 0.0)
    step = at_height(calibration, centroids, 1.0) - base
    heights = np.einsum("ij,ij->i", footprints - base, step) / np.einsum("ij,ij->i", step, step)
    return float(max(np.median(heights), 0.0))


@dataclass(frozen=True, slots=True)
class ViewHeight:
    """An upright object's height and footprint centre measured from one view's mask.

    Attributes:
        height_mm: the object's height above the counter.
        footprint_mm: its footprint centre, counter mm.
    """

    height_mm: float
    footprint_mm: tuple[float, float]


def measure_view_height(
    calibration: CameraCalibration, mask: npt.NDArray[np.bool_], *, flat_tolerance: float
) -> ViewHeight | None:
    """Height and footprint centre of an upright object alone on the counter, from its mask.

    Every outline pixel's ray is met with the counter. On the counter, the image of the
    vertical through a place runs straight away from the nadir (the point under the
    camera), and a point ``h`` above the counter lands ``k = Hc / (Hc - h)`` times as far
    from it as the point under it (``Hc``: the camera's height). So the outline's point
    nearest the nadir is the footprint's near edge (at ``d - r``, on the counter), its
    farthest the top's far edge (at ``(d + r) k``), and its width across the line of sight
    the top's (``2 r k``). Assumed: the footprint is as deep along the line of sight as it
    is wide across it (round, square, or a box turned differently in each view, the
    views' median then evening it out), and the top is no narrower than the base. Then
    ``k = (far - width) / near``. A flat object gives ``k = 1``; ``k`` below 1 by more
    than ``flat_tolerance`` (the outline deeper along the line of sight than across it: a
    long box turned across, a mug's handle) breaks the assumption, not a height of 0.

    Returns:
        ``None`` without the counter's pose, for an empty mask, when the object stands
        over the point under the camera (its outline reaches the nadir: no near edge on
        the counter to read), or when the outline breaks the assumption. Near the nadir
        (a near edge closer than the outline is wide) a footprint not quite as deep as
        wide moves ``k`` by its mismatch over ``near``: such views are measured, but read
        hundreds of mm off (second look 123's cereal box, 673-752 mm against 280).
    """
    outline = outline_on_counter(calibration, mask)
    return None if outline is None else height_from_outline(outline, flat_tolerance)


def height_from_outline(outline: CounterOutline, flat_tolerance: float) -> ViewHeight | None:
    """:func:`measure_view_height` of an outline already met with the counter."""
    nadir, along, across = outline.nadir, outline.along, outline.across
    radial, sideways = outline.radial, outline.sideways
    near, far, width = float(radial.min()), float(radial.max()), outline.width
    if near <= 0.0:
        return None
    k = (far - width) / near
    if k < 1.0 - flat_tolerance:
        return None
    k = max(k, 1.0)
    top_centre = nadir + along * (far - width / 2.0) + across * float(
        (sideways.max() + sideways.min()) / 2.0)
    foot = nadir + (top_centre - nadir) / k
    return ViewHeight(outline.camera_height * (1.0 - 1.0 / k), (float(foot[0]), float(foot[1])))


@dataclass(frozen=True, slots=True)
class CounterOutline:
    """A mask's outline met with the counter, in the frame of its line of sight.

    Attributes:
        nadir: the counter point under the camera, counter mm.
        camera_height: the camera's height above the counter, mm.
        along: unit vector from the nadir toward the region's centre (the line of sight).
        across: unit vector across it.
        radial: each outline point's distance from the nadir along ``along``, mm.
        sideways: each outline point's offset along ``across``, mm.
    """

    nadir: npt.NDArray[np.float64]
    camera_height: float
    along: npt.NDArray[np.float64]
    across: npt.NDArray[np.float64]
    radial: npt.NDArray[np.float64]
    sideways: npt.NDArray[np.float64]

    @property
    def width(self) -> float:
        """Across the line of sight, mm."""
        return float(self.sideways.max() - self.sideways.min())

    @property
    def across_over_along(self) -> float:
        """The outline's width across the line of sight over its depth along it. Height
        stretches an outline along the line of sight only, so well above 1 it shows a long,
        low footprint turned across (a spoon), whatever the object's height."""
        return self.width / max(float(self.radial.max() - self.radial.min()), 1e-9)


def outline_on_counter(
    calibration: CameraCalibration, mask: npt.NDArray[np.bool_]
) -> CounterOutline | None:
    """Every outline pixel's ray met with the counter, seen from the nadir; ``None``
    without the counter's pose, for an empty mask, or where the rays miss the counter."""
    if calibration.rvec is None or not mask.any():
        return None
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL,
                                   cv2.CHAIN_APPROX_NONE)
    outline = np.concatenate([c.reshape(-1, 2) for c in contours]).astype(np.float64)
    on_counter = calibration.pixels_to_camera(outline)
    on_counter = on_counter[np.all(np.isfinite(on_counter), axis=1)]
    if len(on_counter) < 3:
        return None
    points = calibration.camera_to_counter(on_counter)[:, :2]
    camera = calibration.camera_to_counter([[0.0, 0.0, 0.0]])[0]
    nadir, camera_height = camera[:2], float(camera[2])
    ys, xs = np.nonzero(mask)
    centre = calibration.pixels_to_counter([[float(xs.mean()), float(ys.mean())]])[0]
    along = centre - nadir
    if not np.all(np.isfinite(along)) or np.linalg.norm(along) == 0 or camera_height <= 0:
        return None
    along /= np.linalg.norm(along)
    across = np.array([-along[1], along[0]])
    return CounterOutline(nadir, camera_height, along, across, (points - nadir) @ along,
                          (points - nadir) @ across)
