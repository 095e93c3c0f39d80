"""Rendering a planned session frame by frame, its depth and hands, and its truth.

The static scene is rendered once per layout of objects on the counter (cached); each
frame then copies it, darkens the arm's and the carried object's soft shadow, draws the
carried object (depth-tested against the static scene, so a spoon dips behind a cup's
rim) and the arm on top, and hands the canvas to the sensor model.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.synth.arm import ArmPose
from kitchenact_cli.synth.camera import Canvas
from kitchenact_cli.synth.objects import FUNCTIONAL_CLASS
from kitchenact_cli.synth.render import Buffers, View, draw_mesh
from kitchenact_cli.synth.scenario import Motion, SessionPlan, _side_reach
from kitchenact_cli.synth.scene import Kitchen, Placement, StaticLayer
from kitchenact_cli.synth.truth import TRUTH_VERSION, camera_record
from kitchenact_cli.synth.views import truth_camera, truth_frame, truth_xy

HAND_NAMES = {"left": "left_hand_1", "right": "right_hand_1"}
STAMP0_NS = 1_765_000_000 * 1_000_000_000  # fixed session start so files are reproducible
NO_DEPTH = ("glass",)  # Kinect sees through glass: no reading there


@dataclass
class RenderedFrame:
    """One frame as the sensor delivers it, with the truth of that instant.

    Attributes:
        index: 0-based frame number.
        t: time (s) from the session start.
        bgr: colour image ``(480, 640, 3)`` uint8.
        depth_mm: depth ``(480, 640)`` uint16 (mm, 0 = no reading) on depth frames, else
            ``None``: registered to the colour image, or in the depth camera's own image
            when the kitchen has a ``depth_camera``.
        hands: ``{tf child frame: (x, y, z)}`` in m in the colour optical frame.
        hand_mask: ``(480, 640)`` bool, where the hand (palm, fingers) is drawn; only
            when asked for (tests).
        dynamic: an arm, its shadow or a carried object is in view.
    """

    index: int
    t: float
    bgr: npt.NDArray[np.uint8]
    depth_mm: npt.NDArray[np.uint16] | None
    hands: dict[str, tuple[float, float, float]]
    hand_mask: npt.NDArray[np.bool_] | None
    dynamic: bool


def _minjerk(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (10 - 15 * s + 6 * s * s)


class SessionRenderer:
    """Frames of a planned session.

    Args:
        kitchen: the kitchen of the random seed.
        plan: from :func:`~kitchenact_cli.synth.scenario.plan_session`.
        fps: colour frame rate.
        depth_rate: depth frames per second (a divisor of ``fps`` is best; 0 = none).
    """

    def __init__(self, kitchen: Kitchen, plan: SessionPlan, fps: float = 15.0,
                 depth_rate: float = 5.0) -> None:
        self.kitchen = kitchen
        self.plan = plan
        self.fps = fps
        self.frames_total = int(round(plan.duration * fps))
        self.depth_every = max(int(round(fps / depth_rate)), 1) if depth_rate > 0 else 0
        self.view = kitchen.views[1]
        self.painter = kitchen.arm_painter(self.view, plan.seed)
        self._layers: dict[tuple, StaticLayer] = {}
        self._events = sorted(
            [(t, k, inst, p) for m in plan.motions for (t, k, inst, p) in m.events],
            key=lambda e: e[0])
        mx = (self.view.canvas.width - kitchen.camera.width) // 2
        my = (self.view.canvas.height - kitchen.camera.height) // 2
        self._inner = (mx - 6, my - 6, mx + kitchen.camera.width + 6,
                       my + kitchen.camera.height + 6)

    # ------------------------------------------------------------ state at time t

    def layout(self, t: float) -> dict[str, Placement]:
        """Objects standing on the counter at ``t`` (instance -> placement)."""
        on: dict[str, Placement] = {}
        for te, kind, inst, place in self._events:
            if te > t:
                break
            if kind in ("pick", "gone"):
                on.pop(inst, None)
            elif kind == "place" and place is not None:
                on[inst] = place
        return on

    def layer(self, on: dict[str, Placement]) -> StaticLayer:
        """The (cached) static render of a layout."""
        key = tuple(sorted((p.instance, p.x, p.y, p.yaw) for p in on.values()))
        layer = self._layers.get(key)
        if layer is None:
            layer = self.kitchen.render_static(sorted(on.values(), key=lambda p: p.instance))
            self._layers[key] = layer
        return layer

    def _motion_at(self, t: float) -> Motion | None:
        for m in self.plan.motions:
            if m.start <= t <= m.end:
                return m
        return None

    def arm_state(self, t: float, on: dict[str, Placement]):
        """``(pose of the moving arm or None, carried mesh or None, side)`` at ``t``."""
        m = self._motion_at(t)
        if m is None:
            return None, None, None
        keys = m.keys
        k = 0
        while k + 1 < len(keys) and keys[k + 1].t <= t:
            k += 1
        a = keys[k]
        b = keys[min(k + 1, len(keys) - 1)]
        span = b.t - a.t
        s = _minjerk((t - a.t) / span) if span > 1e-9 else 1.0
        hand = a.hand + (b.hand - a.hand) * s
        if a.stir > 0 and b.stir > 0:
            env = math.sin(math.pi * min(max((t - a.t) / max(span, 1e-6), 0), 1)) ** 0.5
            w = 2 * math.pi * 1.5 * t
            hand = hand + np.array([math.cos(w), math.sin(w), 0.0]) * a.stir * env
        tilt = a.tilt + (b.tilt - a.tilt) * s
        tilt_dir = b.tilt_dir if b.tilt > 0 else a.tilt_dir
        carried = a.carried if a.carried not in on else None
        pose = ArmPose(hand, m.shoulder, bool(a.grip or carried), m.hand)
        mesh = None
        if carried is not None:
            label = self.plan.labels[carried]
            spec = self.kitchen.specs[label]
            d = pose.direction()[:2]
            d = d / max(np.linalg.norm(d), 1e-6)
            reach = 60.0 if label == "spoon" else _side_reach(spec)
            yaw = math.atan2(d[1], d[0]) if label == "spoon" else m.carry_yaw
            x, y = hand[0] + d[0] * reach, hand[1] + d[1] * reach
            z = hand[2] - spec.grip_height - 10.0
            mesh = spec.mesh(x, y, yaw, z, (tilt, tilt_dir) if tilt > 1e-4 else None)
        return pose, mesh, m.hand

    def helper_pose(self, t: float) -> ArmPose | None:
        """The other arm when it steadies a container during stirring, else ``None``."""
        m = self._motion_at(t)
        if m is None or not m.helper or m.helper_shoulder is None:
            return None
        keys = m.helper
        if not keys[0].t <= t <= keys[-1].t:
            return None
        k = 0
        while k + 1 < len(keys) and keys[k + 1].t <= t:
            k += 1
        a, b = keys[k], keys[min(k + 1, len(keys) - 1)]
        span = b.t - a.t
        s = _minjerk((t - a.t) / span) if span > 1e-9 else 1.0
        hand = a.hand + (b.hand - a.hand) * s
        return ArmPose(hand, m.helper_shoulder, bool(a.grip and b.grip), m.helper_hand)

    def hands(self, t: float, pose: ArmPose | None, side: str | None,
              helper: ArmPose | None = None) -> dict[str, tuple[float, float, float]]:
        """Both hands' palm centres (m, optical frame); an idle one rests out of view."""
        out = {}
        for name in ("left", "right"):
            if helper is not None and helper.side == name:
                p = helper.hand
            elif pose is not None and side == name:
                p = pose.hand
            else:
                p = self.plan.rest[name] + np.array(
                    [6 * math.sin(0.7 * t + (name == "left")), 4 * math.cos(0.5 * t), 0.0])
            cam = self.kitchen.camera.to_camera(p)[0] / 1000.0
            out[HAND_NAMES[name]] = tuple(float(round(v, 6)) for v in cam)
        return out

    # ------------------------------------------------------------ drawing

    def _in_view(self, box: tuple[int, int, int, int] | None) -> bool:
        if box is None:
            return False
        x0, y0, x1, y1 = box
        ix0, iy0, ix1, iy1 = self._inner
        return x1 > ix0 and x0 < ix1 and y1 > iy0 and y0 < iy1

    def _shadow(self, img: npt.NDArray[np.uint8], polys: list[npt.NDArray[np.float64]],
                ) -> tuple[int, int, int, int] | None:
        """Darken the soft shadow of ``polys`` (counter mm) on ``img`` in place."""
        if not polys:
            return None
        H = self.kitchen.counter_to_canvas(1)
        q = 4
        h, w = img.shape[:2]
        pts_px = [cv2.perspectiveTransform(p.reshape(-1, 1, 2).astype(np.float64), H)
                  .reshape(-1, 2) for p in polys]
        allp = np.vstack(pts_px)
        x0 = int(max(allp[:, 0].min() - 24, 0))
        y0 = int(max(allp[:, 1].min() - 24, 0))
        x1 = int(min(allp[:, 0].max() + 24, w))
        y1 = int(min(allp[:, 1].max() + 24, h))
        if x1 - x0 < q or y1 - y0 < q:
            return None
        sw, sh = (x1 - x0 + q - 1) // q, (y1 - y0 + q - 1) // q
        small = np.zeros((sh, sw), np.float32)
        for p in pts_px:
            cv2.fillPoly(small, [np.round((p - [x0, y0]) / q * 16).astype(np.int32)], 1.0,
                         cv2.LINE_AA, 4)
        small = cv2.GaussianBlur(small, (0, 0), 2.2)
        mask = cv2.resize(small, (sw * q, sh * q), interpolation=cv2.INTER_LINEAR)
        mask = mask[: y1 - y0, : x1 - x0]
        k = 1 - self.kitchen.shadow_factor()
        crop = img[y0:y1, x0:x1]
        crop[:] = (crop.astype(np.float32) * (1 - k * mask[..., None])).astype(np.uint8)
        return (x0, y0, x1, y1)

    def _draw_object(self, img: npt.NDArray[np.uint8], depth: npt.NDArray[np.float32],
                     mesh, write_depth: npt.NDArray[np.float32] | None,
                     ) -> tuple[int, int, int, int] | None:
        """Draw a carried object over ``img`` with a depth test against ``depth``."""
        verts = np.vstack([f.verts for f in mesh])
        cam = verts @ self.view.R.T + self.view.t
        if cam[:, 2].min() < 60:
            return None
        px = self.view.project(cam)
        h, w = img.shape[:2]
        x0, y0 = int(max(px[:, 0].min() - 2, 0)), int(max(px[:, 1].min() - 2, 0))
        x1, y1 = int(min(px[:, 0].max() + 3, w)), int(min(px[:, 1].max() + 3, h))
        if x1 <= x0 or y1 <= y0:
            return None
        K = self.view.canvas.K.copy()
        K[0, 2] -= x0
        K[1, 2] -= y0
        sub = View(Canvas(K, x1 - x0, y1 - y0, 1), self.view.R, self.view.t)
        buf = Buffers(img[y0:y1, x0:x1].astype(np.float32), depth[y0:y1, x0:x1].copy())
        draw_mesh(mesh, sub, buf, self.kitchen.light)
        img[y0:y1, x0:x1] = np.clip(buf.color + 0.5, 0, 255).astype(np.uint8)
        if write_depth is not None:
            write_depth[y0:y1, x0:x1] = np.minimum(write_depth[y0:y1, x0:x1], buf.depth)
        return (x0, y0, x1, y1)

    def frame(self, index: int, want_mask: bool = False) -> RenderedFrame:
        """Render frame ``index``."""
        t = index / self.fps
        on = self.layout(t)
        layer = self.layer(on)
        img = layer.color.copy()
        pose, mesh, side = self.arm_state(t, on)
        with_depth = self.depth_every > 0 and index % self.depth_every == 0
        depth = layer.depth.copy() if with_depth else None
        dynamic = False
        hand_mask = None
        helper = self.helper_pose(t)
        arms = [p for p in (helper, pose) if p is not None]  # the stirring arm on top
        if arms:
            polys = [q for p in arms for q in self.painter.shadow_points(p)]
            if mesh is not None:
                sp = self.kitchen.shadow_polygon(mesh)
                if sp is not None:
                    polys.append(sp)
            sbox = self._shadow(img, polys)
            obox = self._draw_object(img, layer.depth, mesh, depth) if mesh is not None else None
            dynamic = self._in_view(sbox) or self._in_view(obox)
            masks = []
            for arm in arms:
                drawing = self.painter.draw(img, arm)
                dynamic = dynamic or self._in_view(drawing.bbox)
                if depth is not None:
                    _arm_depth(depth, drawing)
                if want_mask and arm is pose:
                    m = np.zeros(img.shape[:2], np.uint8)
                    for pts, _, part in drawing.polys:
                        if part == "hand":
                            cv2.fillConvexPoly(m, pts, 1)
                    masks.append(m)
            if masks:
                hand_mask = self.kitchen.camera.distort(masks[0], nearest=True) > 0
        bgr = self.kitchen.finish(img, t, index)
        depth_mm = None
        if depth is not None:
            nod = np.isin(layer.ids, [i for i, p in enumerate(layer.instances)
                                      if p.label in NO_DEPTH])
            if self.kitchen.depth_camera is None:
                depth_mm = kinect_depth(self.kitchen, depth, nod, index)
            else:  # unregistered: what the depth camera itself sees
                depth_mm = self.kitchen.depth_camera.image(layer, depth, index)
        hands = self.hands(t, pose, side, helper)
        return RenderedFrame(index, t, bgr, depth_mm, hands, hand_mask, dynamic)

    def frames(self, want_mask: bool = False) -> Iterator[RenderedFrame]:
        """Every frame in order."""
        for i in range(self.frames_total):
            yield self.frame(i, want_mask)


