"""End to end on a small generated scene: enroll, then run, through the CLI."""

from __future__ import annotations

import json
import logging
from collections import Counter
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest

from kitchenact_cli.cli import app
from kitchenact_cli.config import (
    STATE_STEPS,
    AnalysisConfig,
    HiddenBehindConfig,
    LiftConfig,
    MotionConfig,
    SegmentConfig,
    StateConfig,
    describe,
    from_mapping,
)
from kitchenact_cli.errors import ConfigError
from kitchenact_cli.functional.interaction import points_in_image
from kitchenact_cli.outputs.results import read_jsonl
from kitchenact_cli.records import Frame, HandPosition
from kitchenact_cli.run.pipeline import Resources, SessionAnalyser, still_scenes_record
from kitchenact_cli.run.session import RunOptions, load_resources
from kitchenact_cli.state.actions import Detection, ObjectTracker
from kitchenact_cli.state.consistency import covered_objects
from kitchenact_cli.state.lift import LiftDetector
from kitchenact_cli.state.memory import StateMemory
from kitchenact_cli.state.pieces import Pieces
from kitchenact_cli.state.stage import analyse_state, check_steps, recognise_pieces, steps_page
from kitchenact_cli.state.steps import STEPS, StateTools
from kitchenact_cli.vision.geometry import Region, region_from_mask
from kitchenact_cli.vision.segment import foreground_mask
from kitchenact_cli.vision.recognise import UNKNOWN, Recognition
from tests.scene import COLOURS, FPS, W, counter, make_scene

ROOT = Path(__file__).resolve().parents[1]
LIFT_FRAMES = LiftConfig().frames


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
    # the red block moves while it is on the counter: the lifted test ran
    assert set(activities["timing_ms"]) >= {"motion", "lifted", "segment", "recognise", "actions"}
    assert activities["static_confirm_s"] == pytest.approx(
        MotionConfig().static_window / activities["fps"], abs=1e-6
    )
    # one events.jsonl line per still scene analysed as a static state
    events = (results / "events.jsonl").read_text().splitlines()
    assert activities["still_scenes"] == {"analysed": len(events), "dismissed": []}
    assert (results / "activity.png").stat().st_size > 5000


def test_rescore_of_a_run_gives_its_episodes(results: Path, scene, tmp_path: Path) -> None:
    from typer.testing import CliRunner

    out = tmp_path / "rescored"
    done = CliRunner().invoke(
        app, ["rescore", str(results), "--recipes", str(scene["recipes"]), "--out", str(out)]
    )
    assert done.exit_code == 0, done.output
    again = json.loads((out / results.name / "activities.json").read_text())
    assert again["episodes"] == json.loads((results / "activities.json").read_text())["episodes"]
    episodes = [f["episode"] for f in read_jsonl(results / "frames.jsonl")]
    assert [f["episode"] for f in read_jsonl(out / results.name / "frames.jsonl")] == episodes


def test_annotated_video_has_every_frame_and_the_panel(results: Path) -> None:
    capture = cv2.VideoCapture(str(results / "annotated.mp4"))
    count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
    ok, image = capture.read()
    capture.release()
    frames = sum(1 for _ in read_jsonl(results / "frames.jsonl"))
    assert ok and count == frames
    assert image.shape[1] > W  # the score panel beside the frame


# --- the lifted test: what the motion stage takes for an object lifted off the counter ---

GLASS_AT, GLASS_RADIUS = (120, 110), 20  # px
HAND_Z_M = 0.8  # a hand 200 mm above the scene's counter (the camera is 1000 mm above it)


def _glass(image: np.ndarray, at: tuple[int, int]) -> None:
    """A transparent glass: a dark rim, the counter seen through it."""
    cv2.circle(image, at, GLASS_RADIUS, (60, 70, 80), 3)


def _cup(image: np.ndarray, at: tuple[int, int]) -> None:
    """An opaque cup."""
    cv2.circle(image, at, GLASS_RADIUS, (170, 90, 30), -1)


@pytest.fixture(scope="module")
def lift_scene(scene, results) -> tuple[SessionAnalyser, np.ndarray]:
    """An analyser of the scene's calibration over a counter, and the counter (float)."""
    base = counter(np.random.default_rng(3))
    resources = load_resources(RunOptions(
        calib=scene["calib"], models=scene["root"] / "objects.yaml", recipes=scene["recipes"]))
    resources = replace(resources, background=np.clip(base, 0, 255).astype(np.uint8))
    return SessionAnalyser(resources, FPS), base


