"""Camera matrix and lens distortion from chessboard views (OpenCV's calibrateCamera)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.calibration.board import BoardSpec, View
from kitchenact_cli.calibration.common import FloatArray
from kitchenact_cli.config import CalibrationConfig
from kitchenact_cli.errors import CalibrationError

#: fewest views with a board that calibrateCamera is asked to work from (Zhang's method
#: needs three views of a plane for the five intrinsic parameters)
MIN_VIEWS = 3

_FLAG_NAMES = {
    cv2.CALIB_FIX_ASPECT_RATIO: "CALIB_FIX_ASPECT_RATIO",
    cv2.CALIB_FIX_PRINCIPAL_POINT: "CALIB_FIX_PRINCIPAL_POINT",
    cv2.CALIB_ZERO_TANGENT_DIST: "CALIB_ZERO_TANGENT_DIST",
    cv2.CALIB_FIX_K3: "CALIB_FIX_K3",
}


@dataclass(frozen=True, slots=True)
class IntrinsicsFit:
    """What calibrateCamera made of the views.

    Attributes:
        K: camera matrix, ``float64 (3, 3)``, pixels.
        dist: plumb-bob distortion ``(k1, k2, p1, p2, k3)``, ``float64 (5,)``.
        size: ``(width, height)`` of the views (px).
        rms: RMS reprojection error over all corners (px), as calibrateCamera returns it.
        per_view: RMS reprojection error of each used view (px), ``float64 (m,)``.
        used: names of the views used, in the order of ``per_view``.
        no_board: names of the views where no board was found.
        outliers: names of used views whose error is an outlier
            (``calibration.outlier_factor``).
        dropped: names of outlier views left out of this fit (``drop_outliers``).
        flags: the calibrateCamera flags.
        board: the board.
        detectors: detector that found the board in each used view.
        coverage: share of the image inside the outline of some used view's corners;
            where no view reached, the lens model is extrapolated.

    """

    K: FloatArray
    dist: FloatArray
    size: tuple[int, int]
    rms: float
    per_view: FloatArray
    used: tuple[str, ...]
    no_board: tuple[str, ...]
    outliers: tuple[str, ...]
    dropped: tuple[str, ...]
    flags: int
    board: BoardSpec
    detectors: tuple[str, ...] = ()
    coverage: float = 0.0

    def summary(self) -> dict[str, Any]:
        """Build the ``calibration:`` section of the calibration file (plain YAML data)."""
        names = [name for bit, name in _FLAG_NAMES.items() if self.flags & bit]
        return {
            "rms": float(self.rms),
            "per_view": [
                {"view": name, "error": float(e), "detector": d}
                for name, e, d in zip(
                    self.used,
                    self.per_view,
                    self.detectors or [""] * len(self.used),
                    strict=True,
                )
            ],
            "flags": int(self.flags),
            "flag_names": names,
            "board": self.board.text,
            "square_mm": float(self.board.square_mm),
            "views_used": len(self.used),
            "coverage": round(float(self.coverage), 4),
            "views_rejected": [
                *({"view": n, "reason": "no board found"} for n in self.no_board),
                *({"view": n, "reason": "outlier, dropped"} for n in self.dropped),
            ],
            "outliers": list(self.outliers),
        }


def image_coverage(views: Sequence[View], size: tuple[int, int]) -> float:
    """Measure the share of the image inside the convex outline of some view's corners."""
    w, h = size
    scale = 4  # a quarter-resolution mask is plenty for a share
    mask = np.zeros((max(h // scale, 1), max(w // scale, 1)), np.uint8)
    for view in views:
        if view.corners is not None:
            hull = cv2.convexHull(np.asarray(view.corners / scale, np.float32))
            cv2.fillConvexPoly(mask, np.rint(hull).astype(np.int32), 1)
    return float(mask.mean())


def _outliers(errors: FloatArray, config: CalibrationConfig) -> npt.NDArray[np.bool_]:
    median = float(np.median(errors))
    return errors > max(config.outlier_factor * median, config.outlier_min_px)


def calibrate_intrinsics(
    views: Sequence[View],
    board: BoardSpec,
    *,
    fix_aspect: bool = False,
    drop_outliers: bool = False,
    config: CalibrationConfig | None = None,
) -> IntrinsicsFit:
    """Intrinsics and distortion from the views with a board (cv2.calibrateCamera).

    Args:
        views: every view looked at, with or without a board.
        board: the board in them.
        fix_aspect: keep fx = fy (``CALIB_FIX_ASPECT_RATIO`` with aspect ratio 1).
        drop_outliers: calibrate again without the outlier views.
        config: what makes a view an outlier (``calibration.outlier_*``); None: defaults.

    Raises:
        CalibrationError: no board in any view, fewer than ``MIN_VIEWS`` views with a
            board, or views of different sizes.

    """
    if not views:
        raise CalibrationError("no calibration images given")
    sizes = {v.size for v in views}
    if len(sizes) > 1:
        first = views[0]
        other = next(v for v in views if v.size != first.size)
        raise CalibrationError(
            f"images of different sizes: {first.name} is {first.size[0]}x{first.size[1]}, "
            f"{other.name} is {other.size[0]}x{other.size[1]}; calibrate one camera "
            "resolution at a time"
        )
    size = views[0].size
    found = [v for v in views if v.corners is not None]
    no_board = tuple(v.name for v in views if v.corners is None)
    if not found:
        raise CalibrationError(
            f"no {board.text} chessboard found in any of the {len(views)} images; "
            "check --board (inner corners, e.g. 9x6 for a board of 10x7 squares)"
        )
    if len(found) < MIN_VIEWS:
        raise CalibrationError(
            f"a {board.text} board was found in only {len(found)} of {len(views)} images; "
            f"calibration needs at least {MIN_VIEWS} views at different angles"
        )
    flags = cv2.CALIB_FIX_ASPECT_RATIO if fix_aspect else 0

    def run(selected: list[View]) -> tuple[float, FloatArray, FloatArray, FloatArray]:
        objects = [board.object_points()] * len(selected)
        images = [v.corners.astype(np.float32).reshape(-1, 1, 2) for v in selected]  # type: ignore[union-attr]
        # with CALIB_FIX_ASPECT_RATIO only the ratio fx/fy of this guess is used (1)
        guess = np.eye(3)
        rms, K, dist, _r, _t, _si, _se, per_view = cv2.calibrateCameraExtended(
            objects, images, size, guess, np.zeros(5), flags=flags
        )
        return (
            float(rms),
            np.asarray(K, np.float64),
            np.asarray(dist, np.float64).reshape(-1)[:5],
            np.asarray(per_view, np.float64).reshape(-1),
        )

    try:
        rms, K, dist, per_view = run(found)
    except cv2.error as exc:
        raise CalibrationError(
            f"calibrateCamera failed on {len(found)} views ({exc.err}); "
            "use more views with the board tilted at different angles"
        ) from exc
    outlier_mask = _outliers(per_view, config or CalibrationConfig())
    outliers = tuple(v.name for v, bad in zip(found, outlier_mask, strict=True) if bad)
    dropped: tuple[str, ...] = ()
    used = found
    if drop_outliers and outliers and len(found) - len(outliers) >= MIN_VIEWS:
        used = [v for v, bad in zip(found, outlier_mask, strict=True) if not bad]
        dropped = outliers
        rms, K, dist, per_view = run(used)
    check_intrinsics(K, dist, "calibrateCamera")
    return IntrinsicsFit(
        K=K,
        dist=dist,
        size=size,
        rms=rms,
        per_view=per_view,
        used=tuple(v.name for v in used),
        no_board=no_board,
        outliers=outliers,
        dropped=dropped,
        flags=flags,
        board=board,
        detectors=tuple(v.detector for v in used),
        coverage=image_coverage(used, size),
    )


def check_intrinsics(K: FloatArray, dist: FloatArray, where: str) -> None:
    """Raise CalibrationError when the camera matrix or distortion cannot be used."""
    if not (np.all(np.isfinite(K)) and np.all(np.isfinite(dist))):
        raise CalibrationError(f"{where}: the camera matrix or distortion is not finite")
    if not (K[0, 0] > 0 and K[1, 1] > 0) or abs(K[2, 2] - 1) > 1e-9 or np.any(K[2, :2] != 0):
        raise CalibrationError(
            f"{where}: not a camera matrix (fx, fy must be > 0, last row 0 0 1): {K.tolist()}"
        )
