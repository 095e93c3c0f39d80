"""functional strings/train/evaluate: --classes for CAD-120, the recommended defaults,
strict JSON."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from typer.testing import CliRunner

from kitchenact_cli.cli import app
from kitchenact_cli.functional.evaluate import KernelResult, strict_json
from kitchenact_cli.functional.strings import read_strings, write_strings
from tests.test_cad120 import reach_touch_leave, relations, write_qsr


def _strings(path: Path) -> Path:
    rng = np.random.default_rng(3)
    records = []
    for i in range(24):
        cls = ("container", "tool")[i % 2]
        # the two classes differ in which symbols their runs use
        symbols = "IAUL" if cls == "container" else "ICUL"
        string = "".join(s * int(n) for s, n in zip(rng.choice(list(symbols), 12),
                                                   rng.integers(3, 25, 12), strict=True))
        records.append({"id": f"s{i % 6}/{cls}#{i}", "class": cls, "string": string,
                        "subject": f"s{i % 6}", "group": str(i)})
    write_strings(path, records)
    return path


def test_cad120_classes_file_is_applied(tmp_path: Path) -> None:
    qsr = write_qsr(tmp_path / "person9" / "making_cereal_5.txt",
                    relations(RH_bowl=reach_touch_leave()))
    classes = tmp_path / "classes.yaml"
    classes.write_text("bowl: tool\n")
    out = tmp_path / "s.jsonl"
    result = CliRunner().invoke(app, ["functional", "strings", "--from", "cad120", str(qsr),
                                      "--classes", str(classes), "--out", str(out)])
    assert result.exit_code == 0, result.output
    by_name = {r["object"]: r["class"] for r in read_strings(out)}
    assert by_name == {"bowl": "tool", "milk": "ingredient"}  # milk: the built-in table


def test_cad120_bad_classes_file_is_refused(tmp_path: Path) -> None:
    qsr = write_qsr(tmp_path / "person9" / "making_cereal_5.txt", relations())
    classes = tmp_path / "classes.yaml"
    classes.write_text("- bowl\n")
    result = CliRunner().invoke(app, ["functional", "strings", "--from", "cad120", str(qsr),
                                      "--classes", str(classes), "--out", str(tmp_path / "s")])
    assert result.exit_code == 2
    assert "mapping of object label to class" in result.output


def test_train_defaults_are_the_recommended_settings(tmp_path: Path) -> None:
    model = tmp_path / "m.json"
    result = CliRunner().invoke(app, ["functional", "train", str(_strings(tmp_path / "s.jsonl")),
                                      "--out", str(model)])
    assert result.exit_code == 0, result.output
    saved = json.loads(model.read_text())
    assert saved["kernel"]["k"] == 5
    assert saved["options"]["flicker"] == 10 and saved["options"]["compress"] is True


def _strict(text: str):
    def refuse(constant: str):
        raise AssertionError(f"{constant} is not JSON")

    return json.loads(text, parse_constant=refuse)


def test_evaluate_json_is_strict_json(tmp_path: Path) -> None:
    result = CliRunner().invoke(app, ["functional", "evaluate", str(_strings(tmp_path / "s.jsonl")),
                                      "--splits", "4", "--json"], env={"COLUMNS": "10000"})
    assert result.exit_code == 0, result.output
    report = _strict(result.output)
    assert report["random_splits"] and report["strings"] == 24


def test_a_result_without_scored_splits_is_null_not_nan() -> None:
    unscored = KernelResult("SSK K=5", np.array([np.nan, np.nan]), np.zeros((2, 2), np.int64),
                            ("a", "b"), np.array([1.0, np.inf]))
    data = unscored.to_dict()
    assert data["mean"] is None and data["std"] is None
    assert data["accuracies"] == [None, None] and data["C"] == [1.0, None]
    assert _strict(json.dumps(data, allow_nan=False)) == data
    assert strict_json({"x": (float("nan"), 2.0)}) == {"x": [None, 2.0]}
