"""Reading the files a user hands over: text, YAML, JSON, JSON Lines, images, videos.

Every command reads its inputs here, so every way a file can be wrong ends the same way:
the caller's :class:`~kitchenact_cli.errors.KitchenactError` naming the file and what to do.
A PNG copied to ``x.yaml``, a file in another encoding, random bytes appended to a JSON
Lines file, a YAML alias bomb or a document nested thousands deep, a name that is not
UTF-8: none of them escapes as ``UnicodeDecodeError``, ``MemoryError`` or a crash inside
OpenCV.

The limits below bound what reading a file may cost; they are not analysis settings (no
result depends on them), so they live here and not in :mod:`kitchenact_cli.config`.
"""

from __future__ import annotations

import contextlib
import logging
import os
import reprlib
import sys
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import yaml


from kitchenact_cli.errors import ConfigError, KitchenactError, SourceError

log = logging.getLogger("kitchenact")

MIB = 1024 * 1024
# Largest YAML or JSON text read (bytes): an object-model file of 10 objects is 0.15 MiB.
MAX_TEXT_BYTES = 64 * MIB
# Most values a YAML document may hold once its aliases are expanded (the models file of
# 10 objects holds 25 000): more is an alias bomb, refused before anything is built.
MAX_YAML_VALUES = 2_000_000
# Deepest nesting of lists and mappings in a YAML document (the models file nests 5 deep).
MAX_YAML_DEPTH = 64
# Characters of a user's value quoted in an error message.
QUOTE_CHARS = 60



def _yaml() -> tuple[Any, Any]:
    """PyYAML and its safe loader, libyaml's when present (same safety as yaml.safe_load,
    ~30x faster); imported on first use, so the command line starts without it."""
    import yaml

    return yaml, getattr(yaml, "CSafeLoader", yaml.SafeLoader)

# the first bytes of binary formats a user may pass by mistake where text is expected
_SIGNATURES: tuple[tuple[bytes, int, str], ...] = (
    (b"\x89PNG\r\n\x1a\n", 0, "a PNG image"),
    (b"\xff\xd8\xff", 0, "a JPEG image"),
    (b"GIF8", 0, "a GIF image"),
    (b"BM", 0, "a BMP image"),
    (b"II*\x00", 0, "a TIFF image"),
    (b"MM\x00*", 0, "a TIFF image"),
    (b"\x89MCAP", 0, "an MCAP recording"),
    (b"#ROSBAG", 0, "a ROS 1 bag"),
    (b"ftyp", 4, "an MP4/MOV video"),
    (b"RIFF", 0, "a RIFF file (AVI video or WAV)"),
    (b"\x1a\x45\xdf\xa3", 0, "a Matroska/WebM video"),
    (b"PK\x03\x04", 0, "a zip archive"),
    (b"\x1f\x8b", 0, "a gzip archive"),
    (b"(\xb5/\xfd", 0, "a zstd archive"),
    (b"%PDF", 0, "a PDF document"),
    (b"SQLite format 3", 0, "an SQLite database"),
)

_IMAGE_KINDS = ("a PNG image", "a JPEG image", "a GIF image", "a BMP image", "a TIFF image")

_short = reprlib.Repr()
_short.maxlevel = 2
_short.maxstring = QUOTE_CHARS
_short.maxother = QUOTE_CHARS
for _name in ("maxlist", "maxtuple", "maxdict", "maxset", "maxfrozenset", "maxdeque"):
    setattr(_short, _name, 4)


def quote(value: Any, limit: int = QUOTE_CHARS) -> str:
    """``repr(value)`` cut to ``limit`` characters, in time bounded by ``limit``.

    Error messages quote a user's value with this: a value built from a YAML alias bomb
    (or a 50 MB string) is shown as its first characters, never formatted whole.
    """
    try:
        text = _short.repr(value)
    except Exception:  # a value whose repr fails still gets a message
        text = f"<{type(value).__name__}>"
    return shorten(text, limit)


def shorten(text: str, limit: int = QUOTE_CHARS) -> str:
    """``text`` cut to ``limit`` characters (``...`` at the end when cut)."""
    return text if len(text) <= limit else text[: limit - 3] + "..."


