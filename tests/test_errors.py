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

from kitchenact_cli.outputs import results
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


def said(result, *words: str) -> bool:
    """Whether the output holds every one of ``words`` (Rich wraps long lines anywhere,
    so whitespace is ignored on both sides)."""
    text = "".join(result.output.lower().split())
    missing = [w for w in words if "".join(w.lower().split()) not in text]
    assert not missing, (missing, result.output)
    return True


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


def _truth_file_missing(scene, tmp):
    (tmp / "res" / "coffee").mkdir(parents=True)
    (tmp / "res" / "coffee" / "events.jsonl").write_text("")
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
    ("unsupported-encoding", _bad_encoding, 2, ("yuv.mcap", "nv12", "not supported", "--topic")),
    ("zero-frames", _empty_images, 2, ("frames",)),
    ("start-after-end", _start_after_end, 2, ("short.mp4", "no colour frame", "--start")),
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
    ("truth-file-missing", _truth_file_missing, 2, ("none.truth.yaml", "no such truth file")),
]


@pytest.mark.parametrize(("build", "code", "words"), [c[1:] for c in CASES],
                         ids=[c[0] for c in CASES])
def test_bad_input_is_one_clear_line(scene, tmp_path, build, code, words) -> None:
    result = invoke(build(scene, tmp_path))
    assert result.exit_code == code, result.output
    assert said(result, *words)


def _lines(path: Path) -> int:
    return sum(1 for _ in results.read_jsonl(path))


def _chunked_mcap(tmp: Path) -> tuple[Path, bytes, list]:
    """A 40-frame 64x48 ROS 1 MCAP in 20 small chunks; its bytes and chunk indexes."""
    from mcap.reader import make_reader

    path = mf.write_ros1_mcap(tmp / "chunks.mcap", mf.session_items(mf.make_frames(40, SMALL)),
                              chunk_size=4000)
    with path.open("rb") as stream:
        chunks = make_reader(stream).get_summary().chunk_indexes
    return path, path.read_bytes(), chunks


def test_truncated_mcap_keeps_the_frames_before_the_cut(scene, tmp_path) -> None:
    _, data, _ = _chunked_mcap(tmp_path)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    result = invoke(run_args(scene, tmp_path / "out", cut, calib=scene["calib_small"]))
    assert result.exit_code == 0, result.output
    assert said(result, "cut.mcap", "cut short or damaged")
    frames = _lines(tmp_path / "out" / "cut" / "frames.jsonl")
    assert 10 <= frames < 40


