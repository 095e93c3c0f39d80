"""An upright object's height from the outlines of all its enrolled views at once.

Seen from a camera, an upright object with vertical sides (a tin, a carton, a box) fills
on the counter the hull of its footprint and of its top face; the top face, ``h`` above the
counter, lands on the counter as the footprint scaled by ``k = Hc / (Hc - h)`` about the
nadir (the point under the camera, ``Hc`` its height; ``k``, the lift of the settings).
In support functions (how far a shape reaches in each direction ``u``, from the nadir):

    outline(u) = max(foot(u), k * foot(u))

A single view cannot tell a footprint deep along the line of sight from a tall object
(:func:`~kitchenact_cli.vision.position.measure_view_height` assumes it is as deep as
wide, which a box turned along it breaks by tens of mm). The views of one object share
its footprint and its height, and stand at other places and turns: fitted together, the
footprint's shape and the height are told apart. Two footprints are fitted, a circle and a
rectangle, each with one place (and turn) per view, and the one whose outlines fit better
is kept. Residuals beyond ``height_fit_scale_mm`` count linearly (a mug's handle, what is
left of a shadow).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.optimize import least_squares

from kitchenact_cli.config import EnrollConfig
from kitchenact_cli.vision.position import CounterOutline, height_from_outline

# turns (radians) a rectangle's fit starts from in each view: a quarter turn maps it onto
# itself with its sides swapped, so these cover every turn
_START_TURNS = np.radians([0.0, 22.5, 45.0, 67.5])


@dataclass(frozen=True, slots=True)
class UprightFit:
    """The upright object the views' outlines fit best (:func:`fit_upright`).

    Attributes:
        shape: ``"circle"`` or ``"rectangle"``, its footprint.
        height_mm: its height above the counter.
        footprints_mm: where it stood in each view, counter mm, in the outlines' order.
        view_heights_mm: each view's height with the footprint's shape held at the fit's
            (how far the views agree).
        half_sizes_mm: the circle's radius, or the rectangle's half-sides.
        residual_mm: the median distance of the outlines from the fitted ones.
    """

    shape: str
    height_mm: float
    footprints_mm: tuple[tuple[float, float], ...]
    view_heights_mm: tuple[float, ...]
    half_sizes_mm: tuple[float, ...]
    residual_mm: float


def _directions(count: int) -> npt.NDArray[np.float64]:
    angles = np.linspace(0.0, 2.0 * np.pi, count, endpoint=False)
    return np.column_stack([np.cos(angles), np.sin(angles)])


def _reach(outline: CounterOutline, directions: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """How far the outline reaches in each direction, from the nadir (its support function)."""
    points = np.column_stack([outline.radial, outline.sideways])
    return (points @ directions.T).max(axis=0)


def _rectangle_reach(directions: npt.NDArray[np.float64], half_long: float, half_short: float,
                     turn: float) -> npt.NDArray[np.float64]:
    side = np.array([np.cos(turn), np.sin(turn)])
    return (half_long * np.abs(directions @ side)
            + half_short * np.abs(directions @ np.array([-side[1], side[0]])))


def _lifted(foot: npt.NDArray[np.float64], scale: float) -> npt.NDArray[np.float64]:
    """The outline's reach: the footprint's, or its top's where that reaches farther."""
    return np.maximum(foot, scale * foot)


def _start_centre(outline: CounterOutline, half: float, scale: float) -> list[float]:
    """Where a fit starts a view's footprint centre: ``half`` beyond the outline's near
    edge, and across the line of sight in the middle of the top's width scaled back."""
    return [float(outline.radial.min()) + half,
            float(outline.sideways.max() + outline.sideways.min()) / 2.0 / scale]


def _height(scale: float, camera_height: float) -> float:
    """The height whose plane the lift ``scale`` (``k``) stands for."""
    return camera_height * (1.0 - 1.0 / scale)


