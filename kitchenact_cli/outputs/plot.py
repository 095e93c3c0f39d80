"""``activity.png``: the per-frame confidences (method likelihood; the instantaneous scores
of method formula) and the accumulated evidence or scores over time, episodes shaded.

Drawn with OpenCV into one image, one array per curve: matplotlib's import alone would
cost every run about half a second, longer than the plot takes to draw. Recipes whose
scores are equal would hide each other: each curve has its own dash pattern, drawn in
order so that a dashed line over a solid one lets both colours show. The legend sits
right of the panels, so it covers no peak. With the truth, a strip under the curves sets
the true segments against the episodes found. OpenCV's Hershey fonts draw Latin letters
(accents too); a title in another script shows as ``?``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.activity.likelihood import NONE
from kitchenact_cli.outputs.results import write_bytes_atomic

Image = npt.NDArray[np.uint8]
# matplotlib's "tab10" palette
TAB10 = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
         "#7f7f7f", "#bcbd22", "#17becf")
# dash patterns (px on, px off, ...): solid first (underneath), then ever sparser dashes
DASHES: tuple[tuple[int, ...], ...] = ((), (10, 6), (2, 4), (12, 4, 2, 4), (4, 8),
                                       (16, 6, 2, 6, 2, 6))
NONE_DASH = DASHES[1]  # thinner and grey: no recipe of its own
BLACK, GREY, SHADE = (0, 0, 0), (115, 115, 115), (224, 224, 224)
FONT = cv2.FONT_HERSHEY_SIMPLEX
SUBPIXEL_BITS = 4  # polyline coordinates in 1/16 px


@dataclass(frozen=True)
class Box:
    """A rectangle of the image, in px: left, top, right, bottom."""

    x0: int
    y0: int
    x1: int
    y1: int

    def overlaps(self, other: Box) -> bool:
        return self.x0 < other.x1 and other.x0 < self.x1 and self.y0 < other.y1 \
            and other.y0 < self.y1


@dataclass
class Panel:
    """One set of axes: where it sits and the data range it shows."""

    box: Box
    t_range: tuple[float, float]
    y_range: tuple[float, float]

    def x(self, t: npt.ArrayLike) -> npt.NDArray[np.float64]:
        lo, hi = self.t_range
        return self.box.x0 + (np.asarray(t, np.float64) - lo) / (hi - lo) * (self.box.x1
                                                                              - self.box.x0)

    def y(self, value: npt.ArrayLike) -> npt.NDArray[np.float64]:
        lo, hi = self.y_range
        return self.box.y1 - (np.asarray(value, np.float64) - lo) / (hi - lo) * (
            self.box.y1 - self.box.y0)


@dataclass
class ActivityChart:
    """The drawn plot and where its parts are (the tests read them)."""

    image: Image
    panels: list[Panel]
    legend: Box | None = None
    legend_names: list[str] = field(default_factory=list)
    strip: Panel | None = None
    points: int = 0


def bgr(hex_colour: str) -> tuple[int, int, int]:
    """``"#rrggbb"`` as OpenCV's (blue, green, red)."""
    red, green, blue = (int(hex_colour[i:i + 2], 16) for i in (1, 3, 5))
    return blue, green, red


def _columns(frames: Iterable[dict[str, Any]], max_points: int
             ) -> tuple[npt.NDArray[np.float64], list[str], npt.NDArray[np.float64],
                        npt.NDArray[np.float64], npt.NDArray[np.float64] | None]:
    """Times, recipe names, the instant and accumulated scores as arrays, and the
    confidence of "none yet" (None: the records have no confidences, method formula).

    Read as a stream and thinned as it comes (every ``step``-th record, the step doubled
    whenever twice ``max_points`` are kept), so an hour holds a few thousand records.
    """
    kept: list[dict[str, Any]] = []
    step = 1
    for index, record in enumerate(frames):
        if index % step == 0:
            kept.append(record)
            if len(kept) >= 2 * max_points:
                kept, step = kept[::2], step * 2
    names = sorted({name for record in kept for name in record["instant"]})

    def scores(key: str) -> npt.NDArray[np.float64]:
        return np.array([[r[key].get(n, 0.0) for n in names] for r in kept],
                        np.float64).reshape(len(kept), len(names))

    none = (np.array([r["confidence"].get(NONE, 0.0) for r in kept], np.float64)
            if kept and "confidence" in kept[0] else None)
    return np.array([r["t"] for r in kept], np.float64), names, scores("instant"), \
        scores("accumulated"), none