def _stands(analyser: SessionAnalyser, base: np.ndarray, draw) -> np.ndarray:
    """Make the object ``draw`` draws at GLASS_AT the last static state's only object,
    its region the outline filled (as the segmenter makes it); the state's snapshot."""
    snapshot = np.clip(base, 0, 255).astype(np.uint8)
    draw(snapshot, GLASS_AT)
    mask = np.zeros(snapshot.shape[:2], np.uint8)
    cv2.circle(mask, GLASS_AT, GLASS_RADIUS + 1, 1, -1)
    x, y, w, h = cv2.boundingRect(mask)
    analyser.memory.advance(snapshot, {
        "it#1": Region(mask > 0, (x, y, w, h), int(mask.sum()), 0.0, GLASS_AT, False)})
    return snapshot


def _hand_at(analyser: SessionAnalyser, u: float, v: float) -> HandPosition:
    """A tf hand whose palm is seen at pixel (u, v), HAND_Z_M from the camera."""
    K = analyser.resources.calibration.K
    x, y = (u - K[0, 2]) / K[0, 0] * HAND_Z_M, (v - K[1, 2]) / K[1, 1] * HAND_Z_M
    return HandPosition("right_hand_1", (x, y, HAND_Z_M))


def _with_hand(image: np.ndarray, base: np.ndarray, at: tuple[int, int],
               grain: bool = False) -> np.ndarray:
    """A hand of the counter's mean colour (skin on a wooden counter) at ``at``, its
    sleeve down to the bottom edge; ``grain``: with the counter's grain too (what the
    image cannot tell from the counter at all)."""
    out = image.copy()
    cv2.line(out, (at[0], 400), at, (70, 70, 70), 22)
    disc = np.zeros(out.shape[:2], np.uint8)
    cv2.circle(disc, at, 28, 1, -1)
    if grain:
        out[disc > 0] = np.clip(base, 0, 255).astype(np.uint8)[disc > 0]
    else:
        out[disc > 0] = base.reshape(-1, 3).mean(0).astype(np.uint8)
    return out


def _lifted(analyser: SessionAnalyser, frame: np.ndarray,
            hands: tuple[HandPosition, ...], frames: int = LIFT_FRAMES,
            lift: LiftDetector | None = None) -> bool:
    """Whether ``frames`` tested frames in a row, each ``frame``, find it#1 lifted (by
    ``lift``, else the analyser's lifted test)."""
    analyser.memory.lift.reset()
    for _ in range(frames):
        _check(analyser, frame, hands, lift)
    return "it#1" in analyser.memory.lifted


def _check(analyser: SessionAnalyser, frame: np.ndarray, hands: tuple[HandPosition, ...],
           lift: LiftDetector | None = None) -> None:
    reference = analyser.segmenter.reference
    assert reference is not None
    (lift or analyser.lift).check(frame, hands, analyser.memory, reference)


def test_still_glass_beside_a_moving_arm_is_not_lifted(lift_scene) -> None:
    analyser, base = lift_scene
    snapshot = _stands(analyser, base, _glass)
    beside = (GLASS_AT[0] + 70, GLASS_AT[1] + 10)
    frame = _with_hand(snapshot, base, beside)
    assert not _lifted(analyser, frame, (_hand_at(analyser, *beside),))
    assert not _lifted(analyser, frame, ())


@pytest.mark.parametrize("draw", [_glass, _cup])
def test_still_object_under_a_hand_like_the_counter_is_not_lifted(lift_scene, draw) -> None:
    analyser, base = lift_scene
    frame = _with_hand(_stands(analyser, base, draw), base, GLASS_AT, grain=True)
    # the image alone takes it for lifted: the hand over it looks like the counter
    assert _lifted(analyser, frame, ())
    # the tf hand says what covers the object's place: nothing is decided under it
    assert not _lifted(analyser, frame, (_hand_at(analyser, *GLASS_AT),))


