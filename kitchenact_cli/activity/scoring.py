"""Activity scores from object events, frame by frame: the thesis' formulas
(``activity.method: formula``; :class:`FormulaScorer`) and the dispatch to the
likelihood of what has been handled (the default; activity/likelihood.py).

For every recipe j and each object list L of the current static state, M (moved),
A (added) and U (unchanged)::

    Lv_j(L)  = a * Ingd_j(L) + b * Uts_j(L) + c * Subs_j(L)
    Act_j    = alpha_j * Lv_j(M) + beta_j * Lv_j(A) + gamma_j * Lv_j(U)
    alpha_j  = beta_j = dec_time_j / 2
    gamma_j  = (1 - dec_time_j) + min_cont
    dec_time_j += 1 / (average_time_j * frame_rate)   each frame, capped at 1

``Ingd_j(L)`` is the share of j's ingredients found in L (weighted by the recipe's
per-object relevance when it sets any), likewise utensils and substitutes. ``dec_time`` is
reset to 0 when an episode starts, so at the k-th frame of an episode (k = 0 first)
``dec_time = min(1, k / (average_time * frame_rate))``: early in an episode the objects
already on the counter (U) weigh most, later what the person moves and adds.

An episode starts at the first moving frame and ends when no movement has been seen for
more than ``episode_gap`` seconds (the frames of that pause, where the static states after
the last movement are analysed, still belong to it). The pause is counted from when the
scene stopped changing: the motion detector reports static only after
``motion.static_window`` frames of stillness, and those frames are part of the pause.
Its accumulated score is the sum of the instantaneous scores of its frames; its activity
is their argmax (ties: the first recipe in load order; all zero: none).

The lists M, A, U are those of the latest analysed static state and hold until the next.
When an episode starts nothing has moved yet in it: every object present counts as
unchanged until the next state; with ``activity.forget_leftovers`` (the default) that holds
for the first episode only, and what earlier episodes left stays out of U until handled
(:class:`ListKeeper`). Labels ``cup#2`` count as ``cup``; ``unknown`` counts as
nothing. ``activity.moved_scale``, ``added_scale``, ``unchanged_scale`` and ``time_scale``
(1 = the thesis) scale alpha, beta, gamma and the average times; ``kitchenact tune`` learns
them.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from kitchenact_cli.config import ActivityConfig
from kitchenact_cli.errors import ConfigError
from kitchenact_cli.records import UNKNOWN
from kitchenact_cli.activity.recipes import ROLES, Recipe, base_label


_LIST_OF_ACTION = {
    "MOVE": "moved",
    "ADD": "added",
    "UNCHANGED": "unchanged",
    # A new object whose action cannot be told yet is on the counter: it counts as present.
    "UNDETERMINED": "unchanged",
}


@dataclass(frozen=True, slots=True)
class ObjectLists:
    """The object classes of one static state, split by what happened to them.

    Attributes:
        moved: labels (``#id`` stripped) whose action was MOVE (the thesis' M).
        added: labels that were ADDed (A).
        unchanged: labels UNCHANGED or UNDETERMINED (U). REMOVEd objects are in none.
    """

    moved: frozenset[str] = frozenset()
    added: frozenset[str] = frozenset()
    unchanged: frozenset[str] = frozenset()

    @property
    def present(self) -> frozenset[str]:
        """Every object class on the counter."""
        return self.moved | self.added | self.unchanged

    def at_episode_start(self) -> ObjectLists:
        """The lists as a new episode sees them: everything present is unchanged."""
        return ObjectLists(unchanged=self.present)


class ListKeeper:
    """The M, A, U lists in force, state after state and episode after episode.

    With ``forget_leftovers`` the objects present when a later episode starts (what the
    earlier ones left on the counter) are dropped from U until the person moves or adds
    them again: a finished activity's glass is no evidence for the next one. The first
    episode keeps the thesis' reading (everything present is unchanged).
    """

    def __init__(self, forget_leftovers: bool) -> None:
        self.forget_leftovers = forget_leftovers
        self._raw = ObjectLists()
        self._leftover: frozenset[str] = frozenset()
        self._episodes = 0

    def episode_started(self) -> ObjectLists:
        """A new episode starts: nothing has moved in it yet."""
        if self.forget_leftovers and self._episodes > 0:
            self._leftover = self._raw.present
        self._episodes += 1
        self._raw = self._raw.at_episode_start()
        return self.lists

    def state(self, lists: ObjectLists) -> ObjectLists:
        """A new static state's lists."""
        self._raw = lists
        self._leftover = self._leftover - lists.moved - lists.added
        return self.lists

    @property
    def lists(self) -> ObjectLists:
        """The lists as the scores see them."""
        raw = self._raw
        return ObjectLists(raw.moved, raw.added, raw.unchanged - self._leftover)


def _field(obj: Any, name: str) -> Any:
    if isinstance(obj, Mapping):
        return obj.get(name)
    return getattr(obj, name, None)


def _action_name(action: Any) -> str:
    name = getattr(action, "name", action)
    return str(name or "").upper()


def object_lists(event: Any) -> ObjectLists:
    """The M, A, U lists of an analysed static state.

    Args:
        event: an :class:`ObjectLists`; an events.jsonl record (a mapping with
            ``objects``); any object with an ``objects`` attribute; or an iterable of
            objects. Each object is a mapping or record with ``label`` and ``action``
            (a string such as ``"MOVE"`` or an Enum whose name is one).
    """
    if isinstance(event, ObjectLists):
        return event
    objects = _field(event, "objects")
    if objects is None:
        objects = event
    lists: dict[str, set[str]] = {"moved": set(), "added": set(), "unchanged": set()}
    for obj in objects:
        label = base_label(str(_field(obj, "label") or ""))
        if not label or label == UNKNOWN:
            continue
        target = _LIST_OF_ACTION.get(_action_name(_field(obj, "action")))
        if target is not None:
            lists[target].add(label)
    return ObjectLists(
        moved=frozenset(lists["moved"]),
        added=frozenset(lists["added"]),
        unchanged=frozenset(lists["unchanged"]),
    )


def role_shares(recipe: Recipe, labels: frozenset[str]) -> tuple[float, float, float]:
    """``(Ingd_j(L), Uts_j(L), Subs_j(L))``: weighted shares of each role found in L.

    A role the recipe leaves empty (or whose weights are all 0) has share 0.
    """
    shares = []
    for role in ROLES:
        objects = recipe.role(role)
        total = sum(recipe.weight(o) for o in objects)
        found = sum(recipe.weight(o) for o in objects if o in labels)
        shares.append(found / total if total > 0 else 0.0)
    return shares[0], shares[1], shares[2]


def level(recipe: Recipe, labels: frozenset[str], config: ActivityConfig) -> float:
    """``Lv_j(L) = a*Ingd_j(L) + b*Uts_j(L) + c*Subs_j(L)``."""
    ingd, uts, subs = role_shares(recipe, labels)
    return config.a * ingd + config.b * uts + config.c * subs


def dec_increment(recipe: Recipe, config: ActivityConfig, fps: float) -> float:
    """What ``dec_time`` grows by each frame: ``1 / (average_time * frame_rate)``."""
    average = recipe.average_time if recipe.average_time is not None else config.average_time
    return 1.0 / (average * config.time_scale * fps)


def dec_time(frames_since_reset: int, increment: float) -> float:
    """``dec_time`` at the k-th frame after a reset: ``min(1, k * increment)``."""
    return min(1.0, frames_since_reset * increment)


def weights_of(dec: float, config: ActivityConfig) -> tuple[float, float, float]:
    """``(alpha, beta, gamma)`` for a ``dec_time`` (with the config's scales)."""
    half = dec / 2.0
    return (
        config.moved_scale * half,
        config.added_scale * half,
        config.unchanged_scale * ((1.0 - dec) + config.min_cont),
    )


def check_config(config: ActivityConfig) -> None:
    """Check what a single field's range cannot: the method, ``a + b + c = 1``, the
    stand-ins table.

    Raises:
        ConfigError: an unknown method, weights that do not add up to 1, or a bad table.
    """
    if config.method not in METHODS:
        raise ConfigError(
            f"config activity.method: {config.method!r} is not one of {', '.join(METHODS)}"
        )
    if config.method == "likelihood":
        from kitchenact_cli.activity.likelihood import parse_idle_prior, parse_stand_ins

        parse_stand_ins(config.functional_stand_ins)
        parse_idle_prior(config.idle_prior)
    total = config.a + config.b + config.c
    if not math.isclose(total, 1.0, abs_tol=1e-6):
        raise ConfigError(
            f"config activity.a + b + c must be 1, got {total:g} "
            f"(a={config.a:g}, b={config.b:g}, c={config.c:g}); change them together"
        )


def best(scores: Mapping[str, float]) -> str | None:
    """The argmax of scores: the first of equal maxima, ``None`` when all are 0."""
    name: str | None = None
    top = 0.0
    for key, value in scores.items():
        if value > top:
            name, top = key, value
    return name


@dataclass(frozen=True, slots=True)
class FrameScore:
    """One line of ``frames.jsonl``.

    Attributes:
        frame: frame index. t: time (s) from the session start.
        motion: ``moving`` or ``static``.
        episode: index of the episode the frame belongs to, or ``None``.
        instant: ``Act_j`` of this frame for every recipe.
        accumulated: sum of ``Act_j`` over the episode so far (zeros outside episodes).
        activity: argmax of ``accumulated`` (``None`` outside episodes or when all are 0).
    """

    frame: int
    t: float
    motion: str
    episode: int | None
    instant: dict[str, float]
    accumulated: dict[str, float]
    activity: str | None

    def to_record(self) -> dict[str, Any]:
        """The frames.jsonl line (contract in DESIGN.md)."""
        return {
            "frame": self.frame,
            "t": round(self.t, 6),
            "motion": self.motion,
            "episode": self.episode,
            "instant": {k: round(v, 6) for k, v in self.instant.items()},
            "accumulated": {k: round(v, 6) for k, v in self.accumulated.items()},
            "activity": self.activity,
        }


@dataclass(frozen=True, slots=True)
class Episode:
    """One episode of activity, as ``activities.json`` lists it.

    Attributes:
        index: 0-based, in order of time.
        start_t, end_t: times (s) of its first and last frame.
        start_frame, end_frame: indices of its first and last frame.
        activity: argmax of ``accumulated`` (``None`` when every score stayed 0).
        accumulated: sum of every recipe's instantaneous score over its frames (method
            likelihood: the evidence ``S_j`` of the objects handled in it).
        confidence: method likelihood: each recipe's and "none"'s confidence at its end.
    """

    index: int
    start_t: float
    end_t: float
    start_frame: int
    end_frame: int
    activity: str | None
    accumulated: dict[str, float]
    confidence: dict[str, float] | None = None

    def to_record(self) -> dict[str, Any]:
        """The activities.json entry (contract in DESIGN.md; ``confidence`` with method
        likelihood only)."""
        record: dict[str, Any] = {
            "index": self.index,
            "start_t": round(self.start_t, 6),
            "end_t": round(self.end_t, 6),
            "activity": self.activity,
            "accumulated": {k: round(v, 6) for k, v in self.accumulated.items()},
        }
        if self.confidence is not None:
            record["confidence"] = {k: round(v, 6) for k, v in self.confidence.items()}
        return record


@dataclass(slots=True)
class EpisodeTracker:
    """Where episodes start and end, from the moving/static flag of each frame.

    ``update`` returns the index of the episode the frame belongs to (or ``None``),
    whether an episode starts at this frame, and the index of the episode closed by it
    (the frame itself is then outside it). Shared by :class:`ActivityScorer` and the
    fast evaluator of ``kitchenact tune`` so both cut episodes the same way.

    ``static_confirm`` (s) is how long the motion detector waits for the scene to stay
    unchanged before it reports static (``motion.static_window`` frames): the pause began
    that long before the first static frame, and the gap is counted from there.
    """

    gap: float
    static_confirm: float = 0.0
    current: int | None = None
    count: int = 0
    last_move_t: float = -math.inf
    _moving_since: float = -math.inf
    _was_moving: bool = False

    def update(self, t: float, moving: bool) -> tuple[int | None, bool, int | None]:
        """Advance by one frame at time ``t`` (s)."""
        closed: int | None = None
        started = False
        if moving:
            if not self._was_moving:
                self._moving_since = t
            if self.current is None:
                self.current = self.count
                self.count += 1
                started = True
            self.last_move_t = t
        else:
            if self._was_moving:
                start = min(self.last_move_t, t - self.static_confirm)
                self.last_move_t = max(self._moving_since, start)
            if self.current is not None and t - self.last_move_t > self.gap:
                closed = self.current
                self.current = None
        self._was_moving = moving
        return self.current, started, closed


@dataclass(slots=True)
class _Open:
    index: int
    start_t: float
    start_frame: int
    end_t: float
    end_frame: int
    accumulated: dict[str, float] = field(default_factory=dict)


METHODS = ("likelihood", "formula")
"""``activity.method``: the likelihood of what has been handled (activity/likelihood.py),
or the thesis' formulas (this module)."""


class ActivityScorer:
    """Frame-by-frame activity over a session, by ``config.method``.

    Args:
        recipes: the activities to score, in the order ties are broken.
        config: the activity settings (``method`` chooses the scorer).
        fps: frame rate of the session (frames/s).
        static_confirm: seconds of stillness the motion detector waits for before it
            reports static (:class:`EpisodeTracker`).
        functional_classes: object id -> functional class (objects.json), for objects not
            enrolled (method likelihood only).

    Raises:
        ConfigError: an unknown method, no recipe, or settings out of place.

    Example::

        scorer = ActivityScorer(recipes, cfg.activity, fps=15)
        for frame in frames:
            record = scorer.update(frame.index, frame.t, moving, event_or_none)
        episodes = scorer.finish()
    """

    def __init__(
        self, recipes: Sequence[Recipe], config: ActivityConfig, fps: float,
        static_confirm: float = 0.0, functional_classes: Mapping[str, str] | None = None,
    ) -> None:
        check_config(config)
        if not fps > 0:
            raise ConfigError(f"frame rate must be positive to score activities, got {fps!r}")
        self._scorer: FormulaScorer | Any
        if config.method == "formula":
            self._scorer = FormulaScorer(recipes, config, fps, static_confirm)
        else:
            from kitchenact_cli.activity.likelihood import LikelihoodScorer

            self._scorer = LikelihoodScorer(
                recipes, config, fps, static_confirm, functional_classes
            )

    @property
    def episodes(self) -> tuple[Episode, ...]:
        """The episodes closed so far."""
        return tuple(self._scorer.episodes)

    def update(self, frame_index: int, t: float, moving: bool, event: Any = None) -> Any:
        """Score one frame (see :meth:`FormulaScorer.update`); its record has
        ``to_record()``, the frames.jsonl line."""
        return self._scorer.update(frame_index, t, moving, event)

    def finish(self) -> tuple[Episode, ...]:
        """Close an episode still open at the end of the session; every episode."""
        return tuple(self._scorer.finish())

    @property
    def idle_choice(self) -> str | None:
        """Method likelihood: the recipe most likely while nothing has been handled
        (``activity.idle_prior``), ``None`` when all are alike or with method formula."""
        return getattr(self._scorer, "idle_choice", None)

    @property
    def lists(self) -> ObjectLists:
        """Method formula: the M, A, U lists in force."""
        return self._scorer.lists


class FormulaScorer:
    """Frame-by-frame activity scores over a session (the thesis' formulas).

    Args:
        recipes: the activities to score, in the order ties are broken.
        config: weights and the episode gap.
        fps: frame rate of the session (frames/s), for ``dec_time``'s growth.
        static_confirm: seconds of stillness the motion detector waits for before it reports
            static (:class:`EpisodeTracker`); 0 when the flags mark the pauses exactly.

    Raises:
        ConfigError: no recipe, ``a + b + c != 1``, or a frame rate that is not positive.

    """

    def __init__(
        self, recipes: Sequence[Recipe], config: ActivityConfig, fps: float,
        static_confirm: float = 0.0,
    ) -> None:
        if not recipes:
            raise ConfigError("no recipe to score; pass --recipes DIR with *.yaml recipes")
        if not fps > 0:
            raise ConfigError(f"frame rate must be positive to score activities, got {fps!r}")
        check_config(config)
        self.recipes = tuple(recipes)
        self.config = config
        self.fps = float(fps)
        self._increments = [dec_increment(r, config, self.fps) for r in self.recipes]
        self._tracker = EpisodeTracker(config.episode_gap, static_confirm)
        self._since_reset = 0
        self._keeper = ListKeeper(config.forget_leftovers)
        self._levels: list[tuple[float, float, float]] = []
        self._set_lists(ObjectLists())
        self._open: _Open | None = None
        self._episodes: list[Episode] = []
        self._zeros = {r.name: 0.0 for r in self.recipes}

    @property
    def lists(self) -> ObjectLists:
        """The M, A, U lists in force."""
        return self._keeper.lists

    @property
    def episodes(self) -> tuple[Episode, ...]:
        """The episodes closed so far."""
        return tuple(self._episodes)

    def _set_lists(self, lists: ObjectLists) -> None:
        # Lv only changes with the lists: computed once per state, not once per frame.
        self._levels = [
            (
                level(recipe, lists.moved, self.config),
                level(recipe, lists.added, self.config),
                level(recipe, lists.unchanged, self.config),
            )
            for recipe in self.recipes
        ]

    def instant(self) -> dict[str, float]:
        """``Act_j`` for every recipe with the lists and ``dec_time`` in force."""
        scores = {}
        for recipe, increment, (lv_m, lv_a, lv_u) in zip(
            self.recipes, self._increments, self._levels, strict=True
        ):
            alpha, beta, gamma = weights_of(dec_time(self._since_reset, increment), self.config)
            scores[recipe.name] = alpha * lv_m + beta * lv_a + gamma * lv_u
        return scores

    def update(self, frame_index: int, t: float, moving: bool, event: Any = None) -> FrameScore:
        """Score one frame.

        Args:
            frame_index: the frame's index in the session.
            t: its time (s) from the session start.
            moving: whether the motion detector found movement in it.
            event: the analysed static state at this frame (anything
                :func:`object_lists` accepts), or ``None`` when none was analysed.

        Returns:
            The frame's record (``frames.jsonl`` line via ``to_record()``).
        """
        episode, started, closed = self._tracker.update(t, moving)
        if closed is not None:
            self._close()
        if started:
            self._since_reset = 0
            self._set_lists(self._keeper.episode_started())
            assert episode is not None
            self._open = _Open(episode, t, frame_index, t, frame_index, dict(self._zeros))
        if event is not None:
            self._set_lists(self._keeper.state(object_lists(event)))
        instant = self.instant()
        self._since_reset += 1
        activity: str | None = None
        accumulated = self._zeros
        if self._open is not None:
            acc = self._open.accumulated
            for name, value in instant.items():
                acc[name] += value
            self._open.end_t, self._open.end_frame = t, frame_index
            accumulated = dict(acc)
            activity = best(acc)
        return FrameScore(
            frame=frame_index,
            t=t,
            motion="moving" if moving else "static",
            episode=episode,
            instant=instant,
            accumulated=dict(accumulated),
            activity=activity,
        )

    def _close(self) -> None:
        if self._open is None:
            return
        o = self._open
        self._episodes.append(
            Episode(
                index=o.index,
                start_t=o.start_t,
                end_t=o.end_t,
                start_frame=o.start_frame,
                end_frame=o.end_frame,
                activity=best(o.accumulated),
                accumulated=dict(o.accumulated),
            )
        )
        self._open = None

    def finish(self) -> tuple[Episode, ...]:
        """Close an episode still open at the end of the session; every episode."""
        self._close()
        return self.episodes


def session_activity(episodes: Iterable[Episode]) -> str | None:
    """One activity for a whole session: argmax of the summed episode scores.

    For recordings of a single activity (e.g. the Breakfast sessions), whose pauses may
    cut it into several episodes.
    """
    total: dict[str, float] = {}
    for episode in episodes:
        for name, value in episode.accumulated.items():
            total[name] = total.get(name, 0.0) + value
    return best(total)
