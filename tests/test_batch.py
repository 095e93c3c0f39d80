"""A batch loads its resources once, with the options its sessions run with."""

from __future__ import annotations

import os

from kitchenact_cli.run import session
from tests.test_errors import invoke, run_args, scene  # noqa: F401 (the fixture)


def test_a_batch_loads_its_resources_once(scene, tmp_path, monkeypatch) -> None:
    names = ["one", "two"]
    for name in names:
        (tmp_path / f"{name}.mp4").write_bytes(scene["short"].read_bytes())
    monkeypatch.setattr(session, "_cache", {})
    # one core: the sessions run without a reader thread, options other than the defaults
    monkeypatch.setattr(os, "cpu_count", lambda: 1)
    loaded = []
    real = session.HistogramRecogniser

    def counted(*args, **kwargs):
        loaded.append(args[0])
        return real(*args, **kwargs)

    monkeypatch.setattr(session, "HistogramRecogniser", counted)
    args = run_args(scene, tmp_path / "out", *(tmp_path / f"{n}.mp4" for n in names))
    result = invoke(args)
    assert result.exit_code == 0, result.output
    assert all((tmp_path / "out" / n / "activities.json").is_file() for n in names)
    assert len(loaded) == 1  # the models once: checked first, then used by both sessions
    assert len(session._cache) == 1
