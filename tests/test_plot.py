"""activity.png: legend off the curves, equal scores still visible, truth beside episodes."""

from __future__ import annotations

import numpy as np

from kitchenact_cli.outputs.plot import activity_figure, plot_activity


def _frames(count: int, fps: float = 15.0):
    for i in range(count):
        rise = min(1.0, i / 100)
        # coffee and chocolate score the same: a tie the plot must not hide
        yield {"t": i / fps, "instant": {"coffee": rise, "chocolate": rise, "juice": 0.5 * rise},
               "accumulated": {"coffee": 3 * rise, "chocolate": 3 * rise, "juice": rise}}


EPISODES = [{"index": 0, "start_t": 2.0, "end_t": 18.0, "activity": "coffee"}]
TRUTH = [(3.0, 17.0, "coffee")]


def test_legend_sits_outside_every_axis() -> None:
    figure = activity_figure(_frames(300), EPISODES, "s", TRUTH)
    figure.canvas.draw()
    renderer = figure.canvas.get_renderer()
    legend = figure.legends[0].get_window_extent(renderer)
    for axis in figure.axes:
        assert not legend.overlaps(axis.get_window_extent(renderer))
    assert [t.get_text() for t in figure.legends[0].get_texts()] == \
        ["chocolate", "coffee", "juice"]


def test_tied_curves_differ_in_line_style_and_the_later_is_on_top() -> None:
    figure = activity_figure(_frames(300), EPISODES)
    lines = {line.get_label(): line for line in figure.axes[0].get_lines()}
    chocolate, coffee = lines["chocolate"], lines["coffee"]
    assert np.array_equal(chocolate.get_ydata(), coffee.get_ydata())
    assert chocolate.get_linestyle() != coffee.get_linestyle()
    assert coffee.get_zorder() > chocolate.get_zorder()


def test_truth_strip_shows_true_segments_and_episodes_found() -> None:
    without = activity_figure(_frames(300), EPISODES)
    assert len(without.axes) == 2
    figure = activity_figure(_frames(300), EPISODES, truth_segments=TRUTH)
    strip = figure.axes[2]
    assert [t.get_text() for t in strip.get_yticklabels()] == ["found", "truth"]
    spans = [p.get_x() for p in strip.patches]  # the true segment and the episode
    assert sorted(round(x, 3) for x in spans) == [2.0, 3.0]
    labels = sorted(t.get_text().strip() for t in strip.texts)
    assert labels == ["coffee", "coffee"]


def test_an_hour_is_thinned_while_read(tmp_path) -> None:
    hour = 15 * 3600
    figure = activity_figure(_frames(hour), EPISODES, max_points=1000)
    points = len(figure.axes[0].get_lines()[0].get_xdata())
    assert 1000 <= points < 2000
    times = figure.axes[0].get_lines()[0].get_xdata()
    assert times[0] == 0.0 and times[-1] > 3500  # the whole hour, not its first minutes
    out = plot_activity(_frames(300), EPISODES, tmp_path / "activity.png", "s", TRUTH)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
