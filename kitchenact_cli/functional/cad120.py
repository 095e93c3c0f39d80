"""Interaction strings from the CAD-120 qualitative spatial relations (QSR files).

A QSR file (``qsr/personN/<activity>_<videoid>.txt``) names its entities on line 1
(``Head,RH,LH,<objects>``) and then has one line per unordered pair, in the order of
``itertools.combinations`` over the entities, ``A,B:`` followed by one relation per frame
(about 30 fps): 0 touching (< 0.25 m), 1 near (< 0.8 m), 2 far. The rules that turn them
into states (documented with reasons in docs/functional.md):

* hand relation: the closest hand (the smaller relation of RH and LH), or one hand with
  ``hand="right"``/``"left"``; it is used as an ordinal distance with ``D1 = 2`` (far) and
  ``D2 = 1`` (touch), so far -> I, near -> A or L by the direction of the last change
  (entered from far: A, from touch: L), touch -> C or U
  (:func:`~kitchenact_cli.functional.states.states_from_distances`);
* in use: a touch frame is U when the object is being moved or used. Moved: during the
  touch episode (a maximal run of touch frames), extended by ``margin`` frames on both
  sides because the 6-frame smoothing of the relations delays changes, one of the object's
  relations to another object changes while that other object is not held by a hand
  (within ``margin`` frames; a held one is the one moving: a microwave does not move when
  a bowl is put into it); the whole episode is then U (a carried object moves all the time
  it is held, not only at the frame a relation flips). Used: a touch frame where the
  object also touches the head (drinking from a cup) is U (``head_use``). The plain
  reading (``attribute=False, head_use=False``) counts every relation change;
* two optional rules, off by default (measured in docs/functional.md: neither helps
  reliably on subjects 1, 3, 4): ``busy_idle``, a near frame is I when every hand near the
  object is touching another object (the hand works elsewhere; "near" < 0.8 m covers
  most of a counter, so without it I is about 2% of all frames); ``lookahead``, the
  direction of a near run read from both of its ends, as the recording is offline: near
  before a touch is A, after one L, between two touches the first half L and the second
  A, between far and far (or the video's ends) the first half A and the second L.

Labels: ``class`` from the object name (:data:`NAME_CLASSES`), ``affordance`` the
object's most frequent non-stationary affordance over the video's segments in
``Segmentation_labeling.txt`` (ties: the one seen first; never anything but stationary:
``stationary``).
"""

from __future__ import annotations

import itertools
import re
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from kitchenact_cli.errors import SourceError
from kitchenact_cli.functional.states import states_from_distances

NAME_CLASSES: dict[str, str | None] = {
    "bowl": "container",
    "cup": "container",
    "box": "ingredient",
    "milk": "ingredient",
    "medcinebox": "ingredient",
    "cloth": "tool",
    "plate": "support area",
    # stationary, receives objects put into it, never carried: treated by the hands like a
    # place to put things (docs/functional.md gives the reasons and the other choice)
    "microwave": "support area",
    "book": None,  # none of the four functional classes
}
"""Object name -> functional class (``None``: no class, left out of training)."""

_HANDS = {"closest": ("RH", "LH"), "right": ("RH",), "left": ("LH",)}


@dataclass(frozen=True, slots=True)
class QsrVideo:
    """The relations of one CAD-120 video.

    Attributes:
        path: the QSR file.
        video_id: the numeric id at the end of the file name.
        activity: the high-level activity (the file name before the id).
        subject: the folder name (``person1`` ...).
        entities: ``Head``, ``RH``, ``LH`` and the objects, in file order.
        relations: ``int8`` of shape ``(pairs, frames)``, 0 touch / 1 near / 2 far, one
            row per pair in ``itertools.combinations(range(len(entities)), 2)`` order.

    """

    path: Path
    video_id: str
    activity: str
    subject: str
    entities: tuple[str, ...]
    relations: npt.NDArray[np.int8]

    @property
    def objects(self) -> tuple[str, ...]:
        """The object entities (after Head, RH, LH)."""
        return self.entities[3:]

    @property
    def frames(self) -> int:
        """Number of frames."""
        return int(self.relations.shape[1])

    def pair(self, a: int, b: int) -> npt.NDArray[np.int8]:
        """Relations between entities ``a`` and ``b`` (indices), shape ``(frames,)``."""
        a, b = min(a, b), max(a, b)
        n = len(self.entities)
        row = a * n - a * (a + 1) // 2 + (b - a - 1)  # rank in combinations order
        return self.relations[row]