def display_name(path: Path | str) -> str:
    """A file name any console, log or plot title can show (undecodable bytes escaped)."""
    return printable(str(path))


def printable(text: str) -> str:
    r"""``text`` with the bytes of a non-UTF-8 file name in it escaped (as ``\xff``).

    Python keeps such bytes as lone surrogates, which no console or plot can encode.
    """
    return text.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")


def sniff(path: Path | str) -> str | None:
    """What a file's first bytes say it is (``'a PNG image'``...), or None."""
    try:
        with Path(path).open("rb") as handle:
            head = handle.read(16)
    except OSError:
        return None
    return _kind_of(head)


def _kind_of(head: bytes) -> str | None:
    for signature, offset, kind in _SIGNATURES:
        if head[offset: offset + len(signature)] == signature:
            return kind
    return None


def is_image_file(path: Path | str) -> bool:
    """Whether a file's first bytes are those of an image format (PNG, JPEG...)."""
    return sniff(path) in _IMAGE_KINDS


def read_bytes(path: Path | str, what: str, error: type[KitchenactError] = ConfigError,
               limit: int | None = None) -> bytes:
    """A whole file as bytes, at most ``limit`` of them.

    Raises:
        KitchenactError: (``error``) the file is missing, a folder, unreadable or larger
            than ``limit``.
    """
    path = Path(path)
    try:
        with path.open("rb") as handle:
            data = handle.read() if limit is None else handle.read(limit + 1)
    except OSError as exc:
        raise error(f"{display_name(path)}: cannot read {what} ({exc.strerror or exc}); "
                    f"pass the path of a {_file_of(what)}") from exc
    if limit is not None and len(data) > limit:
        raise error(f"{display_name(path)}: larger than {limit // MIB} MiB; "
                    f"this is no {what} file")
    return data


def _file_of(what: str) -> str:
    """``config file`` for ``config``; ``truth file`` stays as it is."""
    return what if what.endswith("file") else f"{what} file"


def decode_text(data: bytes, path: Path | str, what: str,
                error: type[KitchenactError] = ConfigError) -> str:
    """``data`` as UTF-8 text (a byte-order mark allowed).

    Raises:
        KitchenactError: (``error``) the bytes are a binary format or not UTF-8.
    """
    name = display_name(path)
    kind = _kind_of(data[:16])
    if kind is not None or b"\x00" in data[:8192]:
        raise error(f"{name}: this is {kind or 'binary data'}, not a {what} (a text file); "
                    f"pass the {_file_of(what)}")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise error(f"{name} line {line}: not UTF-8 text (byte 0x{data[exc.start]:02x}); "
                    f"save the {what} as UTF-8") from None


def read_text(path: Path | str, what: str, error: type[KitchenactError] = ConfigError) -> str:
    """A UTF-8 text file of at most :data:`MAX_TEXT_BYTES`.

    Raises:
        KitchenactError: (``error``) the file is missing, too large, binary or not UTF-8.
    """
    return decode_text(read_bytes(path, what, error, MAX_TEXT_BYTES), path, what, error)


def _not_yaml(exc: yaml.YAMLError, where: str, what: str, error: type[KitchenactError],
              fix: str | None) -> KitchenactError:
    mark = getattr(exc, "problem_mark", None)
    line = f" line {mark.line + 1}" if mark is not None else ""
    advice = fix or f"fix the {what}'s syntax"
    return error(f"{where}{line}: not valid YAML; {advice}")


