"""Depth in the depth camera's own frame registered to the colour image.

A Kinect driver publishes ``/camera/depth/image_raw`` in the depth camera's optical frame
with its own ``camera_info``; the colour camera sits a few cm beside it with another lens.
:class:`DepthRegistration` does what the drivers' ``depth_registered`` does: every depth
pixel is undistorted with the depth intrinsics, lifted with its reading to a 3-D point,
moved into the colour optical frame by the tf between the two frames, and projected with
the colour intrinsics; where several readings land on one colour pixel the nearest wins.
Where the colour lens magnifies more than the depth lens (a longer focal length), one
depth pixel covers a block of colour pixels (``depth_image_proc``'s
``fill_upsampling_holes``), so the registered image has no holes between its readings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.sources.base import log
from kitchenact_cli.sources.decode import field, frame_id

# the distortion models OpenCV's 4-8 coefficient form covers
_OPENCV_MODELS = frozenset({"", "plumb_bob", "rational_polynomial"})
# a depth pixel never needs more than this many colour pixels across: a larger focal
# length ratio is a mismatched camera_info, and the blocks would blur the objects
_MAX_BLOCK = 4


@dataclass(frozen=True, slots=True)
class Intrinsics:
    """A camera's image size, matrix and OpenCV distortion, and the frame it sees in."""

    width: int
    height: int
    K: npt.NDArray[np.float64]  # (3, 3)
    D: npt.NDArray[np.float64]  # (n,), OpenCV order
    frame_id: str = ""


def intrinsics_from_camera_info(message: Any) -> Intrinsics | None:
    """A ``sensor_msgs/CameraInfo`` (ROS 1 ``K``/``D``, ROS 2 ``k``/``d``) or
    ``foxglove.CameraCalibration`` as :class:`Intrinsics`; ``None`` when it has no
    usable matrix or a distortion model OpenCV does not take (``equidistant``)."""
    matrix = next((v for v in (field(message, "K"), field(message, "k")) if v is not None), None)
    coeffs = next((v for v in (field(message, "D"), field(message, "d")) if v is not None), ())
    model = str(field(message, "distortion_model", "") or "")
    width, height = int(field(message, "width", 0) or 0), int(field(message, "height", 0) or 0)
    if matrix is None or len(matrix) != 9 or model not in _OPENCV_MODELS:
        return None
    K = np.asarray(matrix, dtype=np.float64).reshape(3, 3)
    if K[0, 0] <= 0 or K[1, 1] <= 0 or width <= 0 or height <= 0:
        return None  # an unset camera_info (all zeros)
    D = np.zeros(5) if len(coeffs) == 0 else np.asarray(coeffs, dtype=np.float64)
    if D.size not in (4, 5, 8):
        return None  # thin-prism and tilted-sensor terms: not a ROS camera_info model
    return Intrinsics(width, height, K, D, frame_id(message))


def project(points: npt.NDArray[np.float64], K: npt.NDArray[np.float64],
            D: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Pixels (n, 2) of camera-frame points (n, 3) with ``z > 0``: OpenCV's projection
    with 4, 5 or 8 distortion coefficients, vectorised (``cv2.projectPoints`` also works
    out Jacobians, ten times the cost for a whole depth image)."""
    k = np.zeros(8)
    k[: D.size] = D
    k1, k2, p1, p2, k3, k4, k5, k6 = k
    x, y = points[:, 0] / points[:, 2], points[:, 1] / points[:, 2]
    r2 = x * x + y * y
    radial = ((1 + r2 * (k1 + r2 * (k2 + r2 * k3)))
              / (1 + r2 * (k4 + r2 * (k5 + r2 * k6))))
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return np.column_stack([K[0, 0] * xd + K[0, 1] * yd + K[0, 2], K[1, 1] * yd + K[1, 2]])


class DepthRegistration:
    """Registers depth images of one depth camera to one colour camera.

    Args:
        depth: the depth camera's intrinsics (its image size is the depth images').
        colour: the colour camera's intrinsics (the registered image's size).
        colour_from_depth: 4x4 matrix mapping a point (m) of the depth optical frame into
            the colour optical frame (the tf ``colour frame <- depth frame``).
    """

    def __init__(self, depth: Intrinsics, colour: Intrinsics,
                 colour_from_depth: npt.NDArray[np.float64]) -> None:
        self.depth, self.colour = depth, colour
        self.rotation = np.asarray(colour_from_depth, dtype=np.float64)[:3, :3]
        self.translation = np.asarray(colour_from_depth, dtype=np.float64)[:3, 3]
        # each depth pixel's undistorted ray (x/z, y/z), worked out once
        v, u = np.mgrid[0 : depth.height, 0 : depth.width]
        pixels = np.column_stack([u.ravel(), v.ravel()]).astype(np.float64)
        normalised = cv2.undistortPoints(pixels.reshape(-1, 1, 2), depth.K, depth.D)
        self._ray_x = np.ascontiguousarray(normalised[:, 0, 0])
        self._ray_y = np.ascontiguousarray(normalised[:, 0, 1])
        ratio = max(colour.K[0, 0] / depth.K[0, 0], colour.K[1, 1] / depth.K[1, 1])
        # one depth pixel spans about `ratio` colour pixels: a block that wide leaves no gap
        self.block = int(min(_MAX_BLOCK, max(1, math.ceil(ratio - 1e-6))))
        self._size_warned = False

    def __call__(self, depth_m: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
        """The depth image (m, NaN = no reading) as seen from the colour camera: the
        colour image's size, each pixel the nearest reading's z in the colour frame."""
        colour = self.colour
        if depth_m.shape != (self.depth.height, self.depth.width):
            if not self._size_warned:
                self._size_warned = True
                log.warning("depth images are %dx%d, their camera_info says %dx%d; no depth "
                            "used for such images (check the depth topic's camera_info)",
                            depth_m.shape[1], depth_m.shape[0],
                            self.depth.width, self.depth.height)
            return np.full((colour.height, colour.width), np.nan, dtype=np.float32)
        out = np.full(colour.height * colour.width, np.inf, dtype=np.float32)
        z = depth_m.ravel()
        valid = np.flatnonzero(np.isfinite(z) & (z > 0))
        z = z[valid].astype(np.float64)
        x, y = self._ray_x[valid] * z, self._ray_y[valid] * z
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = self.rotation
        tx, ty, tz = self.translation
        points = np.column_stack([r00 * x + r01 * y + r02 * z + tx,
                                  r10 * x + r11 * y + r12 * z + ty,
                                  r20 * x + r21 * y + r22 * z + tz])
        points = points[points[:, 2] > 0]
        projected = project(points, colour.K, colour.D)
        reading = points[:, 2].astype(np.float32)
        corner = np.round(projected - (self.block - 1) / 2.0).astype(np.int64)
        for dy in range(self.block):
            for dx in range(self.block):
                px, py = corner[:, 0] + dx, corner[:, 1] + dy
                inside = (px >= 0) & (px < colour.width) & (py >= 0) & (py < colour.height)
                np.minimum.at(out, py[inside] * colour.width + px[inside], reading[inside])
        out[np.isinf(out)] = np.nan
        return out.reshape(colour.height, colour.width)

