"""The calibrated camera: pixels <-> counter mm, the 3-D helpers and their frames."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.calibration.common import FloatArray
from kitchenact_cli.calibration.planes import apply_homography, rotation_matrix, undistort_points
from kitchenact_cli.errors import CalibrationError


def _f64(array: Any, shape: tuple[int, ...]) -> FloatArray:
    out = np.array(array, dtype=np.float64, copy=True).reshape(shape)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, slots=True)
class CameraCalibration:
    """A calibrated camera looking at the counter: everything ``run`` needs.

    Attributes:
        K: camera matrix, ``float64 (3, 3)``, pixels.
        dist: plumb-bob distortion ``(k1, k2, p1, p2, k3)``, ``float64 (5,)``.
        size: image ``(width, height)`` in pixels.
        homography: undistorted pixels -> board plane (mm), ``float64 (3, 3)``, scaled so
            that w > 0 for pixels that see the counter; ``None`` without a table section.
        world_transform: board frame -> counter frame, ``float64 (4, 4)`` rigid, turning
            only about the plane normal (identity by default).
        rvec, tvec: board frame -> camera frame, ``(3,)`` Rodrigues vector and ``(3,)``
            translation in mm; ``None`` without a table section.
        camera_name: the ROS camera name.

    """

    K: FloatArray
    dist: FloatArray
    size: tuple[int, int]
    homography: FloatArray | None = None
    world_transform: FloatArray = field(default_factory=lambda: np.eye(4))
    rvec: FloatArray | None = None
    tvec: FloatArray | None = None
    camera_name: str = "camera"
    # derived once: a state maps a few points at a time, where building these matrices
    # again cost more than the mapping; _planar is the world transform restricted to the
    # plane (homogeneous 2-D)
    _planar: FloatArray = field(init=False, repr=False, compare=False)
    _planar_inverse: FloatArray = field(init=False, repr=False, compare=False)
    _pixels_to_counter_h: FloatArray | None = field(init=False, repr=False, compare=False)
    _K_inverse: FloatArray = field(init=False, repr=False, compare=False)
    _R: FloatArray | None = field(init=False, repr=False, compare=False)
    _field_radius: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # frozen dataclass: store read-only float64 copies so no caller can change them
        object.__setattr__(self, "K", _f64(self.K, (3, 3)))
        object.__setattr__(self, "dist", _f64(np.asarray(self.dist).reshape(-1)[:5], (5,)))
        object.__setattr__(self, "world_transform", _f64(self.world_transform, (4, 4)))
        object.__setattr__(self, "size", (int(self.size[0]), int(self.size[1])))
        if self.homography is not None:
            object.__setattr__(self, "homography", _f64(self.homography, (3, 3)))
        for name in ("rvec", "tvec"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _f64(getattr(self, name), (3,)))
        if (self.rvec is None) != (self.tvec is None):
            raise ValueError("rvec and tvec go together")
        T = self.world_transform
        planar = _f64([[T[0, 0], T[0, 1], T[0, 3]], [T[1, 0], T[1, 1], T[1, 3]],
                       [0.0, 0.0, 1.0]], (3, 3))
        derived = {
            "_planar": planar,
            "_planar_inverse": _f64(np.linalg.inv(planar), (3, 3)),
            # the board's homography and then the world transform, as one matrix: its w is
            # the homography's (the world transform's last row is 0, 0, 1)
            "_pixels_to_counter_h": (None if self.homography is None
                                     else _f64(planar @ self.homography, (3, 3))),
            "_K_inverse": _f64(np.linalg.inv(self.K), (3, 3)),
            "_R": None if self.rvec is None else _f64(rotation_matrix(self.rvec), (3, 3)),
        }
        for name, value in derived.items():
            object.__setattr__(self, name, value)
        object.__setattr__(self, "_field_radius", self._border_radius())  # needs _K_inverse

    def _border_radius(self) -> float:
        """The largest distance from the optical axis (x/z, y/z) that the image border
        sees: beyond it no point is in the image, and the lens polynomial, which folds back
        past its calibrated range, must not be asked (it would put such a point inside)."""
        width, height = self.size
        along = np.linspace(0.0, 1.0, 9)
        border = np.concatenate([
            np.column_stack([along * (width - 1), np.zeros(9)]),
            np.column_stack([along * (width - 1), np.full(9, height - 1.0)]),
            np.column_stack([np.zeros(9), along * (height - 1)]),
            np.column_stack([np.full(9, width - 1.0), along * (height - 1)]),
        ])
        rays = self.rays(border)
        return float(np.sqrt((rays[:, :2] ** 2).sum(axis=1) / rays[:, 2] ** 2).max())

    def camera_to_pixels(self, points_m: npt.ArrayLike) -> FloatArray:
        """Camera-frame points ``(n, 3)`` -> raw image pixels ``(n, 2)`` (distortion
        applied); NaN rows for points behind the camera or outside the field the image
        border sees (where the lens model does not hold)."""
        xyz = np.asarray(points_m, np.float64).reshape(-1, 3)
        pixels = np.full((len(xyz), 2), np.nan)
        ahead = xyz[:, 2] > 0
        normalised = xyz[ahead, :2] / xyz[ahead, 2:3]
        inside = np.sqrt((normalised**2).sum(axis=1)) <= self._field_radius
        if inside.any():
            points = np.column_stack([normalised[inside], np.ones(int(inside.sum()))])
            projected, _ = cv2.projectPoints(points, np.zeros(3), np.zeros(3), self.K,
                                             self.dist)
            rows = np.flatnonzero(ahead)[inside]
            pixels[rows] = np.asarray(projected, np.float64).reshape(-1, 2)
        return pixels

    # -- planar mapping

    def _require_table(self) -> FloatArray:
        if self.homography is None:
            raise CalibrationError(
                "the calibration has no counter plane (table: section); run "
                "kitchenact calibrate with --table IMG or --points FILE"
            )
        return self.homography

    def undistort_pixels(self, points_px: npt.ArrayLike) -> FloatArray:
        """Raw pixels ``(n, 2)`` -> undistorted pixels ``(n, 2)`` (same K)."""
        return undistort_points(_points(points_px), self.K, self.dist)

    def pixels_to_counter(self, points_px: npt.ArrayLike) -> FloatArray:
        """Raw image pixels ``(n, 2)`` -> counter positions ``(n, 2)`` in mm.

        Undistorts (cv2.undistortPoints with P=K, iterated to convergence), maps through
        the homography, then the world transform. A pixel whose ray does not meet the
        counter in front of the camera (above the horizon) gives a NaN row.

        Raises:
            CalibrationError: the calibration has no counter plane.
            ValueError: non-finite input.

        """
        self._require_table()
        to_counter = self._pixels_to_counter_h
        assert to_counter is not None  # set with the homography
        counter, w = apply_homography(to_counter, self.undistort_pixels(points_px))
        counter[w <= 0] = np.nan
        return counter

    def counter_to_pixels(self, points_mm: npt.ArrayLike) -> FloatArray:
        """Counter positions ``(n, 2)`` mm -> raw image pixels ``(n, 2)`` (distortion applied).

        A counter point behind the camera gives a NaN row.
        """
        H = self._require_table()
        board, _ = apply_homography(self._planar_inverse, _points(points_mm))
        if len(board) == 0:
            return np.zeros((0, 2))
        undistorted, w = apply_homography(np.linalg.inv(H), board)
        normalised = np.linalg.solve(
            self.K, np.column_stack([undistorted, np.ones(len(board))]).T
        ).T
        projected, _ = cv2.projectPoints(normalised, np.zeros(3), np.zeros(3), self.K, self.dist)
        pixels = np.asarray(projected, np.float64).reshape(-1, 2)
        pixels[w <= 0] = np.nan
        return pixels

    # -- 3-D

    def _require_pose(self) -> tuple[FloatArray, FloatArray]:
        if self.rvec is None or self.tvec is None:
            raise CalibrationError(
                "the calibration has no counter pose (table: rvec/tvec); run "
                "kitchenact calibrate with --table IMG or --points FILE"
            )
        assert self._R is not None  # set with rvec
        return self._R, self.tvec

    def rays(self, points_px: npt.ArrayLike) -> FloatArray:
        """Return the unit viewing rays ``(n, 3)`` (camera frame) of raw pixels ``(n, 2)``."""
        undistorted = self.undistort_pixels(points_px)
        K_inverse = self._K_inverse
        rays = undistorted @ K_inverse[:, :2].T + K_inverse[:, 2]
        return rays / np.sqrt(np.einsum("ij,ij->i", rays, rays))[:, None]

    def counter_to_camera(
        self, points_mm: npt.ArrayLike, height_mm: npt.ArrayLike = 0.0
    ) -> FloatArray:
        """Counter positions ``(n, 2)`` mm (and heights above it) -> camera frame ``(n, 3)`` m.

        Args:
            points_mm: x, y in the counter frame (mm), ``(n, 2)``.
            height_mm: height above the counter, towards the camera (mm), scalar or ``(n,)``.

        """
        R, t = self._require_pose()
        xy = apply_homography(self._planar_inverse, _points(points_mm))[0]
        # the board's z points into the counter: a height above it is -z
        heights = np.broadcast_to(np.asarray(height_mm, np.float64), len(xy))
        board = np.column_stack([xy, -heights])
        return (board @ R.T + t) / 1000.0

    def camera_to_counter(self, points_m: npt.ArrayLike) -> FloatArray:
        """Camera-frame points ``(n, 3)`` m -> ``(n, 3)``: counter x, y (mm) and height (mm).

        The height is above the counter plane, positive towards the camera.
        """
        R, t = self._require_pose()
        xyz = np.asarray(points_m, np.float64).reshape(-1, 3) * 1000.0
        if not np.all(np.isfinite(xyz)):
            raise ValueError("camera_to_counter: non-finite input")
        board = (xyz - t) @ R
        xy = apply_homography(self._planar, board[:, :2])[0]
        return np.column_stack([xy, -board[:, 2]])

    def pixels_to_camera(self, points_px: npt.ArrayLike) -> FloatArray:
        """Raw pixels ``(n, 2)`` -> the counter point they see, camera frame ``(n, 3)`` m."""
        R, t = self._require_pose()
        rays = self.rays(points_px)
        normal = R[:, 2]
        # the plane is {X : normal . X = normal . t}; intersect each ray with it
        depth = float(normal @ t) / (rays @ normal)
        depth[depth <= 0] = np.nan
        return rays * depth[:, None] / 1000.0


def _points(points: npt.ArrayLike) -> FloatArray:
    array = np.asarray(points, np.float64)
    if array.size == 0:
        return np.zeros((0, 2))
    array = array.reshape(-1, 2)
    if not np.all(np.isfinite(array)):
        raise ValueError("points must be finite")
    return array
