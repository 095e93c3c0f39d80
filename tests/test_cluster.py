"""run --scheduler: sessions on a Dask cluster give the same files as a local run."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from kitchenact_cli.run import cluster
from kitchenact_cli.cli import app
from kitchenact_cli.run.cluster import absolute_options
from kitchenact_cli.run.session import RunOptions
from tests.scene import SHORT, H, enroll, enroll_and_run, make_scene

distributed = pytest.importorskip("distributed")

OTHER = (  # blue added, then carried out of the frame
    ("still", 1.5),
    ("carry", "blue", (200, H - 10), (200, 150)),
    ("still", 1.5),
    ("carry", "blue", (200, 150), (200, H + 30)),
    ("still", 1.5),
)


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> dict[str, Path]:
    return make_scene(tmp_path_factory.mktemp("cluster_scene"),
                      sessions=[("first", SHORT), ("second", OTHER)])


def _without_timing(path: Path) -> dict:
    record = json.loads(path.read_text())
    assert record.pop("timing_ms"), "timings are there (and differ between runs)"
    return record


@pytest.fixture(scope="module")
def local(scene: dict[str, Path]) -> Path:
    return enroll_and_run(scene, ["first", "second"], scene["root"] / "local")


def test_cluster_run_matches_local_run(scene: dict[str, Path], local: Path) -> None:
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                  dashboard_address=None) as cluster:
        remote = enroll_and_run(scene, ["first", "second"], scene["root"] / "remote",
                                "--scheduler", cluster.scheduler_address)
    for name in ("first", "second"):
        for file in ("frames.jsonl", "events.jsonl", "activity.png"):
            assert (remote / name / file).read_bytes() == (local / name / file).read_bytes(), (
                name, file)
        assert _without_timing(remote / name / "activities.json") == _without_timing(
            local / name / "activities.json")
    events = [json.loads(line) for line in (local / "second" / "events.jsonl").open()]
    assert [o["action"] for o in events[-1]["objects"]] == ["REMOVE"]


def test_unreachable_scheduler_is_one_error_line(scene: dict[str, Path],
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(cluster, "CONNECT_TIMEOUT_S", 1.0)
    models = enroll(scene)
    done = CliRunner().invoke(app, [
        "run", str(scene["first"]), "--calib", str(scene["calib"]), "--models", str(models),
        "--recipes", str(scene["recipes"]), "--out", str(scene["root"] / "never"),
        "--scheduler", "tcp://127.0.0.1:9",
    ])
    assert done.exit_code == 2
    assert "cannot reach the Dask scheduler at tcp://127.0.0.1:9" in done.output


def test_options_become_absolute(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "recipes").mkdir()
    (tmp_path / "recipes" / "a.yaml").write_text("name: a\ningredients: [x]\n")
    monkeypatch.chdir(tmp_path)
    options = absolute_options(RunOptions(calib=Path("cam.yaml"), truth=Path("truth"),
                                          video=True))
    assert options.calib == tmp_path / "cam.yaml"
    assert options.truth == tmp_path / "truth"
    assert options.recipes == tmp_path / "recipes"  # the default of this working directory
    assert options.video is True and options.background is None
