"""``kitchenact synth session``: a duration too short for the script is said and lengthened
before anything is drawn."""

from __future__ import annotations

import logging

from typer.testing import CliRunner

import kitchenact_cli.synth as synth
from kitchenact_cli.cli import app


class _Rendered(Exception):
    """Stops the command at the render call, whose arguments the test reads."""


def test_a_short_duration_is_lengthened_before_rendering(monkeypatch, tmp_path, caplog) -> None:
    calls = []

    def render_session(out_dir, scenario, seed, duration, *args, **kwargs):
        calls.append((scenario, duration, [r.getMessage() for r in caplog.records]))
        raise _Rendered

    monkeypatch.setattr(synth, "render_session", render_session)
    with caplog.at_level(logging.WARNING, logger="kitchenact"):
        result = CliRunner().invoke(app, ["synth", "session", str(tmp_path), "--scenario",
                                          "coffee", "--duration", "20"])
    assert isinstance(result.exception, _Rendered), result.output
    [(scenario, duration, said_before)] = calls
    assert scenario == "coffee" and duration > 20
    assert any("needs at least" in m and f"with {duration:g} s" in m for m in said_before)


def test_a_duration_long_enough_is_kept(monkeypatch, tmp_path) -> None:
    calls = []

    def render_session(out_dir, scenario, seed, duration, *args, **kwargs):
        calls.append(duration)
        raise _Rendered

    monkeypatch.setattr(synth, "render_session", render_session)
    result = CliRunner().invoke(app, ["synth", "session", str(tmp_path), "--duration", "90"])
    assert isinstance(result.exception, _Rendered)
    assert calls == [90.0]


def test_an_unknown_scenario_fails_before_drawing(tmp_path) -> None:
    result = CliRunner().invoke(app, ["synth", "session", str(tmp_path), "--scenario", "tea"])
    assert result.exit_code == 2
    assert "frames" not in result.output  # no progress bar drawn first
    assert "tea" in result.output


