"""The virtual camera: a Kinect-like colour camera above the counter.

Frames: the *counter* frame has its origin at the table chessboard's first inner corner,
x along the board's 9-corner direction, y along its 6-corner direction, z up, in mm. The
camera's optical frame is x right, y down, z forward (ROS ``camera_rgb_optical_frame``),
also in mm inside this package (tf output converts to m).

Rendering happens in an *ideal* (undistorted) pinhole image, the *canvas*, that is larger
than the output image by a margin so that every output pixel finds its source; lens
distortion is then applied to whole frames with precomputed ``cv2.remap`` maps.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import cv2
import numpy as np
import numpy.typing as npt

WIDTH = 640
HEIGHT = 480


@dataclass(frozen=True)
class Canvas:
    """An ideal pinhole image the renderer draws into.

    Attributes:
        K: 3x3 intrinsics (px) of the canvas, float64.
        width, height: canvas size (px).
        scale: canvas pixels per output pixel (2 for supersampled static renders).
    """

    K: npt.NDArray[np.float64]
    width: int
    height: int
    scale: int


@dataclass(frozen=True)
class CameraModel:
    """True intrinsics, distortion and pose of the virtual camera.

    Attributes:
        K: 3x3 intrinsics (px), float64.
        dist: OpenCV distortion ``(k1, k2, p1, p2, k3)``, shape ``(5,)``.
        R: rotation counter -> camera optical frame, 3x3.
        t: translation counter -> camera (mm), shape ``(3,)``: ``X_cam = R @ X_counter + t``.
        width, height: image size (px).
    """

    K: npt.NDArray[np.float64]
    dist: npt.NDArray[np.float64]
    R: npt.NDArray[np.float64]
    t: npt.NDArray[np.float64]
    width: int = WIDTH
    height: int = HEIGHT
    _cache: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def position(self) -> npt.NDArray[np.float64]:
        """Camera centre in the counter frame (mm), shape ``(3,)``."""
        return -self.R.T @ self.t

    @property
    def rvec(self) -> npt.NDArray[np.float64]:
        """Rodrigues vector of ``R`` (counter -> camera), shape ``(3,)``."""
        return cv2.Rodrigues(self.R)[0].ravel()

    def to_camera(self, points: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Counter points (mm), shape ``(n, 3)``, in the optical frame (mm), ``(n, 3)``."""
        pts = np.asarray(points, np.float64).reshape(-1, 3)
        return pts @ self.R.T + self.t

    def project(self, points: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Counter points (mm) ``(n, 3)`` to distorted image pixels ``(n, 2)``."""
        pts = np.asarray(points, np.float64).reshape(-1, 1, 3)
        px, _ = cv2.projectPoints(pts, self.rvec, self.t, self.K, self.dist)
        return px.reshape(-1, 2)

    def project_camera(self, points: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Optical-frame points ``(n, 3)`` (any unit) to distorted pixels ``(n, 2)``."""
        pts = np.asarray(points, np.float64).reshape(-1, 1, 3)
        px, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), self.K, self.dist)
        return px.reshape(-1, 2)

    def undistort_pixels(self, pixels: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Distorted pixels ``(n, 2)`` to undistorted pixels ``(n, 2)`` (same K)."""
        pts = np.asarray(pixels, np.float64).reshape(-1, 1, 2)
        criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-10)
        out = cv2.undistortPoints(pts, self.K, self.dist, None, None, self.K, criteria)
        return out.reshape(-1, 2)

    @property
    def homography(self) -> npt.NDArray[np.float64]:
        """3x3 homography from undistorted pixels to counter mm (z = 0), ``H[2, 2] = 1``."""
        plane_to_px = self.K @ np.column_stack([self.R[:, 0], self.R[:, 1], self.t])
        H = np.linalg.inv(plane_to_px)
        return H / H[2, 2]

    def pixel_to_counter(self, pixels: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Distorted pixels ``(n, 2)`` to counter mm ``(n, 2)`` on the plane z = 0."""
        und = self.undistort_pixels(pixels)
        return cv2.perspectiveTransform(und.reshape(-1, 1, 2), self.homography).reshape(-1, 2)

    def canvas(self, scale: int = 1) -> Canvas:
        """The ideal canvas at ``scale`` canvas px per image px, margin included."""
        mx, my = self._margin
        K = self.K.copy()
        K[0, 2] += mx
        K[1, 2] += my
        K[:2] *= scale
        # A pixel centre at i maps to scale*i + (scale-1)/2 on the finer grid.
        K[0, 2] += (scale - 1) / 2
        K[1, 2] += (scale - 1) / 2
        return Canvas(K, (self.width + 2 * mx) * scale, (self.height + 2 * my) * scale, scale)

    @cached_property
    def _ideal_of_output(self) -> npt.NDArray[np.float32]:
        """For each output pixel, its undistorted position (px), ``(h, w, 2)`` float32."""
        u, v = np.meshgrid(np.arange(self.width), np.arange(self.height))
        grid = np.stack([u, v], -1).reshape(-1, 2).astype(np.float64)
        return self.undistort_pixels(grid).reshape(self.height, self.width, 2).astype(np.float32)

    @cached_property
    def _margin(self) -> tuple[int, int]:
        ideal = self._ideal_of_output
        mx = max(0.0, -ideal[..., 0].min(), ideal[..., 0].max() - (self.width - 1))
        my = max(0.0, -ideal[..., 1].min(), ideal[..., 1].max() - (self.height - 1))
        return int(np.ceil(mx)) + 4, int(np.ceil(my)) + 4

    @cached_property
    def maps(self) -> tuple[npt.NDArray, npt.NDArray]:
        """Fixed-point remap maps from the scale-1 canvas to the distorted image."""
        mx, my = self._margin
        ideal = self._ideal_of_output + np.array([mx, my], np.float32)
        return cv2.convertMaps(ideal[..., 0], ideal[..., 1], cv2.CV_16SC2)

    @cached_property
    def float_maps(self) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
        """Float remap maps (x, y) from the scale-1 canvas, for nearest-neighbour use."""
        mx, my = self._margin
        ideal = self._ideal_of_output
        return ideal[..., 0] + mx, ideal[..., 1] + my

    def distort(self, canvas_image: npt.NDArray, nearest: bool = False) -> npt.NDArray:
        """Apply the lens: a scale-1 canvas image to the ``(h, w, ...)`` output image."""
        if nearest:
            fx, fy = self.float_maps
            return cv2.remap(canvas_image, fx, fy, cv2.INTER_NEAREST)
        m1, m2 = self.maps
        return cv2.remap(canvas_image, m1, m2, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)

    def visible_counter_polygon(self, inset_px: float = 0.0) -> npt.NDArray[np.float64]:
        """Counter region (mm) seen inside the image shrunk by ``inset_px``, ``(n, 2)``."""
        w, h, m = self.width - 1, self.height - 1, inset_px
        edge = []
        for s in np.linspace(0, 1, 17):
            edge.append((m + s * (w - 2 * m), m))
        for s in np.linspace(0, 1, 17):
            edge.append((w - m, m + s * (h - 2 * m)))
        for s in np.linspace(0, 1, 17):
            edge.append((w - m - s * (w - 2 * m), h - m))
        for s in np.linspace(0, 1, 17):
            edge.append((m, h - m - s * (h - 2 * m)))
        return self.pixel_to_counter(np.array(edge))


def look_at(position: npt.ArrayLike, target: npt.ArrayLike, roll_deg: float = 0.0):
    """Rotation and translation (counter -> optical) of a camera at ``position`` (mm).

    The image's x axis stays as close to the counter's +x as the view allows, then the
    camera rolls by ``roll_deg`` about its optical axis.
    """
    pos = np.asarray(position, np.float64)
    forward = np.asarray(target, np.float64) - pos
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    R = np.stack([right, down, forward])
    a = np.deg2rad(roll_deg)
    roll = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    R = roll @ R
    return R, -R @ pos


def random_camera(seed: int) -> CameraModel:
    """The camera of a seed: fx = fy about 525, Kinect-like distortion, ~1 m up, tilted.

    The camera looks from the person's side (negative y) down onto the counter, 25-38
    degrees from vertical, so the arm enters mostly from the bottom image edge.
    """
    rng = np.random.default_rng([seed, 101])
    f = 525.0 + rng.uniform(-6, 6)
    K = np.array(
        [[f, 0, 319.5 + rng.uniform(-8, 8)], [0, f, 239.5 + rng.uniform(-6, 6)], [0, 0, 1]]
    )
    dist = np.array(
        [
            rng.uniform(0.10, 0.20),
            rng.uniform(-0.40, -0.22),
            rng.uniform(-0.0025, 0.0025),
            rng.uniform(-0.0025, 0.0025),
            rng.uniform(0.08, 0.22),
        ]
    )
    height = 1000.0 + rng.uniform(-60, 60)
    tilt = np.deg2rad(rng.uniform(25, 38))
    azimuth = np.deg2rad(rng.uniform(-10, 10))
    target = np.array([100.0 + rng.uniform(-40, 40), 80.0 + rng.uniform(-30, 30), 0.0])
    back = height * np.tan(tilt)
    position = target + np.array([back * np.sin(azimuth), -back * np.cos(azimuth), height])
    R, t = look_at(position, target, rng.uniform(-4, 4))
    return CameraModel(K=K, dist=dist, R=R, t=t)
