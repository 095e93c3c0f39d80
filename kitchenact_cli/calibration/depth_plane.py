"""The counter plane from depth: the support plane of Pieropan et al. 2013.

For a recording with depth registered to the colour image but no board lying on the
counter: the depth images of its first static frames, their per-pixel median lifted to
3-D points, a plane fitted by RANSAC (three points at a time, inliers within
``calibration.plane_inlier_mm``) and refined by least squares on its inliers. The counter
frame it gives: origin where the optical axis meets the plane, x along the image's x
seen on the plane, z into the counter (the board frame's convention).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.calibration.planes import TableFit, homography_from_pose
from kitchenact_cli.config import CalibrationConfig
from kitchenact_cli.errors import CalibrationError

FloatArray = npt.NDArray[np.float64]


def depth_points(
    depths_m: Sequence[npt.NDArray[np.floating]], K: FloatArray, dist: FloatArray, step: int
) -> FloatArray:
    """Camera-frame points (mm, ``(n, 2..)``) of the per-pixel median of depth images
    (metres along the optical axis; NaN or 0: no reading), every ``step``-th pixel."""
    stack = np.stack([np.asarray(d, np.float32)[::step, ::step] for d in depths_m])
    stack = np.where(stack > 0, stack, np.nan)
    with warnings.catch_warnings():  # a pixel without any reading stays NaN
        warnings.simplefilter("ignore", RuntimeWarning)
        median = np.nanmedian(stack, axis=0) if len(stack) > 1 else stack[0]
    ys, xs = np.nonzero(np.isfinite(median))
    z = median[ys, xs].astype(np.float64) * 1000.0
    pixels = np.column_stack([xs * step, ys * step]).astype(np.float64)
    normalised = cv2.undistortPoints(pixels.reshape(-1, 1, 2), K, dist).reshape(-1, 2)
    return np.column_stack([normalised * z[:, None], z])


def fit_plane(points_mm: FloatArray, config: CalibrationConfig) -> tuple[FloatArray, float,
                                                                          npt.NDArray[np.bool_]]:
    """RANSAC plane ``n . X = d`` (unit ``n`` pointing away from the camera, ``d`` > 0 mm)
    through camera-frame points, refined on its inliers; returns ``(n, d, inliers)``.

    Raises:
        CalibrationError: too few points, or no plane holds ``plane_min_share`` of them.
    """
    if len(points_mm) < 3:
        raise CalibrationError("fewer than 3 depth readings; is depth recorded?")
    rng = np.random.default_rng(0)  # the same file every time
    best = np.zeros(len(points_mm), bool)
    for _ in range(config.plane_iterations):
        a, b, c = points_mm[rng.choice(len(points_mm), 3, replace=False)]
        normal = np.cross(b - a, c - a)
        length = float(np.linalg.norm(normal))
        if length < 1e-9:
            continue
        normal /= length
        inliers = np.abs((points_mm - a) @ normal) <= config.plane_inlier_mm
        if inliers.sum() > best.sum():
            best = inliers
    if best.sum() < config.plane_min_share * len(points_mm):
        raise CalibrationError(
            f"no plane holds {100 * config.plane_min_share:.0f}% of the depth readings "
            f"(best {100 * best.mean():.0f}%); does the counter fill most of the view?"
        )
    centre = points_mm[best].mean(axis=0)
    normal = np.linalg.svd(points_mm[best] - centre)[2][2]
    if normal @ centre < 0:
        normal = -normal
    inliers = np.abs((points_mm - centre) @ normal) <= config.plane_inlier_mm
    return normal, float(normal @ centre), inliers


def table_from_depth(
    depths_m: Sequence[npt.NDArray[np.floating]],
    K: FloatArray,
    dist: FloatArray,
    config: CalibrationConfig | None = None,
) -> TableFit:
    """The counter's pose and homography from depth images registered to the colour
    camera (``source: depth``; residuals: the inliers' distances to the plane, mm)."""
    config = config or CalibrationConfig()
    points = depth_points(depths_m, K, dist, config.plane_step_px)
    normal, distance, inliers = fit_plane(points, config)
    axis = np.array([0.0, 0.0, 1.0])
    if normal @ axis <= 1e-6:
        raise CalibrationError("the plane from depth is seen edge-on; not a counter below")
    origin = axis * (distance / float(normal @ axis))
    x = np.array([1.0, 0.0, 0.0]) - normal[0] * normal
    x /= np.linalg.norm(x)
    y = np.cross(normal, x)
    R = np.column_stack([x, y, normal])  # counter frame -> camera frame, z into the counter
    rvec = cv2.Rodrigues(R)[0].reshape(3)
    residuals = np.abs(points @ normal - distance)
    return TableFit(
        source="depth", rvec=rvec, tvec=origin, homography=homography_from_pose(K, rvec, origin),
        rms_px=float("nan"), residuals_mm=residuals, inliers=inliers,
        corners=np.zeros((0, 2)),
    )


def plane_error(fit: TableFit, reference: TableFit | None = None, *,
                rvec: FloatArray | None = None, tvec: FloatArray | None = None
                ) -> tuple[float, float]:
    """Angle (degrees) between a fitted plane and a reference (another fit, or a board's
    ``rvec``/``tvec``), and the reference plane's distance (mm) from the fit's origin."""
    if reference is not None:
        rvec, tvec = reference.rvec, reference.tvec
    assert rvec is not None and tvec is not None
    normal = cv2.Rodrigues(np.asarray(fit.rvec, np.float64))[0][:, 2]
    other = cv2.Rodrigues(np.asarray(rvec, np.float64))[0][:, 2]
    angle = float(np.degrees(np.arccos(np.clip(abs(normal @ other), -1.0, 1.0))))
    offset = float(abs((np.asarray(fit.tvec) - np.asarray(tvec)) @ other))
    return angle, offset
