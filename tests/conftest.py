"""Shared fixtures: small recordings written by the real writers into tmp_path."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

SHARED_DATA = Path(__file__).resolve().parents[2] / "shared" / "data"


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """../shared/data, or a clean skip where it is absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"real data folder {SHARED_DATA} is absent")
    return SHARED_DATA


@pytest.fixture
def runner() -> CliRunner:
    return CliRunner()


def moving_block_frames(count: int = 20, size: tuple[int, int] = (160, 120), seed: int = 0):
    """A coloured block moving over a plain, slightly noisy counter, BGR uint8."""
    rng = np.random.default_rng(seed)
    width, height = size
    frames = []
    for i in range(count):
        image = np.full((height, width, 3), (90, 120, 150), np.uint8)
        noise = rng.integers(0, 6, size=image.shape, dtype=np.uint8)
        image = cv2.add(image, noise)
        x = 10 + 4 * i
        cv2.rectangle(image, (x, 40), (x + 30, 70), (30, 40, 200), -1)
        frames.append(image)
    return frames


@pytest.fixture
def block_video(tmp_path: Path) -> Path:
    """A 20-frame 15 fps mp4 of a moving block."""
    path = tmp_path / "block.mp4"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 15, (160, 120))
    assert writer.isOpened()
    for image in moving_block_frames():
        writer.write(image)
    writer.release()
    return path
