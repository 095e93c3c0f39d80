"""Where default inputs come from: the working directory first, then the packaged copies.

So ``kitchenact run sample_videos/...`` works from a fresh checkout (``./calib``,
``./models``, ``./recipes``) and from anywhere else once installed.
"""

from __future__ import annotations

from pathlib import Path

PACKAGE_DATA = Path(__file__).resolve().parents[1] / "data"

DEFAULT_FILES = {
    "calib": Path("calib") / "camera.yaml",
    "models": Path("models") / "objects.yaml",
}


def resolve_file(kind: str, given: Path | None) -> Path | None:
    """The file to use for ``kind`` (``calib`` or ``models``): given, local, packaged.

    Returns ``None`` when neither a local nor a packaged copy exists (the caller decides
    whether that is an error); a given path is returned as it is, for the loader to check.
    """
    if given is not None:
        return given
    relative = DEFAULT_FILES[kind]
    for candidate in (Path.cwd() / relative, PACKAGE_DATA / relative):
        if candidate.is_file():
            return candidate
    return None