def _arm_depth(depth: npt.NDArray[np.float32], drawing: Any) -> None:
    """Write the arm's surface depth (mm) into ``depth`` (canvas, in place).

    Cylinders get the depth interpolated along their axis; hand parts a constant one.
    """
    axes = list(drawing.axes or [])
    cyl = [p for p in drawing.polys if p[2] != "hand"]
    h, w = depth.shape
    for (pts, _z, _part), axis in zip(cyl, axes, strict=False):
        x0, y0 = np.maximum(pts.min(0) - 1, 0)
        x1, y1 = np.minimum(pts.max(0) + 2, [w, h])
        if x1 <= x0 or y1 <= y0:
            continue
        region = np.zeros((y1 - y0, x1 - x0), np.uint8)
        cv2.fillConvexPoly(region, pts - [x0, y0], 1)
        pa, pb, za, zb = axis
        ab = pb - pa
        yy, xx = np.mgrid[y0:y1, x0:x1].astype(np.float32)
        s = ((xx - pa[0]) * ab[0] + (yy - pa[1]) * ab[1]) / max(float(ab @ ab), 1e-6)
        zz = (za + np.clip(s, 0, 1) * (zb - za)).astype(np.float32)
        crop = depth[y0:y1, x0:x1]
        np.minimum(crop, np.where(region > 0, zz, np.float32(np.inf)), out=crop)
    for pts, z, part in drawing.polys:
        if part != "hand":
            continue
        x0, y0 = np.maximum(pts.min(0) - 1, 0)
        x1, y1 = np.minimum(pts.max(0) + 2, [w, h])
        if x1 <= x0 or y1 <= y0:
            continue
        region = np.zeros((y1 - y0, x1 - x0), np.uint8)
        cv2.fillConvexPoly(region, pts - [x0, y0], 1)
        crop = depth[y0:y1, x0:x1]
        np.minimum(crop, np.where(region > 0, np.float32(z), np.float32(np.inf)), out=crop)


