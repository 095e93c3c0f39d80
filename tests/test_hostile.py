"""The hostile-input catalogue, second round (docs/errors.md, rows 48 on).

Each case builds what a hostile but realistic user hands over (a PNG copied to a YAML
name, random bytes after a JSON Lines file, NaN in a config, an alias bomb, a label file
with 0 fps...), drives the CLI and checks: one line naming the file and what to do, exit 2
(or a warning and the rest of the work), no traceback.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
import pytest

from tests.test_errors import invoke, run_args, said, scene  # noqa: F401 (fixture)
from tests.test_user_files import alias_bomb
from tests.truth_files import write_truth

PNG = cv2.imencode(".png", np.full((8, 8, 3), 200, np.uint8))[1].tobytes()


@pytest.fixture(scope="module")
def results(scene, tmp_path_factory) -> Path:  # noqa: F811
    """One analysed session (``out/short``) the result readers are fed with."""
    out = tmp_path_factory.mktemp("results") / "out"
    assert invoke(run_args(scene, out, scene["short"])).exit_code == 0
    return out


def _png_as(name: str, option: str) -> Callable[..., list[str]]:
    def build(paths, tmp):
        (tmp / name).write_bytes(PNG)
        return [*run_args(paths, tmp / "out", paths["short"]), option, str(tmp / name)]
    return build


def _png_as_calib(paths, tmp):
    (tmp / "camera.yaml").write_bytes(PNG)
    return run_args(paths, tmp / "out", paths["short"], calib=tmp / "camera.yaml")


def _png_as_recipe(paths, tmp):
    (tmp / "recipes").mkdir()
    (tmp / "recipes" / "tea.yaml").write_bytes(PNG)
    args = run_args(paths, tmp / "out", paths["short"])
    args[args.index("--recipes") + 1] = str(tmp / "recipes")
    return args


def _png_as_positions(paths, tmp):
    (tmp / "positions.yaml").write_bytes(PNG)
    return ["enroll", str(paths["enroll"]), "--out", str(tmp / "m.yaml"), "--calib",
            str(paths["calib"]), "--positions", str(tmp / "positions.yaml")]


def _bomb_positions(paths, tmp):
    (tmp / "positions.yaml").write_text(alias_bomb())
    return ["enroll", str(paths["enroll"]), "--out", str(tmp / "m.yaml"), "--calib",
            str(paths["calib"]), "--positions", str(tmp / "positions.yaml")]


def _config(text: str) -> Callable[..., list[str]]:
    def build(paths, tmp):
        (tmp / "config.yaml").write_text(text)
        return [*run_args(paths, tmp / "out", paths["short"]), "--config", str(tmp / "config.yaml")]
    return build


def _bomb_recipe(paths, tmp):
    (tmp / "recipes").mkdir()
    (tmp / "recipes" / "r.yaml").write_text(alias_bomb() + "name: *l8\ningredients: [red]\n")
    args = run_args(paths, tmp / "out", paths["short"])
    args[args.index("--recipes") + 1] = str(tmp / "recipes")
    return args


def _recipe(text: str) -> Callable[..., list[str]]:
    def build(paths, tmp):
        (tmp / "recipes").mkdir()
        (tmp / "recipes" / "r.yaml").write_text(text)
        args = run_args(paths, tmp / "out", paths["short"])
        args[args.index("--recipes") + 1] = str(tmp / "recipes")
        return args
    return build


def _heights(text: str) -> Callable[..., list[str]]:
    def build(paths, tmp):
        (tmp / "heights.yaml").write_text(text)
        return [*run_args(paths, tmp / "out", paths["short"]), "--heights",
                str(tmp / "heights.yaml")]
    return build


def _options(*extra: str) -> Callable[..., list[str]]:
    def build(paths, tmp):
        return [*run_args(paths, tmp / "out", paths["short"]), *extra]
    return build


def _image_folder_fps(fps: str) -> Callable[..., list[str]]:
    def build(paths, tmp):
        (tmp / "frames").mkdir()
        cv2.imwrite(str(tmp / "frames" / "0001.png"), np.zeros((240, 320, 3), np.uint8))
        return [*run_args(paths, tmp / "out", tmp / "frames"), "--fps", fps]
    return build


def _breakfast(header: str, lines: str) -> Callable[..., list[str]]:
    def build(paths, tmp):
        (tmp / "bf" / "segments").mkdir(parents=True)
        (tmp / "bf" / "segments" / "P03_coffee.txt").write_text(header + lines)
        return ["import", "breakfast", str(tmp / "bf"), "--out", str(tmp / "out")]
    return build


def _breakfast_binary(paths, tmp):
    (tmp / "bf" / "segments").mkdir(parents=True)
    (tmp / "bf" / "segments" / "P03_coffee.txt").write_bytes(PNG)
    return ["import", "breakfast", str(tmp / "bf"), "--out", str(tmp / "out")]


def _breakfast_mapping_binary(paths, tmp):
    build = _breakfast("", "1 10 SIL\n11 30 pour_coffee\n")
    args = build(paths, tmp)
    (tmp / "mapping.yaml").write_bytes(PNG)
    return [*args, "--mapping", str(tmp / "mapping.yaml")]


# id, builder(scene, tmp) -> argv, exit code, words of the one line (lower case)
CASES: list[tuple[str, Callable[..., list[str]], int, tuple[str, ...]]] = [
    ("png-as-config", _png_as("config.yaml", "--config"), 2, ("config.yaml", "png image")),
    ("png-as-calib", _png_as_calib, 2, ("camera.yaml", "png image", "calibration")),
    ("png-as-heights", _png_as("heights.yaml", "--heights"), 2, ("heights.yaml", "png image")),
    ("png-as-truth", _png_as("s.truth.yaml", "--truth"), 2, ("s.truth.yaml", "png image")),
    ("png-as-recipe", _png_as_recipe, 2, ("tea.yaml", "png image", "recipe")),
    ("png-as-positions", _png_as_positions, 2, ("positions.yaml", "png image")),
    ("png-as-breakfast-segments", _breakfast_binary, 2, ("p03_coffee.txt", "png image")),
    ("png-as-breakfast-mapping", _breakfast_mapping_binary, 2, ("mapping.yaml", "png image")),
    ("start-after-end", _options("--start", "20", "--end", "5"), 2, ("--end", "before")),
    ("start-negative", _options("--start", "-3"), 2, ("--start",)),
    ("end-nan", _options("--end", "nan"), 2, ("--end",)),
    ("fps-zero", _image_folder_fps("0"), 2, ("--fps",)),
    ("fps-negative", _image_folder_fps("-15"), 2, ("--fps",)),
    ("fps-nan", _image_folder_fps("nan"), 2, ("--fps",)),
    ("config-nan-episode-gap", _config("activity:\n  episode_gap: .nan\n"), 2,
     ("activity.episode_gap", "finite")),
    ("config-nan-moving-fraction", _config("motion:\n  moving_fraction: .nan\n"), 2,
     ("motion.moving_fraction", "finite")),
    ("config-inf", _config("recognition:\n  unknown_distance: .inf\n"), 2,
     ("recognition.unknown_distance", "finite")),
    ("config-alias-bomb", _config("motion: &m\n  width: 160\n" + alias_bomb()), 2,
     ("config.yaml", "alias bomb")),
    ("config-long-value", _config("motion:\n  width: '" + "w" * 100_000 + "'\n"), 2,
     ("motion.width", "integer", "...")),
    ("recipe-alias-bomb", _bomb_recipe, 2, ("r.yaml", "alias bomb")),
    ("positions-alias-bomb", _bomb_positions, 2, ("positions.yaml", "alias bomb")),
    ("recipe-nan-weight", _recipe("name: r\ningredients: [red]\nweights: {red: .nan}\n"), 2,
     ("r.yaml", "weight of 'red'", ">= 0")),
    ("recipe-inf-time", _recipe("name: r\ningredients: [red]\naverage_time: .inf\n"), 2,
     ("r.yaml", "average_time", "positive")),
    ("heights-nan", _heights("red: .nan\n"), 2, ("heights.yaml", ">= 0", "red")),
    ("breakfast-zero-fps", _breakfast("# 0 fps\n", "1 10 SIL\n"), 2,
     ("p03_coffee.txt", "line 1", "'0' fps", "frame rate")),
    ("breakfast-dots-fps", _breakfast("# ... fps\n", "1 10 SIL\n"), 2,
     ("p03_coffee.txt", "line 1", "'...' fps")),
    ("breakfast-huge-frame", _breakfast("", "1 10 SIL\n11 99999999999 pour_coffee\n"), 2,
     ("p03_coffee.txt", "line 2", "99999999999", "outside any recording")),
]


@pytest.mark.parametrize(("build", "code", "words"), [c[1:] for c in CASES],
                         ids=[c[0] for c in CASES])
def test_hostile_input_is_one_clear_line(scene, tmp_path, build, code, words) -> None:  # noqa: F811
    result = invoke(build(scene, tmp_path))
    assert result.exit_code == code, result.output
    assert said(result, *words)
    if code == 2:
        assert result.output.lower().count("error") <= 2, result.output  # one line


@pytest.mark.parametrize("command", ["evaluate", "tune"])
def test_a_png_as_truth_is_one_line(results, tmp_path, command) -> None:
    truth = tmp_path / "truth.yaml"
    truth.write_bytes(PNG)
    argv = {"evaluate": ["evaluate", str(results / "short"), str(truth)],
            "tune": ["tune", str(results), "--truth", str(truth), "--out",
                     str(tmp_path / "t.yaml")]}[command]
    result = invoke(argv)
    assert result.exit_code == 2, result.output
    assert said(result, "truth.yaml", "png image, not a truth file")


@pytest.mark.parametrize("command", ["evaluate", "rescore", "report"])
def test_events_with_random_bytes_appended_name_the_line(results, tmp_path, command) -> None:
    import shutil

    session = tmp_path / "out" / "short"
    shutil.copytree(results / "short", session)
    events = session / "events.jsonl"
    lines = events.read_bytes().count(b"\n")
    with events.open("ab") as handle:
        handle.write(np.random.default_rng(5).integers(0, 256, 300, np.uint8).tobytes()
                     .replace(b"\n", b"") + b"\n" + b"\x00\xff")
    truth = write_truth(tmp_path / "short.truth.yaml", 126)  # whole: the events are at fault
    argv = {"evaluate": ["evaluate", str(session), str(truth)],
            "rescore": ["rescore", str(session), "--out", str(tmp_path / "re")],
            "report": ["report", str(tmp_path / "out")]}[command]
    result = invoke(argv)
    assert result.exit_code in (1, 2), result.output
    assert said(result, "events.jsonl", f"line {lines + 1}", "not a json line")
