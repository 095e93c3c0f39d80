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


# ----------------------------------------------------------- the examples of docs/formats.md

FORMATS = ROOT / "docs" / "formats.md"


def _examples() -> dict[str, str]:
    """The text after each ``<!-- format: NAME -->`` marker: its code block or table."""
    import re

    text = FORMATS.read_text(encoding="utf-8")
    found = {}
    for match in re.finditer(r"<!-- format: (\S+) -->\n(```\w*\n(.*?)```|((?:\|[^\n]*\n)+))",
                             text, re.S):
        found[match.group(1)] = match.group(3) if match.group(3) is not None \
            else match.group(4)
    return found


def _kind(value: object) -> str:
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int | float):
        return "number"
    return type(value).__name__


def assert_same_shape(example: object, real: object, path: str = "",
                      open_keys: tuple[str, ...] = ()) -> None:
    """``example`` has the keys of ``real`` at every level (lists: their first items).

    Under a path in ``open_keys`` the keys are data (object names, ids): the example's
    must be among the real ones, not all of them.
    """
    if example is None or real is None:
        return  # a nullable field: either side may show null
    assert _kind(example) == _kind(real), f"{path}: {_kind(example)} in the doc, " \
                                          f"{_kind(real)} written"
    if isinstance(example, dict):
        assert isinstance(real, dict)
        missing = set(real) - set(example)
        extra = set(example) - set(real)
        assert not extra, f"{path}: the doc shows {sorted(extra)}, not written"
        if path not in open_keys:
            assert not missing, f"{path}: written but not in the doc: {sorted(missing)}"
        for key in example:
            assert_same_shape(example[key], real[key], f"{path}.{key}".lstrip("."), open_keys)
    elif isinstance(example, list) and example and real:
        assert isinstance(real, list)
        assert_same_shape(example[0], real[0], f"{path}[]", open_keys)


def _yaml(text: str) -> object:
    import yaml

    return yaml.safe_load(text)


def _lines(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def test_every_format_has_its_example() -> None:
    assert set(_examples()) == {
        "calibration", "models", "recipe", "truth", "frames.jsonl", "events.jsonl",
        "activities.json", "objects.json", "strings.jsonl", "results.mcap", "scores",
    }


def test_calibration_example_is_what_calibrate_writes(tmp_path: Path) -> None:
    from kitchenact_cli.calibration import load_calibration, save_calibration

    example = _yaml(_examples()["calibration"])
    # the shipped file is what `calibrate` wrote for the samples
    assert_same_shape(example, _yaml((ROOT / "calib/camera.yaml").read_text()))
    # saved again from what was loaded (no fit report then): only documented keys
    written = tmp_path / "camera.yaml"
    save_calibration(written, load_calibration(ROOT / "calib/camera.yaml"))
    saved = _yaml(written.read_text())
    assert set(saved) <= set(example) and set(saved["table"]) <= set(example["table"])


def test_models_example_is_what_enroll_writes(tmp_path: Path) -> None:
    from tests.scene import make_scene

    scene = make_scene(tmp_path, sessions=())
    models = tmp_path / "objects.yaml"
    done = CliRunner().invoke(app, ["enroll", str(scene["enroll"]), "--calib",
                                    str(scene["calib"]), "--out", str(models)])
    assert done.exit_code == 0, done.output
    real = _yaml(models.read_text())
    example = _yaml(_examples()["models"])
    # object names are data: compare the documented object with one that was enrolled
    documented = next(iter(example["objects"].values()))
    # written only when measured (the doc says so): the test scene's flat squares have
    # neither positions nor a height their views agree on
    for key in ("centre_height_mm", "centre_height_from", "height_mm", "height_spread_mm",
                "height_rough", "shadow_apart"):
        if key not in real["objects"][next(iter(real["objects"]))]:
            documented.pop(key)
    example["objects"] = {next(iter(real["objects"])): documented}
    assert_same_shape(example, real, open_keys=("objects",))


def test_recipe_example_loads_and_has_the_shipped_keys() -> None:
    from kitchenact_cli.activity.recipes import load_recipes

    example = _yaml(_examples()["recipe"])
    shipped = _yaml((ROOT / "recipes" / "coffee.yaml").read_text())
    assert_same_shape(example, {**shipped, "average_time": 1.0, "weights": {"milk": 1.0}},
                      open_keys=("weights",))
    folder = ROOT / "recipes"
    names = [r.name for r in load_recipes(folder)]
    assert "coffee" in names


def test_truth_example_is_what_synth_writes() -> None:
    real = _yaml((ROOT / "sample_videos/sessions/coffee.truth.yaml").read_text())
    assert_same_shape(_yaml(_examples()["truth"]), real, open_keys=("objects",))


@pytest.mark.parametrize("name", ["frames.jsonl", "events.jsonl"])
def test_results_lines_are_what_run_writes(run_results: Path, name: str) -> None:
    [example] = [json.loads(line) for line in _examples()[name].splitlines()]
    real = _lines(run_results / name)
    # the documented record against a written one of the same kind (an episode's frame)
    sample = next(r for r in real if r.get("episode") is not None) if name == "frames.jsonl" \
        else next(r for r in real if r["objects"])
    assert_same_shape(example, sample)


def test_activities_and_objects_are_what_run_writes(run_results: Path) -> None:
    for name in ("activities.json", "objects.json"):
        real = json.loads((run_results / name).read_text())
        assert_same_shape(json.loads(_examples()[name]), real)


def test_strings_example_is_what_functional_strings_writes(run_results: Path,
                                                           tmp_path: Path) -> None:
    out = tmp_path / "strings.jsonl"
    done = CliRunner().invoke(app, ["functional", "strings", str(run_results.parent),
                                    "--out", str(out)])
    assert done.exit_code == 0, done.output
    [example] = [json.loads(line) for line in _examples()["strings.jsonl"].splitlines()]
    for record in _lines(out):
        assert_same_shape(example, record)


def test_results_mcap_topics_are_the_documented_ones(run_results: Path) -> None:
    from mcap.reader import make_reader

    documented = set()
    for row in _examples()["results.mcap"].splitlines()[2:]:
        topic, schema, encoding = (cell.strip().strip("`") for cell in row.split("|")[1:4])
        documented.add((topic, schema, encoding))
    with (run_results / "results.mcap").open("rb") as stream:
        summary = make_reader(stream).get_summary()
    written = {(c.topic, summary.schemas[c.schema_id].name, c.message_encoding)
               for c in summary.channels.values()}
    assert written == documented
    with (run_results / "results.mcap").open("rb") as stream:
        _, _, first = next(make_reader(stream).iter_messages(topics=["/kitchenact/scores"]))
    assert_same_shape(json.loads(_examples()["scores"]), json.loads(first.data))
