"""The counter plane: the board's pose, the table fit and fits from measured points."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.calibration.board import BoardSpec
from kitchenact_cli.calibration.common import FloatArray, log, read_calibration_yaml
from kitchenact_cli.config import CalibrationConfig
from kitchenact_cli.errors import CalibrationError

# cv2.undistortPoints runs a fixed 5 iterations by default, which leaves up to a few
# thousandths of a pixel near the corners of a strongly distorted image; iterate to
# convergence so that pixel -> mm -> pixel round-trips exactly.
_UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-10)


def rotation_matrix(rvec: FloatArray) -> FloatArray:
    """The 3x3 rotation of a Rodrigues vector."""
    R, _ = cv2.Rodrigues(np.asarray(rvec, np.float64).reshape(3))
    return np.asarray(R, np.float64)


def _normalise_homography(H: npt.ArrayLike, reference_px: FloatArray, where: str) -> FloatArray:
    """Scale H so that w = 1 at ``reference_px`` (a pixel seeing the counter)."""
    H = np.asarray(H, np.float64)
    if not np.all(np.isfinite(H)):
        raise CalibrationError(f"{where}: the homography is not finite")
    w = float(H[2] @ np.array([reference_px[0], reference_px[1], 1.0]))
    singular = np.linalg.svd(H / np.abs(H).max(), compute_uv=False)
    if abs(w) < 1e-12 or singular[-1] < 1e-10 * singular[0]:
        raise CalibrationError(
            f"{where}: the homography is degenerate (singular); the points or the board "
            "view do not span the counter plane"
        )
    return H / w


def homography_from_pose(K: FloatArray, rvec: FloatArray, tvec: FloatArray) -> FloatArray:
    """Homography from undistorted pixels to the board plane (mm), ``float64 (3, 3)``.

    A board point (X, Y, 0) projects to the undistorted pixel ``K [r1 r2 t] (X, Y, 1)``;
    the inverse of that matrix maps pixels back to the plane. Scaled so that w = 1 at the
    pixel of the board origin.
    """
    R = rotation_matrix(rvec)
    forward = K @ np.column_stack([R[:, 0], R[:, 1], np.asarray(tvec, np.float64).reshape(3)])
    try:
        H = np.linalg.inv(forward)
    except np.linalg.LinAlgError as exc:
        raise CalibrationError(
            "the board pose gives a singular homography: the camera looks along the counter"
        ) from exc
    origin = forward @ np.array([0.0, 0.0, 1.0])
    return _normalise_homography(H, origin[:2] / origin[2], "board pose")


@dataclass(frozen=True, slots=True)
class TableFit:
    """The counter plane: from a board lying on it, or from pixel/mm pairs.

    Attributes:
        source: ``board`` or ``points``.
        rvec, tvec: board (counter) frame -> camera frame: Rodrigues vector ``(3,)`` and
            translation ``(3,)`` in mm, as solvePnP returns them.
        homography: undistorted pixels -> board plane (mm), ``float64 (3, 3)``.
        rms_px: RMS reprojection error of the pose (px).
        residuals_mm: per point, distance (mm) between the known position and the pixel
            mapped through the homography, ``float64 (n,)``.
        inliers: per point, whether RANSAC kept it (all True for a board), ``bool (n,)``.
        corners: the board corners (px, ``(n, 2)``) for a board (of all table images,
            one after the other), else the given pixels.
        boards: number of table images the plane was fitted to (0 for points).

    """

    source: str
    rvec: FloatArray
    tvec: FloatArray
    homography: FloatArray
    rms_px: float
    residuals_mm: FloatArray
    inliers: npt.NDArray[np.bool_]
    corners: FloatArray
    boards: int = 0

    @property
    def rms_mm(self) -> float:
        """RMS of the inlier residuals (mm)."""
        r = self.residuals_mm[self.inliers]
        return float(np.sqrt(np.mean(r**2))) if len(r) else float("nan")

    def summary(self) -> dict[str, Any]:
        """Extra keys of the ``table:`` section (plain YAML data)."""
        return {
            "source": self.source,
            "rms": float(self.rms_px),
            "rms_mm": self.rms_mm,
            "max_mm": float(self.residuals_mm.max()),
            "points": int(len(self.residuals_mm)),
            "inliers": int(self.inliers.sum()),
            **({"boards": self.boards} if self.boards else {}),
        }


def undistort_points(points_px: FloatArray, K: FloatArray, dist: FloatArray) -> FloatArray:
    """Raw pixels to undistorted pixels (camera matrix ``K`` kept), iterated to convergence."""
    if len(points_px) == 0:
        return np.zeros((0, 2))
    src = np.ascontiguousarray(points_px, np.float64).reshape(-1, 1, 2)
    out = cv2.undistortPoints(src, K, dist, P=K, criteria=_UNDISTORT_CRITERIA)
    return np.asarray(out, np.float64).reshape(-1, 2)


def apply_homography(H: npt.ArrayLike, points: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``points`` mapped by ``H``, and the homogeneous coordinate w of each."""
    H = np.asarray(H, np.float64)
    homog = np.asarray(points, np.float64).reshape(-1, 2) @ H[:, :2].T + H[:, 2]
    return homog[:, :2] / homog[:, 2:3], homog[:, 2]


