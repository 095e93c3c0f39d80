"""activity.png: legend off the curves, equal scores still visible, truth beside episodes."""

from __future__ import annotations

import cv2
import numpy as np

from kitchenact_cli.outputs.plot import TAB10, activity_chart, bgr, nice_ticks, plot_activity


def _frames(count: int, fps: float = 15.0):
    for i in range(count):
        rise = min(1.0, i / 100)
        # coffee and chocolate score the same: a tie the plot must not hide
        yield {"t": i / fps, "instant": {"coffee": rise, "chocolate": rise, "juice": 0.5 * rise},
               "accumulated": {"coffee": 3 * rise, "chocolate": 3 * rise, "juice": rise}}


EPISODES = [{"index": 0, "start_t": 2.0, "end_t": 18.0, "activity": "coffee"}]
TRUTH = [(3.0, 17.0, "coffee")]


def _pixels_of(image, box, colour, tolerance=40):
    """How many pixels inside ``box`` are close to ``colour``."""
    part = image[box.y0 + 2:box.y1 - 1, box.x0 + 2:box.x1 - 1].astype(int)
    return int((np.abs(part - np.array(colour)).max(axis=2) < tolerance).sum())


def test_legend_sits_outside_every_panel_and_names_the_recipes() -> None:
    chart = activity_chart(_frames(300), EPISODES, "s", TRUTH)
    assert chart.legend is not None
    for panel in [*chart.panels, chart.strip]:
        assert not chart.legend.overlaps(panel.box)
    assert chart.legend.x1 <= chart.image.shape[1] and chart.legend.y1 <= chart.image.shape[0]
    assert chart.legend_names == ["chocolate", "coffee", "juice"]


def test_tied_curves_both_show_their_colour() -> None:
    chart = activity_chart(_frames(300), EPISODES)
    chocolate, coffee = bgr(TAB10[0]), bgr(TAB10[1])  # sorted names take the colours in turn
    for panel in chart.panels:
        # the tie: both colours visible, the later (dashed) one over the earlier (solid)
        assert _pixels_of(chart.image, panel.box, chocolate) > 100
        assert _pixels_of(chart.image, panel.box, coffee) > 100


def test_a_curve_is_drawn_where_its_values_are() -> None:
    frames = [{"t": i / 10, "instant": {"juice": 0.8}, "accumulated": {"juice": 2.0},
               "confidence": {"juice": 0.8, "none yet": 0.2}} for i in range(200)]
    chart = activity_chart(frames, [])
    upper = chart.panels[0]
    y = int(round(float(upper.y(0.8))))
    x = int(round(float(upper.x(10.0))))
    column = chart.image[upper.box.y0:upper.box.y1, x].astype(int)
    near = np.abs(column - np.array(bgr(TAB10[0]))).max(axis=1) < 60
    rows = np.flatnonzero(near) + upper.box.y0
    assert rows.size and abs(rows.mean() - y) <= 2
    assert chart.legend_names == ["juice", "none yet"]


def test_truth_strip_shows_true_segments_and_episodes_found() -> None:
    without = activity_chart(_frames(300), EPISODES)
    assert without.strip is None
    chart = activity_chart(_frames(300), EPISODES, truth_segments=TRUTH)
    strip = chart.strip
    coffee = bgr(TAB10[1])
    height = strip.box.y1 - strip.box.y0
    truth_row = strip.box.y1 - int(0.75 * height)
    found_row = strip.box.y1 - int(0.25 * height)
    for row, (start, end) in ((truth_row, (3.0, 17.0)), (found_row, (2.0, 18.0))):
        line = chart.image[row, strip.box.x0:strip.box.x1].astype(int)
        xs = np.flatnonzero(np.abs(line - np.array(coffee)).max(axis=1) < 30) + strip.box.x0
        assert abs(xs.min() - float(strip.x(start))) <= 2
        assert abs(xs.max() - float(strip.x(end))) <= 2


def test_an_hour_is_thinned_while_read(tmp_path) -> None:
    hour = 15 * 3600
    chart = activity_chart(_frames(hour), EPISODES, max_points=1000)
    assert 1000 <= chart.points < 2000
    assert chart.panels[0].t_range[1] > 3500  # the whole hour, not its first minutes
    out = plot_activity(_frames(300), EPISODES, tmp_path / "activity.png", "s", TRUTH)
    image = cv2.imread(str(out))
    assert image is not None and image.shape[1] == 990


def test_ticks_are_round_numbers_covering_the_range() -> None:
    assert nice_ticks(0.0, 1.0, most=6) == [0.0, 0.2, 0.4, 0.6, 0.8, 1.0]
    assert nice_ticks(0.0, 61.0, most=9) == [0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0]
    ticks = nice_ticks(-0.9, 18.5, most=6)
    assert ticks[0] >= -0.9 and ticks[-1] <= 18.5 and ticks == sorted(ticks)


def test_negative_evidence_stays_inside_its_panel() -> None:
    frames = [{"t": i / 10, "instant": {"tea": 0.1}, "accumulated": {"tea": -4.0 + i / 50},
               "confidence": {"tea": 0.1, "none yet": 0.9}} for i in range(300)]
    chart = activity_chart(frames, [])
    lower = chart.panels[1]
    low, high = lower.y_range
    assert low < -4.0 and high > 2.0
    assert lower.box.y0 < float(lower.y(-4.0)) < lower.box.y1
