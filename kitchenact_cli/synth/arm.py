"""A person's arm: sleeve, skin-coloured hand and fingers, drawn from 3-D key points.

The arm is a chain of tapered cylinders from a shoulder point outside the image to the
wrist, then a palm (a flat ellipse facing down, so the camera sees the back of the hand)
and four fingers plus a thumb. Everything is in the renderer's counter frame (mm, z up);
``draw`` projects it onto the scale-1 canvas, with cylinder shading from the light, and
returns the masks and depth the session renderer needs.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.synth.render import Light, View

SLEEVE_COLORS = [(120, 70, 40), (60, 60, 150), (90, 90, 95), (40, 110, 60), (150, 120, 110),
                 (50, 50, 55)]
SKIN_COLORS = [(125, 160, 215), (105, 140, 200), (80, 115, 170), (140, 175, 225),
               (60, 90, 135)]


@dataclass(frozen=True)
class ArmStyle:
    """Colours (BGR) of the person's sleeve and skin."""

    sleeve: tuple[int, int, int]
    skin: tuple[int, int, int]

    @staticmethod
    def from_seed(seed: int) -> ArmStyle:
        """The person of a seed."""
        rng = np.random.default_rng([seed, 808])
        return ArmStyle(SLEEVE_COLORS[int(rng.integers(len(SLEEVE_COLORS)))],
                        SKIN_COLORS[int(rng.integers(len(SKIN_COLORS)))])


@dataclass(frozen=True)
class ArmPose:
    """Where one arm is.

    Attributes:
        hand: palm centre (mm, counter frame), ``(3,)``; this is what tf reports.
        shoulder: where the arm comes from, outside the view (mm), ``(3,)``.
        grip: fingers closed around something.
        side: ``left`` or ``right`` (the thumb's side).
    """

    hand: npt.NDArray[np.float64]
    shoulder: npt.NDArray[np.float64]
    grip: bool
    side: str

    def direction(self) -> npt.NDArray[np.float64]:
        """Unit vector from the shoulder towards the hand, mostly horizontal.

        Held objects hang off the hand along this direction (the planner uses the same).
        """
        d = self.hand - self.shoulder
        d[2] *= 0.35
        return d / max(np.linalg.norm(d), 1e-6)

    def elbow(self) -> npt.NDArray[np.float64]:
        """Elbow position (mm): the arm bends up and outwards when the hand is near."""
        upper, lower = 330.0, 390.0  # shoulder-elbow, elbow-palm centre (mm)
        v = self.hand - self.shoulder
        dist = float(np.linalg.norm(v))
        if dist >= upper + lower - 1.0:
            return self.shoulder + v * (upper / (upper + lower))
        u = v / max(dist, 1e-6)
        # distance along v to the foot of the elbow, and the bend height (triangle)
        a = (dist * dist + upper * upper - lower * lower) / (2 * dist)
        h = float(np.sqrt(max(upper * upper - a * a, 0.0)))
        side = np.cross(u, [0.0, 0.0, 1.0])
        side /= max(np.linalg.norm(side), 1e-6)
        out = side if self.side == "right" else -side
        bend = 0.55 * np.array([0.0, 0.0, 1.0]) + 0.85 * out
        bend -= (bend @ u) * u
        bend /= max(np.linalg.norm(bend), 1e-6)
        return self.shoulder + u * a + bend * h

    def forearm(self) -> npt.NDArray[np.float64]:
        """Unit vector from the elbow towards the hand, mostly horizontal (hand drawing)."""
        d = self.hand - self.elbow()
        d[2] *= 0.35
        return d / max(np.linalg.norm(d), 1e-6)