@pytest.mark.parametrize("draw", [_glass, _cup])
def test_a_hand_of_the_counters_colour_without_its_grain_is_no_lift(lift_scene, draw) -> None:
    analyser, base = lift_scene
    frame = _with_hand(_stands(analyser, base, draw), base, GLASS_AT)
    # its colour passes for the counter's, but the counter's grain is not there
    assert not _lifted(analyser, frame, ())
    # on a counter of no grain the colour is all there is to go by
    plain_analyser, plain = _on_plain_counter(analyser, base)
    frame = _with_hand(_stands(plain_analyser, plain, draw), plain, GLASS_AT)
    assert _lifted(plain_analyser, frame, ())


def _on_plain_counter(analyser: SessionAnalyser, base: np.ndarray
                      ) -> tuple[SessionAnalyser, np.ndarray]:
    """An analyser like ``analyser`` over a counter of ``base``'s mean colour and no grain,
    and that counter (float)."""
    plain = np.clip(np.full_like(base, base.reshape(-1, 3).mean(0)), 0, 255)
    return SessionAnalyser(replace(analyser.resources, background=plain.astype(np.uint8)),
                           FPS), plain


def _in_shade(image: np.ndarray, share: float) -> np.ndarray:
    """The image with the arm's shadow over the object's place: a disc well beyond it
    dimmed to ``share`` of its light."""
    disc = np.zeros(image.shape[:2], np.uint8)
    cv2.circle(disc, GLASS_AT, 3 * GLASS_RADIUS, 1, -1)
    out = image.astype(np.float32)
    out[disc > 0] *= share
    return np.clip(out, 0, 255).astype(np.uint8)


def _without_in_shade(analyser: SessionAnalyser) -> LiftDetector:
    config = analyser.resources.config
    return LiftDetector(replace(config, state=replace(config.state, lift=replace(
        config.state.lift, in_shade=False))), analyser.resources.calibration)


def _pale_print(counter_bgr: np.ndarray):
    """A drawer of a pale object of the counter's hue with a print on it (stripes of
    another hue, thin): a white carton on a grey stone."""
    pale = np.clip(counter_bgr * 1.6, 0, 255)

    def draw(image: np.ndarray, at: tuple[int, int]) -> None:
        cv2.circle(image, at, GLASS_RADIUS, pale.tolist(), -1)
        for dy in (-10, 0, 10):
            cv2.line(image, (at[0] - 15, at[1] + dy), (at[0] + 15, at[1] + dy),
                     (pale * (1.0, 0.75, 0.6)).tolist(), 1)

    return draw


def test_an_object_still_there_in_the_arms_shade_is_not_lifted(lift_scene) -> None:
    analyser, base = lift_scene
    # on a counter with no grain to go by
    plain_analyser, plain = _on_plain_counter(analyser, base * 0.8)
    frame = _in_shade(_stands(plain_analyser, plain, _pale_print(plain[0, 0])), 0.62)
    # in that shade it has the counter's colour and brightness: the per-pixel tests take
    # it for the counter, but it is the object as it stood, dimmed
    shaded = foreground_mask(frame, plain.astype(np.float32), SegmentConfig())
    (u, v), half = GLASS_AT, GLASS_RADIUS // 2
    assert not shaded[v - half : v + half, u - half : u + half].any()
    assert _lifted(plain_analyser, frame, (), lift=_without_in_shade(plain_analyser))
    # a shadow explains the object as it stood there, not the counter (its print steps)
    assert not _lifted(plain_analyser, frame, ())


def test_an_object_lifted_out_of_the_arms_shade_is_lifted(lift_scene) -> None:
    analyser, base = lift_scene
    # a pale object of the counter's hue taken up: its place in the arm's faint shadow
    # looks like the counter in shade and like the object in deeper shade; a shadow
    # explains the counter there (its grain stays), not the object's print
    _stands(analyser, base, _pale_print(base.reshape(-1, 3).mean(0)))
    shaded = _in_shade(np.clip(base, 0, 255).astype(np.uint8), 0.85)
    assert _lifted(analyser, shaded, ())
    # a cup taken up, its place in the arm's deeper shadow: the grain there says counter
    _stands(analyser, base, _cup)
    shaded = _in_shade(np.clip(base, 0, 255).astype(np.uint8), 0.6)
    assert _lifted(analyser, shaded, ())
    # the pre-test alone takes only the counter in full light for the counter
    assert not _lifted(analyser, shaded, (), lift=_without_in_shade(analyser))


