"""The second look's kitchen: camera, lamps and window, counter top, sensor.

Differences from the present look, part by part:

- camera: 0.7-1.5 m above the counter, 0-40 degrees from vertical, a focal length
  chosen to frame 1.0-1.4 m of counter (about 400-1150 px), barrel or pincushion lens;
- light: one to three ceiling lamps, warm or cool, and often a window low on one side,
  each casting its own soft shadow (the window's softest), with light falling off away
  from each lamp;
- counter: wood, stone, tiles or laminate, light or dark (:mod:`.surfaces`);
- sensor: auto-exposure in steps of 1/6 EV metered on each frame (a dark sleeve coming
  in brightens the whole image by a step or two), a fixed white-balance error, a softer
  lens, noise that grows with the gain;
- depth: an unregistered depth camera (:mod:`.depth`).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.synth.arm import ArmPainter
from kitchenact_cli.synth.camera import CameraModel
from kitchenact_cli.synth.render import Buffers, Face, Light, View, draw_mesh, plane_depth
from kitchenact_cli.synth.scene import SUPERSAMPLE, Kitchen, Placement, StaticLayer, _grow
from kitchenact_cli.synth.second.depth import DepthCamera
from kitchenact_cli.synth.second.goods import BESIDE, DISTRACTORS, specs_for
from kitchenact_cli.synth.second.people import SleevePainter, person
from kitchenact_cli.synth.second.surfaces import counter_top

EV_STEP = 1.0 / 6.0  # the auto-exposure's step (EV)
WARM = np.array([0.72, 0.88, 1.12])  # BGR of a 2700 K lamp relative to white
COOL = np.array([1.08, 1.02, 0.93])
DAYLIGHT = np.array([1.15, 1.04, 0.90])


def second_camera(seed: int) -> CameraModel:
    """The colour camera of a seed: height, tilt and focal length vary together.

    The focal length frames 1.0-1.4 m of counter at the target whatever the height, so
    a high camera has a long lens and a low one a wide lens.
    """
    rng = np.random.default_rng([seed, 9101])
    height = rng.uniform(700.0, 1500.0)
    tilt = np.deg2rad(rng.uniform(0.0, 40.0))
    azimuth = np.deg2rad(rng.uniform(-15.0, 15.0))
    target = np.array([100.0 + rng.uniform(-50, 50), 70.0 + rng.uniform(-40, 40), 0.0])
    distance = height / np.cos(tilt)
    f = 640.0 * distance / rng.uniform(1000.0, 1400.0)
    K = np.array([[f, 0, 319.5 + rng.uniform(-12, 12)],
                  [0, f * rng.uniform(0.995, 1.005), 239.5 + rng.uniform(-10, 10)],
                  [0, 0, 1]])
    k1 = rng.uniform(-0.25, 0.1)
    dist = np.array([k1, rng.uniform(0.0, 0.12) if k1 < 0 else rng.uniform(-0.08, 0.0),
                     rng.uniform(-0.002, 0.002), rng.uniform(-0.002, 0.002), 0.0])
    back = height * np.tan(tilt)
    position = target + np.array([back * np.sin(azimuth), -back * np.cos(azimuth), height])
    forward = target - position
    forward /= np.linalg.norm(forward)
    right = np.array([np.cos(azimuth), np.sin(azimuth), 0.0])  # level, across the view
    down = np.cross(forward, right)
    R = np.stack([right, down, forward])
    a = np.deg2rad(rng.uniform(-5, 5))
    roll = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    R = roll @ R
    return CameraModel(K=K, dist=dist, R=R, t=-R @ position)


@dataclass(frozen=True)
class Lamp:
    """A light source seen from the counter.

    Attributes:
        direction: unit vector from the counter towards it.
        color: BGR strength on a surface facing it (``(3,)``).
        soft_mm: blur of its shadows on the counter (its size).
        spot: counter point (mm) under it; its light falls off away from there.
        reach_mm: distance over which it falls to about a third.
    """

    direction: npt.NDArray[np.float64]
    color: npt.NDArray[np.float64]
    soft_mm: float
    spot: npt.NDArray[np.float64]
    reach_mm: float


class Lamps:
    """Several lamps and an ambient term, shading per colour channel.

    Has the interface the rasteriser uses of :class:`~kitchenact_cli.synth.render.Light`
    (``direction`` for highlights, ``color``, ``shade``), with ``shade`` returning BGR.
    """

    def __init__(self, lamps: list[Lamp], ambient: npt.NDArray[np.float64]) -> None:
        self.lamps = lamps
        self.ambient_bgr = ambient
        self.color = (1.0, 1.0, 1.0)
        strongest = max(lamps, key=lambda lamp: float(lamp.color.sum() * lamp.direction[2]))
        self.direction = strongest.direction
        self.dominant = strongest

    def shade(self, normal: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """BGR brightness of a face with ``normal``."""
        out = self.ambient_bgr.copy()
        for lamp in self.lamps:
            out += lamp.color * max(0.0, float(normal @ lamp.direction))
        return out

    def on_counter(self, lamp: Lamp) -> npt.NDArray[np.float64]:
        """BGR light one lamp gives the counter."""
        return lamp.color * max(0.0, float(lamp.direction[2]))

    def scalar(self) -> Light:
        """A one-lamp stand-in (the arm painter shades with a number)."""
        top = self.shade(np.array([0.0, 0.0, 1.0]))
        level = float(top.mean())
        dz = max(float(self.direction[2]), 0.2)
        return Light(self.direction, ambient=0.45 * level, diffuse=0.55 * level / dz,
                     color=tuple(float(v) for v in top / level))  # type: ignore[arg-type]


def _direction(azimuth: float, elevation: float) -> npt.NDArray[np.float64]:
    return np.array([np.cos(azimuth) * np.cos(elevation), np.sin(azimuth) * np.cos(elevation),
                     np.sin(elevation)])


def random_lamps(seed: int, target: npt.NDArray[np.float64]) -> Lamps:
    """One to three ceiling lamps, warm or cool, and (seven seeds in ten) a window."""
    rng = np.random.default_rng([seed, 9202])
    lamps = []
    warm_room = rng.uniform() < 0.5
    for _ in range(int(rng.integers(1, 4))):
        tint = WARM if (rng.uniform() < 0.8) == warm_room else COOL
        az, el = rng.uniform(0, 2 * np.pi), np.deg2rad(rng.uniform(50, 85))
        d = _direction(az, el)
        up = rng.uniform(900, 1600)
        spot = target[:2] + d[:2] / max(d[2], 0.1) * up
        lamps.append(Lamp(d, tint * rng.uniform(0.4, 1.0), rng.uniform(6, 16), spot,
                          rng.uniform(1200, 2200)))
    if rng.uniform() < 0.7:
        # a window at the far side or at one end of the counter, low and wide
        az = rng.choice([0.0, np.pi / 2, np.pi]) + rng.uniform(-0.4, 0.4)
        d = _direction(az, np.deg2rad(rng.uniform(18, 35)))
        lamps.append(Lamp(d, DAYLIGHT * rng.uniform(0.6, 1.2), rng.uniform(25, 40),
                          target[:2] + d[:2] * 1500, rng.uniform(1500, 2500)))
    ambient = (DAYLIGHT if rng.uniform() < 0.5 else WARM) * rng.uniform(0.18, 0.32)
    level = rng.uniform(0.8, 1.15)  # a dim or a bright kitchen
    top = ambient + sum(lamp.color * max(0.0, lamp.direction[2]) for lamp in lamps)
    k = level / float(top.mean())
    return Lamps([Lamp(lamp.direction, lamp.color * k, lamp.soft_mm, lamp.spot, lamp.reach_mm)
                  for lamp in lamps], ambient * k)


class SecondKitchen(Kitchen):
    """A seed's kitchen of the second look (``kitchenact synth --look second``)."""

    look = "second"
    light: Lamps  # type: ignore[assignment]
    distractors = DISTRACTORS
    distractor_beside = BESIDE

    def __init__(self, seed: int) -> None:  # noqa: PLR0915 (one set-up)
        self.seed = seed
        self.cache: dict = {}
        self.camera = second_camera(seed)
        self.specs = specs_for(seed)
        target = self.camera.pixel_to_counter([[self.camera.width / 2,
                                                self.camera.height / 2]])[0]
        self.light = random_lamps(seed, target)
        self.views = {s: View(self.camera.canvas(s), self.camera.R, self.camera.t)
                      for s in (1, SUPERSAMPLE)}
        rng = np.random.default_rng([seed, 9303])
        self._albedo, self.material, self.dark = self._counter_albedo(rng)
        self.counter_bgr = tuple(int(v) for v in self._albedo.reshape(-1, 3).mean(0))
        self.counter_depth = {s: plane_depth(v) for s, v in self.views.items()}
        srng = np.random.default_rng([seed, 9404])
        self.blur = float(srng.uniform(0.0, 0.7))
        self.white_balance = srng.uniform(0.94, 1.06, 3)
        self.target_level = float(srng.uniform(105, 135))
        self.illumination = self._illumination()
        self.vignette = self._soft_vignette(float(srng.uniform(0.1, 0.35)))
        sigma = float(srng.uniform(1.5, 3.2))
        shape = (self.camera.height, self.camera.width, 3)
        self._noise = []
        for _ in range(6):
            n = srng.standard_normal(shape, dtype=np.float32) * np.float32(sigma)
            self._noise.append((np.clip(n, 0, 40).astype(np.uint8),
                                np.clip(-n, 0, 40).astype(np.uint8)))
        self.depth_camera = DepthCamera(self, np.random.default_rng([seed, 9505]))

    def arm_painter(self, view: View, seed: int) -> ArmPainter:
        """The person of a session's seed: skin, sleeve colour (maybe the counter's), length."""
        style, short = person(seed, self.counter_bgr)
        return SleevePainter(view, self.light.scalar(), style, short)

    # ------------------------------------------------------------ counter and light

    def _counter_albedo(self, rng: np.random.Generator):
        view = self.views[SUPERSAMPLE]
        H = self.counter_to_canvas(SUPERSAMPLE)
        c = view.canvas
        corners = np.array([[0, 0], [c.width, 0], [c.width, c.height], [0, c.height]],
                           np.float64).reshape(-1, 1, 2)
        mm = cv2.perspectiveTransform(corners, np.linalg.inv(H)).reshape(-1, 2)
        x0, y0 = np.maximum(np.floor(mm.min(0)) - 20, -2500)
        x1, y1 = np.minimum(np.ceil(mm.max(0)) + 20, 2500)
        material, dark, tex = counter_top(rng, (int(y1 - y0), int(x1 - x0)))
        T = np.array([[1, 0, x0], [0, 1, y0], [0, 0, 1]], np.float64)
        img = cv2.warpPerspective(tex, H @ T, (c.width, c.height), flags=cv2.INTER_LINEAR,
                                  borderMode=cv2.BORDER_REFLECT)
        return img.astype(np.float32), material, dark

    def _illumination(self) -> npt.NDArray[np.float32]:
        """Light falling off away from each lamp, on the output image, 1 at the centre."""
        cam = self.camera
        gx, gy = np.meshgrid(np.linspace(0, cam.width - 1, 33), np.linspace(0, cam.height - 1, 25))
        grid = np.column_stack([gx.ravel(), gy.ravel()])
        at = cam.pixel_to_counter(grid)
        centre = cam.pixel_to_counter([[cam.width / 2, cam.height / 2]])

        def level(points):
            total = np.full(len(points), float(self.light.ambient_bgr.mean()))
            for lamp in self.light.lamps:
                r = np.linalg.norm(points - lamp.spot, axis=1) / lamp.reach_mm
                total += float(self.light.on_counter(lamp).mean()) / (1 + r * r) ** 1.5
            return total

        ratio = (level(at) / level(centre)[0]).reshape(gx.shape).astype(np.float32)
        return cv2.resize(ratio, (cam.width, cam.height), interpolation=cv2.INTER_CUBIC)

    def _soft_vignette(self, strength: float) -> npt.NDArray[np.float32]:
        cam = self.camera
        u, v = np.meshgrid(np.arange(cam.width), np.arange(cam.height))
        r2 = ((u - cam.K[0, 2]) ** 2 + (v - cam.K[1, 2]) ** 2) / (cam.K[0, 2] ** 2
                                                                 + cam.K[1, 2] ** 2)
        return (1 - strength * r2).astype(np.float32)

    def shadow_factor(self) -> float:
        """Counter brightness in the strongest lamp's shadow relative to full light."""
        top = self.light.shade(np.array([0.0, 0.0, 1.0]))
        lost = self.light.on_counter(self.light.dominant)
        return float(1 - lost.mean() / top.mean())

    # ------------------------------------------------------------ static scenes

    def render_static(self, placements: list[Placement],
                      extra: list[list[Face]] | None = None) -> StaticLayer:
        """Objects on the counter, supersampled, each lamp casting its own soft shadow."""
        s = SUPERSAMPLE
        view = self.views[s]
        meshes = [p.faces() for p in placements]
        extra = extra or []
        c2 = view.canvas
        c1 = self.views[1].canvas
        lit = np.empty((c2.height, c2.width, 3), np.float32)
        lit[:] = self.light.shade(np.array([0.0, 0.0, 1.0])).astype(np.float32)
        casters = meshes + extra
        if casters:
            for lamp in self.light.lamps:
                polys = [_cast(m, lamp.direction) for m in casters]
                mask = self.shadow_mask([p for p in polys if p is not None], 1,
                                        blur_mm=lamp.soft_mm)
                mask = cv2.resize(mask, (c2.width, c2.height), interpolation=cv2.INTER_LINEAR)
                lit -= mask[..., None] * self.light.on_counter(lamp).astype(np.float32)
            if placements:  # where a base meets the counter, less ambient light reaches
                contact = [_grow(p.footprint(), 4.0) for p in placements]
                occl = self.shadow_mask(contact, 1, blur_mm=6.0)
                occl = cv2.resize(occl, (c2.width, c2.height), interpolation=cv2.INTER_LINEAR)
                lit *= (1 - 0.35 * occl)[..., None]
        color = self._albedo * lit
        buf = Buffers(color, self.counter_depth[s].copy())
        order = sorted(range(len(meshes)), key=lambda i: any(f.alpha < 1 for f in meshes[i]))
        for mesh in extra:
            draw_mesh(mesh, view, buf, self.light, -1)
        for i in order:
            draw_mesh(meshes[i], view, buf, self.light, i)
        color1 = cv2.resize(np.clip(buf.color, 0, 255), (c1.width, c1.height),
                            interpolation=cv2.INTER_AREA)
        depth1 = buf.depth[::s, ::s][: c1.height, : c1.width].copy()
        ids1 = buf.ids[::s, ::s][: c1.height, : c1.width].copy()
        return StaticLayer(np.clip(color1 + 0.5, 0, 255).astype(np.uint8), depth1, ids1,
                           list(placements))

    # ------------------------------------------------------------ sensor

    def exposure_step(self, img: npt.NDArray[np.uint8]) -> int:
        """The auto-exposure's setting (in :data:`EV_STEP`) for a frame, metered centre-weighted."""
        small = img[::8, ::8].astype(np.float32)
        lum = small @ np.array([0.114, 0.587, 0.299], np.float32)
        h, w = lum.shape
        yy, xx = np.mgrid[0:h, 0:w]
        weight = np.exp(-(((xx - w / 2) / (0.5 * w)) ** 2 + ((yy - h / 2) / (0.5 * h)) ** 2))
        level = float((lum * weight).sum() / weight.sum())
        ev = np.log2(self.target_level / max(level, 1.0))
        return int(np.clip(np.round(ev / EV_STEP), -9, 9))

    def _exposure_map(self, step: int) -> npt.NDArray[np.uint8]:
        """Lamp falloff, vignetting, white balance and exposure, in units of 1/64."""
        key = ("gain", step)
        cached = self.cache.get(key)
        if cached is None:
            gain = self.illumination * self.vignette * np.float32(2.0 ** (step * EV_STEP))
            full = gain[..., None] * self.white_balance.astype(np.float32) * 64
            cached = np.clip(full + 0.5, 0, 255).astype(np.uint8)
            self.cache[key] = cached
        return cached

    def finish(self, canvas_bgr: npt.NDArray[np.uint8], t: float, frame_index: int,
               ) -> npt.NDArray[np.uint8]:
        """Sensor output: lens, light falloff, auto-exposure, noise; ``(h, w, 3)`` uint8."""
        img = self.camera.distort(canvas_bgr)
        if self.blur > 0.05:
            img = cv2.GaussianBlur(img, (0, 0), self.blur)
        metered = cv2.multiply(img, self._exposure_map(0), scale=1 / 64)
        step = self.exposure_step(metered)
        img = cv2.multiply(img, self._exposure_map(step), scale=1 / 64)
        k = len(self._noise)
        pos = self._noise[(frame_index * 3) % k][0]
        neg = self._noise[(frame_index * 5 + 1) % k][1]
        if step > 0:  # more gain, more noise
            pos, neg = cv2.add(pos, pos // 2), cv2.add(neg, neg // 2)
        return cv2.subtract(cv2.add(img, pos), neg)


def _cast(faces: list[Face], direction: npt.NDArray[np.float64],
          ) -> npt.NDArray[np.float64] | None:
    """Convex hull (counter mm) of a mesh's shadow on z = 0 from a lamp."""
    if not faces or direction[2] <= 0.05:
        return None
    pts = np.vstack([f.verts for f in faces])
    flat = pts[:, :2] - pts[:, 2:3] / direction[2] * direction[:2]
    return cv2.convexHull(flat.astype(np.float32)).reshape(-1, 2).astype(np.float64)
