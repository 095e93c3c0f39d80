"""A folder of still images, in name order, at a given frame rate."""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

from kitchenact_cli.errors import SourceError
from kitchenact_cli.records import Frame, SourceInfo, TopicInfo
from kitchenact_cli.sources.base import SourceOptions, log, same_size
from kitchenact_cli.user_files import read_image

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".ppm", ".pgm")


def _natural_key(path: Path) -> list[object]:
    # frame_2 before frame_10, as a person numbering files expects
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", path.name)]


def image_files(folder: Path) -> list[Path]:
    """The image files of a folder in natural name order."""
    return sorted(
        (p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file()),
        key=_natural_key,
    )


class ImageFolderSource:
    """Every image of a folder as one frame, ``options.fps`` frames per second."""

    def __init__(self, path: Path, options: SourceOptions | None = None) -> None:
        self.path = Path(path)
        self.options = options or SourceOptions()
        if not self.path.is_dir():
            raise SourceError(f"{self.path}: not a folder of images")
        self._files = image_files(self.path)
        if not self._files:
            raise SourceError(
                f"{self.path}: no images ({', '.join(IMAGE_SUFFIXES)}) in this folder"
            )
        if self.options.fps is None:
            raise SourceError(
                f"{self.path}: a folder of images needs a frame rate; pass --fps"
            )
        self._fps = float(self.options.fps)
        first = read_image(self._files[0], "a frame", SourceError, recording=self.path)
        self._height, self._width = first.shape[:2]

    def _selected(self) -> list[tuple[float, Path]]:
        timed = ((i / self._fps, f) for i, f in enumerate(self._files))
        return [(t, f) for t, f in timed if self.options.in_range(t)]

    def info(self) -> SourceInfo:
        """Describe the folder (count, fps, size of the first image)."""
        selected = self._selected()
        return SourceInfo(
            path=self.path,
            kind="images",
            frames=len(selected),
            fps=self._fps,
            duration=len(selected) / self._fps,
            width=self._width,
            height=self._height,
            image_topic="images",
            topics=(
                TopicInfo(
                    name="images",
                    schema="image files",
                    encoding=self._files[0].suffix.lstrip(".").lower(),
                    count=len(self._files),
                    role="image",
                    image_encoding="bgr8",
                    width=self._width,
                    height=self._height,
                ),
            ),
        )

    def frames(self) -> Iterator[Frame]:
        """Read the images one by one.

        An unreadable one ends the stream with a warning; one of another size than the
        first is skipped, with one.
        """
        return same_size(self._read(), self.path)

    def _read(self) -> Iterator[Frame]:
        for index, (t, file) in enumerate(self._selected()):
            try:
                image = read_image(file, "a frame", SourceError, recording=self.path)
            except SourceError as exc:
                log.warning("%s; stopping after %d frames", exc, index)
                return
            yield Frame(index=index, t=t, stamp_ns=round(t * 1e9), bgr=image)