def test_a_dark_sleeve_over_an_object_is_no_lift(lift_scene) -> None:
    analyser, base = lift_scene
    # a counter with no grain to tell a sleeve from it
    plain_analyser, plain = _on_plain_counter(analyser, base)
    snapshot = _stands(plain_analyser, plain, _cup)
    # a dark grey sleeve of the counter's hue over the cup: the colour tests take it for
    # the counter in a deep shadow, and nothing else can tell
    sleeve = snapshot.copy()
    cv2.circle(sleeve, GLASS_AT, 3 * GLASS_RADIUS, (plain[0, 0] * 0.45).tolist(), -1)
    assert not _lifted(plain_analyser, sleeve, ())


def test_one_frame_showing_the_counter_is_no_lift(lift_scene) -> None:
    analyser, base = lift_scene
    snapshot = _stands(analyser, base, _cup)
    frame = _with_hand(snapshot, base, GLASS_AT, grain=True)
    # a hand passing over looks like the counter for a frame: not yet a lift
    assert not _lifted(analyser, frame, (), frames=LIFT_FRAMES - 1)
    assert _lifted(analyser, frame, ())
    # a frame between that shows the cup where it stood starts the count again
    analyser.memory.lift.reset()
    for shown in [True] * (LIFT_FRAMES - 1) + [False] + [True] * (LIFT_FRAMES - 1):
        _check(analyser, frame if shown else snapshot, ())
    assert "it#1" not in analyser.memory.lifted


@pytest.mark.parametrize("draw", [_glass, _cup])
def test_object_carried_away_is_lifted_with_or_without_hands(lift_scene, draw) -> None:
    analyser, base = lift_scene
    _stands(analyser, base, draw)
    for offset in (50, 80):  # the hand over the place's edge, then clear of it
        hand = (GLASS_AT[0] + offset, GLASS_AT[1])
        frame = _with_hand(np.clip(base, 0, 255).astype(np.uint8), base, hand)
        draw(frame, hand)  # in the hand
        assert _lifted(analyser, frame, (_hand_at(analyser, *hand),)), offset
        assert _lifted(analyser, frame, ()), offset


def test_an_object_behind_a_recognised_one_counts_as_hidden() -> None:
    def box(x0: int, y0: int, x1: int, y1: int) -> Region:
        mask = np.zeros((120, 200), bool)
        mask[y0:y1, x0:x1] = True
        return region_from_mask(mask, None)

    bowl, milk = box(20, 20, 60, 60), box(120, 20, 160, 60)
    # the cereal box now stands over the bowl's place; the milk was taken away
    cereal = box(15, 30, 70, 100)
    overlapping_top = box(20, 20, 60, 30)  # the bowl's rim still seen, joined to the box
    front = region_from_mask(cereal.mask | overlapping_top.mask, None)
    state = StateConfig()

    def covered(last_seen, regions, found) -> set[str]:
        return covered_objects(last_seen, regions, found, state.hidden_behind,
                               state.settled.settled_iou)

    found = [Recognition("cereal", 0.1, "cereal", "view_1")]
    assert covered({"bowl#1": bowl, "milk#1": milk}, [front], found) == {"bowl#1"}
    # an unknown region in front says nothing of what stands behind it
    unknown = [Recognition(UNKNOWN, 0.6, "cereal", "view_1")]
    assert covered({"bowl#1": bowl, "milk#1": milk}, [front], unknown) == set()
    # half covered: the bowl is not behind the box
    assert covered({"bowl#1": bowl}, [box(40, 20, 80, 60)], found) == set()
    # the object itself found where it stood, under another label (an unknown cup
    # recognised now): nothing stands in front of it, so it is not kept beside itself
    cup = [Recognition("cup", 0.3, "cup", "view_1")]
    assert covered({"unknown#1": bowl}, [box(20, 20, 61, 60)], cup) == set()
    assert covered({"unknown#1": bowl}, [box(10, 15, 70, 70)], cup) == {"unknown#1"}
    # a looser cover share takes in the half-covered bowl
    assert covered_objects({"bowl#1": bowl}, [box(40, 20, 80, 60)], found,
                           HiddenBehindConfig(cover_share=0.4), 0.9) == {"bowl#1"}


