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