def kinect_depth(kitchen: Kitchen, depth: npt.NDArray[np.float32], no_reading: npt.NDArray,
                 index: int) -> npt.NDArray[np.uint16]:
    """A Kinect-like registered depth image from canvas depth (mm).

    Disparity is quantised in 1/8 px steps (baseline 75 mm, focal 580 px), with noise
    growing with the square of the distance; the projector's shadow leaves holes to the
    right of near edges (width = disparity jump / 8 px), edges and dark or glassy
    surfaces drop out, and a few random blobs go missing. Returns ``(h, w)`` uint16 mm,
    0 = no reading.
    """
    cam = kitchen.camera
    full = cam.distort(np.where(no_reading, np.inf, depth).astype(np.float32), nearest=True)
    # The structured-light depth has about half the colour resolution: work on 2x2 blocks.
    z = full[::2, ::2]
    rng = np.random.default_rng([kitchen.seed, 1212, index])
    bf = np.float32(75.0 * 580.0 * 8.0)
    valid = np.isfinite(z) & (z > 400) & (z < 4000)
    disp = np.where(valid, bf / np.where(valid, z, np.float32(1.0)), np.float32(0.0))
    disp += rng.standard_normal(disp.shape, dtype=np.float32) * np.float32(0.4)
    disp = np.round(disp)
    holes = ~valid
    # projector shadow: a pixel is hidden when some pixel k full-res px to its left is
    # nearer by more than 8*k disparity steps (one block = 2 px). reach_m(x) =
    # max_{k<=m} disp[x-k] - 16k, doubled in log steps up to 16 blocks.
    step = np.float32(16.0)
    reach = np.full(disp.shape, -1e9, np.float32)
    reach[:, 1:] = disp[:, :-1] - step
    span = 1
    while span < 16:
        shifted = np.full(disp.shape, -1e9, np.float32)
        shifted[:, span:] = reach[:, :-span] - step * span
        np.maximum(reach, shifted, out=reach)
        span *= 2
    holes |= reach > disp
    gx = np.abs(np.diff(disp, axis=1, prepend=disp[:, :1]))
    gy = np.abs(np.diff(disp, axis=0, prepend=disp[:1, :]))
    chance = rng.random(disp.shape, dtype=np.float32)
    holes |= ((gx + gy) > 8) & (chance < 0.5)
    holes |= chance > 0.996
    blob = cv2.resize(rng.standard_normal((12, 16)).astype(np.float32), disp.shape[::-1],
                      interpolation=cv2.INTER_CUBIC)
    holes |= blob > 2.4
    out = np.where(holes | (disp <= 0), np.float32(0), bf / np.maximum(disp, np.float32(1.0)))
    small = np.clip(np.round(out), 0, 65535).astype(np.uint16)
    return cv2.resize(small, (cam.width, cam.height), interpolation=cv2.INTER_NEAREST)


