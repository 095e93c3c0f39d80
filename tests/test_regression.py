"""End to end on the committed samples: recognition, actions, positions and activities
must not get worse than the figures measured when they were committed (README "Run").

The thresholds are floors under those figures, not exact outputs, so a change that makes
recognition worse fails here while harmless changes of detail pass.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from kitchenact_cli.cli import app

ROOT = Path(__file__).resolve().parents[1]
SESSIONS = ROOT / "sample_videos" / "sessions"
ISOLATED = ("coffee", "chocolate", "juice", "cereal")

# measured on the committed samples (README "Run"), minus a margin
MIN_RECOGNISED = 0.98  # measured 1.000
MIN_ACTIONS = 0.95  # measured 0.987
MAX_MEDIAN_MM = 4.5  # measured 4.3
MIN_EPISODES = 0.85  # measured 7 of 7
MIN_ISOLATED_RIGHT = 4  # of 4, measured 4


@pytest.fixture(scope="module")
def evaluation(tmp_path_factory) -> dict:
    sessions = sorted(SESSIONS.glob("*.mp4")) + sorted(SESSIONS.glob("*.mcap"))
    assert sessions, f"no committed sample sessions in {SESSIONS}"
    out = tmp_path_factory.mktemp("regression")
    runner = CliRunner()
    done = runner.invoke(app, [
        "run", *map(str, sessions), "--out", str(out),
        "--calib", str(ROOT / "calib" / "camera.yaml"),
        "--models", str(ROOT / "models" / "objects.yaml"),
        "--recipes", str(ROOT / "recipes"),
    ])
    assert done.exit_code == 0, done.output
    done = runner.invoke(app, ["evaluate", str(out), str(SESSIONS), "--json",
                               "--models", str(ROOT / "models" / "objects.yaml")])
    assert done.exit_code == 0, done.output
    return json.loads(done.stdout)


def test_objects_actions_and_positions(evaluation) -> None:
    total = evaluation["total"]
    assert total["recognition"]["rate"] >= MIN_RECOGNISED
    assert total["actions"]["accuracy"] >= MIN_ACTIONS
    assert total["localisation_mm"]["median"] <= MAX_MEDIAN_MM
    assert total["states"]["matched"] >= 0.9 * total["states"]["total"]


def test_activities(evaluation) -> None:
    assert evaluation["total"]["episodes"]["accuracy"] >= MIN_EPISODES
    right = 0
    for name in ISOLATED:
        mp4 = evaluation["sessions"].get(name) or evaluation["sessions"].get(f"{name}_mp4")
        assert mp4 is not None, f"{name} was not evaluated"
        pairs = mp4["episodes"]["pairs"]
        assert [p["true"] for p in pairs] == [name]
        right += pairs[0]["found"] == name
    assert right >= MIN_ISOLATED_RIGHT


def test_packaged_defaults_are_the_committed_ones() -> None:
    # `kitchenact run` outside a checkout falls back to these copies
    data = ROOT / "kitchenact_cli" / "data"
    for relative in ("calib/camera.yaml", "models/objects.yaml", "models/heights.yaml"):
        assert (data / relative).read_bytes() == (ROOT / relative).read_bytes(), relative
