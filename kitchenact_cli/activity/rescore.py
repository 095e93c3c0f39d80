"""Activity recognition again from the events of earlier runs (``kitchenact rescore``).

A recorded session is what activity scoring needs and nothing of vision: the moving/static
flag of every frame and the analysed static states (events.jsonl). The motion comes from
the ``frames.jsonl`` next to the events; without it, it is rebuilt from the event times:
each event closes a movement, taken to have lasted ``motion_before_event`` seconds before
it (the frame rate comes from ``activities.json`` next to the events, or is passed in).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from kitchenact_cli.activity.scoring import (
    ActivityScorer,
    Episode,
    ObjectLists,
    object_lists,
    session_activity,
)
from kitchenact_cli.config import ActivityConfig
from kitchenact_cli.errors import ConfigError, SourceError
from kitchenact_cli.activity.recipes import Recipe
from kitchenact_cli.outputs.results import JsonlWriter, read_json, read_jsonl, write_json_atomic


@dataclass(frozen=True, slots=True)
class RecordedSession:
    """Motion and object events of one session.

    Attributes:
        name: the session's name (its results folder, or its file's stem).
        fps: frame rate (frames/s).
        moving: moving flag per frame, ``bool``, shape ``(frames,)``.
        times: time (s) of each frame from the session start, ``float64``, ``(frames,)``.
        events: ``(frame index, lists)`` of every analysed static state, by frame.
        group: who or what the session belongs to (a person), for cross-validation.
        truth: the true activity when known.
        records: the raw events.jsonl records (written again as they were).
        static_confirm: seconds of stillness the run's motion detector waited for before it
            reported static (``static_confirm_s`` of activities.json; 0: the flags mark the
            pauses exactly), so episodes end as they did in the run.
        functional_classes: object id -> functional class (objects.json beside the
            events), for objects not enrolled.
        still_scenes: the run's count of still scenes analysed and dismissed
            (``still_scenes`` of activities.json, written again as it was; None: unknown).
    """

    name: str
    fps: float
    moving: npt.NDArray[np.bool_]
    times: npt.NDArray[np.float64]
    events: tuple[tuple[int, ObjectLists], ...]
    group: str | None = None
    truth: str | None = None
    records: tuple[dict[str, Any], ...] = field(default=(), compare=False, repr=False)
    static_confirm: float = 0.0
    functional_classes: Mapping[str, str] = field(default_factory=dict, compare=False)
    still_scenes: Mapping[str, Any] | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        if self.moving.shape != self.times.shape or self.moving.ndim != 1:
            raise ValueError("RecordedSession.moving and .times must be (frames,) alike")

    @property
    def frames(self) -> int:
        """Number of frames."""
        return int(self.moving.shape[0])

    def raw_events(self) -> dict[int, dict[str, Any]]:
        """The events.jsonl records by frame (the last of a frame; those past the end
        dropped), as :attr:`events` holds their lists; empty without records."""
        by_frame: dict[int, dict[str, Any]] = {}
        for record in self.records:
            frame = int(record["frame"])
            if 0 <= frame < self.frames:
                by_frame[frame] = record
        return by_frame

    @classmethod
    def from_records(
        cls,
        name: str,
        fps: float,
        moving: npt.NDArray[np.bool_],
        events: Sequence[Mapping[str, Any]],
        times: npt.NDArray[np.float64] | None = None,
        group: str | None = None,
        truth: str | None = None,
        static_confirm: float = 0.0,
        functional_classes: Mapping[str, str] | None = None,
        still_scenes: Mapping[str, Any] | None = None,
    ) -> RecordedSession:
        """Build from events.jsonl records (``frame`` and ``objects`` are used).

        Events past the last frame are dropped; at one frame, the last event wins.
        """
        moving = np.asarray(moving, dtype=bool)
        if times is None:
            times = np.arange(moving.shape[0], dtype=np.float64) / fps
        by_frame: dict[int, ObjectLists] = {}
        for record in events:
            frame = int(record["frame"])
            if 0 <= frame < moving.shape[0]:
                by_frame[frame] = object_lists(record)
        return cls(
            name=name,
            fps=float(fps),
            moving=moving,
            times=np.asarray(times, dtype=np.float64),
            events=tuple(sorted(by_frame.items())),
            group=group,
            truth=truth,
            records=tuple(dict(r) for r in events),
            static_confirm=float(static_confirm),
            functional_classes=dict(functional_classes or {}),
            still_scenes=still_scenes,
        )


def _event_records(path: Path) -> list[dict[str, Any]]:
    records = []
    for number, record in enumerate(read_jsonl(path), 1):
        if not isinstance(record.get("frame"), int) or not isinstance(record.get("objects"), list):
            raise SourceError(
                f"{path} record {number}: an event needs an integer 'frame' and a list "
                "'objects' (events.jsonl of kitchenact run)"
            )
        records.append(record)
    return records


def load_recorded(
    events_path: Path | str,
    fps: float | None = None,
    motion_before_event: float = 1.0,
    group: str | None = None,
    truth: str | None = None,
) -> RecordedSession:
    """Read a session from its events.jsonl (and frames.jsonl/activities.json beside it).

    Args:
        events_path: an events.jsonl file, or the results folder holding one.
        fps: frame rate when activities.json does not give it (needed without frames.jsonl
            only).
        motion_before_event: seconds of movement assumed before each event when there is
            no frames.jsonl.
        group: cross-validation group (a person), when known.
        truth: the true activity, when known.

    Raises:
        SourceError: no events.jsonl, a malformed record, or no frame rate to be found.
    """
    path = Path(events_path)
    if path.is_dir():
        path = path / "events.jsonl"
    if not path.is_file():
        raise SourceError(f"{path}: events file not found (events.jsonl of kitchenact run)")
    folder = path.parent
    name = folder.name if path.name == "events.jsonl" else path.stem
    records = _event_records(path)
    summary: dict[str, Any] = {}
    if (folder / "activities.json").is_file():
        loaded = read_json(folder / "activities.json")
        summary = loaded if isinstance(loaded, dict) else {}
    rate = summary.get("fps") or fps
    frames_path = folder / "frames.jsonl"
    if frames_path.is_file():
        moving_list: list[bool] = []
        time_list: list[float] = []
        for record in read_jsonl(frames_path):
            frame = record.get("frame")
            if frame != len(moving_list):
                raise SourceError(
                    f"{frames_path}: frame {frame} where {len(moving_list)} was expected; "
                    "frames must be consecutive from 0"
                )
            moving_list.append(record.get("motion") == "moving")
            time_list.append(float(record.get("t", 0.0)))
        moving = np.array(moving_list, dtype=bool)
        times = np.array(time_list, dtype=np.float64)
        if rate is None and len(times) > 1 and times[-1] > times[0]:
            rate = (len(times) - 1) / (times[-1] - times[0])
    else:
        if rate is None:
            raise SourceError(
                f"{path}: no frames.jsonl or activities.json beside it to give the frame "
                "rate; pass --fps"
            )
        count = int(summary.get("frames") or 0)
        last = max((int(r["frame"]) for r in records), default=-1)
        count = max(count, last + 1)
        moving = np.zeros(count, dtype=bool)
        span = max(1, round(motion_before_event * float(rate)))
        for record in records:
            frame = int(record["frame"])
            moving[max(0, frame - span) : frame] = True
        times = np.arange(count, dtype=np.float64) / float(rate)
    if rate is None or not float(rate) > 0:
        raise SourceError(f"{path}: cannot tell the frame rate; pass --fps")
    return RecordedSession.from_records(
        name=name,
        fps=float(rate),
        moving=moving,
        events=records,
        times=times,
        group=group,
        truth=truth,
        static_confirm=_static_confirm_of(summary.get("static_confirm_s")),
        functional_classes=functional_classes_of(folder / "objects.json"),
        still_scenes=still_scenes_of(summary.get("still_scenes")),
    )


def functional_classes_of(path: Path) -> dict[str, str]:
    """Object id -> functional class of an objects.json (empty without the file or
    classes)."""
    if not path.is_file():
        return {}
    data = read_json(path)
    objects = data.get("objects") if isinstance(data, dict) else None
    return {
        str(o["id"]): str(o["functional_class"])
        for o in objects or ()
        if isinstance(o, dict) and o.get("id") and o.get("functional_class")
    }


def still_scenes_of(value: Any) -> Mapping[str, Any] | None:
    """activities.json's ``still_scenes`` as the run wrote it; None where it is missing or
    not of that shape (an older or hand-edited file)."""
    if (isinstance(value, dict) and isinstance(value.get("analysed"), int)
            and isinstance(value.get("dismissed"), list)
            and all(isinstance(d, dict) and isinstance(d.get("step"), str)
                    and isinstance(d.get("count"), int) for d in value["dismissed"])):
        return value
    return None


def _static_confirm_of(value: Any) -> float:
    # results of runs before static_confirm_s was written: the flags taken as exact
    return float(value) if isinstance(value, (int, float)) and value > 0 else 0.0


@dataclass(frozen=True, slots=True)
class RescoreResult:
    """What rescoring one session gave.

    Attributes:
        session: its name. episodes: every episode with its activity.
        activity: the session's activity over all its episodes (argmax of their sums).
        out: the folder written (``None`` when nothing was written).
        early: the session's activity after each share asked of its frames.
    """

    session: str
    episodes: tuple[Episode, ...]
    activity: str | None
    out: Path | None = None
    early: tuple[str | None, ...] = ()


def score_session(
    session: RecordedSession,
    recipes: Sequence[Recipe],
    config: ActivityConfig,
    on_frame: Callable[[dict[str, Any]], None] | None = None,
    last_frame: int | None = None,
    fractions: Sequence[float] = (),
) -> RescoreResult:
    """Run the scorer over a recorded session.

    Args:
        session: motion and events.
        recipes: the activities to score.
        config: weights and the episode gap.
        on_frame: called with every frames.jsonl record, in order.
        last_frame: stop after this frame (early recognition); ``None``: the whole session.
        fractions: shares of the session's frames after which its activity (over the
            episodes so far) is taken, in :attr:`RescoreResult.early`.
    """
    scorer = ActivityScorer(
        recipes, config, session.fps, session.static_confirm, session.functional_classes
    )
    events = session.raw_events() or dict(session.events)
    end = session.frames if last_frame is None else min(session.frames, last_frame + 1)
    moving = session.moving
    times = session.times
    cuts = {max(1, math.ceil(f * session.frames - 1e-9)) - 1: i for i, f in enumerate(fractions)}
    early: list[str | None] = [None] * len(fractions)
    for index in range(end):
        record = scorer.update(index, float(times[index]), bool(moving[index]), events.get(index))
        if on_frame is not None:
            on_frame(record.to_record())
        if index in cuts:
            so_far = (*scorer.episodes, Episode(0, 0.0, 0.0, 0, 0, None, record.accumulated))
            early[cuts[index]] = session_activity(so_far) or scorer.idle_choice
    episodes = scorer.finish()
    # nothing handled in the whole session: the recipe most likely so (method likelihood)
    return RescoreResult(session.name, episodes,
                         session_activity(episodes) or scorer.idle_choice, early=tuple(early))


def rescore_to(
    session: RecordedSession,
    recipes: Sequence[Recipe],
    config: ActivityConfig,
    out_dir: Path,
    write_events: bool = False,
    fractions: Sequence[float] = (),
) -> RescoreResult:
    """Score a session and write frames.jsonl and activities.json into ``out_dir``.

    Args:
        session: motion and events.
        recipes: the activities to score.
        config: weights and the episode gap.
        out_dir: the session's results folder (created).
        write_events: also write the session's events.jsonl there (importers do).
        fractions: as :func:`score_session`.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    if write_events:
        with JsonlWriter(out_dir / "events.jsonl") as events:
            for record in session.records:
                events.write(record)
    with JsonlWriter(out_dir / "frames.jsonl") as frames:
        result = score_session(session, recipes, config, on_frame=frames.write,
                               fractions=fractions)
    write_json_atomic(out_dir / "activities.json", activities_record(session, result))
    return dataclasses.replace(result, out=out_dir)


