"""A small z-buffer rasteriser for planar, convex faces (numpy + OpenCV).

Meshes are lists of :class:`Face` in the counter frame (mm). A face is flat-coloured or
carries a texture (quads only, mapped with a perspective warp). Lambert shading with one
directional light plus ambient. Transparent faces (a glass) are blended over what is
already drawn and do not write depth, so they must be drawn after the opaque ones.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.synth.camera import Canvas


@dataclass
class Face:
    """One planar convex polygon.

    Attributes:
        verts: corners (mm, counter frame), ``(n, 3)`` float64, counter-clockwise seen from
            outside (the side the normal points to).
        color: BGR (0-255) of an untextured face.
        texture: BGR ``uint8`` image mapped onto a quad face, or ``None``.
        uv: texture pixel coordinates of the four corners, ``(4, 2)``.
        alpha: opacity; below 1 the face is blended and writes no depth.
        two_sided: draw also when seen from behind (thin plates, open rims).
        gloss: strength of a specular highlight (0 none).
    """

    verts: npt.NDArray[np.float64]
    color: tuple[float, float, float] = (128.0, 128.0, 128.0)
    texture: npt.NDArray[np.uint8] | None = None
    uv: npt.NDArray[np.float64] | None = None
    alpha: float = 1.0
    two_sided: bool = False
    gloss: float = 0.0

    def normal(self) -> npt.NDArray[np.float64]:
        """Unit normal (Newell's method) in the counter frame."""
        v = self.verts
        n = np.zeros(3)
        for i in range(len(v)):
            a, b = v[i], v[(i + 1) % len(v)]
            n += np.array(
                [(a[1] - b[1]) * (a[2] + b[2]), (a[2] - b[2]) * (a[0] + b[0]),
                 (a[0] - b[0]) * (a[1] + b[1])]
            )
        norm = np.linalg.norm(n)
        return n / norm if norm > 0 else np.array([0.0, 0.0, 1.0])

    def transformed(self, R: npt.NDArray[np.float64], t: npt.NDArray[np.float64]) -> Face:
        """This face moved by ``X -> R @ X + t`` (mm)."""
        return Face(self.verts @ R.T + t, self.color, self.texture, self.uv, self.alpha,
                    self.two_sided, self.gloss)


@dataclass
class Light:
    """Directional light plus ambient.

    Attributes:
        direction: unit vector from the scene towards the light (counter frame).
        ambient: share of light that reaches every face.
        diffuse: strength of the directional part.
        color: BGR tint multiplied into every lit colour.
    """

    direction: npt.NDArray[np.float64]
    ambient: float = 0.45
    diffuse: float = 0.65
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)

    def shade(self, normal: npt.NDArray[np.float64]) -> float:
        """Brightness factor of a face with ``normal``."""
        return self.ambient + self.diffuse * max(0.0, float(normal @ self.direction))


@dataclass
class Buffers:
    """What a render writes: colour, depth and instance ids on a canvas.

    Attributes:
        color: BGR float32 ``(h, w, 3)`` (0-255).
        depth: distance along the optical axis (mm) float32 ``(h, w)``, inf = nothing.
        ids: instance index int16 ``(h, w)``, -1 = counter / nothing.
    """

    color: npt.NDArray[np.float32]
    depth: npt.NDArray[np.float32]
    ids: npt.NDArray[np.int16] = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if self.ids is None:
            self.ids = np.full(self.depth.shape, -1, np.int16)


