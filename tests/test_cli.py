import json
import subprocess
import sys
from pathlib import Path

from kitchenact_cli import __version__
from kitchenact_cli.cli import app


def test_version(runner) -> None:
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0
    assert __version__ in result.output


def test_info_json_on_video(runner, block_video: Path) -> None:
    result = runner.invoke(app, ["info", str(block_video), "--json"])
    assert result.exit_code == 0, result.output
    record = json.loads(result.stdout)
    assert record["frames"] == 20
    assert record["kind"] == "video"
    assert record["width"] == 160


def test_info_missing_file_is_one_line_exit_2(runner, tmp_path: Path) -> None:
    result = runner.invoke(app, ["info", str(tmp_path / "nope.mcap")])
    assert result.exit_code == 2
    assert "no such file" in result.output
    assert "Traceback" not in result.output


def test_python_dash_m() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "kitchenact_cli", "--version"], capture_output=True, text=True
    )
    assert done.returncode == 0
    assert __version__ in done.stdout


def test_sessions_read_ahead_only_while_a_core_is_left_for_the_reader() -> None:
    from kitchenact_cli.cli.run import reads_ahead

    assert reads_ahead(jobs=1, sessions=5, cores=2)  # one session at a time: a core free
    assert reads_ahead(jobs=4, sessions=1, cores=2)  # one session, whatever --jobs says
    assert not reads_ahead(jobs=2, sessions=5, cores=2)  # every core runs a session
    assert not reads_ahead(jobs=1, sessions=1, cores=1)
