"""Video files read through OpenCV's VideoCapture."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import cv2

from kitchenact_cli.errors import SourceError
from kitchenact_cli.records import Frame, SourceInfo, TopicInfo
from kitchenact_cli.sources.base import SourceOptions, log

VIDEO_SUFFIXES = (".mp4", ".avi", ".mkv", ".mov", ".m4v", ".webm", ".mpg", ".mpeg")


class VideoSource:
    """A video file; fps and frame count come from the container."""

    def __init__(self, path: Path, options: SourceOptions | None = None) -> None:
        self.path = Path(path)
        self.options = options or SourceOptions()
        capture = self._open()
        try:
            fps = capture.get(cv2.CAP_PROP_FPS)
            self._fps = float(fps) if fps and fps > 0 else (self.options.fps or 30.0)
            self._count = max(int(capture.get(cv2.CAP_PROP_FRAME_COUNT)), 0)
            self._width = int(capture.get(cv2.CAP_PROP_FRAME_WIDTH))
            self._height = int(capture.get(cv2.CAP_PROP_FRAME_HEIGHT))
        finally:
            capture.release()

    def _open(self) -> cv2.VideoCapture:
        capture = cv2.VideoCapture(str(self.path))
        if not capture.isOpened():
            raise SourceError(
                f"{self.path}: OpenCV cannot open this as a video; "
                "check the file is a complete mp4/avi/mkv"
            )
        return capture

    def info(self) -> SourceInfo:
        """Describe the video from its container header."""
        frames = sum(
            1 for i in range(self._count) if self.options.in_range(i / self._fps)
        )
        fourcc = int(cv2.VideoCapture(str(self.path)).get(cv2.CAP_PROP_FOURCC))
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
        """Decode frames one by one; a frame that fails to decode mid-file ends the stream."""
        capture = self._open()
        delivered = 0
        position = 0
        try:
            while True:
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