@dataclass(frozen=True)
class View:
    """A canvas with the camera pose: what the rasteriser needs to project."""

    canvas: Canvas
    R: npt.NDArray[np.float64]
    t: npt.NDArray[np.float64]

    def project(self, pts_cam: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Optical-frame points (mm) ``(n, 3)`` to canvas px ``(n, 2)`` (ideal pinhole)."""
        K = self.canvas.K
        z = pts_cam[:, 2:3]
        return pts_cam[:, :2] / z * np.array([K[0, 0], K[1, 1]]) + K[:2, 2]


NEAR_MM = 50.0


def draw_face(face: Face, view: View, buf: Buffers, light: Light, instance: int = -1,
              eye_dir: npt.NDArray[np.float64] | None = None) -> None:
    """Rasterise one face into ``buf`` with a depth test (in place)."""
    cam = face.verts @ view.R.T + view.t
    if np.any(cam[:, 2] < NEAR_MM):
        return
    n_world = face.normal()
    n_cam = view.R @ n_world
    facing = float(n_cam @ cam[0])
    if facing >= 0:
        if not face.two_sided:
            return
        n_cam = -n_cam
        n_world = -n_world
    px = view.project(cam)
    h, w = buf.depth.shape
    x0 = max(int(np.floor(px[:, 0].min())) - 1, 0)
    y0 = max(int(np.floor(px[:, 1].min())) - 1, 0)
    x1 = min(int(np.ceil(px[:, 0].max())) + 2, w)
    y1 = min(int(np.ceil(px[:, 1].max())) + 2, h)
    if x1 <= x0 or y1 <= y0:
        return
    cw, ch = x1 - x0, y1 - y0
    mask = np.zeros((ch, cw), np.uint8)
    # Fixed-point corners (4 fractional bits) keep shared edges of neighbours consistent;
    # the 1-px outline closes the cracks between thin faces, the depth test sorts overlaps.
    pts = np.round((px - [x0, y0]) * 16).astype(np.int32)
    cv2.fillConvexPoly(mask, pts, 1, cv2.LINE_8, 4)
    cv2.polylines(mask, [pts], True, 1, 1, cv2.LINE_8, 4)
    if not mask.any():
        return
    K = view.canvas.K
    d = float(n_cam @ cam[0])
    us = (np.arange(x0, x1, dtype=np.float32) - K[0, 2]) / K[0, 0]
    vs = (np.arange(y0, y1, dtype=np.float32) - K[1, 2]) / K[1, 1]
    inv_z = (n_cam[0] * us[None, :] + n_cam[1] * vs[:, None] + n_cam[2]) / d
    with np.errstate(divide="ignore"):
        z = np.where(inv_z > 1e-6, 1.0 / np.maximum(inv_z, 1e-6), np.inf).astype(np.float32)
    zmin, zmax = cam[:, 2].min(), cam[:, 2].max()
    z = np.clip(z, zmin, zmax)
    dcrop = buf.depth[y0:y1, x0:x1]
    sel = (mask > 0) & (z < dcrop - 0.05)
    if not sel.any():
        return
    shade = light.shade(n_world)
    tint = np.array(light.color, np.float32)
    if face.texture is not None and face.uv is not None and len(face.verts) == 4:
        M = cv2.getPerspectiveTransform(face.uv.astype(np.float32),
                                        (px - [x0, y0]).astype(np.float32))
        tex = cv2.warpPerspective(face.texture, M, (cw, ch), flags=cv2.INTER_LINEAR,
                                  borderMode=cv2.BORDER_REPLICATE)
        col = tex[sel].astype(np.float32) * (shade * tint)
    else:
        col = np.array(face.color, np.float32) * (shade * tint)
    if face.gloss > 0 and eye_dir is not None:
        half = light.direction + eye_dir
        half /= np.linalg.norm(half)
        spec = face.gloss * max(0.0, float(n_world @ half)) ** 24 * 255
        col = col + spec
    ccrop = buf.color[y0:y1, x0:x1]
    if face.alpha < 1.0:
        ccrop[sel] = face.alpha * col + (1 - face.alpha) * ccrop[sel]
    else:
        ccrop[sel] = col
        dcrop[sel] = z[sel]
    buf.ids[y0:y1, x0:x1][sel] = instance


def draw_mesh(faces: list[Face], view: View, buf: Buffers, light: Light,
              instance: int = -1) -> None:
    """Draw a mesh: opaque faces first, then transparent ones far to near."""
    eye = -(view.R.T @ view.t)
    opaque = [f for f in faces if f.alpha >= 1.0]
    clear = [f for f in faces if f.alpha < 1.0]
    centre = np.mean([f.verts.mean(0) for f in faces], axis=0) if faces else np.zeros(3)
    eye_dir = eye - centre
    eye_dir /= max(np.linalg.norm(eye_dir), 1e-9)
    for face in opaque:
        draw_face(face, view, buf, light, instance, eye_dir)
    if clear:
        clear.sort(key=lambda f: -float(np.linalg.norm(f.verts.mean(0) - eye)))
        for face in clear:
            draw_face(face, view, buf, light, instance, eye_dir)


def plane_depth(view: View) -> npt.NDArray[np.float32]:
    """Depth (mm) of the counter plane z = 0 at every canvas pixel, ``(h, w)`` float32."""
    K = view.canvas.K
    n_cam = view.R[:, 2]
    d = float(n_cam @ view.t)  # plane z=0: n.X = 0 in counter frame -> n_cam.(Xc - t) = 0
    us = (np.arange(view.canvas.width, dtype=np.float32) - K[0, 2]) / K[0, 0]
    vs = (np.arange(view.canvas.height, dtype=np.float32) - K[1, 2]) / K[1, 1]
    inv_z = (n_cam[0] * us[None, :] + n_cam[1] * vs[:, None] + n_cam[2]) / d
    with np.errstate(divide="ignore"):
        z = np.where(inv_z > 1e-6, 1.0 / np.maximum(inv_z, 1e-6), np.inf)
    return z.astype(np.float32)