# ---------------------------------------------------------------- truth


def state_objects(kitchen: Kitchen, layer: StaticLayer) -> list[dict[str, Any]]:
    """Truth records of the objects of a static layer, in instance order."""
    cam = kitchen.camera
    Q, o = truth_frame(kitchen)
    ids = cam.distort(layer.ids, nearest=True)
    out = []
    for idx, p in enumerate(layer.instances):
        spec = kitchen.specs[p.label]
        mask = (ids == idx).astype(np.uint8)
        area = int(mask.sum())
        x, y = truth_xy(Q, o, p.x, p.y)
        axis = Q @ np.array([math.cos(p.yaw), math.sin(p.yaw), 0.0])
        foot = cam.project(np.column_stack([p.footprint(), np.zeros(len(p.footprint()))]))
        rec: dict[str, Any] = {
            "id": p.instance, "label": p.label,
            "functional_class": FUNCTIONAL_CLASS.get(p.label),
            "x_mm": round(x, 2), "y_mm": round(y, 2),
            "yaw_rad": round(float(math.atan2(axis[1], axis[0])), 4),
            "height_mm": round(spec.height, 1),
            "visible_px": area,
        }
        if area:
            ys, xs = np.nonzero(mask)
            rec["bbox"] = [int(xs.min()), int(ys.min()), int(xs.max() - xs.min() + 1),
                           int(ys.max() - ys.min() + 1)]
            contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
            big = max(contours, key=cv2.contourArea)
            poly = cv2.approxPolyDP(big, 1.0, True).reshape(-1, 2)
            rec["outline"] = [[int(a), int(b)] for a, b in poly]
        else:
            rec["bbox"] = None
            rec["outline"] = []
        rec["footprint_px"] = [[round(float(a), 1), round(float(b), 1)] for a, b in foot]
        out.append(rec)
    return out


