"""evaluate's activity figures: early accuracy per share of each true segment, and the same
with corrupted events (seeded draws)."""

from __future__ import annotations

import json
from pathlib import Path

from kitchenact_cli.cli import app
from kitchenact_cli.config import TuneConfig
from kitchenact_cli.evaluation.evaluate import TruthSegment, score_activities
from kitchenact_cli.outputs.results import JsonlWriter, write_json_atomic
from tests.truth_files import write_truth

ROOT = Path(__file__).resolve().parents[1]


def test_early_accuracy_reads_the_activity_after_each_share_of_a_segment() -> None:
    segments = [TruthSegment(1.0, 11.0, "juice")]
    # wrong until t = 4, right after it
    frames = [{"t": i / 2, "activity": "juice" if i / 2 >= 4 else None} for i in range(30)]
    scores = score_activities(segments, [], frames)
    early = scores.summary()["early"]
    assert early == {"0.1": 0.0, "0.25": 0.0, "0.5": 1.0, "0.75": 1.0, "1.0": 1.0}
    # a segment whose end the frames never reach counts as wrong there
    cut = score_activities(segments, [], frames[:18]).summary()["early"]
    assert cut["1.0"] == 0.0 and cut["0.5"] == 1.0
    assert set(early) == {str(s) for s in TuneConfig().observed_shares}


def test_hindsight_gives_each_frame_its_episodes_label_and_none_outside_episodes() -> None:
    segments = [TruthSegment(0.0, 9.5, "coffee"), TruthSegment(10.0, 19.5, "juice")]
    # episode 0 holds the coffee segment, decided coffee only from t = 6; the juice
    # segment's frames before t = 12 are in no episode, then in episode 1 (labelled cereal)
    frames = [{"t": i / 2, "episode": 0 if i < 20 else (1 if i >= 24 else None),
               "activity": "coffee" if 12 <= i < 20 else None} for i in range(40)]
    episodes = [{"index": 0, "start_t": 0.0, "end_t": 9.5, "activity": "coffee"},
                {"index": 1, "start_t": 12.0, "end_t": 19.5, "activity": "cereal"}]
    summary = score_activities(segments, episodes, frames).summary()["frames"]
    assert summary["count"] == 40
    assert summary["accuracy"] == 8 / 40
    assert summary["hindsight"] == 20 / 40
    episodes[1]["activity"] = "juice"
    assert score_activities(segments, episodes, frames).summary()["frames"]["hindsight"] == 36 / 40


def write_session(folder: Path) -> Path:
    """Results of a juice session (glass, then juice) and its truth (fps 5, 20 s)."""
    folder.mkdir(parents=True)
    events = [
        {"frame": 20, "t": 4.0, "objects": [
            {"id": "glass#1", "label": "glass", "action": "ADD", "x_mm": 0, "y_mm": 0}]},
        {"frame": 50, "t": 10.0, "objects": [
            {"id": "glass#1", "label": "glass", "action": "UNCHANGED", "x_mm": 0, "y_mm": 0},
            {"id": "juice#1", "label": "juice", "action": "ADD", "x_mm": 100, "y_mm": 0}]},
    ]
    with JsonlWriter(folder / "events.jsonl") as writer:
        for event in events:
            writer.write(event)
    with JsonlWriter(folder / "frames.jsonl") as writer:
        for i in range(100):
            moving = 10 <= i < 18 or 40 <= i < 48
            writer.write({"frame": i, "t": i / 5, "motion": "moving" if moving else "static",
                          "activity": "juice" if i >= 20 else None})
    write_json_atomic(folder / "activities.json", {
        "session": folder.name, "fps": 5.0, "frames": 100, "static_confirm_s": 0.0,
        "episodes": [{"index": 0, "start_t": 2.0, "end_t": 19.8, "activity": "juice"}]})
    truth = folder.parent / f"{folder.name}.truth.yaml"
    return write_truth(truth, 100, segments=[{"start_t": 2.0, "end_t": 12.0, "label": "juice"}])


def test_evaluate_reports_early_and_corrupted_figures(runner, tmp_path: Path) -> None:
    truth = write_session(tmp_path / "results" / "juice")
    args = ["evaluate", str(tmp_path / "results" / "juice"), str(truth), "--json",
            "--recipes", str(ROOT / "recipes"), "--corrupt", "0.5", "--draws", "3"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    assert report["total"]["early"]["0.1"] == 0.0 and report["total"]["early"]["0.5"] == 1.0
    dropped = report["corrupted"]["drop 50%"]
    # one of the two events dropped: 0 or 1 juice right at the segment's end
    assert 0.0 <= dropped["early 1.0"]["mean"] <= 1.0
    assert set(dropped["frames"]) == {"mean", "std"}
    assert "wrong 50%" in report["corrupted"]
    again = json.loads(runner.invoke(app, args).stdout)
    assert again["corrupted"] == report["corrupted"]  # seeded


def test_evaluate_reads_early_accuracy_at_the_configs_observed_shares(runner, tmp_path: Path
                                                                      ) -> None:
    truth = write_session(tmp_path / "results" / "juice")
    config = tmp_path / "shares.yaml"
    config.write_text("tune:\n  observed_shares: [0.3, 0.5]\n", encoding="utf-8")
    args = ["evaluate", str(tmp_path / "results" / "juice"), str(truth), "--json",
            "--recipes", str(ROOT / "recipes"), "--corrupt", "0.5", "--draws", "2",
            "--config", str(config)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    # 30% of the segment (t = 5) is after the first juice frame (t = 4)
    assert report["total"]["early"] == {"0.3": 1.0, "0.5": 1.0}
    assert {k for k in report["corrupted"]["drop 50%"] if k.startswith("early")} == {
        "early 0.3", "early 0.5"}
