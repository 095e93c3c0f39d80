"""Writers and readers of the result files (``frames.jsonl``, ``events.jsonl``, ``*.json``).

Everything here writes so that an interrupted run keeps what it finished: whole files go
to a temporary file in the same folder and are moved into place with ``os.replace``
(atomic on one file system); JSON Lines files are written in place and flushed line by
line, so a crash leaves complete lines and at most one truncated last line, which
:func:`read_jsonl` skips.
"""

from __future__ import annotations

import errno
import json
import logging
import math
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from types import TracebackType
from typing import IO, Any

from kitchenact_cli.errors import OutputError

# the readers live with every other reader of a user's file; imported here for the
# modules that read results through this one
from kitchenact_cli.user_files import read_json, read_jsonl, read_yaml

__all__ = ["JsonlWriter", "dumps", "make_dirs", "output_error", "read_json", "read_jsonl",
           "read_yaml", "write_bytes_atomic", "write_json_atomic", "write_text_atomic"]

log = logging.getLogger("kitchenact")

_UMASK = os.umask(0)
os.umask(_UMASK)


def _default(value: Any) -> Any:
    """JSON for values ``json`` does not know (numpy scalars and arrays, paths, enums)."""
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    if hasattr(value, "value") and hasattr(value, "name"):
        return value.value
    raise TypeError(f"cannot write {type(value).__name__} as JSON")


# what json.dumps(obj, default=_default, separators=(",", ":"), allow_nan=False) makes,
# without a new encoder for every line
_LINE = json.JSONEncoder(default=_default, separators=(",", ":"), allow_nan=False)


def dumps(obj: Any) -> str:
    """One compact JSON line; NaN and infinities become ``null`` (JSON has none)."""
    try:
        # most records hold no NaN: one pass, and the copy only when json refuses one
        return _LINE.encode(obj)
    except ValueError:
        return _LINE.encode(_finite(obj))


def _finite(obj: Any) -> Any:
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, Mapping):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite(v) for v in obj]
    return obj


def output_error(path: Path, exc: OSError) -> OutputError:
    """The one line for a result file that cannot be written (full disk named as such)."""
    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        return OutputError(
            f"{path}: the disk is full; free some space (or pass another --out) and run "
            "again with --resume: finished sessions are kept"
        )
    return OutputError(
        f"{path}: cannot write ({exc.strerror or exc}); pass --out a folder you can write"
    )


def make_dirs(folder: Path | str) -> Path:
    """Create a result folder and its parents.

    Raises:
        OutputError: a file stands where a folder should be, or no permission.
    """
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise output_error(folder, exc) from exc
    return folder


def write_bytes_atomic(path: Path | str, data: bytes) -> Path:
    """Write a file atomically (temp file in the same folder, then ``os.replace``).

    Raises:
        OutputError: the file cannot be written (full disk...); an earlier file of that
            name is left as it was.
    """
    path = Path(path)
    make_dirs(path.parent)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise output_error(path, exc) from exc
    try:
        os.fchmod(fd, 0o666 & ~_UMASK)  # mkstemp makes 0600; results are for others to read
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise output_error(path, exc) from exc
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_text_atomic(path: Path | str, text: str) -> Path:
    """Write a UTF-8 text file atomically."""
    return write_bytes_atomic(path, text.encode("utf-8"))


def write_json_atomic(path: Path | str, obj: Any, indent: int | None = 2) -> Path:
    """Write ``obj`` as a JSON file atomically."""
    text = json.dumps(_finite(obj), default=_default, indent=indent, allow_nan=False)
    return write_text_atomic(path, text + "\n")


class JsonlWriter:
    """A JSON Lines file written line by line, each line flushed as it is written.

    Unlike whole files, a JSONL file is written in place: a reader (or ``tail -f``) sees
    every finished line at once, and a run that is killed keeps every complete line,
    with at most a truncated last one, which :func:`read_jsonl` skips. Opening truncates
    a file left by an earlier run.

    Example::

        with JsonlWriter(out / "frames.jsonl") as frames:
            for record in records:
                frames.write(record)
    """

    def __init__(self, path: Path | str) -> None:
        self.path = Path(path)
        self.count = 0
        self._handle: IO[str] | None = None

    def __enter__(self) -> JsonlWriter:
        make_dirs(self.path.parent)
        try:
            self._handle = self.path.open("w", encoding="utf-8")
        except OSError as exc:
            raise output_error(self.path, exc) from exc
        return self

    def write(self, record: Any) -> None:
        """Append one record as a line and flush it.

        Raises:
            OutputError: the line cannot be written (full disk...); the lines before it
                stay in the file.
        """
        if self._handle is None:
            raise ValueError("JsonlWriter.write outside its 'with' block")
        try:
            self._handle.write(dumps(record) + "\n")
            self._handle.flush()
        except OSError as exc:
            raise output_error(self.path, exc) from exc
        self.count += 1

    def close(self) -> None:
        """Close the file (a failed flush of a full disk is already reported by write)."""
        if self._handle is not None:
            handle, self._handle = self._handle, None
            try:
                handle.close()
            except OSError as exc:
                raise output_error(self.path, exc) from exc

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
