"""Resources of a run: the heights file beside the models."""

from __future__ import annotations

import logging
from pathlib import Path

import pytest

from kitchenact_cli.errors import ConfigError
from kitchenact_cli.run.session import load_heights


def test_heights_beside_the_models_are_read(tmp_path: Path) -> None:
    (tmp_path / "heights.yaml").write_text("cup: 95\nplate: 12.5\n")
    assert load_heights(None, tmp_path / "objects.yaml") == {"cup": 95.0, "plate": 12.5}


def test_missing_heights_warn_once_and_place_at_counter_height(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    with caplog.at_level(logging.WARNING, logger="kitchenact"):
        assert load_heights(None, tmp_path / "objects.yaml") == {}
    assert [r.getMessage().split(":")[0] for r in caplog.records] == [
        f"no heights.yaml beside {tmp_path / 'objects.yaml'}"
    ]


def test_given_heights_file_must_exist_and_hold_heights(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="heights file not found"):
        load_heights(tmp_path / "nope.yaml", tmp_path / "objects.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("cup: -3\n")
    with pytest.raises(ConfigError, match="check 'cup'"):
        load_heights(bad, tmp_path / "objects.yaml")


def test_heights_measured_at_enrollment_serve_where_no_file_gives_one(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    measured = {"cup": 91.0, "juice": 220.0}
    with caplog.at_level(logging.WARNING, logger="kitchenact"):
        assert load_heights(None, tmp_path / "objects.yaml", measured) == measured
    assert not caplog.records  # nothing to warn about: enroll measured them
    (tmp_path / "heights.yaml").write_text("cup: 95\nplate: 12.5\n")
    # a heights file still overrides
    assert load_heights(None, tmp_path / "objects.yaml", measured) == {
        "cup": 95.0, "juice": 220.0, "plate": 12.5}
