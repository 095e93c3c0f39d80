"""``activity.png``: instantaneous and accumulated scores over time, episodes shaded."""

from __future__ import annotations

import io
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt  # noqa: E402

from kitchenact_cli.outputs.results import write_bytes_atomic  # noqa: E402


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
        truth_segments: ``(start_t, end_t, label)`` of the true activities, drawn as a band.
        max_points: at most this many points per curve, so an hour stays light.
    """
    records = list(frames)
    step = max(1, len(records) // max_points)
    records = records[::step]
    times = [r["t"] for r in records]
    names = sorted({name for r in records for name in r["instant"]})
    figure, (top, bottom) = plt.subplots(2, 1, figsize=(10, 5.5), sharex=True)
    colours = {name: plt.get_cmap("tab10")(i % 10) for i, name in enumerate(names)}
    for name in names:
        top.plot(times, [r["instant"].get(name, 0.0) for r in records],
                 color=colours[name], label=name, lw=1.2)
        bottom.plot(times, [r["accumulated"].get(name, 0.0) for r in records],
                    color=colours[name], lw=1.2)
    for axis in (top, bottom):
        for episode in episodes:
            axis.axvspan(episode["start_t"], episode["end_t"], color="0.85", zorder=0)
    for episode in episodes:
        if episode.get("activity"):
            top.text(episode["start_t"], 1.02, episode["activity"], fontsize=8,
                     transform=top.get_xaxis_transform(), va="bottom")
    for start, end, label in truth_segments:
        bottom.axvspan(start, end, ymin=0.0, ymax=0.04, color=colours.get(label, "k"))
        bottom.text(start, 0.05, f"truth: {label}", fontsize=7,
                    transform=bottom.get_xaxis_transform())
    top.set_ylabel("instantaneous")
    bottom.set_ylabel("accumulated (episode)")
    bottom.set_xlabel("time (s)")
    if names:
        top.legend(loc="upper right", fontsize=8, ncol=len(names))
    if title:
        figure.suptitle(title)
    figure.tight_layout()
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=90)
    plt.close(figure)
    return write_bytes_atomic(out, buffer.getvalue())
