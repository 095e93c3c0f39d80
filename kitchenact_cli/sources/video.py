"""Video files read through OpenCV's VideoCapture."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import cv2

from kitchenact_cli.errors import SourceError
from kitchenact_cli.records import Frame, SourceInfo, TopicInfo
from kitchenact_cli.sources.base import SourceOptions, log, same_size
from kitchenact_cli.user_files import (
    display_name,
    is_image_file,
    library_messages,
    opencv_path,
    sniff,
)

VIDEO_SUFFIXES = (".mp4", ".avi", ".mkv", ".mov", ".m4v", ".webm", ".mpg", ".mpeg")


class VideoSource:
    """A video file; fps and frame count come from the container."""

    def __init__(self, path: Path, options: SourceOptions | None = None) -> None:
        self.path = Path(path)
        self.options = options or SourceOptions()
        kind = sniff(self.path)
        if is_image_file(self.path):  # OpenCV would take it for a one-frame video
            raise SourceError(
                f"{display_name(self.path)}: this is {kind}, not a video; put the images "
                "of a session in a folder and pass the folder (with --fps)"
            )
        capture = self._open()
        try:
            fps = capture.get(cv2.CAP_PROP_FPS)
            self._fps = float(fps) if math.isfinite(fps) and fps > 0 else (
                self.options.fps or 30.0)
            count = capture.get(cv2.CAP_PROP_FRAME_COUNT)
            self._count = max(int(count), 0) if math.isfinite(count) else 0
            self._width = int(capture.get(cv2.CAP_PROP_FRAME_WIDTH))
            self._height = int(capture.get(cv2.CAP_PROP_FRAME_HEIGHT))
            self._fourcc = int(capture.get(cv2.CAP_PROP_FOURCC))
        finally:
            capture.release()
        if self._width <= 0 or self._height <= 0:
            raise SourceError(
                f"{display_name(self.path)}: OpenCV opens this video but finds no frame size "
                "(its header is missing or damaged); check the file is a complete mp4/avi/mkv"
            )

    def _open(self) -> cv2.VideoCapture:
        # any file name (see opencv_path); ffmpeg's own lines become one warning of ours
        with opencv_path(self.path) as name, \
                library_messages(display_name(self.path), warn=False) as said:
            capture = cv2.VideoCapture(name)
        if not capture.isOpened():
            why = f" (ffmpeg: {said.first()})" if said.lines else ""
            raise SourceError(
                f"{display_name(self.path)}: OpenCV cannot open this as a video{why}; "
                "check the file is a complete mp4/avi/mkv"
            )
        said.warn()
        return capture

    def info(self) -> SourceInfo:
        """Describe the video from its container header."""
        frames = sum(
            1 for i in range(self._count) if self.options.in_range(i / self._fps)
        )
        fourcc = self._fourcc
        codec = "".join(chr((fourcc >> (8 * k)) & 0xFF) for k in range(4)).strip("\x00")
        return SourceInfo(
            path=self.path,
            kind="video",
            frames=frames,
            fps=self._fps,
            duration=frames / self._fps,
            width=self._width,
            height=self._height,
            image_topic="video",
            topics=(
                TopicInfo(
                    name="video",
                    schema=codec or "video",
                    encoding="bgr8",
                    count=self._count,
                    role="image",
                    image_encoding="bgr8",
                    width=self._width,
                    height=self._height,
                ),
            ),
        )

    def frames(self) -> Iterator[Frame]:
        """Decode frames one by one.

        A frame that fails to decode mid-file ends the stream; one of another size than
        the first (a stream re-encoded part-way) is skipped.
        """
        return same_size(self._decode(), self.path)

    def _decode(self) -> Iterator[Frame]:
        capture = self._open()
        delivered = 0
        position = 0
        try:
            while True:
                with library_messages(display_name(self.path)):
                    ok, image = capture.read()
                if not ok or image is None:
                    if self._count and position < self._count - 1:
                        log.warning(
                            "%s: video stopped decoding at frame %d of %d; "
                            "the frames before it are used",
                            self.path,
                            position,
                            self._count,
                        )
                    break
                t = position / self._fps
                position += 1
                if self.options.end is not None and t > self.options.end:
                    break
                if not self.options.in_range(t):
                    continue
                if image.ndim == 2:
                    image = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
                yield Frame(index=delivered, t=t, stamp_ns=round(t * 1e9), bgr=image)
                delivered += 1
        finally:
            capture.release()