def board_pose(
    corners: FloatArray, board: BoardSpec, K: FloatArray, dist: FloatArray
) -> tuple[FloatArray, FloatArray, float]:
    """Pose of the board from its corners (solvePnP IPPE, refined by Levenberg-Marquardt).

    Returns:
        ``(rvec (3,), tvec (3,) mm, rms reprojection error px)``.

    """
    objects = board.object_points().astype(np.float64)
    image = corners.reshape(-1, 1, 2).astype(np.float64)
    ok, rvec, tvec = cv2.solvePnP(objects, image, K, dist, flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        raise CalibrationError("solvePnP found no pose for the table board")
    rvec, tvec = cv2.solvePnPRefineLM(objects, image, K, dist, rvec, tvec)
    projected, _ = cv2.projectPoints(objects, rvec, tvec, K, dist)
    rms = float(np.sqrt(np.mean(np.sum((projected.reshape(-1, 2) - corners) ** 2, axis=1))))
    return np.asarray(rvec, np.float64).reshape(3), np.asarray(tvec, np.float64).reshape(3), rms


def _in_plane(
    rvec0: FloatArray, tvec0: FloatArray, rvec: FloatArray, tvec: FloatArray
) -> tuple[FloatArray, float, float]:
    """Pose of a board relative to the first one: ``(x, y, yaw)`` and its out-of-plane part.

    Returns:
        ``(array([x mm, y mm, yaw rad]), distance along the normal mm, tilt degrees)``.

    """
    R0, R = rotation_matrix(rvec0), rotation_matrix(rvec)
    R_rel = R0.T @ R
    t_rel = R0.T @ (np.asarray(tvec, np.float64) - np.asarray(tvec0, np.float64))
    tilt = math.degrees(math.acos(float(np.clip(R_rel[2, 2], -1.0, 1.0))))
    yaw = math.atan2(R_rel[1, 0], R_rel[0, 0])
    return np.array([t_rel[0], t_rel[1], yaw]), float(t_rel[2]), tilt


def _placed(board: BoardSpec, xy_yaw: FloatArray) -> FloatArray:
    """The board's corners turned by yaw and moved by (x, y) in the plane, ``(n, 3)`` mm."""
    x, y, yaw = xy_yaw
    c, s = math.cos(yaw), math.sin(yaw)
    obj = board.object_points().astype(np.float64)
    out = np.zeros_like(obj)
    out[:, 0] = c * obj[:, 0] - s * obj[:, 1] + x
    out[:, 1] = s * obj[:, 0] + c * obj[:, 1] + y
    return out


def fit_table(
    corners: FloatArray | Sequence[FloatArray],
    board: BoardSpec,
    K: FloatArray,
    dist: FloatArray,
    *,
    names: Sequence[str] | None = None,
    config: CalibrationConfig | None = None,
) -> TableFit:
    """Find the counter plane from a board lying flat on it, in one or more table images.

    With one image the plane is the board's pose (:func:`board_pose`). The board covers
    only a small part of a counter seen from a metre away, so a tenth of a pixel of
    corner noise tilts the plane enough to move far counter points by several mm; every
    further image of the board lying elsewhere on the same counter constrains the tilt
    over a wider base. All boards are then fitted at once (Levenberg-Marquardt over the
    reprojection error of all corners): the pose of the first board, which keeps
    defining the counter frame, and for each other board its position and turn in that
    plane.

    Args:
        corners: the board corners (px, ``(n, 2)``) of the first table image, or a list
            of them, one per table image (the first defines the counter frame).
        board: the board.
        K: camera matrix ``(3, 3)``.
        dist: distortion ``(5,)``.
        names: the table images, for error messages.
        config: how far another board may leave the first one's plane
            (``calibration.table_plane_mm``, ``table_plane_deg``); None: the defaults.

    Raises:
        CalibrationError: a board's pose cannot be found, or a board is not lying on the
            plane of the first one.

    """
    config = config or CalibrationConfig()
    sets = (
        [np.asarray(corners, np.float64).reshape(-1, 2)]
        if isinstance(corners, np.ndarray)
        else [np.asarray(c, np.float64).reshape(-1, 2) for c in corners]
    )
    if not sets:
        raise ValueError("fit_table needs the corners of at least one board")
    labels = (
        list(names) if names is not None else [f"table board {i + 1}" for i in range(len(sets))]
    )
    rvec, tvec, rms = board_pose(sets[0], board, K, dist)
    placements = [np.zeros(3)]
    kept = [sets[0]]
    for label, found in zip(labels[1:], sets[1:], strict=True):
        r, t, _ = board_pose(found, board, K, dist)
        xy_yaw, off_mm, tilt = _in_plane(rvec, tvec, r, t)
        if abs(off_mm) > config.table_plane_mm:
            raise CalibrationError(
                f"{label}: the board is {off_mm:.0f} mm off and {tilt:.1f} degrees tilted "
                f"from the plane of the first table board ({labels[0]}); every --table "
                "image must show the board lying flat on the same counter"
            )
        if tilt > config.table_plane_deg:
            # on the counter yet tilted: its own pose is wrong (a board in an image corner
            # the lens model fits worst), not the board; the others make the plane
            log.warning(
                "%s: the board's pose is %.1f degrees off the plane of %s though it lies on "
                "it (%.0f mm); left out of the counter plane (the lens model may fit that "
                "part of the image poorly)", label, tilt, labels[0], off_mm,
            )
            continue
        placements.append(xy_yaw)
        kept.append(found)
    sets = kept
    if len(sets) > 1:
        rvec, tvec, placements, rms = _refine_plane(sets, board, K, dist, rvec, tvec, placements)
    H = homography_from_pose(K, rvec, tvec)
    residuals = []
    for found, xy_yaw in zip(sets, placements, strict=True):
        mm, _ = apply_homography(H, undistort_points(found, K, dist))
        residuals.append(np.linalg.norm(mm - _placed(board, xy_yaw)[:, :2], axis=1))
    all_corners = np.concatenate(sets)
    return TableFit(
        source="board",
        rvec=rvec,
        tvec=tvec,
        homography=H,
        rms_px=rms,
        residuals_mm=np.concatenate(residuals),
        inliers=np.ones(len(all_corners), bool),
        corners=all_corners,
        boards=len(sets),
    )


def _refine_plane(
    sets: list[FloatArray],
    board: BoardSpec,
    K: FloatArray,
    dist: FloatArray,
    rvec: FloatArray,
    tvec: FloatArray,
    placements: list[FloatArray],
) -> tuple[FloatArray, FloatArray, list[FloatArray], float]:
    """Fit the plane pose and the boards' in-plane placements to all corners at once."""
    from scipy.optimize import least_squares  # scipy is slow to import; only needed here

    observed = np.concatenate(sets).reshape(-1)

    def unpack(p: FloatArray) -> tuple[FloatArray, FloatArray, list[FloatArray]]:
        rest = p[6:].reshape(-1, 3)
        return p[:3], p[3:6], [np.zeros(3), *rest]

    def residual(p: FloatArray) -> FloatArray:
        r, t, placed = unpack(p)
        points = np.concatenate([_placed(board, q) for q in placed])
        projected, _ = cv2.projectPoints(points, r, t, K, dist)
        return np.asarray(projected, np.float64).reshape(-1) - observed

    start = np.concatenate([rvec, tvec, *placements[1:]])
    result = least_squares(residual, start, method="lm", xtol=1e-12, ftol=1e-12)
    r, t, placed = unpack(result.x)
    rms = float(np.sqrt(np.mean(result.fun.reshape(-1, 2) ** 2) * 2))
    return r, t, placed, rms


def _check_spread(points: FloatArray, what: str, where: str) -> None:
    centred = points - points.mean(axis=0)
    singular = np.linalg.svd(centred, compute_uv=False)
    if singular[0] == 0 or singular[1] < 1e-3 * singular[0]:
        raise CalibrationError(
            f"{where}: the {what} are collinear (or all the same); a homography needs four "
            "or more points spread over the counter, no three on one line"
        )


def fit_points(
    pixels_px: FloatArray,
    counter_mm: FloatArray,
    K: FloatArray,
    dist: FloatArray,
    *,
    ransac_mm: float = 5.0,
    where: str = "points",
) -> TableFit:
    """Find the counter plane from four or more pixel/mm pairs (findHomography, RANSAC).

    Args:
        pixels_px: raw image pixels of the points, ``(n, 2)``.
        counter_mm: the same points on the counter (mm), ``(n, 2)``.
        K: camera matrix ``(3, 3)``, to undistort the pixels.
        dist: distortion ``(5,)``.
        ransac_mm: RANSAC's inlier threshold (mm on the counter).
        where: how to name the points in error messages (the file).

    Raises:
        CalibrationError: fewer than 4 points, non-finite values, collinear points, or a
            degenerate homography.

    """
    pixels_px = np.asarray(pixels_px, np.float64).reshape(-1, 2)
    counter_mm = np.asarray(counter_mm, np.float64).reshape(-1, 2)
    if len(pixels_px) != len(counter_mm):
        raise ValueError("pixels_px and counter_mm must have the same length")
    if len(pixels_px) < 4:
        raise CalibrationError(
            f"{where}: {len(pixels_px)} point(s) given; a homography needs at least 4"
        )
    if not (np.all(np.isfinite(pixels_px)) and np.all(np.isfinite(counter_mm))):
        raise CalibrationError(f"{where}: a point has a non-finite (NaN or inf) coordinate")
    _check_spread(pixels_px, "pixels", where)
    _check_spread(counter_mm, "counter positions", where)
    undistorted = undistort_points(pixels_px, K, dist)
    H, mask = cv2.findHomography(undistorted, counter_mm, cv2.RANSAC, ransac_mm)
    if H is None:
        raise CalibrationError(
            f"{where}: findHomography found no homography; check that pixel and mm "
            "coordinates belong to the same points"
        )
    inliers = mask.reshape(-1).astype(bool)
    _check_spread(counter_mm[inliers], "inlier points", where) if inliers.sum() >= 3 else None
    if inliers.sum() < 4:
        raise CalibrationError(f"{where}: only {inliers.sum()} points agree with one plane")
    H = _normalise_homography(H, undistorted[inliers].mean(axis=0), where)
    mapped, w = apply_homography(H, undistorted)
    if np.any(w[inliers] <= 0):
        raise CalibrationError(f"{where}: the homography puts points behind the camera")
    residuals = np.linalg.norm(mapped - counter_mm, axis=1)
    objects = np.column_stack([counter_mm[inliers], np.zeros(int(inliers.sum()))])
    ok, rvec, tvec = cv2.solvePnP(
        objects, pixels_px[inliers].reshape(-1, 1, 2), K, dist, flags=cv2.SOLVEPNP_IPPE
    )
    if not ok:
        raise CalibrationError(f"{where}: solvePnP found no camera pose for these points")
    rvec, tvec = cv2.solvePnPRefineLM(
        objects, pixels_px[inliers].reshape(-1, 1, 2), K, dist, rvec, tvec
    )
    projected, _ = cv2.projectPoints(objects, rvec, tvec, K, dist)
    rms = float(
        np.sqrt(np.mean(np.sum((projected.reshape(-1, 2) - pixels_px[inliers]) ** 2, axis=1)))
    )
    return TableFit(
        source="points",
        rvec=np.asarray(rvec, np.float64).reshape(3),
        tvec=np.asarray(tvec, np.float64).reshape(3),
        homography=H,
        rms_px=rms,
        residuals_mm=residuals,
        inliers=inliers,
        corners=pixels_px,
    )


def load_points(path: Path | str) -> tuple[FloatArray, FloatArray]:
    """Read pixel/mm pairs from YAML.

    Format (a top-level list is accepted too)::

        points:
          - {pixel: [412.5, 288.0], mm: [0, 0]}
          - {pixel: [530.1, 290.2], mm: [200, 0]}

    Returns:
        ``(pixels (n, 2) px, counter positions (n, 2) mm)``.

    Raises:
        CalibrationError: unreadable file, missing keys, non-numeric or non-finite values.

    """
    path = Path(path)
    data = read_calibration_yaml(path)
    items = data.get("points") if isinstance(data, dict) else data
    if not isinstance(items, list):
        raise CalibrationError(
            f"{path}: expected a list under 'points:' of {{pixel: [u, v], mm: [x, y]}}"
        )
    pixels, mm = [], []
    for i, item in enumerate(items):
        if not isinstance(item, dict) or "pixel" not in item or "mm" not in item:
            raise CalibrationError(f"{path}: point {i} needs the keys 'pixel' and 'mm'")
        pair = []
        for key in ("pixel", "mm"):
            value = item[key]
            try:
                xy = np.asarray(value, dtype=np.float64)
            except (TypeError, ValueError):
                xy = np.zeros(0)
            if xy.shape != (2,):
                raise CalibrationError(f"{path}: point {i} {key}: expected [x, y], got {value!r}")
            if not np.all(np.isfinite(xy)):
                raise CalibrationError(f"{path}: point {i} {key} is not finite: {value!r}")
            pair.append(xy)
        pixels.append(pair[0])
        mm.append(pair[1])
    return np.array(pixels).reshape(-1, 2), np.array(mm).reshape(-1, 2)