def test_object_lifted_a_little_is_lifted_by_its_base(lift_scene, monkeypatch) -> None:
    analyser, base = lift_scene
    calibration = analyser.resources.calibration
    _stands(analyser, base, _cup)
    where = calibration.pixels_to_counter(np.array([GLASS_AT], float))[0]
    region = analyser.memory.regions["it#1"]
    monkeypatch.setattr(analyser.memory, "tracker", ObjectTracker())  # the module's kept
    analyser.tracker.update([Detection("it", 0.1, *where, region.bbox, GLASS_AT)])  # it#1
    # the image direction in which a point moves as it rises off the counter there
    ends = calibration.counter_to_camera([where, where], np.array([0.0, 100.0]))
    ends_px, _ = points_in_image(calibration, ends)
    up = (ends_px[1] - ends_px[0]) / np.linalg.norm(ends_px[1] - ends_px[0])
    # raised by 0.6 of its radius in the image: most of its old place is still covered
    at = tuple(int(round(c)) for c in np.array(GLASS_AT) + 0.6 * GLASS_RADIUS * up)
    frame = np.clip(base, 0, 255).astype(np.uint8)
    _cup(frame, at)
    assert _lifted(analyser, frame, ())
    config = analyser.resources.config
    whole_only = replace(config, state=replace(config.state, lift=replace(
        config.state.lift, lifted_base_share=1.01)))  # the whole place only
    assert not _lifted(analyser, frame, (), lift=LiftDetector(whole_only, calibration))


def test_a_state_with_a_sleeve_from_the_border_tries_no_split(lift_scene, monkeypatch) -> None:
    analyser, base = lift_scene
    frame = np.clip(base, 0, 255).astype(np.uint8)
    # two blocks touching: their region is far from both models, so it is tried for a split
    cv2.rectangle(frame, (20, 20), (59, 49), COLOURS["red"], -1)
    cv2.rectangle(frame, (60, 20), (99, 49), COLOURS["blue"], -1)
    # a grey long sleeve from the bottom edge, larger than ARM_AREA_PX
    cv2.rectangle(frame, (150, 120), (239, 239), (70, 70, 70), -1)

    def region(x0: int, y0: int, x1: int, y1: int) -> Region:
        mask = np.zeros(frame.shape[:2], bool)
        mask[y0:y1, x0:x1] = True
        return region_from_mask(mask, analyser.segmenter.to_counter)

    pair, sleeve = region(20, 20, 100, 50), region(150, 120, 240, 240)
    assert sleeve.touches_border and sleeve.area_px >= StateConfig().arms.arm_area_px
    tried: list[tuple[int, int, int, int]] = []
    scores = analyser.tools.separator.scores
    monkeypatch.setattr(analyser.tools.separator, "scores",
                        lambda bgr, part: tried.append(part.bbox) or scores(bgr, part))

    def recognised(regions: list[Region], config: AnalysisConfig | None = None) -> Pieces:
        return recognise_pieces(Frame(0, 0.0, 0, frame), Pieces.of_regions(
            regions, analyser.segmenter.to_counter), StateMemory(), analyser.tools,
            config or analyser.resources.config)

    pieces = recognised([pair])
    assert tried == [pair.bbox]
    assert {r.bbox for r in pieces.regions} == {(20, 20, 40, 30), (60, 20, 40, 30)}
    assert {p.made_by for p in pieces} <= {"colour_split", "pair_split"}
    tried.clear()
    # with the arm in view the state is dismissed: nothing is split or joined
    pieces = recognised([pair, sleeve])
    assert tried == []
    assert pieces.regions == [pair, sleeve] and pieces[1].label == UNKNOWN
    # the splits switched off (a config change): the pair stays one region
    config = analyser.resources.config
    no_splits = replace(config, state=replace(config.state, steps=tuple(
        name for name in STATE_STEPS if name not in ("colour_split", "pair_split"))))
    assert recognised([pair], no_splits).regions == [pair] and tried == []


