"""The objects of the second look: other shapes, printed packaging, glass and metal.

The labels are those of the recipes (``cup``, ``milk``...), the things are not: a brick
carton with a cap instead of a gable-top one, a cocoa tin instead of a box, a coffee bag
box, a tall juice carton, a mug with a tapered body. Every object has three designs
(colours, printed text and pictures) and a seed picks one per object, so two kitchens
hold different packaging for the same label. The distractors look like recipe objects on
purpose: a steel knife like the spoon, an apple in the red of a mug, a wooden cutting
board in the colours of a cereal box.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.synth.objects import (
    FUNCTIONAL_CLASS,
    ObjectSpec,
    _band,
    _canvas,
    _circle,
    _grain,
    _offset,
    _rect,
    box,
    disc,
    lathe,
)
from kitchenact_cli.synth.render import Face

DESIGNS = 3
DISTRACTORS = ("knife", "apple", "board")
#: a distractor is put down beside the recipe object it resembles, when that is out
BESIDE = {"knife": "spoon", "apple": "cup", "board": "cereal"}

Color = tuple[int, int, int]
STEEL = (150, 148, 144)


@dataclass(frozen=True)
class DesignedSpec(ObjectSpec):
    """An object type of the second look: one of its designs, built on demand."""

    design: int = 0

    def own_faces(self) -> tuple[Face, ...]:
        """The mesh of this design in the object's frame, built once."""
        return _designed_faces(self.label, self.design)

    def local_faces(self) -> list[Face]:
        """The mesh in the object's own frame."""
        return list(self.own_faces())


@cache
def _designed_faces(label: str, design: int) -> tuple[Face, ...]:
    return tuple(_BUILDERS[label](design))


# ---------------------------------------------------------------- printing


def _print(img: npt.NDArray[np.uint8], text: str, centre: tuple[float, float], width: float,
           color: Color, font: int = cv2.FONT_HERSHEY_SIMPLEX, outline: Color | None = None,
           ) -> None:
    """Print ``text`` centred at ``centre`` (fractions of the image), ``width`` wide."""
    h, w = img.shape[:2]
    (tw, _), _ = cv2.getTextSize(text, font, 1.0, 2)
    scale = width * w / tw
    thick = max(int(scale * 2.0), 1)
    (tw, th), _ = cv2.getTextSize(text, font, scale, thick)
    org = (int(centre[0] * w - tw / 2), int(centre[1] * h + th / 2))
    if outline is not None:
        cv2.putText(img, text, org, font, scale, outline, thick + 3, cv2.LINE_AA)
    cv2.putText(img, text, org, font, scale, color, thick, cv2.LINE_AA)


