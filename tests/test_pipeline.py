"""End to end on a small generated scene: enroll, then run, through the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from kitchenact_cli.calibration import CameraCalibration, save_calibration
from kitchenact_cli.cli import app
from kitchenact_cli.results import read_jsonl

W, H, FPS = 320, 240, 15
MM_PER_PX = 2.0
COLOURS = {"red": (40, 50, 190), "blue": (170, 90, 30), "green": (60, 160, 60)}


def counter(rng: np.random.Generator) -> np.ndarray:
    noise = cv2.GaussianBlur(rng.normal(0, 1, (H, W)).astype(np.float32), (0, 0), 3)
    noise = noise / noise.std()
    yy, xx = np.mgrid[0:H, 0:W]
    grain = np.sin(xx / 3.0 + 2.0 * noise) * 12 + noise * 8
    base = np.stack([95 + grain, 125 + grain, 160 + grain], -1)
    return np.clip(base, 0, 255).astype(np.float32)


def draw(base: np.ndarray, blocks: dict[str, tuple[int, int]], arm: tuple[int, int] | None,
         rng: np.random.Generator) -> np.ndarray:
    image = base.copy()
    for name, (x, y) in blocks.items():
        cv2.rectangle(image, (x - 20, y - 15), (x + 20, y + 15), COLOURS[name], -1)
    if arm is not None:  # a sleeve from the bottom edge to the hand
        x, y = arm
        cv2.line(image, (x, H + 40), (x, y), (70, 70, 70), 22)
        cv2.circle(image, (x, y), 13, (120, 150, 200), -1)
    image += rng.normal(0, 2.0, image.shape)
    return np.clip(image, 0, 255).astype(np.uint8)


def write_session(path: Path, base: np.ndarray, rng: np.random.Generator) -> None:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), FPS, (W, H))
    blocks: dict[str, tuple[int, int]] = {}

    def still(seconds: float) -> None:
        for _ in range(int(seconds * FPS)):
            writer.write(draw(base, blocks, None, rng))

    def carry(name: str | None, start: tuple[int, int], end: tuple[int, int]) -> None:
        # arm comes in to `start`, carries `name` (if any) to `end`, leaves
        steps = 10
        for i in range(steps):
            hand = (start[0], int(H + 20 + (start[1] - H - 20) * (i + 1) / steps))
            writer.write(draw(base, blocks, hand, rng))
        held = blocks.pop(name) if name in blocks else None
        for i in range(steps):
            hand = (int(start[0] + (end[0] - start[0]) * (i + 1) / steps),
                    int(start[1] + (end[1] - start[1]) * (i + 1) / steps))
            shown = dict(blocks)
            if name is not None and (held is not None or i == steps - 1 or True):
                shown[name] = hand
            writer.write(draw(base, shown, hand, rng))
        if name is not None and end[1] < H:
            blocks[name] = end
        for i in range(steps):
            hand = (end[0], int(end[1] + (H + 20 - end[1]) * (i + 1) / steps))
            writer.write(draw(base, blocks, hand, rng))

    still(1.5)
    carry("red", (80, H - 10), (80, 80))
    still(2.0)
    carry("blue", (200, H - 10), (200, 150))
    still(2.0)
    carry("red", (80, 80), (110, 140))
    still(2.0)
    carry("blue", (200, 150), (200, H + 30))  # carried out of the frame
    still(2.0)
    writer.release()


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("scene")
    rng = np.random.default_rng(7)
    base = counter(rng)
    enroll_dir = root / "enroll"
    enroll_dir.mkdir()
    cv2.imwrite(str(enroll_dir / "background.png"), draw(base, {}, None, rng))
    for name in COLOURS:
        (enroll_dir / name).mkdir()
        for k, (x, y) in enumerate([(60, 60), (160, 120), (250, 70), (90, 180), (230, 190)]):
            cv2.imwrite(str(enroll_dir / name / f"view_{k + 1}.png"),
                        draw(base, {name: (x, y)}, None, rng))
    calib = root / "camera.yaml"
    f = 1000.0 / MM_PER_PX  # 1000 mm above the counter, looking straight down
    camera = CameraCalibration(
        K=np.array([[f, 0, W / 2], [0, f, H / 2], [0, 0, 1]]),
        dist=np.zeros(5),
        size=(W, H),
        homography=np.diag([MM_PER_PX, MM_PER_PX, 1.0]),
        rvec=np.zeros(3),
        tvec=np.array([-W / 2 * MM_PER_PX, -H / 2 * MM_PER_PX, 1000.0]),
    )
    save_calibration(calib, camera)
    recipes = root / "recipes"
    recipes.mkdir()
    (recipes / "redblue.yaml").write_text(
        "name: redblue\ningredients: [red]\nutensils: [blue]\nsubstitutes: []\n"
    )
    (recipes / "greens.yaml").write_text(
        "name: greens\ningredients: [green]\nutensils: [blue]\nsubstitutes: []\n"
    )
    session = root / "session.mp4"
    write_session(session, base, rng)
    return {"root": root, "enroll": enroll_dir, "calib": calib, "recipes": recipes,
            "session": session}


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