def test_a_hand_on_a_sleeve_of_the_counters_colour_is_no_static_state(scene, results) -> None:
    # a blue-grey counter: over one of skin colour (wood), skin tells nothing
    base = np.ascontiguousarray(counter(np.random.default_rng(3))[..., ::-1])
    resources = load_resources(RunOptions(
        calib=scene["calib"], models=scene["root"] / "objects.yaml", recipes=scene["recipes"]))
    resources = replace(resources, background=np.clip(base, 0, 255).astype(np.uint8))
    image = np.clip(base, 0, 255).astype(np.uint8)
    cv2.rectangle(image, (200, 60), (239, 89), COLOURS["red"], -1)
    # the sleeve only darkens the counter, as a shadow would; the hand is skin
    sleeve = np.zeros(image.shape[:2], np.uint8)
    cv2.line(sleeve, (120, 239), (120, 110), 1, 24)
    image[sleeve > 0] = (image[sleeve > 0] * 0.55).astype(np.uint8)
    cv2.circle(image, (120, 100), 15, (90, 130, 210), -1)

    def state(arms_from: Counter[str]) -> dict[str, object] | None:
        memory, tools = _stage(resources)
        memory.arm_sides.update(arms_from)
        result = analyse_state(Frame(0, 0.0, 0, image), memory, tools, resources.config)
        assert (result.event is None) == (result.dismissed_by == "arm_in_view")
        return result.event

    # the session's movements came in from the bottom, where the sleeve reaches
    assert state(Counter({"bottom": 3, "left": 1})) is None
    # from elsewhere, or not yet known: the hand is an unknown object like any other
    for arms_from in (Counter({"top": 3}), Counter()):
        found = state(arms_from)
        assert found is not None
        assert sorted(o["label"] for o in found["objects"]) == ["red", UNKNOWN]


def test_a_still_object_seen_alone_before_is_judged_alone_beside_a_newcomer(lift_scene) -> None:
    analyser, base = lift_scene
    frame = np.clip(base, 0, 255).astype(np.uint8)
    # a small red thing, too small for the red block unless something may hide part of it
    cv2.rectangle(frame, (20, 20), (35, 49), COLOURS["red"], -1)
    cv2.rectangle(frame, (40, 20), (79, 49), COLOURS["blue"], -1)  # put down beside it

    def region(x0: int, x1: int) -> Region:
        mask = np.zeros(frame.shape[:2], bool)
        mask[20:50, x0:x1] = True
        return region_from_mask(mask, analyser.segmenter.to_counter)

    small, newcomer = region(20, 36), region(40, 80)
    memory = StateMemory()

    def labels(regions: list[Region], settled: str | None = None) -> list[str]:
        pieces = Pieces.of_regions(regions, analyser.segmenter.to_counter)
        pieces[0].object_id = settled  # a still object where it stood
        return [piece.label for piece in recognise_pieces(
            Frame(0, 0.0, 0, frame), pieces, memory, analyser.tools, analyser.resources.config)]

    assert labels([small])[0] == UNKNOWN  # alone: all of it
    assert labels([small, newcomer])[0] == "red"
    # it stood alone at the last state and its pixels did not change: still all of it
    memory.advance(frame, {"it#1": small})
    assert labels([small, newcomer], "it#1") == [UNKNOWN, "blue"]
    # one that stood beside something then may be partly hidden, as before
    memory.advance(frame, {"it#1": small, "box#1": newcomer})
    assert labels([small, newcomer], "it#1")[0] == "red"


def test_an_object_put_down_in_front_of_another_leaves_it_in_place(scene, results) -> None:
    base = counter(np.random.default_rng(3))
    resources = load_resources(RunOptions(
        calib=scene["calib"], models=scene["root"] / "objects.yaml", recipes=scene["recipes"]))
    resources = replace(resources, background=np.clip(base, 0, 255).astype(np.uint8))
    memory, tools = _stage(resources)
    before = np.clip(base, 0, 255).astype(np.uint8)
    cv2.rectangle(before, (100, 60), (139, 89), COLOURS["red"], -1)
    first = analyse_state(Frame(0, 0.0, 0, before), memory, tools, resources.config).event
    assert first is not None and [o["id"] for o in first["objects"]] == ["red#1"]
    assert list(memory.regions) == ["red#1"]
    # a thing of a colour no model knows put down over the red block's right part
    after = before.copy()
    cv2.rectangle(after, (124, 70), (179, 119), (40, 200, 230), -1)
    result = analyse_state(Frame(1, 1.0, 1, after), memory, tools, resources.config)
    found = result.event
    assert found is not None
    # the red block's piece is what split_by_previous cut off the new thing's region
    assert {p.object_id: p.made_by for p in result.pieces}["red#1"] == "split_by_previous"

    objects = {o["id"]: o for o in found["objects"]}
    assert sorted(objects) == ["red#1", "unknown#1"]
    red = objects["red#1"]
    assert red["action"] == "UNCHANGED"
    assert (red["x_mm"], red["y_mm"]) == (first["objects"][0]["x_mm"], first["objects"][0]["y_mm"])
    assert objects["unknown#1"]["action"] == "ADD"


