"""``activity.png``: the per-frame confidences (method likelihood; the instantaneous scores
of method formula) and the accumulated evidence or scores over time, episodes shaded.

One Agg figure (no pyplot state, no display), one array per curve. Recipes whose scores
are equal would hide each other: each curve has its own line style, drawn so that a
dashed line over a solid one lets both colours show. The legend sits outside the axes,
so it covers no peak. With the truth, a strip under the curves sets the true segments
against the episodes found.
"""

from __future__ import annotations

import io
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from kitchenact_cli.activity.likelihood import NONE
from kitchenact_cli.outputs.results import write_bytes_atomic

# solid first (underneath), then ever sparser dashes drawn over it
LINE_STYLES = ("-", (0, (5, 3)), (0, (1, 2)), (0, (6, 2, 1, 2)), (0, (2, 4)),
               (0, (8, 3, 1, 3, 1, 3)))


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


def activity_figure(
    frames: Iterable[dict[str, Any]],
    episodes: Sequence[dict[str, Any]],
    title: str = "",
    truth_segments: Sequence[tuple[float, float, str]] = (),
    max_points: int = 4000,
) -> Figure:
    """The activity plot's figure (see :func:`plot_activity`)."""
    times, names, instant, accumulated, none = _columns(frames, max_points)
    colours = {name: colormaps["tab10"](i % 10) for i, name in enumerate(names)}
    rows = 3 if truth_segments else 2
    figure = Figure(figsize=(11, 6.2 if truth_segments else 5.5), layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.subplots(rows, 1, sharex=True, squeeze=False,
                           height_ratios=[1, 1, 0.32][:rows])[:, 0]
    top, bottom = axes[0], axes[1]
    for i, name in enumerate(names):
        style = {"color": colours[name], "linestyle": LINE_STYLES[i % len(LINE_STYLES)],
                 "lw": 1.4, "zorder": 2 + i}
        top.plot(times, instant[:, i], label=name, **style)
        bottom.plot(times, accumulated[:, i], **style)
    if none is not None:
        top.plot(times, none, label="none yet", color="0.45", linestyle=(0, (3, 2)), lw=1.0,
                 zorder=1)
    for axis in axes[:2]:
        for episode in episodes:
            axis.axvspan(episode["start_t"], episode["end_t"], color="0.88", zorder=0)
    for episode in episodes:
        if episode.get("activity"):
            top.text(episode["start_t"], 1.01, episode["activity"], fontsize=8,
                     transform=top.get_xaxis_transform(), va="bottom")
    if truth_segments:
        strip = axes[2]
        for start, end, label in truth_segments:
            strip.axvspan(start, end, ymin=0.55, ymax=0.95, color=colours.get(label, "0.4"))
            strip.text(start, 0.75, f" {label}", fontsize=7, va="center",
                       transform=strip.get_xaxis_transform())
        for episode in episodes:
            activity = episode.get("activity")
            strip.axvspan(episode["start_t"], episode["end_t"], ymin=0.05, ymax=0.45,
                          color=colours.get(activity or "", "0.75"))
            strip.text(episode["start_t"], 0.25, f" {activity or '-'}", fontsize=7,
                       va="center", transform=strip.get_xaxis_transform())
        strip.set_yticks([0.25, 0.75], ["found", "truth"])
        strip.set_ylim(0, 1)
    top.set_ylabel("instantaneous" if none is None else "confidence")
    bottom.set_ylabel("accumulated (episode)" if none is None else "evidence (episode)")
    axes[-1].set_xlabel("time (s)")
    if names:
        figure.legend(loc="outside right upper", fontsize=8, title="recipe",
                      title_fontsize=8)
    if title:
        figure.suptitle(title)
    return figure


def render_activity(
    frames: Iterable[dict[str, Any]],
    episodes: Sequence[dict[str, Any]],
    title: str = "",
    truth_segments: Sequence[tuple[float, float, str]] = (),
    max_points: int = 4000,
) -> bytes:
    """The activity plot as PNG bytes (see :func:`plot_activity`)."""
    buffer = io.BytesIO()
    activity_figure(frames, episodes, title, truth_segments, max_points).savefig(
        buffer, format="png", dpi=90)
    return buffer.getvalue()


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
