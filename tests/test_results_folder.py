"""A results folder never lies: complete only when all of its files are (issue 36).

Each session is written in ``--out/.partial/<name>`` and moved into place whole, with
``complete.json`` (the recording's size and time, the settings' digest) written last;
``--resume`` keeps a folder only when that marker matches. A lock on ``--out`` keeps a
second run out; two recordings of one name get two folders. Also the batch's error paths:
one failed session is its line alone, ``--debug`` shows each session's traceback, and a
bug in one session does not end the batch.
"""

from __future__ import annotations

from pathlib import Path

from typer.testing import CliRunner

from kitchenact_cli.cli import app
from kitchenact_cli.outputs import results
from kitchenact_cli.run import session as session_module
from tests.test_errors import invoke, run_args, said, scene  # noqa: F401 (fixture)


def _copy(scene_paths: dict[str, Path], tmp: Path, *names: str) -> list[Path]:
    paths = []
    for name in names:
        path = tmp / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(scene_paths["short"].read_bytes())
        paths.append(path)
    return paths


def test_a_crash_before_the_plot_leaves_no_folder_and_resume_redoes_it(
        scene, tmp_path, monkeypatch) -> None:  # noqa: F811
    (session,) = _copy(scene, tmp_path, "s.mp4")
    args = [*run_args(scene, tmp_path / "out", session), "--resume"]

    def broken_plot(*args, **kwargs):
        raise MemoryError("plot")  # any crash after activities.json

    # run_session imports the plot when it draws (matplotlib loads only then)
    monkeypatch.setattr("kitchenact_cli.outputs.plot.plot_activity", broken_plot)
    result = CliRunner().invoke(app, args)
    assert result.exit_code != 0
    assert not (tmp_path / "out" / "s").exists()  # nothing that looks like results
    assert (tmp_path / "out" / ".partial" / "s" / "activities.json").is_file()
    monkeypatch.undo()
    result = invoke(args)
    assert result.exit_code == 0 and "kept" not in result.output, result.output
    folder = tmp_path / "out" / "s"
    assert {p.name for p in folder.iterdir()} >= {
        "frames.jsonl", "events.jsonl", "activities.json", "activity.png", "complete.json"}
    assert not (tmp_path / "out" / ".partial").exists()


def test_an_interrupted_rerun_keeps_the_old_folder_whole(
        scene, tmp_path, monkeypatch) -> None:  # noqa: F811
    (session,) = _copy(scene, tmp_path, "s.mp4")
    args = run_args(scene, tmp_path / "out", session)
    assert invoke(args).exit_code == 0
    folder = tmp_path / "out" / "s"
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    real = results.JsonlWriter.write

    def interrupted(self, record):
        if self.count == 20:
            raise KeyboardInterrupt
        return real(self, record)

    monkeypatch.setattr(results.JsonlWriter, "write", interrupted)
    assert invoke(args).exit_code == 130
    monkeypatch.undo()
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before  # no mixture
    result = invoke([*args, "--resume"])
    assert result.exit_code == 0 and "kept" in result.output, result.output


def test_resume_redoes_a_session_made_with_other_settings(scene, tmp_path) -> None:  # noqa: F811
    (session,) = _copy(scene, tmp_path, "s.mp4")
    args = [*run_args(scene, tmp_path / "out", session), "--resume"]
    assert invoke(args).exit_code == 0
    assert "kept" in invoke(args).output
    (tmp_path / "config.yaml").write_text("activity:\n  episode_gap: 30\n")
    result = invoke([*args, "--config", str(tmp_path / "config.yaml")])
    assert result.exit_code == 0 and "kept" not in result.output, result.output


def test_a_folder_without_its_marker_is_not_complete(scene, tmp_path) -> None:  # noqa: F811
    (session,) = _copy(scene, tmp_path, "s.mp4")
    args = [*run_args(scene, tmp_path / "out", session), "--resume"]
    assert invoke(args).exit_code == 0
    (tmp_path / "out" / "s" / "complete.json").unlink()  # as an older version left it
    assert "kept" not in invoke(args).output


def test_a_second_run_into_a_locked_out_is_refused(scene, tmp_path) -> None:  # noqa: F811
    (session,) = _copy(scene, tmp_path, "s.mp4")
    out = tmp_path / "out"
    out.mkdir()
    with session_module.lock_folder(out):  # a run in progress (same process: flock is
        # per open file, so this holds against the CLI's own open)
        result = invoke(run_args(scene, out, session))
    assert result.exit_code == 2, result.output
    assert said(result, "another kitchenact run", "--out")
    assert not (out / "s").exists()
    assert invoke(run_args(scene, out, session)).exit_code == 0  # let go when it ended


def test_two_sessions_of_one_name_get_two_folders(scene, tmp_path) -> None:  # noqa: F811
    first, second = _copy(scene, tmp_path, "a/juice.mp4", "b/juice.mp4")
    result = invoke(run_args(scene, tmp_path / "out", first, second))
    assert result.exit_code == 0, result.output
    folders = sorted(p.name for p in (tmp_path / "out").iterdir() if not p.name.startswith("."))
    assert folders == ["juice_mp4", "juice_mp4_2"]
    pairs = session_module.session_dirs([first, second, first], tmp_path)
    assert [t.name for _, t in pairs] == ["juice_mp4", "juice_mp4_2"]  # named twice: once


def test_one_failed_session_is_its_line_alone(scene, tmp_path) -> None:  # noqa: F811
    result = invoke(run_args(scene, tmp_path / "out", tmp_path / "nope.mp4"))
    assert result.exit_code == 2
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:"), result.output  # no table


def test_debug_shows_the_traceback_of_each_failed_session(scene, tmp_path) -> None:  # noqa: F811
    args = ["--debug", *run_args(scene, tmp_path / "out", scene["short"], tmp_path / "nope.mp4")]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 1, result.output
    assert "Traceback" in result.output and "SourceError" in result.output
    assert "nope.mp4: no such file" in result.output


def test_a_bug_in_one_session_does_not_end_the_batch(
        scene, tmp_path, monkeypatch) -> None:  # noqa: F811
    from kitchenact_cli.cli import run as run_cli

    first, second = _copy(scene, tmp_path, "one.mp4", "two.mp4")
    real = run_cli.run_session

    def buggy(path, *args, **kwargs):
        if path.stem == "one":
            raise IndexError("index 240 is out of bounds")
        return real(path, *args, **kwargs)

    monkeypatch.setattr(run_cli, "run_session", buggy)
    result = invoke(run_args(scene, tmp_path / "out", first, second))
    assert result.exit_code == 1, result.output
    assert said(result, "one.mp4", "indexerror", "this is a bug", "--debug", "1 of 2")
    assert (tmp_path / "out" / "two" / "complete.json").is_file()
