"""The session's levels brought to the enrollment's (kitchenact_cli.vision.levels): the
offset of a recording's pipeline found from the empty counter, and what it does to the
colours the models are compared with."""

from __future__ import annotations

import logging
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest

from kitchenact_cli.config import AnalysisConfig, RecognitionConfig
from kitchenact_cli.errors import ModelError
from kitchenact_cli.records import Frame
from kitchenact_cli.run.pipeline import SessionAnalyser
from kitchenact_cli.run.session import RunOptions, load_resources
from kitchenact_cli.vision.levels import EmptyCounter, at_levels, counter_grid, level_offsets
from kitchenact_cli.vision.recognise import HistogramRecogniser, describe
from kitchenact_cli.vision.recognition.descriptors import DescriptorParams
from kitchenact_cli.vision.recognition.models import (
    MethodStats,
    ModelSet,
    ObjectModel,
    ViewModel,
    load_models,
    models_from_yaml,
    models_to_yaml,
    save_models,
)
from tests.scene import FPS, counter, enroll, make_scene

LIMIT = RecognitionConfig().level_offset_max


def _counter() -> np.ndarray:
    return np.clip(counter(np.random.default_rng(5)), 0, 255).astype(np.uint8)


def _grid(image: np.ndarray) -> np.ndarray:
    return counter_grid(image, 12, 16)  # the scene's 320 x 240 in 16 columns


def _shifted(image: np.ndarray, offsets) -> np.ndarray:
    return np.clip(image.astype(np.float32) + np.float32(offsets), 0, 255).astype(np.uint8)


