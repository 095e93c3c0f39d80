"""The objects of the virtual kitchen as 3-D meshes with printed labels.

Every object is built in its own frame: origin at the centre of its footprint on the
counter, z up, mm. ``ObjectSpec.mesh(pose)`` gives the faces in the counter frame. Colours
are BGR. Similar objects are similar on purpose (milk, sugar and plate mostly white,
coffee and chocolate both brown) but each keeps a distinct label colour or size so a
colour histogram of its views can still tell it apart.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.synth.render import Face

PX_PER_MM = 2.0

#: Functional class of each recipe object (DESIGN.md, functional descriptors).
FUNCTIONAL_CLASS = {
    "spoon": "tool",
    "cup": "container",
    "glass": "container",
    "bowl": "container",
    "plate": "support",
    "coffee": "ingredient",
    "chocolate": "ingredient",
    "milk": "ingredient",
    "sugar": "ingredient",
    "juice": "ingredient",
    "cereal": "ingredient",
}

RECIPE_OBJECTS = tuple(sorted(FUNCTIONAL_CLASS))
DISTRACTORS = ("phone", "apple", "towel")


@dataclass(frozen=True)
class ObjectSpec:
    """An object type.

    Attributes:
        label: object name (``cup``).
        kind: ``box``, ``lathe``, ``spoon``... (informative).
        footprint: ``(n, 2)`` outline of the base in the object's frame (mm).
        height: height above the counter (mm).
        grip_height: where a hand holds it (mm above its base).
        functional_class: tool, container, support, ingredient, or ``None`` (distractor).
    """

    label: str
    kind: str
    footprint: npt.NDArray[np.float64]
    height: float
    grip_height: float
    functional_class: str | None

    @property
    def radius(self) -> float:
        """Largest distance (mm) of the footprint from the object's origin."""
        return float(np.linalg.norm(self.footprint, axis=1).max())

    def local_faces(self) -> list[Face]:
        """The mesh in the object's own frame."""
        return _BUILDERS[self.label]()

    def mesh(self, x: float, y: float, yaw: float, z: float = 0.0,
             tilt: tuple[float, float] | None = None) -> list[Face]:
        """Faces in the counter frame at ``(x, y)`` mm, turned ``yaw`` rad, raised ``z`` mm.

        ``tilt`` = ``(angle rad, direction rad)`` tips the object about its grip point
        towards the counter direction ``direction`` (pouring).
        """
        R = rot_z(yaw)
        origin = np.array([x, y, z])
        if tilt is not None and abs(tilt[0]) > 1e-6:
            angle, direction = tilt
            axis = np.array([-np.sin(direction), np.cos(direction), 0.0])
            T = rodrigues(axis * angle)
            grip = np.array([0.0, 0.0, self.grip_height])
            # X_world = T @ (R @ X - grip) + grip + origin
            Rall = T @ R
            tall = origin + grip - T @ grip
            return [f.transformed(Rall, tall) for f in self.own_faces()]
        return [f.transformed(R, origin) for f in self.own_faces()]

    def own_faces(self) -> tuple[Face, ...]:
        """The mesh in the object's own frame, built once."""
        return _faces(self.label)

    def footprint_at(self, x: float, y: float, yaw: float) -> npt.NDArray[np.float64]:
        """The base outline (mm, counter frame) at a pose, ``(n, 2)``."""
        return self.footprint @ rot_z(yaw)[:2, :2].T + [x, y]


def rot_z(a: float) -> npt.NDArray[np.float64]:
    """Rotation by ``a`` rad about z."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rodrigues(v: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Rotation matrix of a rotation vector (rad)."""
    return cv2.Rodrigues(np.asarray(v, np.float64).reshape(3, 1))[0]


@cache
def _faces(label: str) -> tuple[Face, ...]:
    return tuple(_BUILDERS[label]())


# ---------------------------------------------------------------- textures (labels)


def _canvas(w_mm: float, h_mm: float, color: tuple[int, int, int]) -> npt.NDArray[np.uint8]:
    w, h = max(int(w_mm * PX_PER_MM), 4), max(int(h_mm * PX_PER_MM), 4)
    img = np.empty((h, w, 3), np.uint8)
    img[:] = color
    return img


