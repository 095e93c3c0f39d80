"""Strings files: one interaction string per object and session, as JSON Lines.

The contract (DESIGN.md): one JSON object a line,
``{"id": str, "class": str|null, "string": "IIAAC...", "group": str, "subject": str|null}``.
``id`` is the object *instance* (``cup#1`` of ``run``, ``person1/bowl#1`` of CAD-120): the
random splits keep all strings of one id on the same side; ``group`` is the session or
video the string comes from. Extra keys are kept (CAD-120 adds ``affordance``,
``object``, ``activity``; ``classify`` adds ``predicted``), and ``--label KEY`` lets
``train``/``evaluate`` use another key than ``class`` as the class.

Optional key ``appearance``: the object's normalised visual-word histogram (a list of
numbers summing to 1, or all zeros; :mod:`.appearance`), for the appearance and combined
kernels of ``evaluate``.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from kitchenact_cli.errors import ConfigError, SourceError
from kitchenact_cli.functional.appearance import (
    FEATURES_FILE,
    SessionFeatures,
    Vocabulary,
    object_histograms,
)
from kitchenact_cli.functional.kernel import ALPHABET
from kitchenact_cli.outputs.results import write_text_atomic
from kitchenact_cli.user_files import read_yaml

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
    appearance = record.get("appearance")
    if appearance is not None and not (
        isinstance(appearance, list)
        and appearance
        and all(isinstance(v, (int, float)) and v >= 0 for v in appearance)
    ):
        raise SourceError(
            f"{where}: 'appearance' must be a list of non-negative numbers (a visual-word "
            "histogram) or null"
        )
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
    data = read_yaml(path, "class table", ConfigError)
    if not isinstance(data, dict) or not all(
        isinstance(k, str) and isinstance(v, str) for k, v in data.items()
    ):
        raise ConfigError(f"{path}: expected a mapping of object label to class name")
    table.update(data)
    return table


def _objects_files(source: Path) -> list[tuple[Path, str]]:
    """The ``objects.json`` files of a source, each with its session name.

    The name is the folder's path below ``source`` (``seed2/coffee``), so sessions of the
    same name in different folders stay apart.
    """
    if source.is_file():
        return [(source, source.parent.name)]
    if not source.is_dir():
        raise SourceError(f"{source}: no such file or folder")
    found = sorted(source.rglob("objects.json"))
    if not found:
        raise SourceError(
            f"{source}: no objects.json below it; run `kitchenact run` on recordings with "
            "hands (tf or the hand detector) first"
        )
    return [(f, f.parent.relative_to(source).as_posix() if f.parent != source
             else source.name) for f in found]


def run_records(
    sources: list[Path],
    classes: dict[str, str],
    vocabulary: Vocabulary | None = None,
    frames: str = "one",
    seed: int = 0,
) -> list[Record]:
    """Strings of the objects in ``run`` results (``objects.json`` with ``string``).

    Args:
        sources: ``objects.json`` files or folders searched for them (a ``run --out``
            folder holds one per session).
        classes: object label -> functional class; other labels get class ``null``.
        vocabulary: with it, each object also gets ``appearance``, its visual-word
            histogram from the session's ``appearance.npz`` (``functional appearance``).
        frames: ``one`` random view per object or ``all`` views pooled.
        seed: seed of the random view.

    Returns:
        One record per object with a string: ``id`` is ``session/object`` (objects of
        different sessions are different instances), ``group`` the session (the folder's
        path below the source), ``subject`` from the file's ``subject`` key or ``null``,
        plus ``label`` (and ``appearance``).

    Raises:
        SourceError: a missing path, unreadable JSON, objects without a string, or (with
            a vocabulary) a session without ``appearance.npz``.

    """
    rng = np.random.default_rng(seed)
    records: list[Record] = []
    for path, group in [f for s in sources for f in _objects_files(s)]:
        histograms = None
        if vocabulary is not None:
            features_path = path.parent / FEATURES_FILE
            if not features_path.is_file():
                raise SourceError(
                    f"{features_path}: missing; run `kitchenact functional appearance` on "
                    "the recording first"
                )
            histograms = object_histograms(
                SessionFeatures.load(features_path), vocabulary, frames, rng
            )
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
            objects = data["objects"]
        except OSError as exc:
            raise SourceError(f"{path}: cannot read ({exc.strerror})") from exc
        except (json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError) as exc:
            raise SourceError(f"{path}: not a run objects.json ({exc})") from exc
        for number, obj in enumerate(objects):
            where = f"{path} object {number}"
            if not isinstance(obj, dict) or not isinstance(obj.get("string"), str):
                raise SourceError(f"{where}: no 'string' (was the run made without hands?)")
            label = str(obj.get("label", ""))
            record: Record = {
                "id": f"{group}/{obj.get('id', f'{label}#{number + 1}')}",
                "class": classes.get(label),
                "string": obj["string"],
                "group": group,
                "subject": data.get("subject") if isinstance(data, dict) else None,
                "label": label,
            }
            if histograms is not None:
                histogram = histograms.get(str(obj.get("id")))
                record["appearance"] = (
                    None if histogram is None else [round(float(v), 6) for v in histogram]
                )
            records.append(check_record(record, where))
    return records
