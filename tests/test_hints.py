"""Every hint prints the command a user can paste, brackets included.

Help texts and error lines go through Rich, which takes ``[cluster]`` for a style tag
and drops it: ``pip install 'kitchenact[cluster]'`` would show as ``pip install 'kitchenact'``.
"""

from __future__ import annotations

import re
from typing import Any

import pytest
import typer
from typer.testing import CliRunner

from kitchenact_cli.cli import app


def _commands() -> list[tuple[list[str], Any]]:
    found = []

    def walk(path: list[str], command: Any) -> None:
        found.append((path, command))
        if hasattr(command, "commands"):  # a group (typer's own click)
            for name, sub in command.commands.items():
                walk([*path, name], sub)

    walk([], typer.main.get_command(app))
    return found


def _squeezed(text: str) -> str:
    """Text without the white space and panel borders Rich wraps help into."""
    return re.sub(r"[\s│╭╮╰╯─]", "", text)


def _written(text: str) -> list[str]:
    """The bracketed parts a help text means to show (Rich's ``\\[`` is a plain ``[``)."""
    return [part.replace("\\[", "[") for part in re.findall(r"\\?\[[^\]\n]*\]", text)]


COMMANDS = _commands()


@pytest.mark.parametrize("path,command", COMMANDS, ids=[" ".join(p) or "kitchenact"
                                                        for p, _ in COMMANDS])
def test_help_shows_every_bracket_it_was_written_with(path: list[str],
                                                      command: Any) -> None:
    texts = [command.help or ""] + [getattr(p, "help", None) or "" for p in command.params]
    wanted = [part for text in texts for part in _written(text)]
    result = CliRunner().invoke(app, [*path, "--help"], env={"COLUMNS": "100"})
    assert result.exit_code == 0, result.output
    shown = _squeezed(result.output)
    missing = [part for part in wanted if _squeezed(part) not in shown]
    assert not missing, f"{' '.join(path)} --help drops {missing}"


def test_the_scheduler_hint_keeps_its_extra() -> None:
    result = CliRunner().invoke(app, ["run", "--help"], env={"COLUMNS": "200"})
    assert "pip install 'kitchenact[cluster]'" in result.output


def test_an_error_line_keeps_the_brackets_of_a_path(tmp_path) -> None:
    missing = tmp_path / "take[raw]"
    result = CliRunner().invoke(app, ["report", str(missing)], env={"COLUMNS": "400"})
    assert result.exit_code == 2
    assert f"{missing}: no such folder" in result.output


def test_the_missing_cluster_extra_error_keeps_its_extra(monkeypatch, tmp_path) -> None:
    import sys

    monkeypatch.setitem(sys.modules, "distributed", None)  # as if not installed
    video = tmp_path / "s.mp4"
    video.write_bytes(b"")
    result = CliRunner().invoke(app, ["run", str(video), "--out", str(tmp_path / "r"),
                                      "--scheduler", "tcp://127.0.0.1:1"],
                                env={"COLUMNS": "400"})
    assert result.exit_code == 2
    assert "pip install 'kitchenact[cluster]'" in result.output