def activities_record(session: RecordedSession, result: RescoreResult) -> dict[str, Any]:
    """The activities.json content (contract in DESIGN.md)."""
    return {
        "session": session.name,
        "fps": session.fps,
        "frames": session.frames,
        "episodes": [e.to_record() for e in result.episodes],
        "timing_ms": {},
        "static_confirm_s": session.static_confirm,
        **({"still_scenes": dict(session.still_scenes)} if session.still_scenes is not None
           else {}),
    }


def accuracy(results: Iterable[tuple[str | None, str | None]]) -> float:
    """Share of (truth, predicted) pairs that agree, over those with a truth."""
    pairs = [(t, p) for t, p in results if t is not None]
    return sum(t == p for t, p in pairs) / len(pairs) if pairs else float("nan")


def check_recipes_name_labels(recipes: Sequence[Recipe],
                              sessions: Sequence[RecordedSession]) -> list[str]:
    """Refuse recipes that name none of the objects the sessions' events hold.

    Returns:
        The events' objects no recipe names (sorted), for a warning.

    Raises:
        ConfigError: the events name objects and no recipe names any of them.
    """
    labels: set[str] = set()
    for session in sessions:
        for _, lists in session.events:
            labels |= lists.present
    named = set().union(*(r.objects for r in recipes)) if recipes else set()
    if labels and not labels & named:
        shown = ", ".join(sorted(labels)[:6]) + (", ..." if len(labels) > 6 else "")
        raise ConfigError(
            f"the recipes name none of the events' objects ({shown}); "
            "pass --recipes DIR with the recipes of these sessions"
        )
    return sorted(labels - named)


def find_event_files(inputs: Sequence[Path]) -> list[Path]:
    """Every events.jsonl named by the inputs.

    Each input is an events file, a session's results folder (holding events.jsonl), or a
    results folder of ``kitchenact run`` (sessions in its sub-folders).

    Raises:
        SourceError: an input that does not exist or holds no events.jsonl.
    """
    found: list[Path] = []
    for item in inputs:
        path = Path(item)
        if path.is_file():
            found.append(path)
        elif (path / "events.jsonl").is_file():
            found.append(path / "events.jsonl")
        elif path.is_dir():
            inner = sorted(path.glob("*/events.jsonl"))
            if not inner:
                raise SourceError(
                    f"{path}: no events.jsonl in it or its sub-folders (results of kitchenact run)"
                )
            found.extend(inner)
        else:
            raise SourceError(f"{path}: not found; pass events.jsonl files or results folders")
    return found