def test_the_offset_is_found_with_objects_standing_on_a_third_of_the_counter() -> None:
    background = _counter()
    session = _shifted(background, (-3, -2, -3))
    h, w = session.shape[:2]
    session[: h // 2, : w * 2 // 3] = (20, 200, 40)  # objects, nothing like the counter
    offsets = level_offsets(_grid(session), _grid(background), LIMIT)
    assert offsets is not None
    np.testing.assert_allclose(offsets, (3, 2, 3), atol=0.5)


def test_a_counter_lit_otherwise_is_compared_as_it_is() -> None:
    background = _counter()
    darker = (background * 0.8).astype(np.uint8)  # another light: 20-30 levels
    assert level_offsets(_grid(darker), _grid(background), LIMIT) is None
    # within the limit it is taken off
    assert level_offsets(_grid(darker), _grid(background), 40.0) is not None


def test_the_offsets_are_added_with_saturation_and_nothing_is_a_no_op() -> None:
    image = np.array([[[0, 128, 254]]], np.uint8)
    assert at_levels(image, None) is image
    assert at_levels(image, np.float32([0.2, -0.3, 0.4])) is image
    np.testing.assert_array_equal(at_levels(image, np.float32([-2, 3, 3])), [[[0, 131, 255]]])


def test_opencv_mp4_writer_darkens_and_the_offset_found_undoes_it(tmp_path: Path) -> None:
    """What the module's docstring says of the mp4 writer, and that the counter finds it."""
    background = _counter()
    path = tmp_path / "counter.mp4"
    h, w = background.shape[:2]
    writer = cv2.VideoWriter(str(path), cv2.CAP_FFMPEG, cv2.VideoWriter_fourcc(*"mp4v"), FPS,
                             (w, h))
    for _ in range(5):
        writer.write(background)
    writer.release()
    capture = cv2.VideoCapture(str(path))
    ok, decoded = capture.read()
    capture.release()
    assert ok
    shift = (decoded.astype(np.float32) - background).reshape(-1, 3).mean(axis=0)
    assert np.all(shift < -0.5) and np.all(shift > -LIMIT)
    offsets = level_offsets(_grid(decoded), _grid(background), LIMIT)
    assert offsets is not None
    after = (at_levels(decoded, offsets).astype(np.float32) - background).reshape(-1, 3)
    assert np.all(np.abs(after.mean(axis=0)) < 0.6)


def _mug_models(mug: np.ndarray, mask: np.ndarray) -> ModelSet:
    views = tuple(ViewModel(f"view_{i + 1}.png", describe(mug, mask)) for i in range(2))
    stats = {m: MethodStats(0.1, 0.05, 0.3) for m in ("colour", "colour+")}
    return ModelSet(DescriptorParams(), {"mug": ObjectModel("mug", views)}, {}, stats)


def test_a_dark_object_three_levels_down_is_nearer_its_view_once_levels_are_matched() -> None:
    rng = np.random.default_rng(2)
    mug = np.clip(rng.normal((38, 46, 62), 4, (60, 60, 3)), 0, 255).astype(np.uint8)
    mask = np.ones(mug.shape[:2], bool)
    recogniser = HistogramRecogniser(_mug_models(mug, mask))
    darker = _shifted(mug, (-3, -2, -3))
    before = recogniser.recognise(darker, mask).distance
    after = recogniser.recognise(at_levels(darker, np.float32([3, 2, 3])), mask).distance
    assert after < 0.5 * before


def test_the_model_file_keeps_the_counter_and_refuses_a_damaged_one(tmp_path: Path) -> None:
    mug = np.full((20, 20, 3), 90, np.uint8)
    counter = EmptyCounter.of(_counter(), 16)
    models = replace(_mug_models(mug, np.ones((20, 20), bool)), counter=counter)
    path = tmp_path / "objects.yaml"
    save_models(path, models)
    loaded = load_models(path).counter
    assert loaded is not None and loaded.size == counter.size == (320, 240)
    assert loaded.means.shape == (12, 16, 3)
    np.testing.assert_allclose(loaded.means, counter.means, atol=0.05)
    data = models_to_yaml(models)
    assert models_from_yaml({k: v for k, v in data.items() if k != "counter"}, "m").counter is None
    data["counter"]["bgr"] = data["counter"]["bgr"][:-1]
    with pytest.raises(ModelError, match="counter"):
        models_from_yaml(data, "m")
    data["counter"] = {"size": [320, 240], "grid": [1, 1], "bgr": [[300, 0, 0]]}
    with pytest.raises(ModelError, match="0-255"):
        models_from_yaml(data, "m")
    data["counter"] = {"grid": [1, 1], "bgr": [[30, 0, 0]]}
    with pytest.raises(ModelError, match="size"):
        models_from_yaml(data, "m")
    data["counter"] = {"size": [320, 240], "grid": [0, 16], "bgr": []}
    with pytest.raises(ModelError, match="grid"):
        models_from_yaml(data, "m")


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> dict[str, Path]:
    return make_scene(tmp_path_factory.mktemp("levels"))


def _analyser(scene, shift, config: AnalysisConfig | None = None):
    """An analyser of the scene's models fed the empty counter (the enrollment's
    background) shifted by ``shift`` until its reference is learnt."""
    resources = load_resources(RunOptions(calib=scene["calib"], models=enroll(scene),
                                          recipes=scene["recipes"]))
    if config is not None:
        resources = replace(resources, config=config)
    analyser = SessionAnalyser(resources, FPS)
    empty = _shifted(cv2.imread(str(scene["enroll"] / "background.png")), shift)
    for index in range(40):
        analyser.feed(Frame(index=index, t=index / FPS, stamp_ns=0, bgr=empty))
        if analyser.segmenter.ready:
            break
    assert analyser.segmenter.ready
    return analyser


def test_a_session_learns_its_offset_from_the_empty_counter(scene) -> None:
    analyser = _analyser(scene, (-3, -1, -2))
    assert analyser.tools.levels is not None
    np.testing.assert_allclose(analyser.tools.levels, (3, 1, 2), atol=0.5)


def test_a_session_far_from_the_enrollment_is_compared_as_it_is_with_a_warning(
        scene, caplog) -> None:
    with caplog.at_level(logging.WARNING, logger="kitchenact"):
        analyser = _analyser(scene, (-20, -20, -20))
        analyser.finish("breakfast")
    assert analyser.tools.levels is None
    assert "breakfast: its empty counter differs" in caplog.text
    assert "level_offset_max" in caplog.text
    config = replace(AnalysisConfig(), recognition=replace(RecognitionConfig(),
                                                           level_offset_max=0.0))
    assert _analyser(scene, (-3, -1, -2), config).tools.levels is None


def test_a_background_given_to_run_is_the_session_s_empty_counter(scene) -> None:
    resources = load_resources(RunOptions(calib=scene["calib"], models=enroll(scene),
                                          recipes=scene["recipes"]))
    empty = _shifted(cv2.imread(str(scene["enroll"] / "background.png")), (2, -3, 1))
    analyser = SessionAnalyser(replace(resources, background=empty), FPS)
    assert analyser.tools.levels is not None
    np.testing.assert_allclose(analyser.tools.levels, (-2, 3, -1), atol=0.5)


def test_models_without_a_counter_are_used_as_before_and_run_says_so(
        scene, tmp_path: Path, caplog) -> None:
    old = tmp_path / "objects.yaml"
    save_models(old, replace(load_models(enroll(scene)), counter=None))
    with caplog.at_level(logging.INFO, logger="kitchenact"):
        resources = load_resources(RunOptions(calib=scene["calib"], models=old,
                                              recipes=scene["recipes"]))
    assert "holds no empty counter" in caplog.text
    empty = _shifted(cv2.imread(str(scene["enroll"] / "background.png")), (2, -3, 1))
    assert SessionAnalyser(replace(resources, background=empty), FPS).tools.levels is None


def test_a_session_of_another_size_is_not_matched(scene, caplog) -> None:
    resources = load_resources(RunOptions(calib=scene["calib"], models=enroll(scene),
                                          recipes=scene["recipes"]))
    empty = _shifted(cv2.imread(str(scene["enroll"] / "background.png")), (2, -3, 1))
    wider = cv2.resize(empty, (empty.shape[1] + 40, empty.shape[0]))
    with caplog.at_level(logging.INFO, logger="kitchenact"):
        analyser = SessionAnalyser(replace(resources, background=wider), FPS)
        analyser.finish("wide")
    assert analyser.tools.levels is None
    assert "wide: its frames are 360x240 px" in caplog.text


def test_a_state_is_recognised_as_at_the_enrollment_s_levels(scene) -> None:
    """The recognition of a state of a session 3 levels down, with its levels matched, is
    that of the same state at the enrollment's levels."""
    from kitchenact_cli.state.memory import StateMemory
    from kitchenact_cli.state.stage import analyse_state
    from kitchenact_cli.state.steps import StateTools
    from tests.scene import COLOURS

    resources = load_resources(RunOptions(calib=scene["calib"], models=enroll(scene),
                                          recipes=scene["recipes"]))
    empty = cv2.imread(str(scene["enroll"] / "background.png"))
    image = empty.copy()
    cv2.rectangle(image, (100, 60), (139, 89), COLOURS["red"], -1)
    shift = (-3, -2, -3)

    def distance(background, frame, levels):
        tools = replace(StateTools.build(resources.config, resources.recogniser,
                                         resources.calibration, background), levels=levels)
        event = analyse_state(Frame(0, 0.0, 0, frame), StateMemory(resources.config.actions),
                              tools, resources.config).event
        assert event is not None and [o["label"] for o in event["objects"]] == ["red"]
        return event["objects"][0]["distance"]

    enrolled = distance(empty, image, None)
    darker = distance(_shifted(empty, shift), _shifted(image, shift), None)
    matched = distance(_shifted(empty, shift), _shifted(image, shift), -np.float32(shift))
    assert matched == pytest.approx(enrolled, abs=1e-3)
    assert abs(darker - enrolled) > abs(matched - enrolled)