@dataclass
class ArmDrawing:
    """What drawing an arm produced (canvas px, scale 1).

    Attributes:
        bbox: ``(x0, y0, x1, y1)`` of everything drawn, or ``None`` when nothing is in view.
        polys: ``[(points (n, 2) int32, depth mm, part)]`` filled shapes, ``part`` is
            ``sleeve``, ``skin`` or ``hand``.
        axes: ``[(pa, pb, za, zb)]`` image end points (px) and surface depths (mm) of the
            arm's cylinders, for depth that varies along the arm.
    """

    bbox: tuple[int, int, int, int] | None
    polys: list[tuple[npt.NDArray[np.int32], float, str]]
    axes: list[tuple[npt.NDArray, npt.NDArray, float, float]] | None = None


def _shade(color: tuple[int, int, int], k: float) -> tuple[float, float, float]:
    return tuple(float(min(255.0, c * k)) for c in color)  # type: ignore[return-value]


class ArmPainter:
    """Draws arms onto canvas images of one kitchen."""

    def __init__(self, view: View, light: Light, style: ArmStyle) -> None:
        self.view = view
        self.light = light
        self.style = style

    def _proj(self, pts: npt.NDArray[np.float64]) -> tuple[npt.NDArray, npt.NDArray]:
        cam = pts @ self.view.R.T + self.view.t
        return self.view.project(cam), cam[:, 2]

    def _cylinder(self, a, b, ra, rb, color, part, out, img, lit_side) -> None:
        (pa, pb), (za, zb) = self._proj(np.array([a, b]))
        if min(za, zb) < 60:
            return
        f = self.view.canvas.K[0, 0]
        rpa, rpb = f * ra / za, f * rb / zb
        axis = pb - pa
        n = np.array([-axis[1], axis[0]]) / max(np.linalg.norm(axis), 1e-6)
        if n @ lit_side < 0:
            n = -n
        depth = float(min(za, zb) - max(ra, rb))
        for frac, shift, k in ((1.0, 0.0, 0.62), (0.72, 0.22, 0.9), (0.3, 0.45, 1.08)):
            ca, cb = pa + n * rpa * shift, pb + n * rpb * shift
            poly = np.array([ca + n * rpa * frac, cb + n * rpb * frac,
                             cb - n * rpb * frac, ca - n * rpa * frac])
            pts = np.round(poly * 16).astype(np.int32)
            cv2.fillConvexPoly(img, pts, _shade(color, k), cv2.LINE_AA, 4)
            if frac == 1.0:
                out.append((np.round(poly).astype(np.int32), depth, part))
                self._axes.append((pa, pb, float(za - ra), float(zb - rb)))
                cv2.circle(img, tuple(np.round(pb * 16).astype(int)), int(rpb * 16),
                           _shade(color, k), -1, cv2.LINE_AA, 4)

    def draw(self, img: npt.NDArray[np.uint8], pose: ArmPose) -> ArmDrawing:
        """Draw ``pose`` onto the canvas image ``img`` (in place)."""
        d = pose.forearm()
        side = np.cross(d, [0.0, 0.0, 1.0])
        side /= max(np.linalg.norm(side), 1e-6)
        up = np.cross(side, d)
        hand = pose.hand
        wrist = hand - d * 58
        cuff = wrist - d * 75
        elbow = pose.elbow()
        polys: list[tuple[npt.NDArray[np.int32], float, str]] = []
        self._axes: list[tuple[npt.NDArray, npt.NDArray, float, float]] = []
        L = self.light.direction
        # which image side of the arm faces the light
        (p0, p1), _ = self._proj(np.array([hand, hand + L * 50]))
        lit_side = p1 - p0
        shade_top = self.light.shade(np.array([0.0, 0.0, 1.0]))
        sleeve = _shade(self.style.sleeve, shade_top)
        skin = _shade(self.style.skin, shade_top)
        self._cylinder(pose.shoulder, elbow, 56, 50, sleeve, "sleeve", polys, img, lit_side)
        self._cylinder(elbow, cuff, 49, 44, sleeve, "sleeve", polys, img, lit_side)
        self._cylinder(cuff + d * 5, wrist, 30, 27, skin, "skin", polys, img, lit_side)
        # palm: flat ellipse in the plane (d, side), seen from above (back of the hand)
        a = np.linspace(0, 2 * np.pi, 20, endpoint=False)
        ring = hand + np.outer(np.cos(a), d * 50) + np.outer(np.sin(a), side * 40) + up * 12
        pr, zr = self._proj(ring)
        if zr.min() > 60:
            pts = np.round(pr * 16).astype(np.int32)
            cv2.fillConvexPoly(img, pts, _shade(self.style.skin, shade_top * 0.95), cv2.LINE_AA, 4)
            inner = hand + np.outer(np.cos(a), d * 36) + np.outer(np.sin(a), side * 28) \
                + up * 16 + side * 6
            pi, _ = self._proj(inner)
            cv2.fillConvexPoly(img, np.round(pi * 16).astype(np.int32),
                               _shade(self.style.skin, shade_top * 1.05), cv2.LINE_AA, 4)
            polys.append((np.round(pr).astype(np.int32), float(zr.min()), "hand"))
        # fingers and thumb
        f = self.view.canvas.K[0, 0]
        thumb_side = -1.0 if pose.side == "right" else 1.0
        reach, drop = (30.0, 28.0) if pose.grip else (52.0, 6.0)
        segments = []
        for k in (-1.5, -0.5, 0.5, 1.5):
            base = hand + d * 40 + side * k * 17 + up * 8
            length = reach * (0.85 if abs(k) > 1 else 1.0)
            segments.append((base, base + d * length - up * drop, 8.5))
        tb = hand + side * thumb_side * 32 - d * 8 + up * 4
        segments.append((tb, tb + d * 38 + side * thumb_side * (6 if pose.grip else 18)
                         - up * (20 if pose.grip else 4), 10.0))
        for p, q, r in segments:
            (pp, pq), (zp, zq) = self._proj(np.array([p, q]))
            if min(zp, zq) < 60:
                continue
            thick = max(int(round(2 * f * r / zp)), 2)
            a = tuple(int(v) for v in np.round(pp * 16))
            b = tuple(int(v) for v in np.round(pq * 16))
            # a darker rim, then the lit finger on top of it
            cv2.line(img, a, b, _shade(self.style.skin, shade_top * 0.8), thick + 2,
                     cv2.LINE_AA, 4)
            cv2.line(img, a, b, _shade(self.style.skin, shade_top * 0.98), max(thick - 2, 1),
                     cv2.LINE_AA, 4)
            half = thick / 2
            axis = pq - pp
            n = np.array([-axis[1], axis[0]]) / max(np.linalg.norm(axis), 1e-6)
            poly = np.array([pp + n * half, pq + n * half, pq - n * half, pp - n * half])
            polys.append((np.round(poly).astype(np.int32), float(min(zp, zq)), "hand"))
        if not polys:
            return ArmDrawing(None, [], [])
        allpts = np.vstack([p for p, _, _ in polys])
        x0, y0 = allpts.min(0)
        x1, y1 = allpts.max(0)
        h, w = img.shape[:2]
        box = (max(int(x0) - 2, 0), max(int(y0) - 2, 0), min(int(x1) + 3, w), min(int(y1) + 3, h))
        if box[2] <= box[0] or box[3] <= box[1]:
            return ArmDrawing(None, polys, self._axes)
        return ArmDrawing(box, polys, self._axes)

    def shadow_points(self, pose: ArmPose) -> list[npt.NDArray[np.float64]]:
        """Counter polygons (mm) of the arm's shadow, one per part."""
        d = pose.forearm()
        side = np.cross(d, [0.0, 0.0, 1.0])
        side /= max(np.linalg.norm(side), 1e-6)
        wrist = pose.hand - d * 58
        elbow = pose.elbow()
        L = self.light.direction
        out = []
        for a, b, r in ((pose.shoulder, elbow, 50.0), (elbow, wrist, 46.0),
                        (wrist, pose.hand + d * 75, 42.0)):
            pts = np.array([a + side * r, b + side * r, b - side * r, a - side * r])
            flat = pts[:, :2] - pts[:, 2:3] / L[2] * L[:2]
            out.append(flat)
        return out