def _fruit(img: npt.NDArray[np.uint8], centre: tuple[float, float], r: float, color: Color,
           leaf: bool = True) -> None:
    """A round fruit with a highlight and a leaf, ``r`` a fraction of the width."""
    h, w = img.shape[:2]
    c = (int(centre[0] * w), int(centre[1] * h))
    rad = max(int(r * w), 2)
    cv2.circle(img, c, rad, color, -1, cv2.LINE_AA)
    hi = tuple(min(255, int(v * 1.35) + 30) for v in color)
    cv2.circle(img, (c[0] - rad // 3, c[1] - rad // 3), max(rad // 4, 1), hi, -1, cv2.LINE_AA)
    if leaf:
        cv2.ellipse(img, (c[0] + rad // 3, c[1] - rad), (max(rad // 2, 1), max(rad // 5, 1)),
                    -30, 0, 360, (40, 140, 50), -1, cv2.LINE_AA)


def _stripes(img: npt.NDArray[np.uint8], period: float, color: Color, vertical: bool = False,
             ) -> None:
    h, w = img.shape[:2]
    n = h if not vertical else w
    step = max(int(period * n), 2)
    for k in range(0, n, 2 * step):
        if vertical:
            cv2.rectangle(img, (k, 0), (k + step, h), color, -1)
        else:
            cv2.rectangle(img, (0, k), (w, k + step), color, -1)


def _dots(img: npt.NDArray[np.uint8], seed: int, color: Color, count: int, r: float) -> None:
    rng = np.random.default_rng(seed)
    h, w = img.shape[:2]
    for _ in range(count):
        cv2.circle(img, (int(rng.uniform(0, w)), int(rng.uniform(0, h))), max(int(r * w), 1),
                   color, -1, cv2.LINE_AA)


def _panel(w_mm: float, h_mm: float, color: Color) -> npt.NDArray[np.uint8]:
    return _canvas(w_mm, h_mm, color)


def _carton(w: float, d: float, h: float, front, side, top_color: Color,
            cap: Color | None, cap_r: float = 14.0) -> list[Face]:
    """A brick carton (front/back print, side print), a flat top and a screw cap."""
    tx = {"front": front, "back": front, "left": side, "right": side}
    faces = box(w, d, h, top_color, tx, top_color=top_color)
    if cap is not None:
        faces += _offset(lathe([(cap_r, 0), (cap_r, 16)], cap, n=16, top_color=cap,
                               gloss=0.3), dx=w * 0.22, dz=h)
    return faces


# ---------------------------------------------------------------- recipe objects


def _milk(design: int) -> list[Face]:
    w, d, h = 90.0, 62.0, 200.0
    ground, ink, accent = [((226, 228, 228), (160, 80, 20), (40, 40, 40)),
                           ((235, 205, 160), (255, 255, 255), (120, 60, 10)),
                           ((222, 226, 230), (40, 40, 190), (60, 150, 60))][design]
    front = _panel(w, h, ground)
    if design == 0:  # a cow: black patches on white, blue wave band
        _band(front, 0.55, 0.75, ink)
        cv2.ellipse(front, (int(front.shape[1] * .5), int(front.shape[0] * .42)),
                    (int(front.shape[1] * .3), int(front.shape[0] * .08)), 0, 0, 360,
                    (250, 250, 250), -1, cv2.LINE_AA)
        _dots(front, 31, accent, 5, 0.06)
        _print(front, "MILK", (0.5, 0.65), 0.7, (255, 255, 255))
    elif design == 1:  # light blue, a glass of milk
        cv2.rectangle(front, (int(front.shape[1] * .35), int(front.shape[0] * .45)),
                      (int(front.shape[1] * .65), int(front.shape[0] * .8)), (250, 250, 250), -1)
        _print(front, "FRESH", (0.5, 0.18), 0.8, ink, outline=accent)
        _print(front, "MILK", (0.5, 0.32), 0.6, accent)
    else:  # white with a red top band and a green meadow
        _band(front, 0.0, 0.22, ink)
        _band(front, 0.82, 1.0, accent)
        _print(front, "LAIT", (0.5, 0.11), 0.6, (255, 255, 255))
        _print(front, "1 L", (0.5, 0.5), 0.45, ink)
    side = _panel(d, h, ground)
    _band(side, 0.55, 0.75, ink) if design == 0 else _band(side, 0.0, 0.22, ink)
    return _carton(w, d, h, _grain(front, 40 + design), _grain(side, 43 + design), ground,
                   (ink if design != 1 else accent))


def _sugar(design: int) -> list[Face]:
    w, d, h = 100.0, 60.0, 135.0
    ground, ink = [((230, 232, 232), (170, 90, 230)), ((95, 140, 185), (30, 50, 80)),
                   ((160, 100, 30), (255, 255, 255))][design]
    front = _panel(w, h, ground)
    _print(front, ["SUGAR", "CANE", "ZUCKER"][design], (0.5, 0.25), 0.85, ink)
    for k in range(3):  # sugar cubes
        x = 0.22 + 0.22 * k
        cv2.rectangle(front, (int(front.shape[1] * x), int(front.shape[0] * .55)),
                      (int(front.shape[1] * (x + .15)), int(front.shape[0] * .7)),
                      (235, 238, 240) if design != 0 else (200, 200, 210), -1)
    side = _panel(d, h, ground)
    _band(side, 0.1, 0.2, ink)
    faces = box(w, d, h, ground, {"front": _grain(front, 50 + design),
                                  "back": _grain(front, 53 + design), "left": side,
                                  "right": side})
    # a folded paper top, narrower than the bag
    faces += _offset(box(w, d * 0.3, 12, ground), dz=h)
    return faces


def _chocolate(design: int) -> list[Face]:
    r, h = 42.0, 150.0
    ground, band, ink = [((30, 45, 75), (60, 180, 220), (230, 240, 245)),
                         ((40, 40, 180), (240, 240, 240), (255, 255, 255)),
                         ((110, 40, 90), (40, 200, 240), (245, 245, 255))][design]
    label = _panel(2 * np.pi * r, 110.0, ground)
    _band(label, 0.15, 0.4, band)
    for k in (0.25, 0.75):
        _print(label, ["COCOA", "CACAO", "CHOCO"][design], (k, 0.27), 0.18,
               ground if design != 1 else (40, 40, 180))
        # a steaming cup
        cx, cy = k, 0.68
        hh, ww = label.shape[:2]
        cv2.rectangle(label, (int(ww * (cx - .04)), int(hh * (cy - .08))),
                      (int(ww * (cx + .04)), int(hh * (cy + .12))), ink, -1)
        cv2.circle(label, (int(ww * (cx + .05)), int(hh * (cy + .02))), int(hh * .05), ink, 3)
    label = _grain(label, 60 + design)
    faces = lathe([(r - 2, 0), (r, 3), (r, 20), (r, 130), (r, 140)], ground, texture=label,
                  tex_band=(20, 130), gloss=0.5)
    faces += lathe([(r + 1, 140), (r + 1, h)], STEEL, top_color=STEEL, gloss=0.9)
    return faces


def _coffee(design: int) -> list[Face]:
    w, d, h = 105.0, 70.0, 175.0
    ground, band, ink = [((25, 25, 28), (20, 120, 235), (240, 240, 240)),
                         ((50, 110, 30), (220, 235, 240), (255, 255, 255)),
                         ((30, 30, 160), (60, 190, 230), (250, 250, 250))][design]
    front = _panel(w, h, ground)
    _band(front, 0.3, 0.45, band)
    _print(front, ["COFFEE", "ESPRESSO", "KAFFEE"][design], (0.5, 0.2), 0.85, ink)
    hh, ww = front.shape[:2]
    for k in range(5):  # beans
        cx, cy = int(ww * (0.2 + 0.15 * k)), int(hh * (0.62 + 0.06 * (k % 2)))
        cv2.ellipse(front, (cx, cy), (int(ww * .05), int(ww * .035)), 30 * k, 0, 360,
                    (30, 60, 110), -1, cv2.LINE_AA)
        cv2.line(front, (cx - int(ww * .03), cy), (cx + int(ww * .03), cy), (20, 35, 60), 2)
    cv2.circle(front, (int(ww * .5), int(hh * .85)), int(ww * .05), (120, 120, 120), -1)
    side = _panel(d, h, ground)
    _band(side, 0.3, 0.45, band)
    faces = box(w, d, h, ground, {"front": _grain(front, 70 + design),
                                  "back": _grain(front, 73 + design), "left": side,
                                  "right": side}, top_color=ground)
    faces += _offset(box(w, 10, 14, ground), dz=h)  # the heat-sealed top
    return faces


def _juice(design: int) -> list[Face]:
    w, d, h = 72.0, 72.0, 235.0
    ground, fruit, ink = [((30, 140, 250), (20, 120, 245), (255, 255, 255)),
                          ((60, 190, 120), (60, 200, 150), (20, 60, 20)),
                          ((60, 40, 200), (120, 40, 170), (255, 255, 255))][design]
    front = _panel(w, h, ground)
    _band(front, 0.0, 0.12, (245, 245, 245))
    _print(front, ["ORANGE", "APPLE", "MULTI"][design], (0.5, 0.25), 0.8, ink)
    for k, (x, y) in enumerate(((0.35, 0.55), (0.65, 0.6), (0.5, 0.75))):
        _fruit(front, (x, y), 0.14, fruit if k != 2 else (20, 180, 230))
    side = _panel(d, h, ground)
    _print(side, "100%", (0.5, 0.4), 0.7, ink)
    return _carton(w, d, h, _grain(front, 80 + design), _grain(side, 83 + design), ground,
                   (40, 160, 40) if design != 1 else (40, 40, 200), cap_r=13.0)


def _cereal(design: int) -> list[Face]:
    w, d, h = 190.0, 70.0, 280.0
    ground, band, ink = [((40, 40, 200), (40, 200, 250), (255, 255, 255)),
                         ((150, 90, 30), (220, 230, 235), (255, 255, 255)),
                         ((60, 170, 110), (50, 210, 240), (30, 30, 120))][design]
    front = _panel(w, h, ground)
    _band(front, 0.05, 0.22, band)
    _print(front, ["CORN FLAKES", "MUESLI", "HONEY O'S"][design], (0.5, 0.135), 0.85,
           ground if design != 2 else ink)
    hh, ww = front.shape[:2]
    cv2.ellipse(front, (int(ww * .5), int(hh * .66)), (int(ww * .36), int(hh * .14)), 0, 0,
                180, (235, 235, 240), -1, cv2.LINE_AA)  # the bowl
    rng = np.random.default_rng(90 + design)
    for _ in range(45):
        cv2.circle(front, (int(ww * rng.uniform(.2, .8)), int(hh * rng.uniform(.56, .67))),
                   int(ww * rng.uniform(.02, .04)), (40, 150, 220), -1, cv2.LINE_AA)
    _fruit(front, (0.8, 0.45), 0.07, (40, 40, 200))
    _print(front, "NEW", (0.18, 0.4), 0.2, ink)
    side = _panel(d, h, ground)
    _band(side, 0.05, 0.22, band)
    _stripes(side, 0.04, band)
    return box(w, d, h, ground, {"front": _grain(front, 93 + design),
                                 "back": _grain(front, 96 + design), "left": side,
                                 "right": side, "top": _panel(w, d, band)})


def _cup(design: int) -> list[Face]:
    r0, r1, h = 36.0, 43.0, 100.0
    glaze = [(40, 40, 190), (220, 222, 222), (150, 140, 40)][design]
    if design == 1:  # white with blue stripes
        tex = _panel(2 * np.pi * r1, h - 8, glaze)
        _stripes(tex, 0.12, (160, 90, 30))
        faces = lathe([(r0 - 3, 0), (r0, 4), (r0 + 0.5, 8), (r1, h)], glaze, texture=tex,
                      tex_band=(8, h), gloss=0.45)
    else:
        faces = lathe([(r0 - 3, 0), (r0, 4), (r0 + 0.5, 8), (r1, h)], glaze, gloss=0.45)
    inner = tuple(int(c * 0.7) for c in glaze)
    faces.append(disc(r1 - 3, h - 10, inner, n=28))
    # a round handle: four short bars on +x
    for z0, dx, hz in ((25, r0 + 10, 55), (25, r0 + 4, 8), (72, r0 + 6, 8)):
        faces += _offset(box(12, 10, hz, glaze), dx=dx, dz=z0)
    return faces


def _glass(design: int) -> list[Face]:
    tint = [(215, 220, 215), (220, 190, 150), (170, 210, 170)][design]
    base = tuple(int(c * 0.85) for c in tint)
    faces = lathe([(33, 0), (34, 10)], base, top_color=base, alpha=0.35, gloss=0.15)
    faces += lathe([(34, 10), (42, 120)], tint, alpha=0.28, gloss=1.0, two_sided=True)
    faces += lathe([(42, 117), (42.5, 120)], (235, 240, 240), alpha=0.6, gloss=1.0,
                   two_sided=True)
    return faces


def _bowl(design: int) -> list[Face]:
    glaze = [(224, 226, 226), (40, 130, 235), (120, 125, 130)][design]
    profile = [(40, 0), (48, 8), (62, 22), (74, 40), (80, 60), (81, 66)]
    if design == 0:
        faces = lathe(profile[:-2], glaze, gloss=0.35)
        faces += lathe(profile[-3:], (170, 100, 30), gloss=0.35)  # a blue rim band
    elif design == 2:  # speckled stoneware
        tex = _panel(2 * np.pi * 80, 66, glaze)
        _dots(tex, 101, (70, 72, 75), 400, 0.003)
        faces = lathe([(40, 0), (40.5, 1), (81, 66)], glaze, texture=tex, tex_band=(1, 66),
                      gloss=0.2)
    else:
        faces = lathe(profile, glaze, gloss=0.35)
    faces.append(disc(77, 58, tuple(int(c * 0.82) for c in glaze), n=32))
    return faces


def _plate(design: int) -> list[Face]:
    body, rim = [((226, 228, 228), (226, 228, 228)), ((205, 230, 240), (60, 140, 60)),
                 ((90, 50, 30), (110, 70, 40))][design]
    faces = lathe([(85, 0), (118, 12), (126, 20)], body, n=40, gloss=0.3)
    faces.append(disc(126, 20, rim, n=40))
    faces.append(disc(119, 20.4, body, n=40, gloss=0.3))
    faces.append(disc(84, 20.8, tuple(int(c * 0.96) for c in body), n=40))
    return faces


def _spoon(design: int) -> list[Face]:
    handle = [STEEL, (60, 110, 160), (30, 30, 32)][design]
    faces = _offset(box(125, 12, 4, handle, top_color=handle), dx=-45)
    for f in faces:
        f.gloss = 0.9 if design == 0 else 0.3
    faces += _offset(box(30, 6, 3, STEEL), dx=32)
    faces += _offset(lathe([(0, 0), (15, 2), (16, 6)], STEEL, n=16, sx=1.5, sy=1.0,
                           top_color=(165, 165, 160), gloss=1.0), dx=70)
    return faces


# ---------------------------------------------------------------- distractors


def _knife(design: int) -> list[Face]:
    handle = [STEEL, (60, 110, 160), (30, 30, 32)][design]  # the spoon's handle
    faces = _offset(box(105, 16, 12, handle, top_color=handle), dx=-60)
    blade = [Face(np.array([(-7, -9, 2), (110, -9, 2), (120, -2, 2), (110, 9, 2),
                            (-7, 9, 2)]), STEEL, gloss=1.0, two_sided=True)]
    return faces + blade


def _apple(design: int) -> list[Face]:
    skin = [(40, 40, 190), (60, 180, 120), (40, 60, 170)][design]
    prof = [(r * 40, 40 + z * 40) for r, z in
            [(0.0, -1.0), (0.45, -0.9), (0.8, -0.6), (0.98, -0.15), (0.97, 0.3),
             (0.8, 0.62), (0.45, 0.85), (0.15, 0.8)]]
    faces = lathe(prof, skin, n=22, gloss=0.6, top_color=tuple(int(c * .7) for c in skin))
    faces += _offset(box(3, 3, 14, (30, 50, 80)), dz=70)
    return faces


def _board(design: int) -> list[Face]:
    wood = [(70, 150, 215), (40, 175, 230), (50, 90, 140)][design]
    top = _panel(320, 210, wood)
    _stripes(top, 0.02, tuple(int(c * 0.88) for c in wood), vertical=True)
    return box(320, 210, 18, wood, {"top": _grain(top, 110 + design, 8)})


_BUILDERS: dict[str, Callable[[int], list[Face]]] = {
    "milk": _milk, "sugar": _sugar, "chocolate": _chocolate, "coffee": _coffee,
    "juice": _juice, "cereal": _cereal, "cup": _cup, "glass": _glass, "bowl": _bowl,
    "plate": _plate, "spoon": _spoon, "knife": _knife, "apple": _apple, "board": _board,
}

_SPOON_FOOT = np.array([(-108, -6), (15, -6), (47, -3), (50, -12), (70, -16), (90, -9),
                        (94, 0), (90, 9), (70, 16), (50, 12), (47, 3), (15, 6), (-108, 6)],
                       np.float64)

#: label -> (kind, footprint, height, grip height)
_SHAPES: dict[str, tuple[str, npt.NDArray[np.float64], float, float]] = {
    "milk": ("box", _rect(90, 62), 216.0, 115.0),
    "sugar": ("box", _rect(100, 60), 147.0, 75.0),
    "chocolate": ("tin", _circle(43), 150.0, 80.0),
    "coffee": ("box", _rect(105, 70), 189.0, 95.0),
    "juice": ("box", _rect(72, 72), 251.0, 120.0),
    "cereal": ("box", _rect(190, 70), 280.0, 140.0),
    "cup": ("mug", _circle(43), 100.0, 55.0),
    "glass": ("glass", _circle(42), 120.0, 65.0),
    "bowl": ("bowl", _circle(81), 66.0, 42.0),
    "plate": ("plate", _circle(126), 21.0, 12.0),
    "spoon": ("spoon", _SPOON_FOOT, 6.0, 3.0),
    "knife": ("knife", _rect(232.5, 18, dx=3.75), 12.0, 6.0),
    "apple": ("sphere", _circle(39), 84.0, 40.0),
    "board": ("board", _rect(320, 210), 18.0, 9.0),
}


def specs_for(seed: int) -> dict[str, ObjectSpec]:
    """The object types of a seed's second-look kitchen, one design each."""
    rng = np.random.default_rng([seed, 4242])
    designs = {label: int(rng.integers(DESIGNS)) for label in _SHAPES}
    designs["knife"] = designs["spoon"]  # the same cutlery set
    if designs["cup"] == 0:
        designs["apple"] = 0  # a red apple beside a red mug
    return {label: DesignedSpec(label, kind, foot, height, grip, FUNCTIONAL_CLASS.get(label),
                                designs[label])
            for label, (kind, foot, height, grip) in _SHAPES.items()}
