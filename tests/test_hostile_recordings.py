"""Hostile recordings (issue 36): frames that change size, a damaged MCAP chunk, file
names that are not UTF-8, what libjpeg and ffmpeg print on their own, a PNG named .mp4.

Each ends in a warning and the rest of the work, or one line and exit 2; never a crash.
"""

from __future__ import annotations

import os
import subprocess
import sys
from functools import cache
from pathlib import Path

import cv2
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kitchenact_cli.outputs import results
from kitchenact_cli.sources import open_source
from tests import mcap_fixtures as mf
from tests.test_errors import SMALL, invoke, run_args, said, scene  # noqa: F401 (fixture)

BAD_NAME = os.fsdecode(b"bad\xffname")  # not UTF-8: Python keeps the byte as a surrogate


def _lines(path: Path) -> int:
    return sum(1 for _ in results.read_jsonl(path))


def test_mcap_whose_frames_shrink_part_way_skips_them_and_finishes(scene, tmp_path) -> None:  # noqa: F811
    frames = mf.make_frames(30, SMALL) + mf.make_frames(10, (32, 24), seed=1)
    path = mf.write_ros1_session(tmp_path / "shrinks.mcap", frames)
    result = invoke(run_args(scene, tmp_path / "out", path, calib=scene["calib_small"]))
    assert result.exit_code == 0, result.output
    assert said(result, "shrinks.mcap", "frame 30", "32x24", "64x48", "skipped",
                "10 of 40 frames skipped")
    folder = tmp_path / "out" / "shrinks"
    assert _lines(folder / "frames.jsonl") == 30
    assert (folder / "activities.json").is_file() and (folder / "complete.json").is_file()


def test_image_folder_whose_second_half_is_smaller_and_the_batch_goes_on(
        scene, tmp_path) -> None:  # noqa: F811
    folder = tmp_path / "frames"
    folder.mkdir()
    for i in range(40):
        size = (320, 240) if i < 20 else (160, 120)
        cv2.imwrite(str(folder / f"{i:04d}.png"), np.full((size[1], size[0], 3), 90, np.uint8))
    result = invoke([*run_args(scene, tmp_path / "out", folder, scene["short"]), "--fps", "15"])
    assert result.exit_code == 0, result.output
    assert said(result, "frame 20", "160x120", "skipped")
    assert _lines(tmp_path / "out" / "frames" / "frames.jsonl") == 20
    assert (tmp_path / "out" / "short" / "complete.json").is_file()  # the session after it


def test_a_background_of_another_size_is_one_line(scene, tmp_path) -> None:  # noqa: F811
    cv2.imwrite(str(tmp_path / "bg.png"), np.zeros((100, 200, 3), np.uint8))
    result = invoke([*run_args(scene, tmp_path / "out", scene["short"]),
                     "--background", str(tmp_path / "bg.png")])
    assert result.exit_code == 2, result.output
    assert said(result, "bg.png", "200x100", "320x240", "empty counter")


