"""Recording readers: every kind yields :class:`~kitchenact_cli.records.Frame` records.

``open_source(path)`` picks the reader by file suffix (``SOURCE_KINDS``, which tests can
patch) or, for a folder, by its content: a ROS 2 bag folder (``metadata.yaml``) or a folder
of images.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from kitchenact_cli.errors import SourceError
from kitchenact_cli.sources.base import FrameSource, SourceOptions
from kitchenact_cli.sources.video import VIDEO_SUFFIXES, VideoSource

__all__ = ["SOURCE_KINDS", "FrameSource", "SourceOptions", "open_source", "source_kind"]

SourceFactory = Callable[[Path, SourceOptions], FrameSource]


def _mcap(path: Path, options: SourceOptions) -> FrameSource:
    from kitchenact_cli.sources.mcap import McapSource

    return McapSource(path, options)


def _rosbag(path: Path, options: SourceOptions) -> FrameSource:
    from kitchenact_cli.sources.rosbag import RosbagSource

    return RosbagSource(path, options)


def _images(path: Path, options: SourceOptions) -> FrameSource:
    from kitchenact_cli.sources.images import ImageFolderSource

    return ImageFolderSource(path, options)


SOURCE_KINDS: dict[str, SourceFactory] = {
    ".mcap": _mcap,
    ".bag": _rosbag,
    "rosbag2": _rosbag,
    "images": _images,
    **{suffix: VideoSource for suffix in VIDEO_SUFFIXES},
}


def source_kind(path: Path) -> str:
    """The key of ``SOURCE_KINDS`` that reads ``path``.

    Raises:
        SourceError: the path does not exist or is of no known kind.

    """
    if not path.exists():
        raise SourceError(f"{path}: no such file or folder")
    if path.is_dir():
        if (path / "metadata.yaml").is_file():
            return "rosbag2"
        return "images"
    suffix = path.suffix.lower()
    if suffix in SOURCE_KINDS:
        return suffix
    known = ", ".join(sorted(k for k in SOURCE_KINDS if k.startswith(".")))
    raise SourceError(
        f"{path}: unknown recording type {suffix or '(no suffix)'!r}; "
        f"kitchenact reads {known}, ROS 2 bag folders and folders of images"
    )


def open_source(path: Path | str, options: SourceOptions | None = None) -> FrameSource:
    """Open a recording for reading.

    Args:
        path: a video file, an MCAP file, a ROS 1 ``.bag``, a ROS 2 bag folder or a folder
            of images.
        options: topic choice, time range, fps for image folders.

    Raises:
        SourceError: the path is missing, of no known kind, or not a readable recording.

    """
    path = Path(path)
    return SOURCE_KINDS[source_kind(path)](path, options or SourceOptions())