def check_yaml_size(text: str, where: str, what: str,
                    error: type[KitchenactError] = ConfigError, fix: str | None = None) -> None:
    """Refuse a YAML document too deep or too large once its aliases are expanded.

    The limits are :data:`MAX_YAML_DEPTH` levels and :data:`MAX_YAML_VALUES` values.

    One pass over the parser's events (no object is built): each anchor's expanded size
    is counted once, so an alias bomb is measured in the time of its text.

    Raises:
        KitchenactError: (``error``) too deep, too large, an alias of itself, or not YAML
            (``fix`` says what to do; default: fix the syntax).
    """
    anchors: dict[str, int] = {}
    open_anchors: set[str] = set()
    stack: list[list[Any]] = [[None, 0]]  # [anchor, values so far]: the document, then
    # each open collection
    yaml, loader = _yaml()
    try:
        for event in yaml.parse(text, Loader=loader):
            if isinstance(event, yaml.CollectionStartEvent):
                if len(stack) > MAX_YAML_DEPTH:
                    raise error(f"{where}: nested deeper than {MAX_YAML_DEPTH} levels; "
                                f"this is no {what}")
                if event.anchor is not None:
                    open_anchors.add(event.anchor)
                stack.append([event.anchor, 1])
                continue
            if isinstance(event, yaml.CollectionEndEvent):
                anchor, size = stack.pop()
                if anchor is not None:
                    anchors[anchor] = size
                    open_anchors.discard(anchor)
            elif isinstance(event, yaml.AliasEvent):
                if event.anchor in open_anchors:
                    raise error(f"{where}: the alias *{quote(event.anchor, 20)} refers to a "
                                f"value that holds it (endless); this is no {what}")
                size = anchors.get(event.anchor, 1)
            elif isinstance(event, yaml.ScalarEvent):
                size = 1
                if event.anchor is not None:
                    anchors[event.anchor] = 1
            else:
                continue
            stack[-1][1] += size
            if stack[-1][1] > MAX_YAML_VALUES:
                raise error(f"{where}: its aliases expand to more than {MAX_YAML_VALUES:,} "
                            f"values (an alias bomb?); this is no {what}")
    except yaml.YAMLError as exc:
        raise _not_yaml(exc, where, what, error, fix) from exc


def parse_yaml(text: str, where: str, what: str,
               error: type[KitchenactError] = ConfigError, fix: str | None = None) -> Any:
    """A YAML document (safe loader), its size and depth checked first.

    Raises:
        KitchenactError: (``error``) not YAML, too deep, or too large once expanded.
    """
    check_yaml_size(text, where, what, error, fix)
    yaml, loader = _yaml()
    try:
        return yaml.load(text, Loader=loader)  # noqa: S506 (a safe loader)
    except yaml.YAMLError as exc:
        raise _not_yaml(exc, where, what, error, fix) from exc
    except RecursionError:
        raise error(f"{where}: nested too deep; this is no {what}") from None


def read_yaml(path: Path | str, what: str, error: type[KitchenactError] = ConfigError) -> Any:
    """A YAML file of at most :data:`MAX_TEXT_BYTES`, its size and depth bounded.

    Args:
        path: the file.
        what: what it holds, for messages (``recipe``, ``truth file``...).
        error: the error to raise (the caller's kind: ``CalibrationError``...).

    Raises:
        ConfigError: (or ``error``) the file cannot be read, is binary or not UTF-8, is
            not YAML (with the line of the error), nests too deep or expands too far.
    """
    return parse_yaml(read_text(path, what, error), display_name(path), what, error)


def parse_json(text: str, where: str, what: str,
               error: type[KitchenactError] = SourceError) -> Any:
    """A JSON document.

    Raises:
        KitchenactError: (``error``) not JSON, or nested too deep to parse.
    """
    import json

    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise error(f"{where} line {exc.lineno}: not valid JSON; is this a {what}?") from None
    except RecursionError:
        raise error(f"{where}: nested too deep; this is no {what}") from None


def read_json(path: Path | str, what: str = "JSON file",
              error: type[KitchenactError] = SourceError) -> Any:
    """A JSON file.

    Raises:
        SourceError: (or ``error``) the file cannot be read, is binary or not JSON.
    """
    return parse_json(read_text(path, what, error), display_name(path), what, error)