def read_qsr(path: Path) -> QsrVideo:
    """Read one QSR file.

    Raises:
        SourceError: unreadable, or not a QSR file (header, pair names or lengths wrong).

    """
    try:
        lines = path.read_text(encoding="utf-8").split()
    except (OSError, UnicodeDecodeError) as exc:
        raise SourceError(f"{path}: cannot read CAD-120 QSR file ({exc})") from exc
    if not lines:
        raise SourceError(f"{path}: empty file, expected a CAD-120 QSR header")
    entities = tuple(lines[0].split(","))
    if entities[:3] != ("Head", "RH", "LH") or len(entities) < 4:
        raise SourceError(f"{path}: line 1 must be Head,RH,LH,<objects>, got {lines[0]!r}")
    pairs = list(itertools.combinations(range(len(entities)), 2))
    if len(lines) - 1 != len(pairs):
        raise SourceError(
            f"{path}: {len(entities)} entities need {len(pairs)} pair lines, found {len(lines) - 1}"
        )
    rows = []
    for number, ((a, b), line) in enumerate(zip(pairs, lines[1:], strict=True), start=2):
        name, _, values = line.partition(":")
        if name != f"{entities[a]},{entities[b]}":
            raise SourceError(
                f"{path} line {number}: expected pair {entities[a]},{entities[b]}, got {name!r}"
            )
        try:
            rows.append(np.array(values.split(","), dtype=np.int8))
        except ValueError as exc:
            raise SourceError(f"{path} line {number}: relations must be 0, 1 or 2") from exc
    if len({r.size for r in rows}) != 1:
        raise SourceError(f"{path}: pair lines have different numbers of frames")
    relations = np.stack(rows)
    if relations.min() < 0 or relations.max() > 2:
        raise SourceError(f"{path}: relations must be 0, 1 or 2")
    match = re.fullmatch(r"(.+)_(\d+)", path.stem)
    activity, video_id = (match.group(1), match.group(2)) if match else (path.stem, path.stem)
    return QsrVideo(path, video_id, activity, path.parent.name, entities, relations)


@dataclass(frozen=True, slots=True)
class Cad120Options:
    """The choices of the relation -> state rules (module docstring).

    Attributes:
        hand: ``closest``, ``right`` or ``left``.
        attribute: a change of the relation to another object counts as this object moving
            only while the other object is not held (``False``: every change counts, the
            plain reading).
        head_use: a touch while the object also touches the head is U (drinking).
        margin: frames added on both sides of a touch episode (and of the other object's
            holding, for ``attribute``) when looking for changes.
        busy_idle: a near frame is I when every hand near this object is touching another
            object (the hand works elsewhere; ``near`` < 0.8 m covers most of the counter).
        lookahead: A/L of a near run from both of its ends (the recording is offline):
            near before a touch is A, after a touch L; between two touches the first half
            is L and the second A; between far and far the first half A, the second L.

    """

    hand: str = "closest"
    attribute: bool = True
    head_use: bool = True
    margin: int = 15
    busy_idle: bool = False
    lookahead: bool = False

    def __post_init__(self) -> None:
        if self.hand not in _HANDS:
            raise ValueError(f"hand must be one of {sorted(_HANDS)}, got {self.hand!r}")
        if self.margin < 0:
            raise ValueError("margin must be >= 0")


def _dilate(mask: npt.NDArray[np.bool_], width: int) -> npt.NDArray[np.bool_]:
    """``mask`` widened by ``width`` frames on both sides."""
    if width <= 0 or not mask.any():
        return mask
    kernel = np.ones(2 * width + 1)
    return np.convolve(mask.astype(np.float64), kernel, mode="same") > 0.5


def object_states(video: QsrVideo, obj: int, options: Cad120Options) -> str:
    """Compute the state string of object ``obj`` (index into :attr:`QsrVideo.entities`, >= 3).

    The rules of the module docstring; ``docs/functional.md`` gives the reasons.
    """
    right, left = video.entities.index("RH"), video.entities.index("LH")

    def held(entity: int) -> npt.NDArray[np.bool_]:
        return np.minimum(video.pair(right, entity), video.pair(left, entity)) == 0

    hands = [video.entities.index(h) for h in _HANDS[options.hand]]
    hand = np.min([video.pair(h, obj) for h in hands], axis=0).astype(np.float64)
    change = np.zeros(video.frames, bool)
    for other in range(3, len(video.entities)):
        if other == obj:
            continue
        rel = video.pair(obj, other)
        flips = np.zeros(video.frames, bool)
        flips[1:] = rel[1:] != rel[:-1]
        if options.attribute:
            # the other object was carried: the change is its movement, not ours
            flips &= ~_dilate(held(other), options.margin)
        change |= flips
    touch = hand == 0
    moving = np.zeros(video.frames, bool)
    for start, stop in _true_runs(touch):
        lo, hi = max(0, start - options.margin), min(video.frames, stop + options.margin)
        if change[lo:hi].any():
            moving[start:stop] = True
    if options.head_use:
        moving |= touch & (video.pair(0, obj) == 0)
    states = np.array(list(states_from_distances(hand, d1=2.0, d2=1.0, moving=moving)))
    near = hand == 1
    if options.lookahead:
        for start, stop in _true_runs(near):
            before = hand[start - 1] if start > 0 else 2.0  # the start of a video: as far
            after = hand[stop] if stop < video.frames else 2.0
            mid = (start + stop + 1) // 2
            if before == 0 and after == 0:
                states[start:mid], states[mid:stop] = "L", "A"
            elif before == 0:
                states[start:stop] = "L"
            elif after == 0:
                states[start:stop] = "A"
            else:
                states[start:mid], states[mid:stop] = "A", "L"
    if options.busy_idle:
        free = np.zeros(video.frames, bool)
        for h in hands:
            rel = video.pair(h, obj)
            busy = np.zeros(video.frames, bool)
            for other in range(3, len(video.entities)):
                if other != obj:
                    busy |= video.pair(h, other) == 0
            free |= (rel <= 1) & ~busy
        states[near & ~free] = "I"
    return "".join(states.tolist())