def test_corrupt_chunk_in_the_middle_reads_on_after_it(scene, tmp_path) -> None:
    _, data, chunks = _chunked_mcap(tmp_path)
    bad = bytearray(data)
    middle = chunks[len(chunks) // 2].chunk_start_offset + 60  # inside the compressed data
    bad[middle:middle + 40] = b"\xff" * 40
    path = tmp_path / "chunk.mcap"
    path.write_bytes(bytes(bad))
    result = invoke(run_args(scene, tmp_path / "out", path, calib=scene["calib_small"]))
    assert result.exit_code == 0, result.output
    assert said(result, "chunk.mcap", "damaged chunk")
    # one chunk holds two frames: the frames before it and every frame after it are read
    assert _lines(tmp_path / "out" / "chunk" / "frames.jsonl") == 38


def test_video_that_stops_decoding_keeps_the_frames_before(scene, tmp_path) -> None:
    capture = cv2.VideoCapture(str(scene["short"]))
    path = tmp_path / "mjpg.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 15, (320, 240))
    count = 0
    while (image := capture.read()[1]) is not None:
        writer.write(image)
        count += 1
    writer.release()
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    result = invoke(run_args(scene, tmp_path / "out", path))
    assert result.exit_code == 0, result.output
    assert said(result, "mjpg.avi", "stopped decoding at frame")
    assert 20 < _lines(tmp_path / "out" / "mjpg" / "frames.jsonl") < count


def test_batch_with_a_failed_session_exits_1_and_keeps_the_good_one(scene, tmp_path) -> None:
    result = invoke(run_args(scene, tmp_path / "out", scene["short"], tmp_path / "gone.mp4"))
    assert result.exit_code == 1, result.output
    assert said(result, "gone.mp4: no such file", "1 of 2 sessions failed")
    assert results.read_json(tmp_path / "out" / "short" / "activities.json")["frames"] > 0


class _FullDisk:
    """A text file whose writes fail with ENOSPC after ``room`` lines."""

    def __init__(self, handle, room: int) -> None:
        self.handle, self.room = handle, room

    def write(self, text: str) -> int:
        if self.room <= 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        self.room -= 1
        return self.handle.write(text)

    def flush(self) -> None:
        self.handle.flush()

    def close(self) -> None:
        self.handle.close()


def test_disk_full_names_the_file_and_keeps_finished_sessions(scene, tmp_path,
                                                              monkeypatch) -> None:
    second = tmp_path / "second.mp4"
    second.write_bytes(scene["short"].read_bytes())
    enter = results.JsonlWriter.__enter__

    def filling(self):
        enter(self)
        if self.path.parent.name == "second":
            self._handle = _FullDisk(self._handle, room=30)
        return self

    monkeypatch.setattr(results.JsonlWriter, "__enter__", filling)
    result = invoke(run_args(scene, tmp_path / "out", scene["short"], second))
    assert result.exit_code == 1, result.output
    assert said(result, "second/frames.jsonl: the disk is full", "--resume")
    assert results.read_json(tmp_path / "out" / "short" / "activities.json")["frames"] > 0
    # the lines written before the disk filled are whole, and kept aside in .partial: no
    # folder of that session's name looks like results
    assert _lines(tmp_path / "out" / ".partial" / "second" / "frames.jsonl") == 30
    assert not (tmp_path / "out" / "second").exists()


def test_disk_full_in_an_atomic_write_keeps_the_old_file(tmp_path, monkeypatch) -> None:
    path = tmp_path / "activities.json"
    results.write_json_atomic(path, {"old": True})
    real_fdopen = os.fdopen

    class Full:
        def __init__(self, handle):
            self.handle = handle

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.handle.close()

        def write(self, data):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(results.os, "fdopen", lambda fd, mode: Full(real_fdopen(fd, mode)))
    with pytest.raises(results.OutputError, match="activities.json: the disk is full"):
        results.write_json_atomic(path, {"new": True})
    assert results.read_json(path) == {"old": True}
    assert [p.name for p in tmp_path.iterdir()] == ["activities.json"]  # no temp file left


def test_debug_shows_the_traceback(tmp_path) -> None:
    import subprocess
    import sys

    done = subprocess.run(
        [sys.executable, "-m", "kitchenact_cli", "--debug", "info", str(tmp_path / "no.mcap")],
        capture_output=True, text=True, timeout=60,
    )
    assert done.returncode != 0
    assert "Traceback" in done.stderr and "SourceError" in done.stderr


def test_ctrl_c_keeps_finished_sessions_and_resume_finishes(scene, tmp_path,
                                                            monkeypatch) -> None:
    from kitchenact_cli.cli import run as run_cli

    names = ["one", "two", "three"]
    for name in names:
        (tmp_path / f"{name}.mp4").write_bytes(scene["short"].read_bytes())
    real = run_cli.run_session

    def interrupted(path, *args, **kwargs):
        if path.stem == "two":
            raise KeyboardInterrupt
        return real(path, *args, **kwargs)

    monkeypatch.setattr(run_cli, "run_session", interrupted)
    args = run_args(scene, tmp_path / "out", *(tmp_path / f"{n}.mp4" for n in names))
    result = invoke(args)
    assert result.exit_code == 130, result.output
    assert said(result, "1 of 3 sessions finished", "not done: two.mp4, three.mp4", "--resume")
    done = tmp_path / "out" / "one" / "activities.json"
    stamp = done.stat().st_mtime_ns
    assert results.read_json(done)["frames"] > 0

    monkeypatch.setattr(run_cli, "run_session", real)
    result = invoke([*args, "--resume"])
    assert result.exit_code == 0, result.output
    assert "kept" in result.output
    assert done.stat().st_mtime_ns == stamp  # not analysed again
    for name in ("two", "three"):
        assert (tmp_path / "out" / name / "activities.json").is_file()


def test_resume_redoes_a_session_newer_than_its_results(scene, tmp_path) -> None:
    session = tmp_path / "s.mp4"
    session.write_bytes(scene["short"].read_bytes())
    args = [*run_args(scene, tmp_path / "out", session), "--resume"]
    assert invoke(args).exit_code == 0
    done = tmp_path / "out" / "s" / "activities.json"
    os.utime(session, ns=(done.stat().st_mtime_ns + 10**9,) * 2)  # the recording changed
    stamp = done.stat().st_mtime_ns
    result = invoke(args)
    assert result.exit_code == 0 and "kept" not in result.output
    assert done.stat().st_mtime_ns > stamp


def test_paths_with_spaces_and_accents_and_nothing_outside_out(scene, tmp_path,
                                                              monkeypatch) -> None:
    folder = tmp_path / "é s"
    folder.mkdir()
    session = folder / "x.mp4"
    session.write_bytes(scene["short"].read_bytes())
    monkeypatch.chdir(tmp_path)  # a stray relative write would land here
    before = {p for p in tmp_path.rglob("*")}
    out = tmp_path / "résultats du jour"
    result = invoke(run_args(scene, out, session))
    assert result.exit_code == 0, result.output
    written = {p for p in tmp_path.rglob("*")} - before
    assert written and all(p == out or out in p.parents for p in written), written
    assert {p.name for p in (out / "x").iterdir()} >= {
        "frames.jsonl", "events.jsonl", "activities.json", "activity.png"}


def test_truth_of_another_session_is_named(scene, tmp_path) -> None:
    out = tmp_path / "out"
    assert invoke(run_args(scene, out, scene["short"])).exit_code == 0
    truth = tmp_path / "other.truth.yaml"
    # another session's truth: a sample's, of as many frames as each case needs
    sample = yaml.safe_load((Path(__file__).parents[1] / "sample_videos" / "sessions"
                             / "coffee.truth.yaml").read_text())
    truth.write_text(yaml.safe_dump({**sample, "frames": 999}))
    result = invoke(["evaluate", str(out / "short"), str(truth)])
    # fewer frames analysed than the truth has: a time range or a cut recording, a warning
    assert result.exit_code == 0, result.output
    assert said(result, "126 frames analysed", "other.truth.yaml has 999", "wrong truth file")
    # more frames analysed than the truth has: surely another session's truth
    truth.write_text(yaml.safe_dump({**sample, "frames": 50}))
    result = invoke(["evaluate", str(out / "short"), str(truth)])
    assert result.exit_code == 2, result.output
    assert said(result, "the truth has 50 frames", "analysed 126", "belongs to another session")
    assert "Traceback" not in result.output