def session_truth(renderer: SessionRenderer, dynamic: list[bool],
                  hands: list[dict[str, tuple[float, float, float]]]) -> dict[str, Any]:
    """The truth mapping of a rendered session (see docs/truth.md)."""
    kitchen, plan = renderer.kitchen, renderer.plan
    fps = renderer.fps
    states = []
    run_start = None
    for i in range(len(dynamic) + 1):
        still = i < len(dynamic) and not dynamic[i]
        if still and run_start is None:
            run_start = i
        if not still and run_start is not None:
            # a static run: the layout cannot change without an arm in view
            on = renderer.layout(run_start / fps)
            states.append((run_start, i - 1, on))
            run_start = None
    out_states = []
    prev: dict[str, dict[str, Any]] | None = None
    prev_layout: dict[str, Placement] = {}
    touched: set[str] = set()
    for n, (first, last, on) in enumerate(states):
        layer = renderer.layer(on)
        objs = state_objects(kitchen, layer)
        if n > 0:
            t0, t1 = states[n - 1][1] / fps, first / fps
            touched = {inst for (te, kind, inst, _) in renderer._events
                       if t0 <= te <= t1 and kind in ("pick", "place")}
        for rec in objs:
            inst = rec["id"]
            if prev is None:
                rec["action"] = "UNDETERMINED"
            elif inst not in prev:
                rec["action"] = "ADD"
            else:
                a, b = prev_layout[inst], on[inst]
                moved = math.hypot(a.x - b.x, a.y - b.y) > 5.0 or abs(a.yaw - b.yaw) > 0.05
                rec["action"] = "MOVE" if moved or inst in touched else "UNCHANGED"
        removed = []
        if prev is not None:
            for inst, rec in prev.items():
                if inst not in on:
                    removed.append({"id": inst, "label": rec["label"], "x_mm": rec["x_mm"],
                                    "y_mm": rec["y_mm"], "action": "REMOVE"})
        out_states.append({
            "index": n, "first_frame": first, "last_frame": last,
            "start_t": round(first / fps, 4), "end_t": round((last + 1) / fps, 4),
            "objects": objs, "removed": removed,
        })
        prev = {r["id"]: r for r in objs}
        prev_layout = dict(on)
    names = list(HAND_NAMES.values())
    return {
        "truth_version": TRUTH_VERSION,
        "scenario": plan.scenario,
        "activities": plan.activities,
        "seed": plan.seed,
        "fps": fps,
        "frames": len(dynamic),
        "duration_s": round(len(dynamic) / fps, 4),
        "stamp0_ns": STAMP0_NS,
        "depth_every": renderer.depth_every,
        "camera": camera_record(truth_camera(kitchen)),
        "objects": {inst: {"label": lab, "functional_class": FUNCTIONAL_CLASS.get(lab)}
                    for inst, lab in sorted(plan.labels.items())},
        "segments": [{"start_t": a, "end_t": b, "label": lab} for a, b, lab in plan.segments],
        "manipulations": [
            {"start_t": round(m.start, 3), "end_t": round(m.end, 3), "kind": m.step.kind,
             "id": m.step.instance, "hand": HAND_NAMES[m.hand],
             "pour_into": m.step.pour_into, "stir_in": m.step.stir_in,
             "activity": m.step.activity}
            for m in plan.motions],
        "states": out_states,
        "hands": {"frames": names,
                  "xyz_m": [[round(v, 4) for n in names for v in h[n]] for h in hands]},
        **({} if kitchen.look == "default" else {"look": kitchen.look}),
        **({} if kitchen.depth_camera is None
           else {"depth_camera": kitchen.depth_camera.record()}),
    }