def _true_runs(mask: npt.NDArray[np.bool_]) -> Iterator[tuple[int, int]]:
    """``(start, stop)`` of every run of True values."""
    edges = np.flatnonzero(np.diff(np.concatenate(([0], mask.astype(np.int8), [0]))))
    yield from zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True)


def read_affordances(path: Path) -> dict[str, list[list[str]]]:
    """``Segmentation_labeling.txt``: video id -> per segment, the objects' affordances.

    Raises:
        SourceError: unreadable or a line without the video, segment and activity fields.

    """
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SourceError(f"{path}: cannot read the CAD-120 labels ({exc})") from exc
    table: dict[str, list[list[str]]] = {}
    for number, line in enumerate(text.splitlines(), start=1):
        fields = line.strip().split(",")
        if fields == [""]:
            continue
        if len(fields) < 4:
            raise SourceError(
                f"{path} line {number}: expected video_id,segment,subactivity,affordances..."
            )
        table.setdefault(fields[0], []).append(fields[3:])
    return table


def majority_affordance(segments: list[list[str]], index: int) -> str:
    """Most frequent non-stationary affordance of object ``index`` (0 = first object)."""
    seen = [seg[index] for seg in segments if index < len(seg)]
    moving = Counter(a for a in seen if a != "stationary")
    return moving.most_common(1)[0][0] if moving else "stationary"


def cad120_class_table(path: Path | None) -> dict[str, str | None]:
    """CAD-120 object name -> class: :data:`NAME_CLASSES`, updated by a YAML mapping file.

    Raises:
        ConfigError: unreadable, not YAML, or not a mapping of text to text.

    """
    if path is None:
        return dict(NAME_CLASSES)
    import yaml

    from kitchenact_cli.functional.strings import load_class_table

    load_class_table(path)  # checks the file: a mapping of text to text
    return {**NAME_CLASSES, **yaml.safe_load(path.read_text(encoding="utf-8"))}


def cad120_records(
    paths: list[Path], labels: Path | None, options: Cad120Options | None = None,
    classes: dict[str, str | None] | None = None,
) -> list[dict[str, object]]:
    """Strings-file records of every object of every QSR file under ``paths``.

    Args:
        paths: QSR files or folders searched recursively for ``*.txt``.
        labels: ``Segmentation_labeling.txt`` for the affordance label, or ``None``.
        options: the state rules.
        classes: object name -> class (default :data:`NAME_CLASSES`).

    Returns:
        One record per object and video: ``id`` (``<subject>/<name>#<n>``, ``n`` counting
        same-named objects in the video: the object instance, assumed the same physical
        object across a subject's videos), ``class``, ``string``, ``group`` (video id),
        ``subject``, and ``affordance``, ``activity``, ``object`` (the name).

    Raises:
        SourceError: a path that does not exist, no QSR file found, or a bad file.

    """
    options = options or Cad120Options()
    classes = NAME_CLASSES if classes is None else classes
    files: list[Path] = []
    for path in paths:
        if path.is_dir():
            files.extend(sorted(p for p in path.rglob("*.txt")))
        elif path.is_file():
            files.append(path)
        else:
            raise SourceError(f"{path}: no such file or folder")
    if not files:
        raise SourceError(f"no CAD-120 QSR files (*.txt) under {', '.join(map(str, paths))}")
    table = read_affordances(labels) if labels is not None else {}
    records: list[dict[str, object]] = []
    for file in files:
        video = read_qsr(file)
        segments = table.get(video.video_id)
        if labels is not None and segments is None:
            raise SourceError(f"{labels}: no labels for video {video.video_id} ({file})")
        count: Counter[str] = Counter()
        for k, name in enumerate(video.objects):
            count[name] += 1
            record: dict[str, object] = {
                "id": f"{video.subject}/{name}#{count[name]}",
                "class": classes.get(name),
                "string": object_states(video, 3 + k, options),
                "group": video.video_id,
                "subject": video.subject,
                "object": name,
                "activity": video.activity,
            }
            if segments is not None:
                record["affordance"] = majority_affordance(segments, k)
            records.append(record)
    return records
