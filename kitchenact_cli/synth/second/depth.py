"""An unregistered depth camera, as a Kinect driver publishes ``/camera/depth/image_raw``.

The depth (IR) camera sits about 25 mm beside the colour camera, with its own
intrinsics and lens. Static scenes are rasterised from its own viewpoint; the moving arm
and carried objects, drawn on the colour canvas, are carried over point by point (each
canvas pixel lifted to 3-D with its depth, moved into the depth camera, splatted with a
z-test). The structured-light noise model of the present look is then applied in the
depth camera's image.
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.synth.camera import CameraModel
from kitchenact_cli.synth.objects import rodrigues
from kitchenact_cli.synth.render import Buffers, Face, Light, View, draw_mesh, plane_depth
from kitchenact_cli.synth.session import NO_DEPTH, kinect_depth
from kitchenact_cli.synth.truth import _r
from kitchenact_cli.synth.writers import (
    COLOR_FRAME,
    DEPTH_FRAME,
    DEPTH_INFO_TOPIC,
    DEPTH_RAW_TOPIC,
)

_FLAT = Light(np.array([0.0, 0.0, 1.0]))  # depth needs no shading


class DepthCamera:
    """The depth camera of a second-look kitchen.

    Attributes:
        model: its intrinsics, lens and pose (counter -> depth optical frame, mm).
        R_in_color, t_in_color: its pose in the colour optical frame,
            ``X_color = R @ X_depth + t`` (mm): what ``/tf_static`` carries.
    """

    topic = DEPTH_RAW_TOPIC
    frame = DEPTH_FRAME
    info_topic = DEPTH_INFO_TOPIC

    def __init__(self, kitchen: Any, rng: np.random.Generator) -> None:
        self.kitchen = kitchen
        color = kitchen.camera
        f = rng.uniform(570.0, 590.0)
        K = np.array([[f, 0, 319.5 + rng.uniform(-6, 6)],
                      [0, f * rng.uniform(0.998, 1.002), 239.5 + rng.uniform(-5, 5)],
                      [0, 0, 1]])
        dist = np.array([rng.uniform(-0.08, 0.04), rng.uniform(-0.05, 0.12),
                         rng.uniform(-0.002, 0.002), rng.uniform(-0.002, 0.002), 0.0])
        self.R_in_color = rodrigues(rng.uniform(-0.006, 0.006, 3))
        self.t_in_color = np.array([-25.0 + rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5),
                                    rng.uniform(-1.5, 1.5)])
        # X_d = R^T (X_c - t) with X_c = R_c X + t_c
        R = self.R_in_color.T @ color.R
        t = self.R_in_color.T @ (color.t - self.t_in_color)
        self.model = CameraModel(K=K, dist=dist, R=R, t=t)
        self.view = View(self.model.canvas(1), R, t)
        self._plane = plane_depth(self.view)
        self._static: dict[tuple, tuple[npt.NDArray[np.float32], npt.NDArray[np.bool_]]] = {}

    @property
    def K(self) -> npt.NDArray[np.float64]:  # noqa: N802 (the usual name)
        """Its intrinsics (px)."""
        return self.model.K

    @property
    def dist(self) -> npt.NDArray[np.float64]:
        """Its distortion ``(k1, k2, p1, p2, k3)``."""
        return self.model.dist

    @property
    def size(self) -> tuple[int, int]:
        """``(width, height)`` of its image (px)."""
        return self.model.width, self.model.height

    def tf_from_color(self) -> tuple[str, str, tuple[float, float, float],
                                     tuple[float, float, float, float]]:
        """``(parent, child, xyz m, quaternion xyzw)`` of the depth frame in the colour one."""
        rvec = cv2.Rodrigues(self.R_in_color)[0].ravel()
        angle = float(np.linalg.norm(rvec))
        axis = rvec / angle if angle > 0 else np.array([0.0, 0.0, 1.0])
        s = np.sin(angle / 2)
        quat = (float(axis[0] * s), float(axis[1] * s), float(axis[2] * s),
                float(np.cos(angle / 2)))
        xyz = tuple(float(v) / 1000.0 for v in self.t_in_color)
        return COLOR_FRAME, DEPTH_FRAME, xyz, quat  # type: ignore[return-value]

    def record(self) -> dict[str, Any]:
        """The truth's ``depth_camera`` section (docs/truth.md)."""
        m = self.model
        return {
            "frame_id": DEPTH_FRAME, "topic": DEPTH_RAW_TOPIC, "info_topic": DEPTH_INFO_TOPIC,
            "image_width": m.width, "image_height": m.height,
            "camera_matrix": [[_r(v, 6) for v in row] for row in m.K],
            "distortion_model": "plumb_bob",
            "distortion_coefficients": [_r(v, 8) for v in m.dist],
            "depth_in_color": {"R": [[_r(v, 9) for v in row] for row in self.R_in_color],
                               "t_mm": [_r(v, 6) for v in self.t_in_color]},
        }

    # ------------------------------------------------------------ rendering

    def _static_depth(self, instances: list) -> tuple[npt.NDArray[np.float32],
                                                      npt.NDArray[np.bool_]]:
        """Depth (mm) of a static layout seen by this camera, and where glass is."""
        key = tuple(instances)
        hit = self._static.get(key)
        if hit is not None:
            return hit
        c = self.view.canvas
        buf = Buffers(np.zeros((c.height, c.width, 3), np.float32), self._plane.copy())
        for i, p in enumerate(instances):
            faces = [Face(f.verts, f.color, None, None, f.alpha, f.two_sided)
                     for f in p.faces()]
            draw_mesh(faces, self.view, buf, _FLAT, i)
        glass = np.isin(buf.ids, [i for i, p in enumerate(instances) if p.label in NO_DEPTH])
        if len(self._static) > 64:
            self._static.clear()
        self._static[key] = (buf.depth, glass)
        return buf.depth, glass

    def image(self, layer: Any, color_depth: npt.NDArray[np.float32], index: int,
              ) -> npt.NDArray[np.uint16]:
        """The depth image (uint16 mm, 0 = no reading) of a frame, in this camera's image.

        ``color_depth`` is the colour canvas's depth with the moving parts drawn in;
        where it is nearer than the static ``layer``, those points are carried over.
        """
        static, glass = self._static_depth(layer.instances)
        depth = np.where(glass, np.float32(np.inf), static).astype(np.float32)
        moving = color_depth < layer.depth - 1.0
        if moving.any():
            v, u = np.nonzero(moving)
            z = color_depth[v, u].astype(np.float64)
            Kc = self.kitchen.views[1].canvas.K
            pts = np.column_stack([(u - Kc[0, 2]) / Kc[0, 0] * z, (v - Kc[1, 2]) / Kc[1, 1] * z,
                                   z])
            pts = (pts - self.t_in_color) @ self.R_in_color  # R^T (X - t), row vectors
            ok = pts[:, 2] > 50
            pts = pts[ok]
            Kd = self.view.canvas.K
            ud = pts[:, 0] / pts[:, 2] * Kd[0, 0] + Kd[0, 2]
            vd = pts[:, 1] / pts[:, 2] * Kd[1, 1] + Kd[1, 2]
            h, w = depth.shape
            flat = depth.ravel()
            zd = pts[:, 2].astype(np.float32)
            # splat to the 2x2 pixels around each point: no cracks where this camera's
            # pixels are smaller than the colour canvas's
            for du in (0, 1):
                for dv in (0, 1):
                    iu = np.floor(ud).astype(np.int64) + du
                    iv = np.floor(vd).astype(np.int64) + dv
                    inside = (iu >= 0) & (iu < w) & (iv >= 0) & (iv < h)
                    np.minimum.at(flat, iv[inside] * w + iu[inside], zd[inside])
        nod = ~np.isfinite(depth)
        return kinect_depth(_Sensor(self.model, self.kitchen.seed + 7919), depth, nod, index)


class _Sensor:
    """What :func:`kinect_depth` reads of a kitchen: the camera and the noise seed."""

    def __init__(self, camera: CameraModel, seed: int) -> None:
        self.camera = camera
        self.seed = seed
