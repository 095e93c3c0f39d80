"""End to end on a small generated scene: enroll, then run, through the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import pytest

from kitchenact_cli.cli import app
from kitchenact_cli.results import read_jsonl
from tests.scene import W, make_scene


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> dict[str, Path]:
    return make_scene(tmp_path_factory.mktemp("scene"))


@pytest.fixture(scope="module")
def results(scene) -> Path:
    from typer.testing import CliRunner

    runner = CliRunner()
    models = scene["root"] / "objects.yaml"
    done = runner.invoke(app, ["enroll", str(scene["enroll"]), "--out", str(models)])
    assert done.exit_code == 0, done.output
    out = scene["root"] / "results"
    done = runner.invoke(app, [
        "run", str(scene["session"]), "--video", "--calib", str(scene["calib"]), "--models", str(models),
        "--recipes", str(scene["recipes"]), "--out", str(out),
    ])
    assert done.exit_code == 0, done.output
    return out / "session"


def test_events_follow_what_the_arm_did(results: Path) -> None:
    events = list(read_jsonl(results / "events.jsonl"))
    actions = [
        {o["id"]: o["action"] for o in event["objects"]} for event in events if event["objects"]
    ]
    assert actions == [
        {"red#1": "ADD"},
        {"red#1": "UNCHANGED", "blue#1": "ADD"},
        {"red#1": "MOVE", "blue#1": "UNCHANGED"},
        {"red#1": "UNCHANGED", "blue#1": "REMOVE"},
    ]
    red = [o for o in events[-1]["objects"] if o["id"] == "red#1"][0]
    # the block's centre (110, 140) px at 2 mm/px
    assert red["x_mm"] == pytest.approx(220, abs=6)
    assert red["y_mm"] == pytest.approx(280, abs=6)


def test_frames_and_episode_name_the_activity(results: Path) -> None:
    frames = list(read_jsonl(results / "frames.jsonl"))
    assert [f["frame"] for f in frames] == list(range(len(frames)))
    assert {f["motion"] for f in frames} == {"moving", "static"}
    activities = json.loads((results / "activities.json").read_text())
    assert activities["frames"] == len(frames)
    assert activities["episodes"], "the movements make an episode"
    assert activities["episodes"][0]["activity"] == "redblue"
    assert set(activities["timing_ms"]) >= {"motion", "segment", "recognise", "actions"}
    assert (results / "activity.png").stat().st_size > 5000


def test_annotated_video_has_every_frame_and_the_panel(results: Path) -> None:
    capture = cv2.VideoCapture(str(results / "annotated.mp4"))
    count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
    ok, image = capture.read()
    capture.release()
    frames = sum(1 for _ in read_jsonl(results / "frames.jsonl"))
    assert ok and count == frames
    assert image.shape[1] > W  # the score panel beside the frame
