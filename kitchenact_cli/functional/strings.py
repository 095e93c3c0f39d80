"""Strings files: one interaction string per object and session, as JSON Lines.

The contract (DESIGN.md): one JSON object a line,
``{"id": str, "class": str|null, "string": "IIAAC...", "group": str, "subject": str|null}``.
``id`` is the object *instance* (``cup#1`` of ``run``, ``person1/bowl#1`` of CAD-120): the
random splits keep all strings of one id on the same side; ``group`` is the session or
video the string comes from. Extra keys are kept (CAD-120 adds ``affordance``,
``object``, ``activity``; ``classify`` adds ``predicted``), and ``--label KEY`` lets
``train``/``evaluate`` use another key than ``class`` as the class.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import yaml

from kitchenact_cli.errors import ConfigError, SourceError
from kitchenact_cli.functional.kernel import ALPHABET
from kitchenact_cli.results import write_text_atomic

Record = dict[str, Any]

OBJECT_CLASSES: dict[str, str] = {
    "bowl": "container",
    "cup": "container",
    "glass": "container",
    "cereal": "ingredient",
    "chocolate": "ingredient",
    "coffee": "ingredient",
    "juice": "ingredient",
    "milk": "ingredient",
    "sugar": "ingredient",
    "spoon": "tool",
    "plate": "support area",
}
"""Object label -> functional class for the objects the shipped recipes use (``run``)."""

REQUIRED = ("id", "class", "string", "group", "subject")


def check_record(record: Any, where: str) -> Record:
    """Check one record against the contract.

    Raises:
        SourceError: not an object, a key missing or of the wrong type, a bad state.

    """
    if not isinstance(record, dict):
        raise SourceError(f"{where}: expected a JSON object")
    for key in REQUIRED:
        if key not in record:
            raise SourceError(f"{where}: key {key!r} is missing (needs {', '.join(REQUIRED)})")
    for key, nullable in (("id", False), ("string", False), ("group", False),
                          ("class", True), ("subject", True)):  # fmt: skip
        value = record[key]
        if not (isinstance(value, str) or (nullable and value is None)):
            kind = "text or null" if nullable else "text"
            raise SourceError(f"{where}: {key!r} must be {kind}, got {value!r}")
    bad = set(record["string"]) - set(ALPHABET)
    if bad:
        raise SourceError(
            f"{where}: string has states {''.join(sorted(bad))!r}; allowed {ALPHABET}"
        )
    return record


def read_strings(path: Path) -> list[Record]:
    """Read a strings file (blank lines skipped).

    Raises:
        SourceError: missing, not JSON Lines, or a record off the contract.

    """
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise SourceError(f"{path}: cannot read strings file ({exc.strerror})") from exc
    except UnicodeDecodeError as exc:
        raise SourceError(f"{path}: not a text file") from exc
    records = []
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        try:
            value = json.loads(line)
        except json.JSONDecodeError as exc:
            raise SourceError(f"{path} line {number}: not JSON ({exc.msg})") from exc
        records.append(check_record(value, f"{path} line {number}"))
    return records


def write_strings(path: Path, records: Iterable[Record]) -> int:
    """Write records as a strings file, atomically; returns how many."""
    lines = [json.dumps(r, separators=(",", ":")) for r in records]
    write_text_atomic(path, "".join(line + "\n" for line in lines))
    return len(lines)


def load_class_table(path: Path | None) -> dict[str, str]:
    """Object label -> class: :data:`OBJECT_CLASSES`, updated by a YAML mapping file.

    Raises:
        ConfigError: unreadable, not YAML, or not a mapping of text to text.

    """
    table = dict(OBJECT_CLASSES)
    if path is None:
        return table
    try:
        data = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read class table ({exc.strerror})") from exc
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML") from exc
    if not isinstance(data, dict) or not all(
        isinstance(k, str) and isinstance(v, str) for k, v in data.items()
    ):
        raise ConfigError(f"{path}: expected a mapping of object label to class name")
    table.update(data)
    return table


def _objects_files(source: Path) -> list[Path]:
    if source.is_file():
        return [source]
    if not source.is_dir():
        raise SourceError(f"{source}: no such file or folder")
    found = sorted(source.rglob("objects.json"))
    if not found:
        raise SourceError(
            f"{source}: no objects.json below it; run `kitchenact run` on recordings with "
            "hands (tf or the hand detector) first"
        )
    return found


def run_records(sources: list[Path], classes: dict[str, str]) -> list[Record]:
    """Strings of the objects in ``run`` results (``objects.json`` with ``string``).

    Args:
        sources: ``objects.json`` files or folders searched for them (a ``run --out``
            folder holds one per session).
        classes: object label -> functional class; other labels get class ``null``.

    Returns:
        One record per object with a string: ``id`` the object id, ``group`` the session
        folder, ``subject`` from the file's ``subject`` key or ``null``, plus ``label``.

    Raises:
        SourceError: a missing path, unreadable JSON, or objects without a string.

    """
    records: list[Record] = []
    for path in [f for s in sources for f in _objects_files(s)]:
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
            objects = data["objects"]
        except OSError as exc:
            raise SourceError(f"{path}: cannot read ({exc.strerror})") from exc
        except (json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError) as exc:
            raise SourceError(f"{path}: not a run objects.json ({exc})") from exc
        group = path.parent.name
        for number, obj in enumerate(objects):
            where = f"{path} object {number}"
            if not isinstance(obj, dict) or not isinstance(obj.get("string"), str):
                raise SourceError(f"{where}: no 'string' (was the run made without hands?)")
            label = str(obj.get("label", ""))
            record = {
                "id": str(obj.get("id", f"{label}#{number + 1}")),
                "class": classes.get(label),
                "string": obj["string"],
                "group": group,
                "subject": data.get("subject") if isinstance(data, dict) else None,
                "label": label,
            }
            records.append(check_record(record, where))
    return records