def read_jsonl(path: Path | str, what: str = "JSON Lines file",
               error: type[KitchenactError] = SourceError) -> Iterator[dict[str, Any]]:
    """The records of a JSON Lines file, streamed (one line in memory at a time).

    A last line without its newline that does not parse (or decode) is what an
    interrupted writer leaves: it is skipped with a warning. A bad line elsewhere (not
    UTF-8, not JSON, not an object) is an error naming the line.

    Raises:
        SourceError: (or ``error``) the file cannot be read, or a line before the last is
            damaged.
    """
    import json

    path = Path(path)
    name = display_name(path)
    try:
        handle = path.open("rb")
    except OSError as exc:
        raise error(f"{name}: cannot read ({exc.strerror}); pass the results folder of "
                    "kitchenact run") from exc
    damaged = ("; the file is damaged: run the session again (kitchenact run) "
               "to rewrite it")
    with handle:
        number = 0
        pending = False
        for raw in handle:
            number += 1
            if pending:
                raise error(f"{name} line {number - 1}: not a JSON line{damaged}")
            if not raw.strip():
                continue
            try:
                record = json.loads(raw.decode("utf-8"))
            except (UnicodeDecodeError, json.JSONDecodeError, RecursionError):
                if raw.endswith(b"\n"):
                    raise error(f"{name} line {number}: not a JSON line{damaged}") from None
                pending = True
                continue
            if not isinstance(record, dict):
                raise error(f"{name} line {number}: expected a JSON object per line{damaged}")
            yield record
        if pending:
            log.warning("%s: last line is truncated (interrupted write?); skipped", name)


def read_image(path: Path | str, what: str, error: type[KitchenactError] = SourceError,
               flags: int | None = None, recording: Path | None = None) -> Any:
    """An image file decoded by OpenCV (BGR ``uint8``, or as ``flags`` ask).

    Any file name works (see :func:`opencv_path`); what libjpeg or libpng print about a
    damaged file becomes one warning of ours (one per ``recording``, when the image is
    a frame of one: a folder of images).

    Raises:
        KitchenactError: (``error``) the file cannot be read or is no image OpenCV decodes.
    """
    import cv2

    path = Path(path)
    head = read_head(path, what, error)
    with opencv_path(path) as name, library_messages(display_name(recording or path)):
        image = cv2.imread(name, cv2.IMREAD_COLOR if flags is None else flags)
    if image is None:
        kind = _kind_of(head)
        said = f" (it is {kind})" if kind is not None and kind not in _IMAGE_KINDS else ""
        raise error(f"{display_name(path)}: cannot read this image as {what}{said}")
    return image


def read_head(path: Path, what: str, error: type[KitchenactError]) -> bytes:
    """The first bytes of a file, to tell what it is (and that it can be read).

    Raises:
        KitchenactError: (``error``) the file is missing, a folder or unreadable.
    """
    try:
        with path.open("rb") as handle:
            return handle.read(16)
    except OSError as exc:
        raise error(f"{display_name(path)}: cannot read {what} ({exc.strerror or exc})") \
            from exc


@contextlib.contextmanager
def opencv_path(path: Path | str) -> Iterator[str]:
    """A name to hand OpenCV's file functions (``imread``, ``VideoCapture``) for ``path``.

    A name that is not UTF-8 crashes ``VideoCapture`` (a segmentation fault) and fails
    ``imread``; one holding ``%`` is taken for an image-sequence pattern: such a file is
    opened here and handed over as ``/proc/self/fd/N`` for the block. Other names are
    handed over as they are.
    """
    text = str(path)
    try:
        text.encode("utf-8")
        plain = "%" not in text
    except UnicodeEncodeError:
        plain = False
    if plain or not Path("/proc/self/fd").is_dir():
        yield text
        return
    fd = os.open(path, os.O_RDONLY)
    try:
        yield f"/proc/self/fd/{fd}"
    finally:
        os.close(fd)


# What the C libraries under OpenCV print on their own (to file descriptor 2, past Python):
# the start of a line, and the library that prints it.
LIBRARY_LINES: tuple[tuple[str, str], ...] = (
    ("Corrupt JPEG data", "the JPEG decoder (libjpeg)"),
    ("Premature end of JPEG", "the JPEG decoder (libjpeg)"),
    ("Invalid JPEG", "the JPEG decoder (libjpeg)"),
    ("Invalid SOS", "the JPEG decoder (libjpeg)"),
    ("Invalid progressive", "the JPEG decoder (libjpeg)"),
    ("Inconsistent progression", "the JPEG decoder (libjpeg)"),
    ("Unsupported marker", "the JPEG decoder (libjpeg)"),
    ("Unsupported JPEG", "the JPEG decoder (libjpeg)"),
    ("Not a JPEG", "the JPEG decoder (libjpeg)"),
    ("JPEG datastream", "the JPEG decoder (libjpeg)"),
    ("Huffman table", "the JPEG decoder (libjpeg)"),
    ("Quantization table", "the JPEG decoder (libjpeg)"),
    ("Sampling factors", "the JPEG decoder (libjpeg)"),
    ("Warning: unknown JFIF", "the JPEG decoder (libjpeg)"),
    ("Bogus ", "the JPEG decoder (libjpeg)"),
    ("libpng ", "the PNG decoder (libpng)"),
    ("[mov,mp4", "the video decoder (ffmpeg)"),
    ("[h264 @", "the video decoder (ffmpeg)"),
    ("[hevc @", "the video decoder (ffmpeg)"),
    ("[mjpeg @", "the video decoder (ffmpeg)"),
    ("[mpeg4 @", "the video decoder (ffmpeg)"),
    ("[matroska", "the video decoder (ffmpeg)"),
    ("[avi @", "the video decoder (ffmpeg)"),
    ("[ WARN:", "OpenCV"),
    ("[ERROR:", "OpenCV"),
)