def _stage(resources: Resources) -> tuple[StateMemory, StateTools]:
    """A fresh memory and the tools of a session analysed with ``resources``."""
    return StateMemory(resources.config.actions), StateTools.build(
        resources.config, resources.recogniser, resources.calibration, resources.background,
        resources.heights_mm)


def test_objects_are_placed_by_the_runs_position_settings(scene, results, monkeypatch) -> None:
    # position.* of the run's config reach the placing (they were the defaults whatever
    # the config said)
    import kitchenact_cli.state.steps as steps

    base = counter(np.random.default_rng(3))
    resources = load_resources(RunOptions(
        calib=scene["calib"], models=scene["root"] / "objects.yaml", recipes=scene["recipes"]))
    resources = replace(resources, background=np.clip(base, 0, 255).astype(np.uint8))
    image = np.clip(base, 0, 255).astype(np.uint8)
    cv2.rectangle(image, (100, 60), (139, 89), COLOURS["red"], -1)
    given = []
    placing = steps.footprints

    def spy(calibration, placings, depth_m=None, config=None):  # type: ignore[no-untyped-def]
        given.append(config)
        return placing(calibration, placings, depth_m, config)

    monkeypatch.setattr(steps, "footprints", spy)
    config = replace(resources.config, position=replace(
        resources.config.position, whole_share=0.9, min_depth_points=7))
    memory, tools = _stage(resources)
    event = analyse_state(Frame(0, 0.0, 0, image), memory, tools, config).event
    assert event is not None and [o["label"] for o in event["objects"]] == ["red"]
    assert given == [config.position]


def test_the_steps_page_is_the_registrys() -> None:
    page = (ROOT / "docs" / "steps.md").read_text()
    assert page == steps_page(), "docs/steps.md is stale: write steps_page() into it"
    positions = [page.index(f". `{name}`\n") for name in STATE_STEPS]
    assert positions == sorted(positions)  # in the order they run
    assert "state.join_thin_neck.neck_px" in page


def test_config_show_lists_every_step_of_the_registry() -> None:
    assert list(STEPS) == sorted(STEPS, key=list(STATE_STEPS).index)  # the same steps
    assert set(STEPS) == set(STATE_STEPS)
    off = AnalysisConfig(state=StateConfig(steps=tuple(
        name for name in STATE_STEPS if name != "join_chains")))
    rows = {name: (value, meaning) for name, value, meaning in describe(off)}
    assert rows["state.steps.segment"][0] == "step 1"
    assert rows["state.steps.join_chains"][0] == "off"
    assert rows["state.steps.track"][0] == f"step {len(STATE_STEPS) - 1}"
    assert all(rows[f"state.steps.{name}"][1] for name in STATE_STEPS)


def test_the_steps_of_a_state_are_checked_when_read() -> None:
    with pytest.raises(ConfigError, match="unknown step 'colour_splits'"):
        StateConfig(steps=("colour_splits",))
    with pytest.raises(ConfigError, match="'recognise' cannot be left out"):
        StateConfig(steps=tuple(n for n in STATE_STEPS if n != "recognise"))
    with pytest.raises(ConfigError, match="named twice"):
        StateConfig(steps=(*STATE_STEPS, "settled"))
    late = tuple(n for n in STATE_STEPS if n != "settled") + ("settled",)
    with pytest.raises(ConfigError, match="'settled' cannot run after 'track'"):
        StateConfig(steps=late)
    with pytest.raises(ConfigError, match="'settled' cannot run after 'track'"):
        check_steps(late)  # the registry's phases say so too
    # a rule may move within its part of the state, or go
    reordered = list(STATE_STEPS)
    reordered.remove("partly_hidden")
    reordered.insert(reordered.index("settled") + 1, "partly_hidden")
    check_steps(StateConfig(steps=tuple(reordered)).steps)
    # a file that sets them says which key is wrong
    with pytest.raises(ConfigError, match="state.steps: expected a list of names"):
        from_mapping(AnalysisConfig, {"state": {"steps": "segment"}})


