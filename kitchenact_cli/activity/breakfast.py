"""Importer of the Breakfast Actions dataset's labels (Kuehne et al., CVPR 2014).

Each session file ``segments/P<person>_<dish>.txt`` holds run-length coded per-frame labels
(``start_frame end_frame label``, inclusive) at 15 fps; a label is ``verb_object``
(``pour_milk``) or ``SIL``. The importer turns them into what ``kitchenact run`` would have
written, without vision:

- motion: a frame is moving while an action (any label but SIL) is under way;
- events: after each action, an analysed static state listing every object on the counter
  with its action (ADD the first time the action touches it, MOVE later, UNCHANGED for the
  others), at the first frame after the action;

with the objects each label touches read from the documented table
``kitchenact_cli/data/breakfast_objects.yaml`` (docs/breakfast.md).
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from kitchenact_cli.errors import ConfigError, SourceError
from kitchenact_cli.activity.rescore import RecordedSession
from kitchenact_cli.user_files import display_name, quote, read_text, read_yaml

MAPPING_FILE = Path(__file__).resolve().parents[1] / "data" / "breakfast_objects.yaml"
"""The shipped verb/object table."""

DISHES = (
    "cereals",
    "coffee",
    "friedegg",
    "juice",
    "milk",
    "pancake",
    "salat",
    "sandwich",
    "scrambledegg",
    "tea",
)
"""The ten dishes of the dataset (``milk`` is chocolate milk)."""

BACKGROUND = "SIL"
CONTAINER = "$container"
_NAME = re.compile(r"^(?P<person>P\d+)_(?P<dish>[A-Za-z]+)$")
_FPS = re.compile(r"(-?[0-9.]+(?:e[-+]?[0-9]+)?|nan|inf)\s*fps", re.IGNORECASE)
# Bounds on a label file's numbers (no camera films faster; no session lasts longer): a
# damaged number beyond them would otherwise size the per-frame arrays.
MAX_LABEL_FPS = 1000.0
MAX_LABEL_SECONDS = 24 * 3600


@dataclass(frozen=True, slots=True)
class ObjectMapping:
    """The verb/object table.

    Attributes:
        labels: ``{label: objects it touches}``; entries may be ``$container`` or
            ``$container|fallback``.
        containers: objects ``$container`` may stand for.
        source: the file it was read from.
    """

    labels: dict[str, tuple[str, ...]]
    containers: tuple[str, ...]
    source: Path | None = None

    def objects(self) -> frozenset[str]:
        """Every object the table can name."""
        names = set(self.containers)
        for entries in self.labels.values():
            for entry in entries:
                if entry.startswith(CONTAINER):
                    _, _, fallback = entry.partition("|")
                    if fallback:
                        names.add(fallback)
                else:
                    names.add(entry)
        return frozenset(names)


def load_mapping(path: Path | str | None = None) -> ObjectMapping:
    """Read a verb/object table (the shipped one by default).

    Raises:
        ConfigError: unreadable, not YAML, or entries that are not lists of names.
    """
    path = Path(path) if path is not None else MAPPING_FILE
    data = read_yaml(path, "object mapping")
    if not isinstance(data, dict) or not isinstance(data.get("labels"), dict):
        raise ConfigError(f"{path}: expected a mapping with 'labels' (and 'containers')")
    unknown = sorted(set(data) - {"labels", "containers"})
    if unknown:
        raise ConfigError(f"{path}: unknown key {quote(unknown[0])}; known: labels, containers")
    labels: dict[str, tuple[str, ...]] = {}
    for label, entries in data["labels"].items():
        if entries is None:
            entries = []
        if not isinstance(entries, list) or not all(isinstance(e, str) for e in entries):
            raise ConfigError(f"{path}: label {quote(label)} must map to a list of object names")
        labels[str(label)] = tuple(entries)
    containers = data.get("containers") or []
    if not isinstance(containers, list) or not all(isinstance(c, str) for c in containers):
        raise ConfigError(f"{path}: containers must be a list of object names")
    return ObjectMapping(labels=labels, containers=tuple(containers), source=path)


@dataclass(frozen=True, slots=True)
class Segment:
    """One run of equal labels: frames ``start`` to ``end`` inclusive."""

    start: int
    end: int
    label: str


@dataclass(frozen=True, slots=True)
class BreakfastSession:
    """One session's labels.

    Attributes:
        name: the file's stem (``P16_coffee``).
        person: ``P16``. dish: ``coffee`` (the truth).
        fps: frames per second (15 unless the file's header says otherwise).
        segments: the label runs in frame order.
        path: the file.
    """

    name: str
    person: str
    dish: str
    fps: float
    segments: tuple[Segment, ...]
    path: Path

    @property
    def frames(self) -> int:
        """Number of frames (the last segment's end + 1)."""
        return self.segments[-1].end + 1 if self.segments else 0

    def labels(self) -> set[str]:
        """Every label the session uses."""
        return {s.label for s in self.segments}


def _frame_rate(text: str, where: str) -> float:
    """The ``N fps`` of a header line, a number in (0, 1000].

    Raises:
        SourceError: not a number, zero, negative, not finite or beyond 1000.
    """
    try:
        fps = float(text)
    except ValueError:
        fps = math.nan
    if not 0 < fps <= MAX_LABEL_FPS:  # also refuses NaN
        raise SourceError(f"{where}: {quote(text)} fps is no frame rate; "
                          f"write a number in (0, {MAX_LABEL_FPS:g}], e.g. '# 15 fps'")
    return fps


def read_session(path: Path | str) -> BreakfastSession:
    """Read one ``segments/P<person>_<dish>.txt`` file.

    Raises:
        SourceError: unreadable, a name not ``P<n>_<dish>``, or a malformed line.
    """
    path = Path(path)
    match = _NAME.match(path.stem)
    if match is None:
        raise SourceError(f"{path}: not a Breakfast session file (expected P<n>_<dish>.txt)")
    lines = read_text(path, "Breakfast segment file", SourceError).splitlines()
    fps = 15.0
    segments: list[Segment] = []
    for number, line in enumerate(lines, 1):
        text = line.strip()
        if not text:
            continue
        if text.startswith("#"):
            found = _FPS.search(text)
            if found:
                fps = _frame_rate(found.group(1), f"{display_name(path)} line {number}")
            continue
        parts = text.split()
        try:
            start, end, label = int(parts[0]), int(parts[1]), parts[2]
        except (IndexError, ValueError):
            raise SourceError(
                f"{path} line {number}: expected 'start_frame end_frame label'"
            ) from None
        if start < 0 or end > fps * MAX_LABEL_SECONDS:
            raise SourceError(
                f"{display_name(path)} line {number}: frame {max(start, end, key=abs)} is "
                f"outside any recording (more than {MAX_LABEL_SECONDS // 3600} h at "
                f"{fps:g} fps, or negative); fix the frame numbers"
            )
        if end < start or (segments and start <= segments[-1].end):
            raise SourceError(f"{path} line {number}: frames {start}-{end} out of order")
        segments.append(Segment(start, end, label))
    if not segments:
        raise SourceError(f"{path}: no labelled frames")
    return BreakfastSession(
        name=path.stem,
        person=match["person"],
        dish=match["dish"],
        fps=fps,
        segments=tuple(segments),
        path=path,
    )


def find_sessions(directory: Path | str) -> list[Path]:
    """The session files of a Breakfast folder (its ``segments/``, or the folder itself).

    Raises:
        SourceError: the folder does not exist or holds no session file.
    """
    directory = Path(directory)
    if not directory.is_dir():
        raise SourceError(f"{directory}: Breakfast folder not found")
    folder = directory / "segments" if (directory / "segments").is_dir() else directory
    files = sorted(p for p in folder.glob("P*_*.txt") if _NAME.match(p.stem))
    if not files:
        raise SourceError(f"{folder}: no Breakfast session files (P<n>_<dish>.txt)")
    return files


def _resolve(entries: Sequence[str], last_container: str | None) -> list[str]:
    objects: list[str] = []
    for entry in entries:
        if entry.startswith(CONTAINER):
            _, _, fallback = entry.partition("|")
            entry = last_container or fallback
            if not entry:
                continue
        if entry not in objects:
            objects.append(entry)
    return objects


EVENT_AT = ("start", "end")
"""When an action's event is placed: at its first frame, or at the first frame after it."""


def session_events(
    session: BreakfastSession, mapping: ObjectMapping, event_at: str = "start"
) -> list[dict[str, Any]]:
    """The events.jsonl records of a session: one per action.

    Each lists the objects on the counter once the action has touched its objects.

    Args:
        session: the labels.
        mapping: the verb/object table.
        event_at: ``start``: the event is at the action's first frame (what a hand tracker
            or the labels know: the objects are being handled); ``end``: at the first frame
            after it (when the thesis' camera sees the static scene again, which delays
            everything by one action).

    Raises:
        ConfigError: a label the mapping does not list (name the label and the table).
    """
    on_counter: dict[str, str] = {}  # label -> id, in order of arrival
    last_container: str | None = None
    events: list[dict[str, Any]] = []
    for segment in session.segments:
        if segment.label == BACKGROUND:
            continue
        entries = mapping.labels.get(segment.label)
        if entries is None:
            raise ConfigError(
                f"{session.path}: label {segment.label!r} is not in the object mapping "
                f"{mapping.source}; add it there"
            )
        touched = _resolve(entries, last_container)
        for name in touched:
            if name in mapping.containers:
                last_container = name
        arrived = [name for name in touched if name not in on_counter]
        for name in arrived:
            on_counter[name] = f"{name}#1"
        objects = []
        for name, ident in on_counter.items():
            if name in arrived:
                action = "ADD"
            elif name in touched:
                action = "MOVE"
            else:
                action = "UNCHANGED"
            objects.append(
                {
                    "id": ident,
                    "label": name,
                    "distance": None,
                    "x_mm": None,
                    "y_mm": None,
                    "bbox": None,
                    "action": action,
                }
            )
        frame = segment.start if event_at == "start" else min(segment.end + 1, session.frames - 1)
        events.append({"frame": frame, "t": frame / session.fps, "objects": objects})
    return events


def session_motion(session: BreakfastSession) -> npt.NDArray[np.bool_]:
    """Moving flag per frame, shape ``(frames,)``: True while an action is under way."""
    moving = np.zeros(session.frames, dtype=bool)
    for segment in session.segments:
        if segment.label != BACKGROUND:
            moving[segment.start : segment.end + 1] = True
    return moving


def to_recorded(
    session: BreakfastSession, mapping: ObjectMapping, event_at: str = "start"
) -> RecordedSession:
    """The session as ``rescore`` sees a recorded one (motion per frame and events).

    ``event_at`` as in :func:`session_events`.
    """
    if event_at not in EVENT_AT:
        raise ConfigError(f"event_at must be one of {', '.join(EVENT_AT)}, got {event_at!r}")
    return RecordedSession.from_records(
        name=session.name,
        fps=session.fps,
        moving=session_motion(session),
        events=session_events(session, mapping, event_at),
        group=session.person,
        truth=session.dish,
    )


def iter_sessions(directory: Path | str) -> Iterator[BreakfastSession]:
    """Every session of a Breakfast folder, read."""
    for path in find_sessions(directory):
        yield read_session(path)


def unmapped_labels(labels: set[str], mapping: ObjectMapping) -> list[str]:
    """Labels missing from the mapping table."""
    return sorted(label for label in labels if label not in mapping.labels)
