"""A session's recording opened and read before its turn (``run/ahead.py``): the first
while the analysis loads, the next while the one before draws its plot. The results are
those of a session opened at its turn, and nothing of it shows before its turn."""

from __future__ import annotations

import inspect
import logging
import os
import threading
from pathlib import Path

import cv2
import pytest

from kitchenact_cli.cli import run as run_cli
from kitchenact_cli.errors import SourceError
from kitchenact_cli.records import SourceInfo
from kitchenact_cli.run import ahead as ahead_module
from kitchenact_cli.run.ahead import OpenedAhead, frames_ahead
from kitchenact_cli.sources import SourceOptions
from kitchenact_cli.sources.prefetch import DEPTH
from tests import mcap_fixtures as mf
from tests.test_errors import invoke, run_args, said, scene  # noqa: F401 (fixture)

RESULTS = ("frames.jsonl", "events.jsonl")


def _early_readers() -> list[str]:
    return [t.name for t in threading.enumerate() if t.name.startswith("frame-reader-ahead")]


def _results(folder: Path) -> dict[str, bytes]:
    return {name: (folder / name).read_bytes() for name in RESULTS}


def test_the_first_session_decodes_while_the_analysis_loads(scene, tmp_path,  # noqa: F811
                                                            monkeypatch) -> None:
    seen: list[list[str]] = []
    real = run_cli._load_analysis

    def loading() -> None:
        seen.append(_early_readers())
        real()

    monkeypatch.setattr(run_cli, "_load_analysis", loading)
    result = invoke(run_args(scene, tmp_path / "ahead", scene["short"]))
    assert result.exit_code == 0, result.output
    assert seen and seen[0], seen  # a reader of the session ran before the analysis loaded
    monkeypatch.setattr(run_cli, "_open_first", lambda *args, **kwargs: None)
    result = invoke(run_args(scene, tmp_path / "at_its_turn", scene["short"]))
    assert result.exit_code == 0, result.output
    assert _results(tmp_path / "ahead" / "short") == _results(tmp_path / "at_its_turn" / "short")
    assert not _early_readers()  # every reader stopped with the run


def test_the_next_session_decodes_while_the_one_before_draws_its_plot(
        scene, tmp_path, monkeypatch) -> None:  # noqa: F811
    sessions = []
    for name in ("one", "two", "three"):
        (tmp_path / f"{name}.mp4").write_bytes(scene["short"].read_bytes())
        sessions.append(tmp_path / f"{name}.mp4")
    order: list[str] = []
    real_open = ahead_module.OpenedAhead.__init__

    def opening(self, path, options) -> None:
        order.append(f"open {path.stem}")
        real_open(self, path, options)

    import kitchenact_cli.outputs.plot as plot

    real_plot = plot.plot_activity

    def drawing(frames, episodes, out, **kwargs):
        order.append(f"plot {out.parent.name}")
        return real_plot(frames, episodes, out, **kwargs)

    monkeypatch.setattr(ahead_module.OpenedAhead, "__init__", opening)
    monkeypatch.setattr(plot, "plot_activity", drawing)
    result = invoke(run_args(scene, tmp_path / "out", *sessions))
    assert result.exit_code == 0, result.output
    assert order == ["open one", "open two", "plot one", "open three", "plot two",
                     "plot three"]
    first = _results(tmp_path / "out" / "one")
    assert all(_results(tmp_path / "out" / name) == first for name in ("two", "three"))
    assert not _early_readers()


def test_a_bad_first_session_is_its_one_line_after_the_models_are_checked(
        scene, tmp_path) -> None:  # noqa: F811
    bad = tmp_path / "cut.mp4"
    bad.write_bytes(scene["short"].read_bytes()[:2000])  # no moov atom: cannot be opened
    result = invoke(run_args(scene, tmp_path / "out", bad))
    assert result.exit_code == 2, result.output
    assert said(result, "cut.mp4", "cannot open this as a video")
    assert result.output.lower().count("error") == 1, result.output
    # the models are checked before any session: their line alone, not the recording's
    args = run_args(scene, tmp_path / "out", bad)
    args[args.index("--models") + 1] = str(tmp_path / "no_models.yaml")
    result = invoke(args)
    assert result.exit_code == 2, result.output
    assert "no_models.yaml" in result.output and "cut.mp4" not in result.output, result.output


def test_what_the_reader_logs_before_its_turn_is_held_and_dropped_without_it(
        scene, tmp_path) -> None:  # noqa: F811
    folder = tmp_path / "frames"
    folder.mkdir()
    ok, data = cv2.imencode(".jpg", mf.make_frames(1, (320, 240))[0])
    for i in range(6):
        (folder / f"{i:04d}.jpg").write_bytes(data.tobytes()[: int(data.size * 0.7)])  # cut
    args = [*run_args(scene, tmp_path / "out", folder), "--fps", "15"]
    args[args.index("--models") + 1] = str(tmp_path / "no_models.yaml")
    result = invoke(args)
    assert result.exit_code == 2, result.output
    # libjpeg's complaint about the frames read ahead never shows: the session never came
    assert "libjpeg" not in result.output and "no_models.yaml" in result.output, result.output