# --- depth at a lower rate than colour: a state waits for the next depth image ---

def _states_and_their_depth(scene, depth_every: int, wait_s: float
                            ) -> tuple[list[int], list[bool]]:
    """Feed the scene's session with a depth image (the counter, 1 m off) on every
    ``depth_every``-th frame; each event's frame, and whether its objects were placed
    with a depth image."""
    import kitchenact_cli.state.steps as steps
    from kitchenact_cli.sources import open_source

    resources = load_resources(RunOptions(
        calib=scene["calib"], models=scene["root"] / "objects.yaml", recipes=scene["recipes"]))
    config = resources.config
    resources = replace(resources, config=replace(
        config, position=replace(config.position, depth_wait_s=wait_s)))
    placed_with: list[bool] = []
    place = steps.footprints

    def spy(calibration, placings, depth_m=None, *args):
        placed_with.append(depth_m is not None)
        return place(calibration, placings, depth_m, *args)

    analyser = SessionAnalyser(resources, FPS)
    events = []
    steps.footprints = spy
    try:
        for frame in open_source(scene["session"]).frames():
            if frame.index % depth_every == 0:
                frame = replace(frame, depth=np.ones(frame.bgr.shape[:2], np.float32))
            _, event = analyser.feed(frame)
            if event is not None:
                events.append(event["frame"])
        last = analyser.flush()
        if last is not None:
            events.append(last["frame"])
    finally:
        steps.footprints = place
    return events, placed_with


def test_a_state_without_depth_on_its_first_frame_waits_for_the_next_depth_image(
        scene, results) -> None:
    every = int(FPS * 0.8)  # depth at 1.25 Hz
    waited, with_depth = _states_and_their_depth(scene, every, 1.0)
    # every state placed with depth, also those whose first frame had none, and each
    # state still reported at its own first frame
    assert len(waited) >= 4 and all(with_depth) and len(with_depth) == len(waited)
    assert any(frame % every for frame in waited)
    # depth only on the first frame: each state waits its second, then goes without
    timed_out, none = _states_and_their_depth(scene, 10**6, 1.0)
    assert timed_out == waited and not any(none[1:])


def test_dismissed_still_scenes_are_counted_by_the_step_that_dismissed_them(scene, results,
                                                                           caplog) -> None:
    resources = load_resources(RunOptions(
        calib=scene["calib"], models=scene["root"] / "objects.yaml", recipes=scene["recipes"]))

    def analysed(base: np.ndarray, arm_bgr: tuple[int, int, int]) -> SessionAnalyser:
        analyser = SessionAnalyser(
            replace(resources, background=np.clip(base, 0, 255).astype(np.uint8)), FPS)
        image = np.clip(base, 0, 255).astype(np.uint8)
        cv2.rectangle(image, (140, 170), (175, image.shape[0] - 1), arm_bgr, -1)  # a forearm
        with caplog.at_level(logging.DEBUG, logger="kitchenact"):
            analyser._analyse_state(Frame(0, 2.5, 0, image))
        return analyser

    skin = (90, 130, 210)
    wood = counter(np.random.default_rng(3))
    caplog.clear()
    grey = analysed(np.ascontiguousarray(wood[..., ::-1]), skin)  # a blue-grey counter
    assert grey.states == 0 and grey.dismissed == {"skin_from_border": 1}
    assert still_scenes_record(grey.states, grey.dismissed) == {
        "analysed": 0, "dismissed": [{"step": "skin_from_border", "count": 1}]}
    assert "2.50 s: the still scene is dismissed by the skin_from_border step" in caplog.text
    # over a counter of skin colour a forearm of the counter's own colour, dimmed as a
    # shade would be, is not taken for skin (the still scene is analysed)
    shade = tuple(int(c) for c in (wood.reshape(-1, 3).mean(0) * 0.8))
    on_wood = analysed(wood, shade)
    assert on_wood.states == 1 and not on_wood.dismissed
    # the session's line says how many were dismissed, by step
    caplog.clear()
    with caplog.at_level(logging.INFO, logger="kitchenact"):
        grey.finish("coffee")
    assert ("coffee: 0 still scenes analysed, 1 dismissed as no static state "
            "(skin_from_border 1;") in caplog.text