ProgressFn = Callable[[int, int], None]


def write_session(renderer: SessionRenderer, out: Path, name: str, fmt: str = "ros1",
                  mp4: bool = True, mcap: bool = True, jpeg_quality: int = 80,
                  progress: ProgressFn | None = None, mp4_kbps: int | None = None,
                  ) -> dict[str, Path]:
    """Render every frame into ``NAME.mp4``, ``NAME.mcap`` and ``NAME.truth.yaml``."""
    from kitchenact_cli.synth.truth import write_yaml
    from kitchenact_cli.synth.writers import McapSessionWriter, Mp4Writer

    out.mkdir(parents=True, exist_ok=True)
    cam = renderer.kitchen.camera
    paths: dict[str, Path] = {}
    video = (Mp4Writer(out / f"{name}.mp4", renderer.fps, (cam.width, cam.height), mp4_kbps)
             if mp4 else None)
    bag = McapSessionWriter(out / f"{name}.mcap", fmt, jpeg_quality) if mcap else None
    dynamic: list[bool] = []
    hands: list[dict[str, tuple[float, float, float]]] = []
    ok = False
    tcam = truth_camera(renderer.kitchen)
    dcam = renderer.kitchen.depth_camera
    try:
        if bag is not None and dcam is not None:
            bag.write_static_tf(STAMP0_NS, *dcam.tf_from_color())
        for fr in renderer.frames():
            stamp = STAMP0_NS + int(round(fr.t * 1e9))
            if video is not None:
                video.write(fr.bgr)
            if bag is not None:
                if fr.index % max(int(round(renderer.fps)), 1) == 0:
                    bag.write_camera_info(stamp, tcam.K, tcam.dist, (cam.width, cam.height))
                    if dcam is not None:
                        bag.write_camera_info(stamp, dcam.K, dcam.dist, dcam.size,
                                              dcam.info_topic, dcam.frame)
                bag.write_image(stamp, fr.bgr)
                if fr.depth_mm is not None and dcam is not None:
                    bag.write_depth(stamp, fr.depth_mm, dcam.topic, dcam.frame)
                elif fr.depth_mm is not None:
                    bag.write_depth(stamp, fr.depth_mm)
                bag.write_hands(stamp, fr.hands)
            dynamic.append(fr.dynamic)
            hands.append(fr.hands)
            if progress is not None:
                progress(fr.index + 1, renderer.frames_total)
        ok = True
    finally:
        if video is not None:
            video.close(ok)
        if bag is not None:
            bag.close(ok)
    if video is not None:
        paths["mp4"] = out / f"{name}.mp4"
    if bag is not None:
        paths["mcap"] = out / f"{name}.mcap"
    truth = session_truth(renderer, dynamic, hands)
    write_yaml(out / f"{name}.truth.yaml", truth)
    paths["truth"] = out / f"{name}.truth.yaml"
    return paths