class _Fit:
    """One footprint shape fitted to every view: the parameters are the scale ``k``, the
    shape's sizes, then per view its centre (and turn)."""

    def __init__(self, reaches: Sequence[npt.NDArray[np.float64]],
                 directions: npt.NDArray[np.float64], config: EnrollConfig) -> None:
        self.reaches, self.directions, self.config = reaches, directions, config

    def solve(self, residuals: Callable[[npt.NDArray[np.float64]], npt.NDArray[np.float64]],
              start: list[float], low: list[float], high: list[float]) -> Any:
        """The least-squares result of scipy (``x``, ``cost``, ``fun``)."""
        return least_squares(residuals, start, bounds=(low, high), loss="soft_l1",
                             f_scale=self.config.height_fit_scale_mm,
                             max_nfev=self.config.height_fit_max_evaluations)

    def circle_foot(self, p: npt.NDArray[np.float64], view: int) -> npt.NDArray[np.float64]:
        """The reach of a view's footprint under the circle's parameters ``p``."""
        return self.directions @ p[2 + 2 * view : 4 + 2 * view] + p[1]

    def rectangle_foot(self, p: npt.NDArray[np.float64], view: int) -> npt.NDArray[np.float64]:
        """The reach of a view's footprint under the rectangle's parameters ``p``."""
        return (self.directions @ p[3 + 3 * view : 5 + 3 * view]
                + _rectangle_reach(self.directions, p[1], p[2], float(p[5 + 3 * view])))

    def circle(self, outlines: Sequence[CounterOutline], scale: float) -> Any:
        views = len(self.reaches)
        radius = float(np.median([o.width for o in outlines])) / 2.0 / scale

        def residuals(p: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
            return np.concatenate([_lifted(self.circle_foot(p, i), p[0]) - self.reaches[i]
                                   for i in range(views)])

        start = [scale, radius]
        for o in outlines:
            start += _start_centre(o, radius, scale)
        return self.solve(residuals, start, [1.0, 0.0] + [-np.inf] * 2 * views,
                          [self.config.height_fit_max_lift, np.inf] + [np.inf] * 2 * views)

    def rectangle(self, outlines: Sequence[CounterOutline], scale: float) -> Any:
        views = len(self.reaches)
        each = [self._one_rectangle(o, reach, scale) for o, reach in zip(outlines, self.reaches,
                                                                          strict=True)]
        long_side = float(np.median([max(x[2], x[3]) for x in each]))
        short_side = float(np.median([min(x[2], x[3]) for x in each]))

        def residuals(p: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
            return np.concatenate([_lifted(self.rectangle_foot(p, i), p[0]) - self.reaches[i]
                                   for i in range(views)])

        start = [scale, long_side, short_side]
        for x in each:
            # the long side first: a view fitted with its sides the other way is turned
            start += [x[0], x[1], x[4] if x[2] >= x[3] else x[4] + np.pi / 2.0]
        return self.solve(residuals, start,
                          [1.0, 0.0, 0.0] + [-np.inf, -np.inf, -4.0 * np.pi] * views,
                          [self.config.height_fit_max_lift, np.inf, np.inf]
                          + [np.inf, np.inf, 4.0 * np.pi] * views)

    def _one_rectangle(self, outline: CounterOutline, reach: npt.NDArray[np.float64],
                       scale: float) -> npt.NDArray[np.float64]:
        """One view's rectangle at a given scale, from the turn that fits best."""
        d = self.directions
        half = outline.width / 2.0 / scale
        centre = _start_centre(outline, half, scale)

        def residuals(p: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
            return _lifted(d @ p[:2] + _rectangle_reach(d, p[2], p[3], p[4]), scale) - reach

        fits = [self.solve(residuals, centre + [0.7 * half, 0.7 * half, float(turn)],
                           [-np.inf, -np.inf, 0.0, 0.0, -2.0 * np.pi],
                           [np.inf, np.inf, np.inf, np.inf, 2.0 * np.pi])
                for turn in _START_TURNS]
        return min(fits, key=lambda f: f.cost).x

    def view_scale(self, view: int, foot: npt.NDArray[np.float64], scale: float) -> float:
        """One view's scale with its footprint held as fitted (place, turn and size)."""
        def residuals(p: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
            return _lifted(foot + self.directions @ p[1:3], p[0]) - self.reaches[view]

        fit = self.solve(residuals, [scale, 0.0, 0.0], [1.0, -np.inf, -np.inf],
                         [self.config.height_fit_max_lift, np.inf, np.inf])
        return float(fit.x[0])


def fit_upright(outlines: Sequence[CounterOutline], config: EnrollConfig) -> UprightFit | None:
    """The height and footprints of one upright object from its views' outlines on the
    counter (:func:`~kitchenact_cli.vision.position.outline_on_counter`), each clear of the
    nadir (an outline reaching the point under the camera has no near edge to read); or
    ``None`` with fewer than ``height_min_views`` outlines.

    Assumed: vertical sides, the top face the footprint's shape (a bowl's wider rim reads
    low), and a footprint near enough a circle or a rectangle.
    """
    if len(outlines) < max(config.height_min_views, 1):
        return None
    directions = _directions(config.height_fit_directions)
    reaches = [_reach(o, directions) for o in outlines]
    fit = _Fit(reaches, directions, config)
    camera_height = outlines[0].camera_height
    per_view = [height_from_outline(o, 1.0) for o in outlines]
    read = [camera_height / (camera_height - m.height_mm) for m in per_view
            if m is not None and m.height_mm < camera_height]
    start = config.height_fit_start_lift
    first = float(np.clip(np.median(read), 1.0, config.height_fit_max_lift)) if read else start
    circle = min((fit.circle(outlines, s) for s in sorted({first, start})),
                 key=lambda f: f.cost)
    rectangle = fit.rectangle(outlines, float(circle.x[0]))
    views = len(outlines)
    sizes: tuple[float, ...]
    if circle.cost <= rectangle.cost:
        best, shape, foot = circle, "circle", fit.circle_foot
        sizes = (float(circle.x[1]),)
        centres = [circle.x[2 + 2 * i : 4 + 2 * i] for i in range(views)]
    else:
        best, shape, foot = rectangle, "rectangle", fit.rectangle_foot
        sizes = (float(rectangle.x[1]), float(rectangle.x[2]))
        centres = [rectangle.x[3 + 3 * i : 5 + 3 * i] for i in range(views)]
    scale = float(best.x[0])
    heights = tuple(_height(fit.view_scale(i, foot(best.x, i), scale), camera_height)
                    for i in range(views))
    footprints: tuple[tuple[float, float], ...] = tuple(
        (float(xy[0]), float(xy[1]))
        for xy in (o.nadir + o.along * c[0] + o.across * c[1]
                   for o, c in zip(outlines, centres, strict=True)))
    return UprightFit(shape, _height(scale, camera_height), footprints, heights, sizes,
                      float(np.median(np.abs(best.fun))))
