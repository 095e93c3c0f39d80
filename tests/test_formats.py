"""docs/formats.md: each documented format against what the writers produce.

One run of the shipped MCAP sample (with --mcap; about 10 s) gives the
results files; the calibration, models, recipes and truth are the files shipped beside it.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from kitchenact_cli.cli import app

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def run_results(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("formats") / "results"
    done = CliRunner().invoke(app, [
        "run", str(ROOT / "sample_videos/sessions/coffee.mcap"), "--mcap",
        "--calib", str(ROOT / "calib/camera.yaml"), "--models", str(ROOT / "models/objects.yaml"),
        "--recipes", str(ROOT / "recipes"), "--out", str(out),
    ])
    assert done.exit_code == 0, (done.output, done.exception)
    return out / "coffee"


def test_activities_fps_is_the_rate_not_its_float_noise(run_results: Path) -> None:
    # the sample's stamps give 15.000000000084842 frames per second
    text = (run_results / "activities.json").read_text()
    assert '"fps": 15.0,' in text
