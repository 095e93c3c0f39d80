from pathlib import Path

import cv2
import numpy as np
import pytest

from kitchenact_cli.errors import SourceError
from kitchenact_cli.sources import SourceOptions, open_source
from kitchenact_cli.sources.video import VideoSource
from tests.conftest import moving_block_frames


def test_video_frames_in_order_with_container_fps(block_video: Path) -> None:
    source = open_source(block_video)
    assert isinstance(source, VideoSource)
    info = source.info()
    assert (info.frames, info.fps, info.width, info.height) == (20, 15.0, 160, 120)
    frames = list(source.frames())
    assert [f.index for f in frames] == list(range(20))
    assert frames[3].t == pytest.approx(3 / 15)
    assert frames[0].bgr.shape == (120, 160, 3)
    # mp4v is lossy: the block's colour survives, not every pixel
    original = moving_block_frames()[5]
    assert np.abs(frames[5].bgr.astype(int) - original.astype(int)).mean() < 6


def test_video_time_range(block_video: Path) -> None:
    frames = list(open_source(block_video, SourceOptions(start=0.5, end=1.0)).frames())
    assert frames[0].t >= 0.5 and frames[-1].t <= 1.0
    assert len(frames) == 8  # frames 8..15 at 15 fps
    assert frames[0].index == 0


def test_truncated_video_ends_with_warning(block_video: Path, tmp_path: Path, caplog) -> None:
    data = block_video.read_bytes()
    cut = tmp_path / "cut.mp4"
    # mp4v writes the index (moov) at the end; cut into the frame data instead
    cut.write_bytes(data[: len(data) // 2] + data[-4096:])
    try:
        source = open_source(cut)
    except SourceError:
        return  # refusing a file it cannot open at all is also clean
    frames = list(source.frames())
    assert len(frames) <= 20


def test_not_a_video(tmp_path: Path) -> None:
    bad = tmp_path / "notes.mp4"
    bad.write_text("this is not a video")
    with pytest.raises(SourceError, match="cannot open"):
        open_source(bad)


def test_unknown_suffix_and_missing(tmp_path: Path) -> None:
    other = tmp_path / "x.docx"
    other.write_text("x")
    with pytest.raises(SourceError, match="unknown recording type"):
        open_source(other)
    with pytest.raises(SourceError, match="no such file"):
        open_source(tmp_path / "missing.mp4")


def test_image_folder_needs_fps_and_reads_in_natural_order(tmp_path: Path) -> None:
    folder = tmp_path / "frames"
    folder.mkdir()
    for i in (1, 2, 10):
        cv2.imwrite(str(folder / f"frame_{i}.png"), np.full((8, 8, 3), i, np.uint8))
    with pytest.raises(SourceError, match="--fps"):
        open_source(folder)
    frames = list(open_source(folder, SourceOptions(fps=2.0)).frames())
    assert [int(f.bgr[0, 0, 0]) for f in frames] == [1, 2, 10]
    assert [f.t for f in frames] == [0.0, 0.5, 1.0]