@cache
def _chunked(tmp: Path) -> tuple[bytes, list, list[int]]:
    """A 40-frame ROS 1 MCAP in small zstd chunks; its bytes, chunk indexes (file order)
    and each colour frame's log time and stamp."""
    from mcap.reader import make_reader

    path = mf.write_ros1_mcap(tmp / "chunks.mcap", mf.session_items(mf.make_frames(40, SMALL)),
                              chunk_size=4000)
    with path.open("rb") as stream:
        reader = make_reader(stream)
        chunks = sorted(reader.get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
        logged = [m.log_time for _, c, m in reader.iter_messages() if "image" in c.topic]
    frames = [f.stamp_ns for f in open_source(path).frames()]
    assert len(frames) == len(logged) == 40
    return path.read_bytes(), chunks, list(zip(logged, frames, strict=True))


@settings(max_examples=15, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.data())
def test_a_damaged_chunk_costs_only_its_own_frames(tmp_path_factory, data) -> None:
    tmp = tmp_path_factory.getbasetemp()
    good, chunks, stamps = _chunked(tmp)
    chunk = data.draw(st.sampled_from(chunks[1:-1]), label="chunk")
    where = data.draw(st.integers(60, max(61, chunk.chunk_length - 41)), label="offset")
    bad = bytearray(good)
    bad[chunk.chunk_start_offset + where: chunk.chunk_start_offset + where + 40] = b"\xff" * 40
    path = tmp / "damaged.mcap"
    path.write_bytes(bytes(bad))
    read = {f.stamp_ns for f in open_source(path).frames()}
    outside = {stamp for logged, stamp in stamps
               if not chunk.message_start_time <= logged <= chunk.message_end_time}
    assert outside <= read  # at most the damaged chunk's frames lost


def test_the_coffee_case_a_damaged_chunk_keeps_the_chunk_after_it(tmp_path) -> None:
    good, chunks, stamps = _chunked(tmp_path)
    chunk = chunks[3]
    bad = bytearray(good)
    bad[chunk.chunk_start_offset + 60: chunk.chunk_start_offset + 100] = b"\xff" * 40
    path = tmp_path / "damaged.mcap"
    path.write_bytes(bytes(bad))
    read = {f.stamp_ns for f in open_source(path).frames()}
    after = {stamp for logged, stamp in stamps if logged > chunk.message_end_time}
    assert after and after <= read  # the next good chunk is not taken with it


def test_a_video_whose_name_is_not_utf8_runs_and_is_described(scene, tmp_path) -> None:  # noqa: F811
    path = tmp_path / f"{BAD_NAME}.mp4"
    path.write_bytes(scene["short"].read_bytes())
    # in a child process: a regression would be a segmentation fault inside OpenCV
    done = subprocess.run([sys.executable, "-m", "kitchenact_cli", "info", path],
                          capture_output=True, timeout=120)
    assert done.returncode == 0, done.stderr.decode(errors="replace")
    assert b"320x240" in done.stdout
    result = invoke([*run_args(scene, tmp_path / "out", path), "--video"])
    assert result.exit_code == 0, result.output
    # the folder's name has the byte escaped: OpenCV's video writer crashes on the name
    assert (tmp_path / "out" / "bad\\xffname" / "annotated.mp4").is_file()
    result = invoke([*run_args(scene, tmp_path / BAD_NAME, path), "--video"])
    assert result.exit_code == 2 and "not utf-8" in result.output.lower(), result.output


def test_an_mcap_whose_name_is_not_utf8_gets_its_plot(scene, tmp_path) -> None:  # noqa: F811
    path = tmp_path / f"{BAD_NAME}.mcap"
    path.write_bytes(scene["mcap"].read_bytes())
    result = invoke(run_args(scene, tmp_path / "out", path, calib=scene["calib_small"]))
    assert result.exit_code == 0, result.output
    assert (tmp_path / "out" / "bad\\xffname" / "activity.png").is_file()
    missing = tmp_path / f"{BAD_NAME}_gone.mp4"
    result = invoke(run_args(scene, tmp_path / "out2", missing))
    assert result.exit_code == 2 and "bad\\xffname_gone.mp4" in result.output, result.output


def test_libjpeg_complaints_become_one_warning_of_ours(scene, tmp_path, capfd) -> None:  # noqa: F811
    folder = tmp_path / "frames"
    folder.mkdir()
    ok, data = cv2.imencode(".jpg", mf.make_frames(1, (320, 240))[0])
    for i in range(6):
        (folder / f"{i:04d}.jpg").write_bytes(data.tobytes()[: int(data.size * 0.7)])  # cut
    result = invoke([*run_args(scene, tmp_path / "out", folder), "--fps", "15"])
    assert result.exit_code == 0, result.output
    text = "".join(result.output.split())
    assert text.count("(libjpeg)reports") == 1, result.output  # one for the folder
    assert "PrematureendofJPEGfile" in text
    raw = capfd.readouterr().err  # what reached the process's own stderr
    assert "Premature end of JPEG file" not in raw


def test_ffmpeg_complaint_is_part_of_our_line(tmp_path, scene) -> None:  # noqa: F811
    path = tmp_path / "cut.mp4"
    path.write_bytes(scene["short"].read_bytes()[:2000])  # no moov atom
    result = invoke(["info", str(path)])
    assert result.exit_code == 2, result.output
    assert said(result, "cut.mp4", "cannot open this as a video")
    assert result.output.lower().count("moov") <= 1


def test_a_png_named_mp4_is_refused(scene, tmp_path) -> None:  # noqa: F811
    path = tmp_path / "photo.mp4"
    path.write_bytes(cv2.imencode(".png", np.zeros((240, 320, 3), np.uint8))[1].tobytes())
    result = invoke(run_args(scene, tmp_path / "out", path))
    assert result.exit_code == 2, result.output
    assert said(result, "photo.mp4", "png image, not a video", "folder")


def test_libjpeg_on_an_mcap_frame_is_one_warning_naming_the_file(scene, tmp_path) -> None:  # noqa: F811
    import dataclasses

    frames = mf.make_frames(40, (320, 240))
    items = mf.session_items(frames)
    cut = 0
    for k, (topic, log_ns, msg) in enumerate(items):
        if isinstance(msg, mf.ImageMsg) and msg.data[:2] == b"\xff\xd8" and 10 <= cut < 14:
            data = bytearray(msg.data)
            data[len(data) * 6 // 10: len(data) * 6 // 10 + 2] = b"\xff\xd9"  # an early end
            items[k] = (topic, log_ns, dataclasses.replace(msg, data=bytes(data)))
        cut += isinstance(msg, mf.ImageMsg) and msg.data[:2] == b"\xff\xd8"
    path = mf.write_ros1_mcap(tmp_path / "jpeg.mcap", items)
    result = invoke(run_args(scene, tmp_path / "out", path))
    assert result.exit_code == 0, result.output
    text = "".join(result.output.split())
    assert text.count("(libjpeg)reports") == 1, result.output
    assert "jpeg.mcap:topic" in text


def test_the_ros_decoder_log_line_is_a_warning_of_ours(capsys) -> None:
    import logging

    from kitchenact_cli.cli.common import setup_logging

    setup_logging(False)
    logging.getLogger("rosout").error("Characters replaced when decoding %s", "message x")
    text = "".join(capsys.readouterr().err.split())
    assert "WARNING" in text and "theROS1messagedecoderreports:Charactersreplaced" in text
