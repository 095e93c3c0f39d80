"""The CLI starts light: heavy libraries load where a command uses them, not on start-up."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("numpy", "scipy", "sklearn", "matplotlib", "cv2", "mcap", "yaml", "rosbags",
         "google.protobuf", "av")


def _loaded_after(code: str) -> list[str]:
    """Heavy top-level packages in ``sys.modules`` after running ``code`` in a new process."""
    probe = (
        "import json, sys\n"
        f"{code}\n"
        f"print(json.dumps([m for m in {HEAVY!r} if m in sys.modules]))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", probe], cwd=ROOT, capture_output=True, text=True, check=True,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"},
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("args", [["--version"], ["--help"], ["run", "--help"],
                                  ["functional", "--help"], ["calibrate", "--help"]])
def test_version_and_help_load_nothing_heavy(args: list[str]) -> None:
    code = (
        "import kitchenact_cli.cli as cli\n"
        f"sys.argv = ['kitchenact', *{args!r}]\n"
        "try:\n    cli.main()\nexcept SystemExit:\n    pass\n"
    )
    assert _loaded_after(code) == []


def test_a_run_loads_neither_scipy_sklearn_matplotlib_nor_pyav(tmp_path: Path) -> None:
    sample = ROOT / "sample_videos" / "sessions" / "juice.mp4"
    args = ["run", str(sample), "--calib", str(ROOT / "calib" / "camera.yaml"), "--models",
            str(ROOT / "models" / "objects.yaml"), "--recipes", str(ROOT / "recipes"),
            "--out", str(tmp_path)]
    code = (
        "import kitchenact_cli.cli as cli\n"
        f"sys.argv = ['kitchenact', *{args!r}]\n"
        "try:\n    cli.main()\nexcept SystemExit as exc:\n    assert not exc.code, exc.code\n"
    )
    loaded = _loaded_after(code)
    assert (tmp_path / "juice" / "activity.png").is_file()  # the whole run, plot included
    assert "numpy" in loaded and "cv2" in loaded  # the probe sees what the analysis needs
    assert not {"scipy", "sklearn", "matplotlib", "av"} & set(loaded), loaded


def test_package_names_still_load_on_use() -> None:
    import kitchenact_cli
    import kitchenact_cli.functional as functional
    from kitchenact_cli.records import Frame
    from kitchenact_cli.sources import open_source

    assert kitchenact_cli.Frame is Frame and kitchenact_cli.open_source is open_source
    assert functional.StringKernel.__module__ == "kitchenact_cli.functional.kernel"
    with pytest.raises(AttributeError):
        _ = kitchenact_cli.no_such_name


def test_functional_margin_default_matches_the_importer() -> None:
    import inspect

    from kitchenact_cli.cli.functional import strings
    from kitchenact_cli.functional.cad120 import Cad120Options

    assert inspect.signature(strings).parameters["margin"].default == Cad120Options().margin