def test_records_are_held_until_the_session_takes_its_source(scene, caplog) -> None:  # noqa: F811
    log = logging.getLogger("kitchenact")
    options = SourceOptions()
    with caplog.at_level(logging.INFO, logger="kitchenact"):
        opened = OpenedAhead(scene["short"], options)
        log.info("the analysis loads")  # another thread's (here the opener's) line passes
        reader = opened.frames._reader  # noqa: SLF001 (the thread whose lines are held)

        def from_reader() -> None:
            log.warning("a line of the reader")

        thread = threading.Thread(target=from_reader, name=reader.name)
        thread.start()
        thread.join()
        assert "the analysis loads" in caplog.text and "a line of the reader" not in caplog.text
        assert opened.is_for(scene["short"], options)
        assert not opened.is_for(scene["short"], SourceOptions(start=1.0))
        source, info, frames = opened.take()
        assert "a line of the reader" in caplog.text
        assert info.frames == sum(1 for _ in frames) > 0
        opened.close()
    assert not _early_readers()


def test_an_error_of_opening_is_raised_at_take_and_nothing_is_read(tmp_path) -> None:
    opened = OpenedAhead(tmp_path / "gone.mp4", SourceOptions())
    assert opened.frames is None
    with pytest.raises(SourceError, match="gone.mp4: no such file"):
        opened.take()
    opened.close()


def test_the_frames_read_ahead_are_bounded_by_bytes(scene) -> None:  # noqa: F811
    def sized(width: int, height: int) -> SourceInfo:
        return SourceInfo(path=Path("x"), kind="video", frames=1, fps=15.0, duration=1.0,
                          width=width, height=height)

    budget = inspect.signature(frames_ahead).parameters["budget"].default
    assert budget == 32 * 2**20  # the figures its docstring gives
    assert frames_ahead(sized(640, 480)) == 36
    assert frames_ahead(sized(1920, 1080)) == 5
    assert frames_ahead(sized(7680, 4320)) == DEPTH  # never fewer than DEPTH
    opened = OpenedAhead(scene["short"], SourceOptions(), budget=3 * 64 * 48 * 3)
    try:
        info = opened.info
        assert info is not None and opened.frames is not None
        limit = frames_ahead(info, 3 * 64 * 48 * 3)
        for _ in range(400):  # until the reader waits on a full queue or has read all
            if opened.frames.waiting() >= min(limit, info.frames):
                break
            threading.Event().wait(0.01)
        assert 0 < opened.frames.waiting() <= limit
    finally:
        opened.close()


@pytest.mark.parametrize(("jobs", "scheduler", "resume", "cores", "count", "opens"), [
    (1, None, False, 2, 2, True),
    (2, None, False, 2, 1, True),  # one session: analysed here, with a reader thread
    (2, None, False, 2, 2, False),  # sessions in parallel: each in a worker of its own
    (1, "tcp://cluster:8786", False, 2, 1, False),
    (1, None, True, 2, 1, False),  # --resume: the first may be kept
    (1, None, False, 1, 1, False),  # one core: no reader thread
])
def test_which_runs_open_their_first_session_ahead(scene, tmp_path, monkeypatch, jobs,  # noqa: F811
                                                    scheduler, resume, cores, count,
                                                    opens) -> None:
    monkeypatch.setattr(os, "cpu_count", lambda: cores)
    sessions = [scene["short"], tmp_path / "other.mp4"][:count]
    opened = run_cli._open_first(sessions, jobs, scheduler, resume)  # noqa: SLF001
    try:
        assert (opened is not None) == opens
    finally:
        if opened is not None:
            opened.close()


def test_a_session_opened_at_its_turn_reads_ahead_the_same_bound(scene, tmp_path,  # noqa: F811
                                                                  monkeypatch) -> None:
    from kitchenact_cli.sources import prefetch

    depths = []
    real = prefetch.ReadAhead

    def recorded(items, depth, *args, **kwargs):
        depths.append(depth)
        return real(items, depth, *args, **kwargs)

    monkeypatch.setattr(prefetch, "ReadAhead", recorded)  # what run's prefetched makes
    monkeypatch.setattr(run_cli, "_open_first", lambda *args, **kwargs: None)
    result = invoke(run_args(scene, tmp_path / "out", scene["short"]))
    assert result.exit_code == 0, result.output
    opened = OpenedAhead(scene["short"], SourceOptions())  # for its info
    try:
        assert opened.info is not None and depths == [frames_ahead(opened.info)]
    finally:
        opened.close()