_native_lock = threading.Lock()
_native_capture: list[int] = []  # the descriptor of one reusable temporary file
_reported: set[tuple[str, str]] = set()


_recording: list[str] = []  # the recording being read, named in warnings about a topic


def forget_library_reports(recording: Path | str | None = None) -> None:
    """Let :func:`library_messages` warn again: each session gets its own warnings.

    They name ``recording`` where the decoder knows only the topic.
    """
    _reported.clear()
    _recording[:] = [] if recording is None else [display_name(recording)]


class LibraryLines:
    """What the C libraries printed during a :func:`library_messages` block."""

    def __init__(self, where: str) -> None:
        self.where = where
        self.lines: list[tuple[str, str]] = []  # (library, its line), known after the block

    def first(self) -> str:
        """The first library line, shortened (empty when none)."""
        return quote(self.lines[0][1], 90) if self.lines else ""

    def warn(self) -> None:
        """One warning of ours per file (or topic) and library."""
        for library, text in self.lines:
            if (self.where, library) in _reported:
                log.debug("%s: %s: %s", self.where, library, text)
                continue
            _reported.add((self.where, library))
            where = printable(self.where)
            if where.startswith("topic ") and _recording:
                where = f"{_recording[0]}: {where}"
            log.warning("%s: %s reports %s; what it could decode is used (its further "
                        "reports here are not shown)", where, library, quote(text, 90))


@contextlib.contextmanager
def library_messages(where: str, warn: bool = True) -> Iterator[LibraryLines]:
    """Catch what the C libraries print to the process's stderr during the block.

    libjpeg's ``Corrupt JPEG data ...``, ffmpeg's ``moov atom not found`` and the like
    become one warning of ours per ``where`` (a file or a topic) and library (or, with
    ``warn=False``, are left in the :class:`LibraryLines` yielded, for the caller's own
    line); any other output of the block (another thread's log line) is passed on as it
    was.
    """
    said = LibraryLines(where)
    with _native_lock:
        try:
            sys.stderr.flush()
            saved = os.dup(2)
        except (OSError, ValueError):  # no stderr to catch: nothing to turn into ours
            yield said
            return
        if not _native_capture:  # one file for every call, emptied only when written to
            with tempfile.TemporaryFile() as spare:
                _native_capture.append(os.dup(spare.fileno()))  # outlives the file object
        capture = _native_capture[0]
        os.dup2(capture, 2)
        try:
            yield said
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            caught = b""
            written = os.lseek(capture, 0, os.SEEK_CUR)
            if written:
                caught = os.pread(capture, written, 0)
                os.ftruncate(capture, 0)
                os.lseek(capture, 0, os.SEEK_SET)
    if caught:
        _sort_library_lines(caught, said)
        if warn:
            said.warn()


def _sort_library_lines(caught: bytes, said: LibraryLines) -> None:
    passed = bytearray()
    for raw in caught.splitlines(keepends=True):
        text = raw.decode("utf-8", "replace").strip()
        library = next((name for start, name in LIBRARY_LINES if text.startswith(start)), None)
        if library is None:
            passed += raw
        else:
            said.lines.append((library, text.split("] ", 1)[-1] if text.startswith("[") else text))
    if passed:
        with contextlib.suppress(OSError):
            os.write(2, bytes(passed))
