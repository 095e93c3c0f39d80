"""Counter tops of the second look: procedural wood, stone, tiles and laminate.

Each maker returns a BGR ``uint8`` albedo at 1 px per mm, ``(h, w, 3)``, light or dark as
the random seed chooses. Nothing is read from disk.
"""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt

Image = npt.NDArray[np.uint8]


def fractal(rng: np.random.Generator, shape: tuple[int, int], cell: float,
            octaves: int = 4) -> npt.NDArray[np.float32]:
    """Sum of band-limited noises from ``cell`` px down, scaled to about [-1, 1]."""
    h, w = shape
    total = np.zeros(shape, np.float32)
    amp = 1.0
    for _ in range(octaves):
        small = rng.standard_normal((max(int(h / cell), 2) + 2, max(int(w / cell), 2) + 2))
        total += amp * cv2.resize(small.astype(np.float32), (w, h),
                                  interpolation=cv2.INTER_CUBIC)
        amp *= 0.5
        cell = max(cell / 2.2, 1.5)
    return total / np.float32(np.abs(total).max() + 1e-6)


def _finish(img: npt.NDArray[np.float32]) -> Image:
    return np.clip(img, 0, 255).astype(np.uint8)


def wood(rng: np.random.Generator, shape: tuple[int, int], dark: bool) -> Image:
    """Butcher-block strips (oak, or walnut when ``dark``) with rings and knots."""
    h, w = shape
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    angle = rng.uniform(-0.5, 0.5) + (np.pi / 2 if rng.uniform() < 0.5 else 0.0)
    across = -np.sin(angle) * xx + np.cos(angle) * yy
    strip = rng.uniform(40, 90)
    index = np.floor(across / strip).astype(np.int32)
    index -= index.min()
    count = int(index.max()) + 1
    tones = rng.uniform(0.8, 1.2, count).astype(np.float32)
    phases = rng.uniform(0, 50, count).astype(np.float32)
    base = (np.array([45, 70, 105], np.float32) if dark
            else np.array([120, 170, 215], np.float32)) * rng.uniform(0.9, 1.1)
    warp = 6 * fractal(rng, shape, 60, 3)
    rings = np.sin(2 * np.pi * (across + warp * 3 + phases[index]) / rng.uniform(2.5, 4.5))
    streak = fractal(rng, (h, w), 25, 3)
    img = base * (tones[index] * (1 + 0.09 * rings + 0.1 * streak))[..., None]
    for _ in range(int(rng.integers(2, 7))):  # knots: dark ellipses stretched along grain
        cx, cy = rng.uniform(0, w), rng.uniform(0, h)
        r = rng.uniform(4, 10)
        du = np.cos(angle) * (xx - cx) + np.sin(angle) * (yy - cy)
        dv = -np.sin(angle) * (xx - cx) + np.cos(angle) * (yy - cy)
        d = np.sqrt((du / (2.5 * r)) ** 2 + (dv / r) ** 2)
        img *= (1 - 0.45 * np.exp(-d * d * 2))[..., None]
    seam = (across % strip) < 0.9
    img[seam] *= 0.7
    return _finish(img)


def stone(rng: np.random.Generator, shape: tuple[int, int], dark: bool) -> Image:
    """Marble with veins (light) or slate with a few light veins (dark)."""
    h, w = shape
    base = (np.array([58, 60, 64], np.float32) if dark
            else np.array([222, 224, 226], np.float32)) * rng.uniform(0.92, 1.05)
    cloud = fractal(rng, shape, 120, 5)
    img = base * (1 + 0.08 * cloud)[..., None]
    vein_color = (np.array([150, 155, 160], np.float32) if dark
                  else np.array([120, 128, 140], np.float32))
    for _ in range(int(rng.integers(2, 5))):
        field = fractal(rng, shape, rng.uniform(80, 200), 5)
        vein = np.exp(-(field / rng.uniform(0.02, 0.05)) ** 2)
        img = img * (1 - 0.6 * vein[..., None]) + vein_color * 0.6 * vein[..., None]
    img += rng.standard_normal(img.shape).astype(np.float32) * 2.5
    return _finish(img)


def tiles(rng: np.random.Generator, shape: tuple[int, int], dark: bool) -> Image:
    """Square tiles with grout lines; some sets have a printed motif on every other tile."""
    h, w = shape
    size = rng.choice([75.0, 100.0, 150.0])
    grout = rng.uniform(2.0, 4.0)
    palette_light = [(215, 220, 225), (190, 215, 235), (200, 225, 205), (230, 205, 180)]
    palette_dark = [(70, 60, 40), (40, 50, 90), (45, 75, 50), (60, 60, 65)]
    palette = palette_dark if dark else palette_light
    tile = np.array(palette[int(rng.integers(len(palette)))], np.float32)
    grout_col = (np.array([150, 150, 150], np.float32) if dark
                 else np.array([120, 125, 128], np.float32)) * rng.uniform(0.8, 1.2)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    ox, oy = rng.uniform(0, size, 2)
    i = np.floor((xx + ox) / size).astype(np.int32)
    j = np.floor((yy + oy) / size).astype(np.int32)
    tone = rng.uniform(0.93, 1.07, (int(j.max() - j.min()) + 1, int(i.max() - i.min()) + 1))
    img = tile * tone[j - j.min(), i - i.min()].astype(np.float32)[..., None]
    img *= (1 + 0.03 * fractal(rng, shape, 30, 3))[..., None]
    if rng.uniform() < 0.5:  # a motif: a diamond in a second colour on the checker tiles
        accent = np.array(palette_light[int(rng.integers(len(palette_light)))], np.float32) \
            * (0.55 if not dark else 1.0)
        u = ((xx + ox) % size) / size - 0.5
        v = ((yy + oy) % size) / size - 0.5
        motif = ((np.abs(u) + np.abs(v)) < 0.3) & ((i + j) % 2 == 0)
        img[motif] = 0.3 * img[motif] + 0.7 * accent
    line = (((xx + ox) % size) < grout) | (((yy + oy) % size) < grout)
    img[line] = grout_col
    return _finish(img)


def laminate(rng: np.random.Generator, shape: tuple[int, int], dark: bool) -> Image:
    """A plain plastic top in one colour with fine speckle."""
    light = [(235, 238, 240), (205, 220, 228), (180, 200, 190), (150, 175, 210),
             (200, 200, 195)]
    darkc = [(35, 35, 38), (40, 40, 110), (70, 55, 30), (45, 70, 40), (85, 85, 88)]
    colors = darkc if dark else light
    base = np.array(colors[int(rng.integers(len(colors)))], np.float32)
    img = base * (1 + 0.025 * fractal(rng, shape, 200, 3))[..., None]
    speck = rng.random(shape) < 0.02
    img[speck] *= rng.uniform(0.8, 1.15)
    img += rng.standard_normal(img.shape).astype(np.float32) * 1.5
    return _finish(img)


MATERIALS = {"wood": wood, "stone": stone, "tiles": tiles, "laminate": laminate}


def counter_top(rng: np.random.Generator, shape: tuple[int, int],
                ) -> tuple[str, bool, Image]:
    """A seed's counter: ``(material, dark, albedo)``."""
    material = str(rng.choice(list(MATERIALS)))
    dark = bool(rng.uniform() < 0.4)
    return material, dark, MATERIALS[material](rng, shape, dark)