def _grain(img: npt.NDArray[np.uint8], seed: int, amount: float = 6.0) -> npt.NDArray[np.uint8]:
    """Faint print/paper texture so label faces are not perfectly flat."""
    rng = np.random.default_rng(seed)
    h, w = img.shape[:2]
    small = rng.normal(0, amount, (max(h // 6, 2), max(w // 6, 2), 1)).astype(np.float32)
    noise = cv2.resize(small, (w, h), interpolation=cv2.INTER_LINEAR)[..., None]
    return np.clip(img.astype(np.float32) + noise, 0, 255).astype(np.uint8)


def _text(img: npt.NDArray[np.uint8], text: str, centre: tuple[float, float], width: float,
          color: tuple[int, int, int], thickness: int = 0) -> None:
    """Print ``text`` centred at ``centre`` (texture px), about ``width`` px wide."""
    font = cv2.FONT_HERSHEY_DUPLEX
    (tw, th), _ = cv2.getTextSize(text, font, 1.0, 2)
    scale = width / tw
    thick = thickness or max(int(scale * 2.2), 1)
    (tw, th), _ = cv2.getTextSize(text, font, scale, thick)
    org = (int(centre[0] - tw / 2), int(centre[1] + th / 2))
    cv2.putText(img, text, org, font, scale, color, thick, cv2.LINE_AA)


def _band(img: npt.NDArray[np.uint8], y0: float, y1: float, color) -> None:
    h, w = img.shape[:2]
    cv2.rectangle(img, (0, int(y0 * h)), (w, int(y1 * h)), color, -1)


# ---------------------------------------------------------------- mesh builders


def _quad(bl, br, tr, tl, color=(128, 128, 128), texture=None, **kw) -> Face:
    verts = np.array([bl, br, tr, tl], np.float64)
    uv = None
    if texture is not None:
        h, w = texture.shape[:2]
        uv = np.array([[0, h - 1], [w - 1, h - 1], [w - 1, 0], [0, 0]], np.float64)
    return Face(verts, tuple(map(float, color)), texture, uv, **kw)


def box(w: float, d: float, h: float, color, textures: dict | None = None, z0: float = 0.0,
        top_color=None) -> list[Face]:
    """An axis-aligned box on ``z0``; ``textures`` maps front/back/left/right/top to images.

    Front faces -y (towards the person and the camera).
    """
    tx = textures or {}
    a, b = w / 2, d / 2
    z1 = z0 + h
    top_color = color if top_color is None else top_color
    return [
        _quad((-a, -b, z0), (a, -b, z0), (a, -b, z1), (-a, -b, z1), color, tx.get("front")),
        _quad((a, -b, z0), (a, b, z0), (a, b, z1), (a, -b, z1), color, tx.get("right")),
        _quad((a, b, z0), (-a, b, z0), (-a, b, z1), (a, b, z1), color, tx.get("back")),
        _quad((-a, b, z0), (-a, -b, z0), (-a, -b, z1), (-a, b, z1), color, tx.get("left")),
        _quad((-a, -b, z1), (a, -b, z1), (a, b, z1), (-a, b, z1), top_color, tx.get("top")),
        _quad((-a, b, z0), (a, b, z0), (a, -b, z0), (-a, -b, z0), color),
    ]


def lathe(profile: list[tuple[float, float]], colors, n: int = 28, texture=None,
          tex_band: tuple[float, float] | None = None, top_color=None, top_z=None,
          sx: float = 1.0, sy: float = 1.0, **kw) -> list[Face]:
    """A body of revolution: ``profile`` is ``[(r, z), ...]`` bottom to top (mm).

    ``colors`` is one BGR or one per profile band. ``texture`` wraps around the band
    ``tex_band = (z0, z1)`` (the profile must have rings at those heights). The top is
    closed at ``top_z`` (default: the last ring) with ``top_color``. ``sx, sy`` squash the
    body into an ellipse (a spoon's bowl).
    """
    faces: list[Face] = []
    angles = np.linspace(0, 2 * np.pi, n + 1)
    if isinstance(colors[0], int | float):
        colors = [colors] * (len(profile) - 1)
    for k in range(len(profile) - 1):
        (r0, z0), (r1, z1) = profile[k], profile[k + 1]
        banded = texture is not None and tex_band is not None and \
            z0 >= tex_band[0] - 1e-6 and z1 <= tex_band[1] + 1e-6
        for i in range(n):
            a0, a1 = angles[i], angles[i + 1]
            p = [(r0 * np.cos(a0) * sx, r0 * np.sin(a0) * sy, z0),
                 (r0 * np.cos(a1) * sx, r0 * np.sin(a1) * sy, z0),
                 (r1 * np.cos(a1) * sx, r1 * np.sin(a1) * sy, z1),
                 (r1 * np.cos(a0) * sx, r1 * np.sin(a0) * sy, z1)]
            if r0 < 1e-6:
                p = [p[0], p[2], p[3]]
            elif r1 < 1e-6:
                p = p[:3]
            face = Face(np.array(p), tuple(map(float, colors[k])), **kw)
            if banded and len(p) == 4:
                th, tw = texture.shape[:2]
                v0 = (tex_band[1] - z0) / (tex_band[1] - tex_band[0]) * (th - 1)
                v1 = (tex_band[1] - z1) / (tex_band[1] - tex_band[0]) * (th - 1)
                u0, u1 = i / n * (tw - 1), (i + 1) / n * (tw - 1)
                face.texture = texture
                face.uv = np.array([[u0, v0], [u1, v0], [u1, v1], [u0, v1]])
            faces.append(face)
    r_top, z_top = profile[-1]
    if top_color is not None:
        zt = z_top if top_z is None else top_z
        ring = [(r_top * np.cos(a) * sx, r_top * np.sin(a) * sy, zt) for a in angles[:-1]]
        faces.append(Face(np.array(ring), tuple(map(float, top_color)), **kw))
    return faces


def disc(r: float, z: float, color, n: int = 32, sx: float = 1.0, sy: float = 1.0,
         **kw) -> Face:
    """A horizontal disc (mm) facing up."""
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return Face(np.column_stack([r * np.cos(a) * sx, r * np.sin(a) * sy, np.full(n, z)]),
                tuple(map(float, color)), **kw)


def _offset(faces: list[Face], dx=0.0, dy=0.0, dz=0.0) -> list[Face]:
    return [f.transformed(np.eye(3), np.array([dx, dy, dz])) for f in faces]


# ---------------------------------------------------------------- the objects


WHITE_CARTON = (232, 236, 238)
WHITE_SUGAR = (236, 238, 240)


def _milk() -> list[Face]:
    w, h = 95.0, 195.0
    side = _canvas(w, h, WHITE_CARTON)
    _band(side, 0.30, 0.62, (175, 95, 25))
    _text(side, "MILK", (side.shape[1] / 2, side.shape[0] * 0.46), side.shape[1] * 0.8,
          (250, 250, 250))
    cv2.ellipse(side, (int(side.shape[1] * 0.5), int(side.shape[0] * 0.80)),
                (int(side.shape[1] * 0.3), int(side.shape[0] * 0.06)), 0, 0, 360,
                (175, 95, 25), -1, cv2.LINE_AA)
    side = _grain(side, 1)
    tx = {"front": side, "back": side, "left": _grain(_canvas(w, h, WHITE_CARTON), 2),
          "right": _grain(_canvas(w, h, WHITE_CARTON), 3)}
    faces = box(w, w, h, WHITE_CARTON, tx)
    a, g = w / 2, 28.0
    # gable top: two slanted roofs and two triangular ends
    faces += [
        _quad((-a, -a, h), (a, -a, h), (a, 0, h + g), (-a, 0, h + g), WHITE_CARTON),
        _quad((a, a, h), (-a, a, h), (-a, 0, h + g), (a, 0, h + g), WHITE_CARTON),
        Face(np.array([(a, -a, h), (a, a, h), (a, 0, h + g)]), WHITE_CARTON),
        Face(np.array([(-a, a, h), (-a, -a, h), (-a, 0, h + g)]), WHITE_CARTON),
        _quad((-a, -4, h + g), (a, -4, h + g), (a, 4, h + g + 8), (-a, 4, h + g + 8),
              (175, 95, 25), two_sided=True),
    ]
    return faces


def _sugar() -> list[Face]:
    w, d, h = 120.0, 75.0, 150.0
    front = _canvas(w, h, WHITE_SUGAR)
    _band(front, 0.12, 0.50, (150, 70, 215))
    _text(front, "SUGAR", (front.shape[1] / 2, front.shape[0] * 0.31), front.shape[1] * 0.8,
          (250, 250, 250))
    for k in range(5):
        cv2.rectangle(front, (int(front.shape[1] * (0.2 + 0.13 * k)), int(front.shape[0] * .66)),
                      (int(front.shape[1] * (0.28 + 0.13 * k)), int(front.shape[0] * .74)),
                      (200, 200, 205), -1)
    front = _grain(front, 4)
    side = _canvas(d, h, WHITE_SUGAR)
    _band(side, 0.12, 0.50, (150, 70, 215))
    side = _grain(side, 5)
    top = _canvas(w, d, WHITE_SUGAR)
    cv2.rectangle(top, (0, int(top.shape[0] * 0.35)), (top.shape[1], int(top.shape[0] * 0.65)),
                  (150, 70, 215), -1)
    return box(w, d, h, WHITE_SUGAR, {"front": front, "back": front, "left": side,
                                      "right": side, "top": _grain(top, 6)})


def _chocolate() -> list[Face]:
    w, d, h = 115.0, 80.0, 160.0
    brown = (45, 80, 125)
    front = _canvas(w, h, brown)
    _band(front, 0.20, 0.55, (35, 200, 235))
    _text(front, "COCOA", (front.shape[1] / 2, front.shape[0] * 0.375), front.shape[1] * 0.78,
          (30, 55, 95))
    cv2.circle(front, (int(front.shape[1] * 0.5), int(front.shape[0] * 0.77)),
               int(front.shape[1] * 0.16), (35, 200, 235), -1, cv2.LINE_AA)
    front = _grain(front, 7)
    side = _canvas(d, h, brown)
    _band(side, 0.20, 0.55, (35, 200, 235))
    side = _grain(side, 8)
    top = _grain(_canvas(w, d, (35, 190, 225)), 9)
    return box(w, d, h, brown, {"front": front, "back": front, "left": side, "right": side,
                                "top": top})


def _coffee() -> list[Face]:
    r, h = 44.0, 135.0
    label = _canvas(2 * np.pi * r, 60.0, (35, 35, 170))
    _text(label, "COFFEE", (label.shape[1] * 0.25, label.shape[0] * 0.5),
          label.shape[1] * 0.3, (235, 240, 245))
    _text(label, "COFFEE", (label.shape[1] * 0.75, label.shape[0] * 0.5),
          label.shape[1] * 0.3, (235, 240, 245))
    cv2.line(label, (0, int(label.shape[0] * 0.12)), (label.shape[1], int(label.shape[0] * .12)),
             (60, 170, 215), 3)
    label = _grain(label, 10)
    jar = (28, 38, 58)
    profile = [(r - 3, 0), (r, 4), (r, 35), (r, 95), (r, 110), (r - 8, 122), (r - 8, h)]
    faces = lathe(profile, jar, texture=label, tex_band=(35, 95), gloss=0.35)
    faces += lathe([(r - 6, h), (r - 6, h + 18)], (30, 30, 150), top_color=(34, 34, 160),
                   gloss=0.2)
    return faces


def _juice() -> list[Face]:
    r = 38.0
    label = _canvas(2 * np.pi * r, 70.0, (240, 245, 245))
    _text(label, "JUICE", (label.shape[1] * 0.25, label.shape[0] * 0.5), label.shape[1] * 0.28,
          (20, 120, 240))
    _text(label, "JUICE", (label.shape[1] * 0.75, label.shape[0] * 0.5), label.shape[1] * 0.28,
          (20, 120, 240))
    label = _grain(label, 11)
    orange = (25, 135, 245)
    profile = [(r - 3, 0), (r, 5), (r, 60), (r, 130), (r, 165), (r * 0.55, 195), (15, 210),
               (15, 222)]
    faces = lathe(profile, orange, texture=label, tex_band=(60, 130), gloss=0.4)
    faces += lathe([(16, 222), (16, 238)], (40, 150, 40), top_color=(45, 160, 45))
    return faces


def _cereal() -> list[Face]:
    w, d, h = 175.0, 65.0, 240.0
    yellow = (40, 195, 245)
    front = _canvas(w, h, yellow)
    _band(front, 0.08, 0.30, (40, 40, 200))
    _text(front, "CEREAL", (front.shape[1] / 2, front.shape[0] * 0.19), front.shape[1] * 0.8,
          (250, 250, 250))
    cx, cy = int(front.shape[1] * 0.5), int(front.shape[0] * 0.65)
    cv2.ellipse(front, (cx, cy), (int(front.shape[1] * 0.32), int(front.shape[0] * 0.12)),
                0, 0, 360, (245, 245, 245), -1, cv2.LINE_AA)
    rng = np.random.default_rng(12)
    for _ in range(40):
        px = int(cx + rng.uniform(-0.26, 0.26) * front.shape[1])
        py = int(cy + rng.uniform(-0.09, 0.05) * front.shape[0])
        cv2.circle(front, (px, py), int(rng.uniform(5, 9)), (30, 120, 215), -1, cv2.LINE_AA)
    front = _grain(front, 13)
    side = _canvas(d, h, yellow)
    _band(side, 0.08, 0.30, (40, 40, 200))
    side = _grain(side, 14)
    top = _grain(_canvas(w, d, yellow), 15)
    return box(w, d, h, yellow, {"front": front, "back": front, "left": side, "right": side,
                                 "top": top})


def _cup() -> list[Face]:
    r, h = 42.0, 95.0
    green = (70, 125, 45)
    faces = lathe([(r - 4, 0), (r, 4), (r, h)], green, gloss=0.35)
    faces.append(disc(r - 3, h - 8, (50, 95, 35), n=28))  # inside, seen through the rim
    # handle: a bent strap on +x
    faces += _offset(box(14, 12, 60, green), dx=r + 12, dz=18)
    faces += _offset(box(14, 12, 10, green), dx=r + 5, dz=70)
    faces += _offset(box(14, 12, 10, green), dx=r + 5, dz=18)
    return faces


def _glass() -> list[Face]:
    tint = (175, 205, 150)
    faces = lathe([(32, 0), (33, 12)], (150, 185, 140), top_color=(150, 185, 140))
    faces += lathe([(33, 12), (40, 110)], tint, alpha=0.45, gloss=0.8, two_sided=True)
    faces.append(disc(40, 110, (200, 220, 190), alpha=0.12, n=28))
    return faces


def _bowl() -> list[Face]:
    blue = (190, 140, 60)
    faces = lathe([(38, 0), (52, 12), (64, 28), (72, 45), (76, 62)], blue, gloss=0.3)
    faces.append(disc(73, 55, (205, 215, 222), n=28, gloss=0.2))
    return faces


def _plate() -> list[Face]:
    faces = lathe([(80, 0), (112, 10), (120, 16)], (210, 222, 228), n=36, gloss=0.2)
    faces.append(disc(120, 16, (90, 165, 205), n=36))
    faces.append(disc(114, 16.4, (236, 240, 242), n=36, gloss=0.2))
    faces.append(disc(78, 16.8, (228, 233, 236), n=36))
    return faces


def _spoon() -> list[Face]:
    steel = (182, 182, 176)
    # a teal plastic handle keeps the small spoon apart from grey and white objects
    faces = _offset(box(110, 13, 5, (110, 140, 20), top_color=(120, 155, 25)), dx=-38)
    faces += _offset(box(35, 6, 3, steel), dx=33)
    faces += _offset(lathe([(0, 0), (14, 2), (15, 6)], steel, n=16, sx=1.45, sy=1.0,
                           top_color=(150, 150, 146), gloss=0.9), dx=68)
    return faces


def _phone() -> list[Face]:
    top = _canvas(75, 150, (50, 45, 40))
    cv2.rectangle(top, (8, 16), (top.shape[1] - 8, top.shape[0] - 16), (90, 70, 60), -1)
    return box(75, 150, 9, (30, 30, 30), {"top": _grain(top, 16)})


def _apple() -> list[Face]:
    prof = [(r * 38, 38 + z * 38) for r, z in
            [(0.0, -1.0), (0.5, -0.87), (0.82, -0.57), (0.98, -0.15), (0.97, 0.25),
             (0.85, 0.55), (0.55, 0.85), (0.2, 0.95)]]
    faces = lathe(prof, (45, 45, 185), n=20, gloss=0.5, top_color=(40, 60, 150))
    faces += _offset(box(3, 3, 12, (30, 60, 90)), dz=72)
    return faces


def _towel() -> list[Face]:
    top = _canvas(300, 180, (235, 235, 230))
    for k in range(0, top.shape[1], 40):
        cv2.rectangle(top, (k, 0), (k + 14, top.shape[0]), (150, 90, 60), -1)
    for k in range(0, top.shape[0], 40):
        cv2.rectangle(top, (0, k), (top.shape[1], k + 8), (150, 90, 60), -1)
    return box(300, 180, 4, (220, 220, 215), {"top": _grain(top, 17, 10)})


_BUILDERS = {
    "milk": _milk, "sugar": _sugar, "chocolate": _chocolate, "coffee": _coffee,
    "juice": _juice, "cereal": _cereal, "cup": _cup, "glass": _glass, "bowl": _bowl,
    "plate": _plate, "spoon": _spoon, "phone": _phone, "apple": _apple, "towel": _towel,
}


def _circle(r: float, n: int = 24, sx: float = 1.0) -> npt.NDArray[np.float64]:
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.column_stack([r * np.cos(a) * sx, r * np.sin(a)])


def _rect(w: float, d: float, dx: float = 0.0) -> npt.NDArray[np.float64]:
    return np.array([(-w / 2 + dx, -d / 2), (w / 2 + dx, -d / 2), (w / 2 + dx, d / 2),
                     (-w / 2 + dx, d / 2)])


SPECS: dict[str, ObjectSpec] = {
    s.label: s
    for s in [
        ObjectSpec("milk", "box", _rect(95, 95), 231.0, 120.0, "ingredient"),
        ObjectSpec("sugar", "box", _rect(120, 75), 150.0, 80.0, "ingredient"),
        ObjectSpec("chocolate", "box", _rect(115, 80), 160.0, 90.0, "ingredient"),
        ObjectSpec("coffee", "jar", _circle(44), 153.0, 80.0, "ingredient"),
        ObjectSpec("juice", "bottle", _circle(38), 238.0, 110.0, "ingredient"),
        ObjectSpec("cereal", "box", _rect(175, 65), 240.0, 130.0, "ingredient"),
        ObjectSpec("cup", "mug", _circle(42), 95.0, 55.0, "container"),
        ObjectSpec("glass", "glass", _circle(40), 110.0, 60.0, "container"),
        ObjectSpec("bowl", "bowl", _circle(76), 62.0, 40.0, "container"),
        ObjectSpec("plate", "plate", _circle(120), 17.0, 10.0, "support"),
        ObjectSpec("spoon", "spoon", np.array(
            [(-93, -6.5), (17, -6.5), (48, -3), (50, -12), (68, -15), (86, -9), (90, 0),
             (86, 9), (68, 15), (50, 12), (48, 3), (17, 6.5), (-93, 6.5)], np.float64),
                   6.0, 3.0, "tool"),
        ObjectSpec("phone", "box", _rect(75, 150), 9.0, 5.0, None),
        ObjectSpec("apple", "sphere", _circle(37), 84.0, 38.0, None),
        ObjectSpec("towel", "cloth", _rect(300, 180), 4.0, 2.0, None),
    ]
}
