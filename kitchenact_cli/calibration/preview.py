"""The preview image: the counter grid and scale drawn over a frame."""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.calibration.camera import CameraCalibration
from kitchenact_cli.calibration.common import FloatArray
from kitchenact_cli.errors import CalibrationError


def visible_counter_box(camera: CameraCalibration, limit_mm: float = 3000.0) -> FloatArray:
    """Bounding box ``(x0, y0, x1, y1)`` (counter mm) of what the image sees of the counter.

    The image border is mapped to the counter; rays above the horizon are left out and
    the box is clipped to ``limit_mm`` around the origin.
    """
    w, h = camera.size
    t = np.linspace(0.0, 1.0, 41)
    border = np.concatenate(
        [
            np.column_stack([t * (w - 1), np.zeros_like(t)]),
            np.column_stack([t * (w - 1), np.full_like(t, h - 1)]),
            np.column_stack([np.zeros_like(t), t * (h - 1)]),
            np.column_stack([np.full_like(t, w - 1), t * (h - 1)]),
        ]
    )
    mm = camera.pixels_to_counter(border)
    mm = mm[np.all(np.isfinite(mm), axis=1)]
    if len(mm) == 0:
        raise CalibrationError("the image sees no part of the counter plane")
    mm = np.clip(mm, -limit_mm, limit_mm)
    return np.array([*mm.min(axis=0), *mm.max(axis=0)])




def draw_preview(
    image: npt.NDArray[np.uint8],
    camera: CameraCalibration,
    *,
    step_mm: float | None = None,
    corners: FloatArray | None = None,
) -> npt.NDArray[np.uint8]:
    """Draw the counter's mm grid and axes, projected through the calibration, on an image.

    Grid lines every ``step_mm`` (by default a round step giving at most 30 lines over
    the visible counter), every fifth one brighter with its counter coordinates written at
    the crossings; the x axis red, the y axis green, from the origin. Lines are sampled
    densely so that they bend with the lens distortion as the real counter edges do.
    Detected board corners (``(n, 2)`` px) are drawn as small circles.

    Returns:
        A BGR ``uint8 (h, w, 3)`` copy of ``image``.

    """
    canvas = image.copy() if image.ndim == 3 else cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    x0, y0, x1, y1 = visible_counter_box(camera)
    if step_mm is None:
        extent = max(x1 - x0, y1 - y0)
        steps_mm = (5.0, 10.0, 20.0, 25.0, 50.0, 100.0, 200.0, 250.0, 500.0, 1000.0)
        step_mm = next((s for s in steps_mm if extent / s <= 30), steps_mm[-1])
    h, w = canvas.shape[:2]
    samples = np.linspace(0.0, 1.0, 200)

    def polyline(points_mm: FloatArray, colour: tuple[int, int, int], thickness: int) -> None:
        px = camera.counter_to_pixels(points_mm)
        inside = (
            np.all(np.isfinite(px), axis=1)
            & (px[:, 0] > -w)
            & (px[:, 0] < 2 * w)
            & (px[:, 1] > -h)
            & (px[:, 1] < 2 * h)
        )
        # only the pieces whose counter point is in front of the camera and near the image
        seen = camera.pixels_to_counter(np.where(inside[:, None], px, 0.0))
        inside &= np.linalg.norm(seen - points_mm, axis=1) < 1.0
        for run in np.split(np.arange(len(px)), np.flatnonzero(~inside)):
            run = run[inside[run]]
            if len(run) >= 2:
                pts = np.rint(px[run] * 16).astype(np.int32).reshape(-1, 1, 2)
                cv2.polylines(canvas, [pts], False, colour, thickness, cv2.LINE_AA, shift=4)

    def text(at: FloatArray, label: str, colour: tuple[int, int, int], size: float) -> None:
        if np.all(np.isfinite(at)) and 0 <= at[0] < w and 0 <= at[1] < h:
            xy = (int(at[0]) + 3, int(at[1]) - 3)
            # a dark outline keeps the label legible on a light counter
            from kitchenact_cli.outputs.annotate import draw_label

            draw_label(canvas, label, xy, size, colour, line_type=cv2.LINE_AA)

    kx = range(int(np.ceil(x0 / step_mm)), int(np.floor(x1 / step_mm)) + 1)
    ky = range(int(np.ceil(y0 / step_mm)), int(np.floor(y1 / step_mm)) + 1)
    for k in kx:
        line = np.column_stack([np.full_like(samples, k * step_mm), y0 + samples * (y1 - y0)])
        polyline(line, (235, 235, 235) if k % 5 == 0 else (140, 140, 140), 1)
    for k in ky:
        line = np.column_stack([x0 + samples * (x1 - x0), np.full_like(samples, k * step_mm)])
        polyline(line, (235, 235, 235) if k % 5 == 0 else (140, 140, 140), 1)
    for i in (k for k in kx if k % 5 == 0):
        for j in (k for k in ky if k % 5 == 0):
            if i == 0 and j == 0:
                continue
            at = camera.counter_to_pixels([[i * step_mm, j * step_mm]])[0]
            text(at, f"{i * step_mm:.0f},{j * step_mm:.0f}", (255, 255, 255), 0.33)
    if corners is not None:
        corners = np.asarray(corners, np.float64).reshape(-1, 2)
        spacing = float(np.median(np.linalg.norm(np.diff(corners, axis=0), axis=1)))
        radius = int(np.clip(spacing / 4, 1, 3) * 16)
        for u, v in corners:
            centre = (int(round(u * 16)), int(round(v * 16)))
            cv2.circle(canvas, centre, radius, (0, 200, 255), 1, cv2.LINE_AA, shift=4)
    length = 2 * step_mm
    axis = np.linspace(0.0, length, 100)
    zeros = np.zeros_like(axis)
    polyline(np.column_stack([axis, zeros]), (0, 0, 255), 2)
    polyline(np.column_stack([zeros, axis]), (0, 200, 0), 2)
    origin = camera.counter_to_pixels([[0.0, 0.0]])[0]
    text(origin, "0", (255, 255, 255), 0.45)
    text(camera.counter_to_pixels([[length, 0.0]])[0], f"x {length:.0f} mm", (80, 80, 255), 0.5)
    text(camera.counter_to_pixels([[0.0, length]])[0], f"y {length:.0f} mm", (80, 255, 80), 0.5)
    return np.asarray(canvas, np.uint8)
