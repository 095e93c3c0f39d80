"""The catalogue of bad inputs (docs/errors.md): each one line, its exit code, no traceback.

Every case builds its bad input in ``tmp_path`` from one small generated scene (enrolled
once per module), drives the CLI with typer's ``CliRunner`` and checks the exit code, the
words of the one line the user sees, and that no traceback leaked.
"""

from __future__ import annotations

import errno
import os
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from kitchenact_cli import results
from kitchenact_cli.calibration import load_calibration, save_calibration
from kitchenact_cli.cli import app
from tests import mcap_fixtures as mf
from tests.scene import SHORT, enroll, make_scene

SMALL = (64, 48)  # size (w, h) of the generated MCAP sessions


@pytest.fixture(scope="module")
def scene(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A scene with one short session, its models and a calibration for the MCAP size."""
    root = tmp_path_factory.mktemp("scene")
    paths = make_scene(root, sessions=(("short", SHORT),))
    paths["models"] = enroll(paths)
    small = load_calibration(paths["calib"])
    scale = SMALL[0] / small.size[0]
    from dataclasses import replace

    small = replace(
        small, K=np.diag([scale, scale, 1.0]) @ small.K, size=SMALL,
        homography=small.homography @ np.diag([1 / scale, 1 / scale, 1.0]),
    )
    paths["calib_small"] = save_calibration(root / "small.yaml", small) or root / "small.yaml"
    paths["mcap"] = mf.write_ros1_session(root / "small.mcap", mf.make_frames(40, SMALL))
    return paths


def run_args(scene: dict[str, Path], out: Path, *sessions: Path | str,
             calib: Path | None = None) -> list[str]:
    return [
        "run", *map(str, sessions), "--calib", str(calib or scene["calib"]),
        "--models", str(scene["models"]), "--recipes", str(scene["recipes"]),
        "--out", str(out),
    ]


def invoke(args: list[str]):
    result = CliRunner().invoke(app, args)
    output = result.output
    assert "Traceback" not in output, output
    if result.exit_code not in (0, 1, 2, 130):
        raise AssertionError((result.exit_code, output, result.exception))
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise AssertionError((output, result.exception))
    return result


def _calib_text(scene: dict[str, Path], edit: Callable[[dict], None], tmp: Path) -> Path:
    data = yaml.safe_load(scene["calib"].read_text())
    edit(data)
    path = tmp / "bad_calib.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _recipes(tmp: Path, files: dict[str, str]) -> Path:
    folder = tmp / "recipes"
    folder.mkdir()
    for name, text in files.items():
        (folder / name).write_text(text)
    return folder


def _with_recipes(scene, tmp, files):
    args = run_args(scene, tmp / "out", scene["short"])
    args[args.index("--recipes") + 1] = str(_recipes(tmp, files))
    return args


def _with_config(scene, tmp, text):
    (tmp / "config.yaml").write_text(text)
    return [*run_args(scene, tmp / "out", scene["short"]), "--config", str(tmp / "config.yaml")]


def _with_models(scene, tmp, text):
    (tmp / "objects.yaml").write_text(text)
    args = run_args(scene, tmp / "out", scene["short"])
    args[args.index("--models") + 1] = str(tmp / "objects.yaml")
    return args


def _no_image_topic(scene, tmp):
    items = [("/tf", mf.START_NS + i * 66_000_000,
              mf.hand_transforms(mf.START_NS + i * 66_000_000, {"left_hand": (0.0, 0.0, 1.0)}))
             for i in range(5)]
    path = mf.WRITERS["ros1"](tmp / "tf_only.mcap", items)
    return run_args(scene, tmp / "out", path, calib=scene["calib_small"])


def _bad_encoding(scene, tmp):
    stamps = [mf.START_NS + i * 66_000_000 for i in range(3)]
    items = [(mf.IMAGE_TOPIC_RAW, t, mf.ImageMsg(
        stamp_ns=t, frame_id=mf.CAMERA_FRAME, data=bytes(64 * 48 * 2),
        encoding="nv12", width=64, height=48, step=128)) for t in stamps]
    path = mf.WRITERS["ros1"](tmp / "yuv.mcap", items)
    return run_args(scene, tmp / "out", path, calib=scene["calib_small"])


def _garbage(name):
    def build(scene, tmp):
        rng = np.random.default_rng(3)
        (tmp / name).write_bytes(rng.integers(0, 256, 4000, dtype=np.uint8).tobytes())
        return run_args(scene, tmp / "out", tmp / name)
    return build


def _empty_images(scene, tmp):
    (tmp / "frames").mkdir()
    return run_args(scene, tmp / "out", tmp / "frames")


def _start_after_end(scene, tmp):
    return [*run_args(scene, tmp / "out", scene["short"]), "--start", "100"]


def _enroll_no_background(scene, tmp):
    folder = tmp / "enroll"
    (folder / "red").mkdir(parents=True)
    src = scene["enroll"] / "red" / "view_1.png"
    (folder / "red" / "view_1.png").write_bytes(src.read_bytes())
    return ["enroll", str(folder), "--out", str(tmp / "m.yaml")]


def _enroll_no_view(scene, tmp):
    folder = tmp / "enroll"
    (folder / "red").mkdir(parents=True)
    (folder / "empty").mkdir()
    for name in ("background.png", "red/view_1.png"):
        (folder / name).write_bytes((scene["enroll"] / name).read_bytes())
    return ["enroll", str(folder), "--out", str(tmp / "m.yaml")]


def _enroll_view_is_background(scene, tmp):
    folder = tmp / "enroll"
    (folder / "ghost").mkdir(parents=True)
    background = (scene["enroll"] / "background.png").read_bytes()
    (folder / "background.png").write_bytes(background)
    (folder / "ghost" / "view_1.png").write_bytes(background)
    return ["enroll", str(folder), "--out", str(tmp / "m.yaml")]


def _out_is_file(scene, tmp):
    (tmp / "taken").write_text("a file, not a folder")
    return run_args(scene, tmp / "taken", scene["short"])


def _truncated_models(scene, tmp):
    text = scene["models"].read_text()
    return _with_models(scene, tmp, text[: len(text) // 2] + "\n  - [1, 2,\n")


def _size_mismatch(scene, tmp):
    return run_args(scene, tmp / "out", scene["mcap"])


def _calib_dir(scene, tmp):
    return run_args(scene, tmp / "out", scene["short"], calib=tmp)


def _missing_calib(scene, tmp):
    return run_args(scene, tmp / "out", scene["short"], calib=tmp / "none.yaml")


def _missing_models(scene, tmp):
    args = run_args(scene, tmp / "out", scene["short"])
    args[args.index("--models") + 1] = str(tmp / "none.yaml")
    return args


def _bad_topic(scene, tmp):
    return [*run_args(scene, tmp / "out", scene["mcap"], calib=scene["calib_small"]),
            "--topic", "/no/such/topic"]


def _calib_nan(scene, tmp):
    def edit(data):
        data["camera_matrix"]["data"][0] = float("nan")
    return run_args(scene, tmp / "out", scene["short"], calib=_calib_text(scene, edit, tmp))


def _calib_singular(scene, tmp):
    def edit(data):
        data["table"]["homography"]["data"] = [1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0, 0.0, 1.0]
    return run_args(scene, tmp / "out", scene["short"], calib=_calib_text(scene, edit, tmp))


def _calib_missing_key(scene, tmp):
    return run_args(scene, tmp / "out", scene["short"],
                    calib=_calib_text(scene, lambda d: d.pop("camera_matrix"), tmp))


def _heights_bad(scene, tmp):
    (tmp / "heights.yaml").write_text("red: -4\n")
    return [*run_args(scene, tmp / "out", scene["short"]), "--heights", str(tmp / "heights.yaml")]


def _background_bad(scene, tmp):
    (tmp / "bg.png").write_bytes(b"not a png")
    return [*run_args(scene, tmp / "out", scene["short"]), "--background", str(tmp / "bg.png")]


def _jobs_zero(scene, tmp):
    return [*run_args(scene, tmp / "out", scene["short"]), "--jobs", "0"]


def _truth_missing(scene, tmp):
    (tmp / "res").mkdir()
    return ["evaluate", str(tmp / "res"), str(tmp / "none.truth.yaml")]


RECIPE = "name: {name}\ningredients: [red]\nutensils: [blue]\n"

# id, builder(scene, tmp) -> argv, exit code, words of the one line (lower case)
CASES: list[tuple[str, Callable[..., list[str]], int, tuple[str, ...]]] = [
    ("missing-session", lambda s, t: run_args(s, t / "out", t / "nope.mp4"), 2,
     ("nope.mp4", "no such file")),
    ("unknown-suffix", _garbage("notes.txt"), 2, ("notes.txt", "unknown recording type")),
    ("mcap-not-a-recording", _garbage("noise.mcap"), 2, ("noise.mcap", "not an mcap")),
    ("video-not-a-recording", _garbage("noise.mp4"), 2, ("noise.mp4", "cannot")),
    ("calib-is-a-directory", _calib_dir, 2, ("is a directory",)),
    ("calib-missing", _missing_calib, 2, ("none.yaml",)),
    ("models-missing", _missing_models, 2, ("none.yaml",)),
    ("mcap-no-image-topic", _no_image_topic, 2, ("tf_only.mcap", "image")),
    ("topic-not-in-file", _bad_topic, 2, ("/no/such/topic",)),
    ("unsupported-encoding", _bad_encoding, 2, ("nv12", "not supported")),
    ("zero-frames", _empty_images, 2, ("frames",)),
    ("start-after-end", _start_after_end, 2, ("short.mp4",)),
    ("size-mismatch", _size_mismatch, 2, ("64x48", "320x240", "calibrat")),
    ("calib-nan", _calib_nan, 2, ("bad_calib.yaml", "camera_matrix", "nan")),
    ("calib-singular-homography", _calib_singular, 2, ("bad_calib.yaml", "singular")),
    ("calib-missing-key", _calib_missing_key, 2, ("bad_calib.yaml", "camera_matrix")),
    ("model-other-bins", lambda s, t: _with_config(s, t, "histogram:\n  bins: 12\n"), 2,
     ("objects.yaml", "bins")),
    ("model-corrupt", _truncated_models, 2, ("objects.yaml", "yaml")),
    ("model-not-models", lambda s, t: _with_models(s, t, "- 1\n- 2\n"), 2,
     ("objects.yaml", "object-model")),
    ("recipe-yaml-syntax", lambda s, t: _with_recipes(s, t, {
        "bad.yaml": "name: bad\ningredients: [red\nutensils: [blue]\n"}), 2,
     ("bad.yaml", "line", "yaml")),
    ("recipe-unknown-key", lambda s, t: _with_recipes(s, t, {
        "r.yaml": RECIPE.format(name="r") + "ingredeints: [green]\n"}), 2,
     ("r.yaml", "ingredeints")),
    ("recipe-empty-ingredients", lambda s, t: _with_recipes(s, t, {
        "r.yaml": "name: r\ningredients: []\n"}), 2, ("r.yaml", "empty ingredient")),
    ("recipe-duplicate-name", lambda s, t: _with_recipes(s, t, {
        "a.yaml": RECIPE.format(name="tea"), "b.yaml": RECIPE.format(name="tea")}), 2,
     ("a.yaml", "b.yaml", "tea")),
    ("config-wrong-type", lambda s, t: _with_config(s, t, "motion:\n  width: wide\n"), 2,
     ("motion.width", "integer")),
    ("config-out-of-range", lambda s, t: _with_config(s, t, "histogram:\n  bins: 500\n"), 2,
     ("histogram.bins", "500", "range")),
    ("config-unknown-key", lambda s, t: _with_config(s, t, "motoin:\n  width: 100\n"), 2,
     ("motoin",)),
    ("heights-negative", _heights_bad, 2, ("heights.yaml", ">= 0")),
    ("background-unreadable", _background_bad, 2, ("bg.png", "--background")),
    ("out-is-a-file", _out_is_file, 2, ("taken", "--out")),
    ("enroll-no-background", _enroll_no_background, 2, ("background",)),
    ("enroll-object-without-view", _enroll_no_view, 2, ("empty",)),
    ("enroll-view-like-background", _enroll_view_is_background, 2, ("view_1.png",)),
    ("jobs-zero", _jobs_zero, 2, ("--jobs",)),
    ("truth-missing", _truth_missing, 2, ("res",)),
]


@pytest.mark.parametrize(("build", "code", "words"), [c[1:] for c in CASES],
                         ids=[c[0] for c in CASES])
def test_bad_input_is_one_clear_line(scene, tmp_path, build, code, words) -> None:
    result = invoke(build(scene, tmp_path))
    assert result.exit_code == code, result.output
    text = " ".join(result.output.lower().split())
    for word in words:
        assert word.lower() in text, (word, result.output)
