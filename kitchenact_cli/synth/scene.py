"""The kitchen of a seed: counter texture, light, static renders and the sensor model.

A :class:`Kitchen` holds everything that stays fixed for a seed (camera, light, counter
colour and depth on the canvas, vignetting, a bank of sensor noise). ``render_static``
draws a set of placed objects (supersampled, with soft cast shadows) once per static
state; ``finish`` turns a canvas image into what the sensor delivers (lens distortion,
vignetting, exposure and white-balance drift, noise).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.synth.arm import ArmPainter, ArmStyle
from kitchenact_cli.synth.camera import CameraModel, random_camera
from kitchenact_cli.synth.objects import DISTRACTORS, SPECS, ObjectSpec
from kitchenact_cli.synth.render import Buffers, Face, Light, View, draw_mesh, plane_depth

SUPERSAMPLE = 2


@dataclass(frozen=True)
class Placement:
    """An object standing on the counter.

    Attributes:
        instance: instance id (``cup#1``).
        label: object type (``cup``).
        x, y: centre of its footprint on the counter (mm).
        yaw: rotation about the counter's z axis (rad).
        specs: the object types of its kitchen's look (label -> spec).
    """

    instance: str
    label: str
    x: float
    y: float
    yaw: float
    specs: Mapping[str, ObjectSpec] = field(default_factory=lambda: SPECS, compare=False,
                                            repr=False)

    def faces(self) -> list[Face]:
        """Its mesh in the counter frame."""
        return self.specs[self.label].mesh(self.x, self.y, self.yaw)

    def footprint(self) -> npt.NDArray[np.float64]:
        """Its base outline on the counter (mm), ``(n, 2)``."""
        return self.specs[self.label].footprint_at(self.x, self.y, self.yaw)


@dataclass
class StaticLayer:
    """One static scene on the scale-1 canvas.

    Attributes:
        color: BGR ``uint8`` ``(H, W, 3)`` with vignetting applied.
        depth: depth (mm) ``float32`` ``(H, W)``.
        ids: index into ``instances`` per pixel, ``int16`` ``(H, W)``, -1 counter.
        instances: the placed objects in drawing order.
    """

    color: npt.NDArray[np.uint8]
    depth: npt.NDArray[np.float32]
    ids: npt.NDArray[np.int16]
    instances: list[Placement]


def _smooth_noise(rng: np.random.Generator, shape: tuple[int, int], cell: float,
                  ) -> npt.NDArray[np.float32]:
    """Band-limited noise in [-1, 1]-ish with features of about ``cell`` px."""
    h, w = shape
    small = rng.standard_normal((max(int(h / cell), 2) + 2, max(int(w / cell), 2) + 2))
    big = cv2.resize(small.astype(np.float32), (w, h), interpolation=cv2.INTER_CUBIC)
    return big * np.float32(1.0 / (np.abs(big).max() + 1e-6))


def wood_texture(rng: np.random.Generator, shape: tuple[int, int]) -> npt.NDArray[np.uint8]:
    """Light oak planks running along x, 1 px per mm, BGR ``uint8`` ``(h, w, 3)``."""
    h, w = shape
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    warp = 18 * _smooth_noise(rng, shape, 90) + 4 * _smooth_noise(rng, shape, 20)
    period = rng.uniform(5.0, 8.0)
    grain = np.sin(2 * np.pi * (yy + warp) / period)
    fine = _smooth_noise(rng, shape, 3)
    base = np.array([110, 158, 196], np.float32) * rng.uniform(0.92, 1.06)
    tone = 1 + 0.07 * grain[..., None] + 0.05 * fine[..., None] \
        + 0.06 * _smooth_noise(rng, shape, 150)[..., None]
    img = base * tone
    plank = rng.uniform(110, 160)
    offset = rng.uniform(0, plank)
    rows = ((yy + offset) // plank).astype(np.int32)
    shades = rng.uniform(0.9, 1.1, rows.max() + 2).astype(np.float32)
    img *= shades[rows][..., None]
    seam = np.abs((yy + offset) % plank) < 1.3
    img[seam] *= 0.55
    for r in range(rows.max() + 1):
        x_joint = rng.uniform(0, w)
        band = (rows == r) & (np.abs(xx - x_joint) < 1.0)
        img[band] *= 0.6
    return np.clip(img, 0, 255).astype(np.uint8)


def granite_texture(rng: np.random.Generator, shape: tuple[int, int]) -> npt.NDArray[np.uint8]:
    """Grey speckled stone, 1 px per mm, BGR ``uint8`` ``(h, w, 3)``."""
    h, w = shape
    base = np.array([128, 131, 136], np.float32) * rng.uniform(0.85, 1.1)
    img = base * (1 + 0.10 * _smooth_noise(rng, shape, 60)[..., None]
                  + 0.06 * _smooth_noise(rng, shape, 12)[..., None])
    for cell, level, color in ((4.0, 0.45, (40, 40, 46)), (5.0, 0.5, (205, 208, 214)),
                               (6.0, 0.55, (105, 115, 160)), (3.0, 0.5, (70, 72, 80))):
        m = (_smooth_noise(rng, shape, cell) > level)[..., None]
        img = np.where(m, 0.35 * img + 0.65 * np.array(color, np.float32), img)
    img += rng.standard_normal(img.shape, dtype=np.float32) * np.float32(3.0)
    return np.clip(img, 0, 255).astype(np.uint8)


class Kitchen:
    """The fixed parts of a seed's virtual kitchen.

    Args:
        seed: chooses the camera, the light, the counter's material and its pattern.

    The class attributes say what differs between looks (``kitchenact synth --look``):
    the object types, the distractors (and which object each is put beside), and the
    depth camera (``None``: depth registered to the colour camera).
    """

    look = "default"
    specs: Mapping[str, ObjectSpec] = SPECS
    distractors: tuple[str, ...] = DISTRACTORS
    distractor_beside: Mapping[str, str] = {}
    depth_camera = None

    def __init__(self, seed: int) -> None:
        self.seed = seed
        self.cache: dict = {}
        self.camera: CameraModel = random_camera(seed)
        rng = np.random.default_rng([seed, 202])
        az = rng.uniform(0, 2 * np.pi)
        el = np.deg2rad(rng.uniform(48, 66))
        direction = np.array([np.cos(az) * np.cos(el), np.sin(az) * np.cos(el), np.sin(el)])
        self.light = Light(direction, ambient=0.42, diffuse=0.62,
                           color=(rng.uniform(0.92, 1.0), rng.uniform(0.97, 1.02),
                                  rng.uniform(1.0, 1.06)))
        self.material = "wood" if rng.uniform() < 0.6 else "granite"
        self.views = {s: View(self.camera.canvas(s), self.camera.R, self.camera.t)
                      for s in (1, SUPERSAMPLE)}
        self._counter = {s: self._render_counter(self.views[s], rng_seed=[seed, 303])
                         for s in (SUPERSAMPLE,)}
        self.counter_depth = {s: plane_depth(v) for s, v in self.views.items()}
        self.vignette = self._vignette()
        nrng = np.random.default_rng([seed, 404])
        shape = (self.camera.height, self.camera.width, 3)
        sigma = 2.3
        self._noise = []
        for _ in range(6):
            n = nrng.standard_normal(shape, dtype=np.float32) * np.float32(sigma)
            self._noise.append((np.clip(n, 0, 40).astype(np.uint8),
                                np.clip(-n, 0, 40).astype(np.uint8)))

    def arm_painter(self, view: View, seed: int) -> ArmPainter:
        """Draws the person of a session's seed in this kitchen."""
        return ArmPainter(view, self.light, ArmStyle.from_seed(seed))

    # ------------------------------------------------------------ counter

    def counter_to_canvas(self, scale: int) -> npt.NDArray[np.float64]:
        """Homography counter mm (z = 0) -> canvas px at ``scale``."""
        view = self.views[scale]
        return view.canvas.K @ np.column_stack([view.R[:, 0], view.R[:, 1], view.t])

    def _render_counter(self, view: View, rng_seed) -> npt.NDArray[np.float32]:
        H = self.counter_to_canvas(view.canvas.scale)
        Hinv = np.linalg.inv(H)
        c = view.canvas
        corners = np.array([[0, 0], [c.width, 0], [c.width, c.height], [0, c.height]],
                           np.float64).reshape(-1, 1, 2)
        mm = cv2.perspectiveTransform(corners, Hinv).reshape(-1, 2)
        x0, y0 = np.floor(mm.min(0)) - 20
        x1, y1 = np.ceil(mm.max(0)) + 20
        x0, x1 = max(x0, -2500), min(x1, 2500)
        y0, y1 = max(y0, -2500), min(y1, 2500)
        rng = np.random.default_rng(rng_seed)
        shape = (int(y1 - y0), int(x1 - x0))
        tex = wood_texture(rng, shape) if self.material == "wood" else granite_texture(rng, shape)
        # texture px (col, row) -> counter mm (x0 + col, y0 + row)
        T = np.array([[1, 0, x0], [0, 1, y0], [0, 0, 1]], np.float64)
        img = cv2.warpPerspective(tex, H @ T, (c.width, c.height), flags=cv2.INTER_LINEAR,
                                  borderMode=cv2.BORDER_REFLECT)
        shade = self.light.shade(np.array([0.0, 0.0, 1.0]))
        return img.astype(np.float32) * (shade * np.array(self.light.color, np.float32))

    def _vignette(self) -> npt.NDArray[np.uint8]:
        """Multiplicative falloff (255 = 1.0) on the output image, ``(h, w, 3)`` uint8."""
        cam = self.camera
        u, v = np.meshgrid(np.arange(cam.width), np.arange(cam.height))
        r2 = ((u - cam.K[0, 2]) ** 2 + (v - cam.K[1, 2]) ** 2) / (cam.K[0, 2] ** 2
                                                                 + cam.K[1, 2] ** 2)
        gain = 1 - 0.32 * r2 ** 1.3
        return np.repeat((np.clip(gain, 0, 1) * 255)[..., None], 3, 2).astype(np.uint8)

    # ------------------------------------------------------------ shadows

    def shadow_polygon(self, faces: list[Face]) -> npt.NDArray[np.float64] | None:
        """Convex hull (counter mm) of the shadow a mesh casts on z = 0, ``(n, 2)``."""
        if not faces:
            return None
        pts = np.vstack([f.verts for f in faces])
        L = self.light.direction
        flat = pts[:, :2] - pts[:, 2:3] / L[2] * L[:2]
        hull = cv2.convexHull(flat.astype(np.float32))
        return hull.reshape(-1, 2).astype(np.float64)

    def shadow_mask(self, polygons: list[npt.NDArray[np.float64]], scale: int,
                    blur_mm: float = 9.0, contact: list[npt.NDArray[np.float64]] | None = None,
                    ) -> npt.NDArray[np.float32]:
        """Soft shadow strength in [0, 1] on the canvas at ``scale``, ``(H, W)`` float32."""
        c = self.views[scale].canvas
        H = self.counter_to_canvas(scale)
        mask = np.zeros((c.height, c.width), np.float32)
        for poly in polygons:
            px = cv2.perspectiveTransform(poly.reshape(-1, 1, 2), H).reshape(-1, 2)
            cv2.fillPoly(mask, [np.round(px * 4).astype(np.int32)], 1.0, cv2.LINE_AA, 2)
        sigma = blur_mm * 0.5 * scale
        mask = cv2.GaussianBlur(mask, (0, 0), sigma)
        if contact:
            cmask = np.zeros_like(mask)
            for poly in contact:
                px = cv2.perspectiveTransform(poly.reshape(-1, 1, 2), H).reshape(-1, 2)
                cv2.fillPoly(cmask, [np.round(px * 4).astype(np.int32)], 1.0, cv2.LINE_AA, 2)
            cmask = cv2.GaussianBlur(cmask, (0, 0), 2.0 * scale)
            mask = np.maximum(mask, 0.8 * cmask)
        return np.clip(mask, 0, 1)

    def shadow_factor(self) -> float:
        """Brightness of the counter in full shadow relative to lit counter."""
        lit = self.light.shade(np.array([0.0, 0.0, 1.0]))
        return self.light.ambient / lit

    # ------------------------------------------------------------ static scenes

    def render_static(self, placements: list[Placement],
                      extra: list[list[Face]] | None = None) -> StaticLayer:
        """Render objects standing on the counter, supersampled, with cast shadows.

        ``extra`` meshes (a chessboard) are drawn and shadowed but get no instance id.
        """
        s = SUPERSAMPLE
        view = self.views[s]
        meshes = [p.faces() for p in placements]
        extra = extra or []
        shadows = [self.shadow_polygon(m) for m in meshes + extra]
        contact = [_grow(p.footprint(), 3.0) for p in placements]
        smask = self.shadow_mask([p for p in shadows if p is not None], s, contact=contact)
        dark = 1 - (1 - self.shadow_factor()) * smask
        color = self._counter[s] * dark[..., None]
        buf = Buffers(color.astype(np.float32), self.counter_depth[s].copy())
        # Opaque meshes first so the transparent glass blends over what lies behind it.
        order = sorted(range(len(meshes)),
                       key=lambda i: any(f.alpha < 1 for f in meshes[i]))
        for mesh in extra:
            draw_mesh(mesh, view, buf, self.light, -1)
        for i in order:
            draw_mesh(meshes[i], view, buf, self.light, i)
        c1 = self.views[1].canvas
        color1 = cv2.resize(np.clip(buf.color, 0, 255), (c1.width, c1.height),
                            interpolation=cv2.INTER_AREA)
        depth1 = buf.depth[::s, ::s][: c1.height, : c1.width].copy()
        ids1 = buf.ids[::s, ::s][: c1.height, : c1.width].copy()
        return StaticLayer(np.clip(color1 + 0.5, 0, 255).astype(np.uint8), depth1, ids1,
                           list(placements))

    # ------------------------------------------------------------ sensor

    def exposure(self, t: float) -> npt.NDArray[np.float64]:
        """Per-channel gain (B, G, R) at time ``t`` (s): slow exposure and white balance drift."""
        rng = np.random.default_rng([self.seed, 505])
        ph = rng.uniform(0, 2 * np.pi, 4)
        g = 1 + 0.045 * np.sin(2 * np.pi * t / 41 + ph[0]) + 0.02 * np.sin(2 * np.pi * t / 13
                                                                           + ph[1])
        wb_b = 1 + 0.025 * np.sin(2 * np.pi * t / 57 + ph[2])
        wb_r = 1 + 0.025 * np.sin(2 * np.pi * t / 67 + ph[3])
        return np.array([g * wb_b, g, g * wb_r])

    def _gain_map(self, t: float) -> npt.NDArray[np.uint8]:
        """Vignetting times exposure gain as ``uint8`` in units of 1/128, ``(h, w, 3)``.

        The drift is slow, so the map is refreshed once per second of session time.
        """
        key = round(t)
        cached = self.cache.get("gain_map")
        if cached is not None and cached[0] == key:
            return cached[1]
        gain = self.exposure(float(key))
        vmap = self.vignette.astype(np.float32) * (gain.astype(np.float32) * (128 / 255))
        gmap = np.clip(vmap + 0.5, 0, 255).astype(np.uint8)
        self.cache["gain_map"] = (key, gmap)
        return gmap

    def finish(self, canvas_bgr: npt.NDArray[np.uint8], t: float, frame_index: int,
               ) -> npt.NDArray[np.uint8]:
        """Sensor output: distort, vignette, expose, add noise. Returns ``(h, w, 3)`` uint8."""
        img = self.camera.distort(canvas_bgr)
        img = cv2.multiply(img, self._gain_map(t), scale=1 / 128)
        k = len(self._noise)
        pos = self._noise[(frame_index * 3) % k][0]
        neg = self._noise[(frame_index * 5 + 1) % k][1]
        img = cv2.add(img, pos)
        return cv2.subtract(img, neg)


def _grow(poly: npt.NDArray[np.float64], mm: float) -> npt.NDArray[np.float64]:
    """Push a polygon's corners ``mm`` away from its centroid."""
    c = poly.mean(0)
    d = poly - c
    n = np.linalg.norm(d, axis=1, keepdims=True)
    return c + d * (n + mm) / np.maximum(n, 1e-6)


def jpeg_roundtrip(img: npt.NDArray[np.uint8], quality: int = 90) -> npt.NDArray[np.uint8]:
    """Encode and decode as JPEG so stills carry JPEG artefacts like a camera's."""
    ok, data = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, quality])
    return cv2.imdecode(data, cv2.IMREAD_COLOR)
