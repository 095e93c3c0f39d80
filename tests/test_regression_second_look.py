"""End to end on the committed second-look sample (sample_videos/second_look, synth seed
111 of `--look second`), with the README's flow: calibrate from the board views and one
table image, enroll with no positions file, run with no heights file, evaluate.

The floors sit a little under the figures measured when the sample was committed
(docs/untuned.md "The committed second-look sample"). They are far from the goals: this
guards against getting worse on a kitchen the rules were not chosen on, nothing more.

The sample's MCAP (JPEG colour, unregistered 16UC1 depth with both camera_info topics,
tf) is 4.5 MB, too large to commit beside the rest; the test renders it from the same seed
and checks that its truth is the committed one, so it shows the committed kitchen.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from kitchenact_cli.cli import app

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_videos" / "second_look"
SESSIONS = SAMPLE / "sessions"
SEED = 111
# docs/untuned.md "Commands": the flags every second-look figure was rendered with
RENDER = ["--seed", str(SEED), "--look", "second", "--duration", "20", "--jpeg-quality", "40",
          "--depth-rate", "1", "--mp4-kbps", "170"]
MCAP_SCENARIO = "juice"

# measured on the committed sample (docs/untuned.md), minus a margin
MP4_MIN_RECOGNISED = 0.58  # measured 0.628 (27 of 43; the apple, 13 of the 43, always the cup;
# 0.605 before the session's levels were matched to the enrollment's)
MP4_MIN_ACTIONS = 0.95  # measured 1.000 (45 of 45)
MP4_MAX_MEDIAN_MM = 6.0  # measured 4.5 (4.6 before heights fitted over all the views, 5.4
# before the own shadow, 12.1 before rough heights)
MP4_MIN_ISOLATED_RIGHT = 2  # of 2, measured 2
MCAP_MIN_RECOGNISED = 0.15  # measured 0.182 (2 of 11: the juice; the cup 0 of 4, the apple 0 of 5)
MCAP_MIN_ACTIONS = 0.9  # measured 1.000 (12 of 12)
MCAP_MAX_MEDIAN_MM = 6.5  # measured 5.7 (3.8 before heights fitted over all the views: the
# juice carton's two states 3.8 -> 8.3 mm; 4.7 before the own shadow; depth registered)
MCAP_MIN_ISOLATED_RIGHT = 1  # of 1, measured 1
# distractors kept unknown: measured 0% (mp4 0 of 13, MCAP 0 of 5, the apple always
# reported as the cup), so no floor can sit under it; the tests check they are scored
MP4_MIN_DISTRACTORS_SCORED = 13
MCAP_MIN_DISTRACTORS_SCORED = 5


def _invoke(runner: CliRunner, *args: str) -> str:
    done = runner.invoke(app, list(args))
    assert done.exit_code == 0, done.output
    return done.stdout


@pytest.fixture(scope="module")
def evaluations(tmp_path_factory) -> dict[str, dict]:
    out = tmp_path_factory.mktemp("second_look")
    runner = CliRunner()
    calibration = SAMPLE / "calibration"
    calib, models = out / "camera.yaml", out / "models" / "objects.yaml"
    _invoke(runner, "calibrate", str(calibration), "--board", "9x6", "--square-mm", "25",
            "--table", str(calibration / "table.png"), "--out", str(calib))
    _invoke(runner, "enroll", str(SAMPLE / "enroll"), "--calib", str(calib),
            "--out", str(models))

    rendered = out / "rendered"
    _invoke(runner, "synth", "session", str(rendered), "--scenario", MCAP_SCENARIO,
            *RENDER, "--no-mp4")
    truth = f"{MCAP_SCENARIO}.truth.yaml"
    assert (rendered / truth).read_bytes() == (SESSIONS / truth).read_bytes(), (
        "synth --look second now renders another kitchen than the committed sample: "
        "render sample_videos/second_look again (docs/untuned.md) and measure its floors")

    sources = {"mp4": sorted(SESSIONS.glob("*.mp4")), "mcap": sorted(rendered.glob("*.mcap"))}
    results = {}
    for kind, sessions in sources.items():
        assert sessions, f"no {kind} session for the second-look sample"
        _invoke(runner, "run", *map(str, sessions), "--out", str(out / kind),
                "--calib", str(calib), "--models", str(models),
                "--recipes", str(ROOT / "recipes"))
        results[kind] = json.loads(_invoke(runner, "evaluate", str(out / kind),
                                           str(SESSIONS), "--json", "--models", str(models)))
    return results


@pytest.mark.parametrize("kind, recognised, actions, median_mm", [
    ("mp4", MP4_MIN_RECOGNISED, MP4_MIN_ACTIONS, MP4_MAX_MEDIAN_MM),
    ("mcap", MCAP_MIN_RECOGNISED, MCAP_MIN_ACTIONS, MCAP_MAX_MEDIAN_MM),
])
def test_objects_actions_and_positions(evaluations, kind, recognised, actions,
                                       median_mm) -> None:
    total = evaluations[kind]["total"]
    assert total["recognition"]["rate"] >= recognised
    assert total["actions"]["accuracy"] >= actions
    assert total["localisation_mm"]["median"] <= median_mm
    assert total["states"]["matched"] >= 0.9 * total["states"]["total"]


@pytest.mark.parametrize("kind, scored", [
    ("mp4", MP4_MIN_DISTRACTORS_SCORED), ("mcap", MCAP_MIN_DISTRACTORS_SCORED)])
def test_distractors_are_scored(evaluations, kind, scored) -> None:
    distractors = evaluations[kind]["total"]["recognition"]["distractors"]
    assert distractors["count"] >= scored


@pytest.mark.parametrize("kind, least_right", [
    ("mp4", MP4_MIN_ISOLATED_RIGHT), ("mcap", MCAP_MIN_ISOLATED_RIGHT)])
def test_isolated_episodes(evaluations, kind, least_right) -> None:
    right = 0
    for name, session in evaluations[kind]["sessions"].items():
        pairs = session["episodes"]["pairs"]
        assert [p["true"] for p in pairs] == [name]
        right += pairs[0]["found"] == name
    assert right >= least_right
