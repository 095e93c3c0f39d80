"""Models and views that are wrong but load (issue 36): refused for what they must be.

An enrollment view in which nearly everything differs from the background (all black: it
was taken as one 307,200 px object), a functional model edited to hold a negative or
too large support index, training strings of other symbols than the five states.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kitchenact_cli.errors import ModelError
from kitchenact_cli.functional.classify import FunctionalModel, train
from kitchenact_cli.functional.kernel import StringKernel
from tests.test_errors import invoke, said, scene  # noqa: F401 (fixture)

STRINGS = ["IAC", "IACC", "IAAC", "ILU", "ILLU", "ILUU", "IAU", "ICLU"]
CLASSES = ["tool", "tool", "tool", "food", "food", "food", "tool", "food"]


@pytest.fixture(scope="module")
def model_file(tmp_path_factory) -> Path:
    model, _ = train(STRINGS, CLASSES, [f"g{i % 4}" for i in range(8)], StringKernel("ssk", 2))
    path = tmp_path_factory.mktemp("model") / "model.json"
    model.save(path)
    return path


def _edited(model_file: Path, tmp: Path, edit) -> Path:
    data = json.loads(model_file.read_text())
    edit(data)
    path = tmp / "edited.json"
    path.write_text(json.dumps(data))
    return path


def test_an_all_black_view_is_refused(scene, tmp_path) -> None:  # noqa: F811
    folder = tmp_path / "enroll"
    (folder / "red").mkdir(parents=True)
    background = scene["enroll"] / "background.png"
    (folder / "background.png").write_bytes(background.read_bytes())
    shape = cv2.imread(str(background)).shape
    cv2.imwrite(str(folder / "red" / "view_1.png"), np.zeros(shape, np.uint8))
    result = invoke(["enroll", str(folder), "--out", str(tmp_path / "m.yaml")])
    assert result.exit_code == 2, result.output
    assert said(result, "view_1.png", "of the view differs from the background",
                "recognition.max_view_share")
    assert not (tmp_path / "m.yaml").exists()


def test_the_view_share_is_a_setting(scene, tmp_path) -> None:  # noqa: F811
    folder = tmp_path / "enroll"
    (folder / "red").mkdir(parents=True)
    for name in ("background.png", "red/view_1.png"):
        (folder / name).write_bytes((scene["enroll"] / name).read_bytes())
    (tmp_path / "c.yaml").write_text("recognition:\n  max_view_share: 0.01\n")
    result = invoke(["enroll", str(folder), "--out", str(tmp_path / "m.yaml"),
                     "--config", str(tmp_path / "c.yaml")])
    assert result.exit_code == 2 and "max_view_share" in result.output, result.output


@settings(max_examples=30, deadline=None, database=None)
@given(st.integers(-10**6, 10**6))
def test_support_indices_out_of_range_are_refused(model_file, tmp_path_factory, index) -> None:
    data = json.loads(model_file.read_text())
    data["support"][0] = index
    source = "edited.json"
    if 0 <= index < len(STRINGS):
        FunctionalModel.from_dict(data, source)  # in range: loads
        return
    with pytest.raises(ModelError, match="support indices"):
        FunctionalModel.from_dict(data, source)


@pytest.mark.parametrize("edit, words", [
    (lambda d: d["support"].__setitem__(0, -1), ("support indices", "-1")),
    (lambda d: d["train_strings"].__setitem__(0, "IAXC"), ("'IAXC'", "I, A, L, C, U")),
    (lambda d: d.__setitem__("C", float("nan")), ("C = nan",)),
    (lambda d: d["dual_coef"][0].__setitem__(0, float("inf")) if isinstance(
        d["dual_coef"][0], list) else d["dual_coef"].__setitem__(0, float("inf")),
     ("nan or infinite",)),
    (lambda d: d["train_classes"].__setitem__(0, "sponge"), ("'sponge'",)),
])
def test_a_functional_model_edited_wrong_is_one_line(model_file, tmp_path, edit, words) -> None:
    path = _edited(model_file, tmp_path, edit)
    strings = tmp_path / "s.jsonl"
    strings.write_text(json.dumps({"id": "x", "string": "IAC"}) + "\n")
    result = invoke(["functional", "classify", str(strings), "--model", str(path),
                     "--out", str(tmp_path / "p.jsonl")])
    assert result.exit_code == 2, result.output
    assert said(result, "edited.json", "damaged functional model", *words)


def test_a_png_as_functional_model_is_one_line(tmp_path) -> None:
    path = tmp_path / "model.json"
    path.write_bytes(cv2.imencode(".png", np.zeros((4, 4, 3), np.uint8))[1].tobytes())
    with pytest.raises(ModelError, match="PNG image"):
        FunctionalModel.load(path)