def nice_ticks(lo: float, hi: float, most: int = 7) -> list[float]:
    """Round tick values (1, 2, 2.5 or 5 times a power of ten) covering ``[lo, hi]``."""
    if hi <= lo:
        return [lo]
    raw = (hi - lo) / max(1, most - 1)
    power = 10.0 ** math.floor(math.log10(raw))
    step = next(m * power for m in (1, 2, 2.5, 5, 10) if m * power >= raw)
    first = math.ceil(lo / step - 1e-9) * step
    return [round(first + i * step, 10) for i in range(int((hi - first) / step + 1e-9) + 1)]


def _label(value: float) -> str:
    return f"{value:.10g}" if abs(value) < 1e6 else f"{value:.3g}"


def _text(image: Image, text: str, origin: tuple[int, int], scale: float = 0.42,
          colour: tuple[int, int, int] = BLACK, align: str = "left") -> None:
    """``text`` with its baseline at ``origin``, left-, centre- or right-aligned."""
    (width, _), _ = cv2.getTextSize(text, FONT, scale, 1)
    x, y = origin
    x -= {"left": 0, "centre": width // 2, "right": width}[align]
    cv2.putText(image, text, (x, y), FONT, scale, colour, 1, cv2.LINE_AA)


def _vertical_text(image: Image, text: str, centre: tuple[int, int],
                   scale: float = 0.42) -> None:
    """``text`` read bottom to top, centred on ``centre`` (an axis' name)."""
    (width, height), base = cv2.getTextSize(text, FONT, scale, 1)
    tile = np.full((height + base + 4, width + 4, 3), 255, np.uint8)
    cv2.putText(tile, text, (2, height + 2), FONT, scale, BLACK, 1, cv2.LINE_AA)
    tile = cv2.rotate(tile, cv2.ROTATE_90_COUNTERCLOCKWISE)
    x = max(0, centre[0] - tile.shape[1] // 2)
    y = max(0, centre[1] - tile.shape[0] // 2)
    region = image[y:y + tile.shape[0], x:x + tile.shape[1]]
    np.minimum(region, tile[:region.shape[0], :region.shape[1]], out=region)


def _dashed(points: npt.NDArray[np.float64], pattern: Sequence[int]
            ) -> list[npt.NDArray[np.float64]]:
    """The pieces of the polyline ``points`` (n, 2) that the dash ``pattern`` draws."""
    if not pattern or len(points) < 2:
        return [points]
    lengths = np.hypot(*np.diff(points, axis=0).T)
    along = np.concatenate([[0.0], np.cumsum(lengths)])
    period = float(sum(pattern))
    # the curve resampled at every pixel of its length, plus its own vertices
    at = np.union1d(along, np.arange(0.0, along[-1], 1.0))
    path = np.column_stack([np.interp(at, along, points[:, 0]),
                            np.interp(at, along, points[:, 1])])
    phase = np.mod(at, period)
    on_ends = np.cumsum(pattern)[::2]
    starts = np.concatenate([[0], np.cumsum(pattern)[1::2]])[:len(on_ends)]
    drawn = np.zeros(len(at), bool)
    for start, end in zip(starts, on_ends, strict=True):
        drawn |= (phase >= start) & (phase < end)
    pieces: list[npt.NDArray[np.float64]] = []
    edges = np.flatnonzero(np.diff(np.concatenate([[0], drawn.astype(np.int8), [0]])))
    for first, last in zip(edges[::2], edges[1::2], strict=True):
        piece = path[first:min(last + 1, len(path))]  # up to the next sample: no gaps at 1 px
        if len(piece) >= 2:
            pieces.append(piece)
    return pieces


def _curve(image: Image, panel: Panel, times: npt.NDArray[np.float64],
           values: npt.NDArray[np.float64], colour: tuple[int, int, int],
           pattern: Sequence[int], thickness: int = 2) -> None:
    """A step curve: each value held until the next record's time."""
    if len(times) == 0:
        return
    step_t = np.repeat(times, 2)[1:]
    step_v = np.repeat(values, 2)[:-1]
    _stroke(image, np.column_stack([panel.x(step_t), panel.y(step_v)]), colour, pattern,
            thickness)


def _stroke(image: Image, points: npt.NDArray[np.float64], colour: tuple[int, int, int],
            pattern: Sequence[int], thickness: int) -> None:
    """The polyline ``points`` (n, 2) px in its dash pattern, anti-aliased at sub-pixel."""
    scaled = [np.round(piece * (1 << SUBPIXEL_BITS)).astype(np.int32).reshape(-1, 1, 2)
              for piece in _dashed(points, pattern)]
    cv2.polylines(image, scaled, False, colour, thickness, cv2.LINE_AA, SUBPIXEL_BITS)


def _time_labels(image: Image, panel: Panel) -> None:
    """The seconds under a panel, at its time ticks."""
    for t in nice_ticks(*panel.t_range, most=9):
        x = int(round(float(panel.x(t))))
        _text(image, _label(t), (x, panel.box.y1 + 18), 0.38, align="centre")


def _axes(image: Image, panel: Panel, name: str, time_labels: bool) -> None:
    """Frame, ticks and tick labels of one panel, its name beside it."""
    box = panel.box
    for value in nice_ticks(*panel.y_range, most=6):
        y = int(round(float(panel.y(value))))
        cv2.line(image, (box.x0 - 4, y), (box.x0, y), BLACK, 1)
        _text(image, _label(value), (box.x0 - 7, y + 4), 0.38, align="right")
    for t in nice_ticks(*panel.t_range, most=9):
        x = int(round(float(panel.x(t))))
        cv2.line(image, (x, box.y1), (x, box.y1 + 4), BLACK, 1)
    if time_labels:
        _time_labels(image, panel)
    cv2.rectangle(image, (box.x0, box.y0), (box.x1, box.y1), BLACK, 1)
    _vertical_text(image, name, (14, (box.y0 + box.y1) // 2))


def _shade(image: Image, panel: Panel, start: float, end: float,
           colour: tuple[int, int, int], rows: tuple[float, float] = (0.0, 1.0)) -> None:
    """A band over ``[start, end]`` s, from ``rows[0]`` to ``rows[1]`` of the panel's height."""
    box = panel.box
    x0, x1 = (int(round(float(v))) for v in panel.x([start, end]))
    x0, x1 = max(x0, box.x0 + 1), min(x1, box.x1 - 1)
    height = box.y1 - box.y0
    y0, y1 = box.y1 - int(rows[1] * height), box.y1 - int(rows[0] * height)
    if x1 > x0:
        cv2.rectangle(image, (x0, max(y0, box.y0 + 1)), (x1, min(y1, box.y1 - 1)), colour, -1)


def _legend(image: Image, left: int, top: int, entries: Sequence[tuple[str, tuple[int, int, int],
            Sequence[int]]]) -> Box:
    """The legend's box, entries one under the other with their line's colour and dashes."""
    widths = [cv2.getTextSize(name, FONT, 0.4, 1)[0][0] for name, _, _ in entries]
    right = left + 46 + max(widths + [cv2.getTextSize("recipe", FONT, 0.4, 1)[0][0]])
    bottom = top + 26 + 18 * len(entries)
    box = Box(left, top, right, bottom)
    cv2.rectangle(image, (left, top), (right, bottom), (200, 200, 200), 1)
    _text(image, "recipe", ((left + right) // 2, top + 16), 0.4, align="centre")
    for i, (name, colour, pattern) in enumerate(entries):
        y = top + 34 + 18 * i
        _stroke(image, np.array([[left + 8, y - 4], [left + 36, y - 4]], np.float64), colour,
                pattern, 2)
        _text(image, name, (left + 42, y), 0.4)
    return box


def _strip(image: Image, panel: Panel, truth_segments: Sequence[tuple[float, float, str]],
           episodes: Sequence[dict[str, Any]], colours: dict[str, tuple[int, int, int]]) -> None:
    """The true segments (upper row) and the episodes found (lower row)."""
    box = panel.box
    rows = {"truth": (0.55, 0.95), "found": (0.05, 0.45)}
    spans = [("truth", s, e, label) for s, e, label in truth_segments]
    spans += [("found", e["start_t"], e["end_t"], e.get("activity") or "")
              for e in episodes]
    for row, start, end, label in spans:
        _shade(image, panel, start, end, colours.get(label, (190, 190, 190)), rows[row])
        x = int(round(float(panel.x(start)))) + 3
        y = box.y1 - int(sum(rows[row]) / 2 * (box.y1 - box.y0)) + 4
        _text(image, label or "-", (max(x, box.x0 + 3), y), 0.36)
    cv2.rectangle(image, (box.x0, box.y0), (box.x1, box.y1), BLACK, 1)
    for row, (low, high) in rows.items():
        y = box.y1 - int((low + high) / 2 * (box.y1 - box.y0)) + 4
        _text(image, row, (box.x0 - 7, y), 0.38, align="right")


def activity_chart(
    frames: Iterable[dict[str, Any]],
    episodes: Sequence[dict[str, Any]],
    title: str = "",
    truth_segments: Sequence[tuple[float, float, str]] = (),
    max_points: int = 4000,
) -> ActivityChart:
    """The activity plot drawn (see :func:`plot_activity`), with where its parts are."""
    times, names, instant, accumulated, none = _columns(frames, max_points)
    colours = {name: bgr(TAB10[i % len(TAB10)]) for i, name in enumerate(names)}
    ends = [float(times[-1]) if len(times) else 1.0]
    ends += [e["end_t"] for e in episodes] + [end for _, end, _ in truth_segments]
    t_range = (0.0, max(1.0, max(ends)) * 1.02)
    # evidence can be negative (the likelihood method's evidence against a recipe)
    evidence_low = min(0.0, float(accumulated.min())) if accumulated.size else 0.0
    evidence_high = max(1.0, float(accumulated.max())) if accumulated.size else 1.0
    pad = 0.05 * (evidence_high - evidence_low)
    width, left, right = 990, 70, 840
    top = 44 if title else 20
    panel_height, gap = 185, 20
    image = np.full((top + 2 * panel_height + gap + (100 if truth_segments else 44), width, 3),
                    255, np.uint8)
    upper = Panel(Box(left, top, right, top + panel_height), t_range, (-0.05, 1.05))
    lower_top = top + panel_height + gap
    lower = Panel(Box(left, lower_top, right, lower_top + panel_height), t_range,
                  (evidence_low - pad, evidence_high + pad))
    strip = (Panel(Box(left, lower.box.y1 + 12, right, lower.box.y1 + 56), t_range, (0, 1))
             if truth_segments else None)
    for panel in (upper, lower):
        for episode in episodes:
            _shade(image, panel, episode["start_t"], episode["end_t"], SHADE)
    if none is not None:
        _curve(image, upper, times, none, GREY, NONE_DASH, thickness=1)
    for i, name in enumerate(names):
        pattern = DASHES[i % len(DASHES)]
        _curve(image, upper, times, instant[:, i], colours[name], pattern)
        _curve(image, lower, times, accumulated[:, i], colours[name], pattern)
    _axes(image, upper, "instantaneous" if none is None else "confidence", False)
    _axes(image, lower, "accumulated (episode)" if none is None else "evidence (episode)",
          strip is None)
    for episode in episodes:
        if episode.get("activity"):
            x = int(round(float(upper.x(episode["start_t"]))))
            _text(image, episode["activity"], (max(x, left), top - 5), 0.36)
    if strip is not None:
        _strip(image, strip, truth_segments, episodes, colours)
        _time_labels(image, strip)
    bottom = (strip or lower).box.y1
    _text(image, "time (s)", ((left + right) // 2, bottom + 36), 0.42, align="centre")
    if title:
        _text(image, title, ((left + right) // 2, 18), 0.55, align="centre")
    entries = [(name, colours[name], DASHES[i % len(DASHES)]) for i, name in enumerate(names)]
    if none is not None:
        entries.append(("none yet", GREY, NONE_DASH))
    legend = _legend(image, right + 14, top, entries) if names else None
    return ActivityChart(image, [upper, lower], legend, [e[0] for e in entries], strip,
                         len(times))


def render_activity(
    frames: Iterable[dict[str, Any]],
    episodes: Sequence[dict[str, Any]],
    title: str = "",
    truth_segments: Sequence[tuple[float, float, str]] = (),
    max_points: int = 4000,
) -> bytes:
    """The activity plot as PNG bytes (see :func:`plot_activity`)."""
    chart = activity_chart(frames, episodes, title, truth_segments, max_points)
    ok, png = cv2.imencode(".png", chart.image)
    if not ok:
        raise RuntimeError("OpenCV could not encode the activity plot as PNG")
    return png.tobytes()


def plot_activity(
    frames: Iterable[dict[str, Any]],
    episodes: Sequence[dict[str, Any]],
    out: Path,
    title: str = "",
    truth_segments: Sequence[tuple[float, float, str]] = (),
    max_points: int = 4000,
) -> Path:
    """Draw the scores of ``frames.jsonl`` records and the episodes into a PNG.

    Args:
        frames: ``frames.jsonl`` records (read as a stream; thinned to ``max_points``).
        episodes: ``activities.json`` episode records.
        out: the PNG to write (atomically).
        title: the plot's title (the session).
        truth_segments: ``(start_t, end_t, label)`` of the true activities, drawn in a
            strip under the curves beside the episodes found.
        max_points: at most this many points per curve, so an hour stays light.
    """
    return write_bytes_atomic(out, render_activity(frames, episodes, title, truth_segments,
                                                   max_points))
