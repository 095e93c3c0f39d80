"""Activity as the recipe that best explains what has been handled (``activity.method:
likelihood``).

Each recipe j is a distribution over the objects a person handles while making it. Over the
vocabulary V (every object some recipe names)::

    m_j(o) = w_role(o) * weight_j(o)        for o in j (ingredient_weight, utensil_weight,
                                             substitute_weight; the recipe's own weights)
    p_j(o) = (1 - eps) * m_j(o) / sum_o' m_j(o') + eps / |V|
    q(o)   = eps / |V|                       "none yet": no recipe explains o

``eps`` is ``activity.smoothing``. The evidence of an episode is the set of objects handled
in it so far, each with a weight x_o: 1 once it was added or moved in the episode, plus
``repeat_weight`` for every later state that adds or moves it again (0: the set of objects
handled, 1: every handling a draw of the multinomial), ``present_weight`` while it only lies
on the counter since before the first episode (what earlier episodes left counts only once
handled again), plus ``time_weight`` per second it was handled (from the state that added
or moved it to the next: each second of handling a further draw, as the thesis' formulas
integrate the moved objects over time). Then, naive Bayes with the
log-likelihoods divided by the temperature T::

    S_j      = sum_o x_o * log(p_j(o) / q(o)) / T          (>= 0; the "accumulated" score)
    P(j)     = (1 - pi0) / J * exp(S_j) / Z
    P(none)  = pi0 / Z                                      pi0 = activity.none_prior

The activity is the most probable recipe, unless "none yet" is; on a tie the recipe that
led in the episode keeps the lead (with a cup and a glass both out, coffee and chocolate
milk can be exactly as likely, and the order the recipes were loaded in says nothing).

An object no recipe names changes nothing. A recipe gains only from the objects it names
and loses relatively from every object it does not: a small recipe leads while only its
few objects are handled, and loses the lead as soon as an object of a larger one appears
(the glass before the chocolate carton: juice, then chocolate milk).

An object not enrolled (``unknown``) whose interaction string gives a functional class
(``functional_class`` of objects.json or of the event's object) stands, with
``activity.functional_roles``, for any object of that class
(``activity.functional_stand_ins``): its likelihood is the sum over them,
``log(sum_{o in C} p_j(o) / sum_{o in C} q(o)) / T`` (Pieropan et al. 2013: an unknown
container counts where a recipe takes a cup or a glass).

Every S_j is linear in the evidence x, so ``kitchenact tune`` scores many sessions at
once from their evidence vectors (:class:`LikelihoodModel` ``.scores``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from kitchenact_cli.activity.recipes import ROLES, Recipe, base_label
from kitchenact_cli.config import ActivityConfig
from kitchenact_cli.errors import ConfigError

NONE = "none"
"""The key of "no activity yet" in a frame's confidences."""

ACTION = "action:"
"""Prefix of the columns of sets of objects handled together in one state."""
OTHER_ACTION = "action:other"

UNKNOWN = "unknown"

HANDLED_ACTIONS = frozenset({"ADD", "MOVE"})
PRESENT_ACTIONS = frozenset({"UNCHANGED", "UNDETERMINED"})


def parse_stand_ins(text: str) -> dict[str, tuple[str, ...]]:
    """``"container: cup glass; tool: spoon"`` -> ``{"container": ("cup", "glass"), ...}``.

    Raises:
        ConfigError: an entry without ``class:`` or without objects.
    """
    table: dict[str, tuple[str, ...]] = {}
    for entry in text.split(";"):
        if not entry.strip():
            continue
        name, colon, objects = entry.partition(":")
        members = tuple(base_label(o) for o in objects.replace(",", " ").split())
        if not colon or not name.strip() or not members:
            raise ConfigError(
                f"config activity.functional_stand_ins: {entry.strip()!r} is not "
                "'class: object object'; separate classes with ';'"
            )
        table[name.strip()] = members
    return table


def parse_idle_prior(text: str) -> dict[str, float]:
    """``"cereals: 0.2; tea: 0.3"`` -> ``{"cereals": 0.2, "tea": 0.3}`` (empty text: ``{}``).

    Raises:
        ConfigError: an entry that is not ``recipe: number``, a negative number, or
            nothing above 0.
    """
    table: dict[str, float] = {}
    for entry in text.split(";"):
        if not entry.strip():
            continue
        name, colon, value = entry.partition(":")
        try:
            share = float(value)
        except ValueError:
            share = math.nan
        if not colon or not name.strip() or not share >= 0 or math.isinf(share):
            raise ConfigError(
                f"config activity.idle_prior: {entry.strip()!r} is not 'recipe: number' "
                "with a number >= 0; separate recipes with ';'"
            )
        table[name.strip()] = share
    if table and not any(table.values()):
        raise ConfigError("config activity.idle_prior: every recipe is at 0; give at least "
                          "one a positive share, or leave it empty")
    return table


def idle_shares(text: str, names: Sequence[str]) -> npt.NDArray[np.float64]:
    """``P(j | nothing handled yet)`` over ``names`` from ``activity.idle_prior``: its
    shares normalised, a recipe it does not name at the mean of those it names; all alike
    when it names none of them (or is empty)."""
    table = {k: v for k, v in parse_idle_prior(text).items() if k in names}
    if not table or not any(table.values()):
        return np.full(len(names), 1.0 / len(names))
    mean = sum(table.values()) / len(table)
    shares = np.array([table.get(n, mean) for n in names])
    return shares / shares.sum()


def idle_choice(shares: npt.NDArray[np.float64]) -> int:
    """The recipe most likely while nothing has been handled; -1 when all are alike (no
    recipe to prefer: "none yet")."""
    if float(shares.max() - shares.min()) <= 1e-12:
        return -1
    return int(np.argmax(shares))


def keep_lead(probabilities: npt.NDArray[np.float64], leader: int | None) -> int:
    """The most probable recipe; the one that led so far keeps the lead while it is as
    probable as the most probable (equal evidence is no reason to change, and the order
    the recipes were loaded in says nothing)."""
    top = int(np.argmax(probabilities))
    if leader is not None and probabilities[leader] >= probabilities[top] - 1e-9:
        return leader
    return top


def idle_prior_text(names: Sequence[str], shares: npt.NDArray[np.float64]) -> str:
    """``activity.idle_prior`` for these shares (4 decimals)."""
    return "; ".join(f"{n}: {float(v):.4f}" for n, v in zip(names, shares, strict=True))


def role_weights(config: ActivityConfig) -> dict[str, float]:
    """The weight of one object of each role."""
    return dict(zip(ROLES, (config.ingredient_weight, config.utensil_weight,
                            config.substitute_weight), strict=True))


def recipe_shares(recipe: Recipe, config: ActivityConfig) -> dict[str, float]:
    """``m_j(o) / sum m_j``: how the recipe's handled objects split among its objects."""
    weights = role_weights(config)
    mass = {o: weights[role] * recipe.weight(o) for role in ROLES for o in recipe.role(role)}
    total = sum(mass.values())
    if total <= 0:
        raise ConfigError(
            f"recipe {recipe.name!r}: every object weighs 0 for method likelihood; "
            "raise activity.ingredient_weight or the recipe's weights"
        )
    return {o: m / total for o, m in mass.items()}


def stand_in_columns(config: ActivityConfig, vocabulary: Sequence[str]) -> dict[str, list[int]]:
    """Per functional class (when ``functional_roles``), the vocabulary positions of the
    objects it stands for (classes that stand for none are left out)."""
    if not config.functional_roles:
        return {}
    index = {o: i for i, o in enumerate(vocabulary)}
    table = {}
    for name, members in parse_stand_ins(config.functional_stand_ins).items():
        inside = [index[m] for m in members if m in index]
        if inside:
            table[name] = inside
    return table


def log_ratios(
    shares: npt.NDArray[np.float64], smoothing: float, stand_ins: Sequence[Sequence[int]],
    temperature: float,
) -> npt.NDArray[np.float64]:
    """``log(p_j / q) / T`` per recipe over the vocabulary, then per stand-in class.

    Args:
        shares: ``m_j(o) / sum m_j`` per recipe and vocabulary object (rows sum to 1).
        smoothing: ``eps``.
        stand_ins: per class, the vocabulary positions it stands for.
        temperature: ``T``.
    """
    floor = smoothing / shares.shape[1]
    p = (1.0 - smoothing) * shares + floor
    blocks = [np.log(p / floor)]
    for inside in stand_ins:
        blocks.append(np.log(p[:, list(inside)].sum(axis=1, keepdims=True)
                             / (floor * len(inside))))
    return np.hstack(blocks) / temperature


def action_log_ratios(tables: npt.NDArray[np.float64], smoothing: float, temperature: float
                      ) -> npt.NDArray[np.float64]:
    """``log(p_j(a) / q_a) / T`` over the known sets of objects handled together, then
    ``action:other``; 0 for a recipe without learned actions (it says nothing of them).

    ``p_j(a) = (1 - eps) * share_j(a) + eps * q_a``, ``q_a = 1 / (known sets + 1)``.
    """
    q = 1.0 / (tables.shape[1] + 1)
    totals = tables.sum(axis=1, keepdims=True)
    shares = np.divide(tables, totals, out=np.zeros_like(tables), where=totals > 0)
    shares = np.hstack([shares, np.zeros((len(tables), 1))])
    ratio = np.log(((1.0 - smoothing) * shares + smoothing * q) / q)
    return np.where(totals > 0, ratio, 0.0) / temperature


@dataclass(frozen=True)
class LikelihoodModel:
    """The log-likelihood ratios of every recipe against "none yet".

    Attributes:
        names: recipe names (the tie order).
        columns: the evidence's columns: the vocabulary's objects, then the functional
            classes (``class:container``) that stand for some of them.
        ratio: ``log(p_j / q) / T`` per recipe and column, ``(recipes, columns)``.
        none_prior: ``pi0``.
        classes: functional class -> its column.
        index: column -> its position in :attr:`columns`.
        actions: set of objects handled together (``egg+pan+spatula``) -> its column
            (``action:...``; every other set counts in ``action:other``); empty when no
            recipe has learned actions.
        idle: ``P(j | nothing handled yet)`` per recipe (``activity.idle_prior``; all alike
            unless learned).
    """

    names: tuple[str, ...]
    columns: tuple[str, ...]
    ratio: npt.NDArray[np.float64]
    none_prior: float
    classes: Mapping[str, str]
    index: Mapping[str, int]
    actions: Mapping[str, str]
    idle: npt.NDArray[np.float64]

    @classmethod
    def from_recipes(cls, recipes: Sequence[Recipe], config: ActivityConfig) -> LikelihoodModel:
        """The model the recipes and the config's likelihood settings define.

        Raises:
            ConfigError: no recipe, a recipe whose objects all weigh 0, or a bad
                ``functional_stand_ins``.
        """
        if not recipes:
            raise ConfigError("no recipe to score; pass --recipes DIR with *.yaml recipes")
        vocabulary = sorted(set().union(*(r.objects for r in recipes)))
        index = {o: i for i, o in enumerate(vocabulary)}
        shares = np.zeros((len(recipes), len(vocabulary)))
        for j, recipe in enumerate(recipes):
            for obj, share in recipe_shares(recipe, config).items():
                shares[j, index[obj]] = share
        members = stand_in_columns(config, vocabulary)
        signatures = sorted(set().union(*({a for a, _ in r.actions} for r in recipes)))
        action_columns = [*(f"{ACTION}{a}" for a in signatures), OTHER_ACTION] \
            if signatures else []
        columns = (*vocabulary, *(f"class:{name}" for name in members), *action_columns)
        ratio = log_ratios(shares, config.smoothing, list(members.values()),
                           config.temperature)
        if signatures:
            tables = np.zeros((len(recipes), len(signatures)))
            where = {a: i for i, a in enumerate(signatures)}
            for j, recipe in enumerate(recipes):
                for handled, share in recipe.actions:
                    tables[j, where[handled]] = share
            ratio = np.hstack([ratio, action_log_ratios(tables, config.smoothing,
                                                        config.temperature)])
        return cls(tuple(r.name for r in recipes), columns, ratio, config.none_prior,
                   {name: f"class:{name}" for name in members},
                   {c: i for i, c in enumerate(columns)},
                   {a: f"{ACTION}{a}" for a in signatures},
                   idle_shares(config.idle_prior, [r.name for r in recipes]))

    def column_of(self, label: str, functional_class: str | None) -> str | None:
        """The evidence column an object counts in (``None``: it explains nothing)."""
        label = base_label(label)
        if label and label != UNKNOWN:
            return label if label in self.index else None
        if functional_class:
            return self.classes.get(functional_class)
        return None

    def vector(self, evidence: Mapping[str, float]) -> npt.NDArray[np.float64]:
        """The evidence ``{column: weight}`` as a vector over :attr:`columns`."""
        x = np.zeros(len(self.columns))
        for column, weight in evidence.items():
            x[self.index[column]] += weight
        return x

    def scores(self, x: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``S_j`` for evidence vectors ``(..., columns)`` -> ``(..., recipes)``."""
        return x @ self.ratio.T

    def confidence(self, scores: npt.NDArray[np.float64], idle: bool = False
                   ) -> tuple[npt.NDArray[np.float64], float]:
        """``P(j)`` for every recipe and ``P(none)`` from the scores ``S_j``; ``idle``:
        nothing handled yet, the recipes weighed by :attr:`idle` instead of alike."""
        with np.errstate(divide="ignore"):
            prior = np.log((1.0 - self.none_prior) * (self.idle if idle else
                                                      np.full(len(self.names),
                                                              1.0 / len(self.names))))
        logs = np.append(scores + prior, math.log(self.none_prior) if self.none_prior > 0
                         else -np.inf)
        top = logs.max()
        weights = np.exp(logs - top)
        probabilities = weights / weights.sum()
        return probabilities[:-1], float(probabilities[-1])


class EpisodeEvidence:
    """What has been handled in the current episode: ``{key: (column, weight)}``.

    A key is an object's class (``cup#2`` counts as ``cup``) or, for an object not
    enrolled, its id. What an earlier episode left on the counter is no evidence in a
    later one until it is added or moved again.
    """

    def __init__(self, model: LikelihoodModel, present_weight: float,
                 classes: Mapping[str, str] | None = None, repeat_weight: float = 0.0,
                 time_weight: float = 0.0, action_weight: float = 0.0) -> None:
        self.model = model
        self.present_weight = present_weight
        self.repeat_weight = repeat_weight
        self.time_weight = time_weight
        self.action_weight = action_weight
        self._signatures: dict[str, float] = {}  # set handled together -> states
        self._seconds: dict[str, float] = {}  # key -> seconds handled in the episode
        self._active: set[str] = set()  # keys the latest state added or moved
        self.classes = dict(classes or {})
        self._present: dict[str, tuple[str, bool]] = {}  # key -> (column, handled)
        self._leftover: set[str] = set()
        self._handled: dict[str, tuple[str, int]] = {}  # key -> (column, times handled)
        self._episodes = 0

    def episode_started(self) -> None:
        """A new episode: nothing handled yet in it."""
        self._handled = {}
        self._signatures = {}
        self._seconds = {}
        self._active = set()
        if self._episodes == 0:
            for key, (column, _) in self._present.items():
                self._handled[key] = (column, 0)
            self._leftover = set()
        else:
            self._leftover = set(self._present)
        self._episodes += 1

    def _items(self, event: Any) -> dict[str, tuple[str, bool]]:
        from kitchenact_cli.activity.scoring import ObjectLists

        if isinstance(event, ObjectLists):  # labels only: no unknown object to place
            event = [{"label": label, "action": action}
                     for action, labels in (("UNCHANGED", event.unchanged),
                                            ("MOVE", event.moved), ("ADD", event.added))
                     for label in sorted(labels)]
        objects = event.get("objects") if isinstance(event, Mapping) else \
            getattr(event, "objects", event)
        items: dict[str, tuple[str, bool]] = {}
        for obj in objects or ():
            get = obj.get if isinstance(obj, Mapping) else lambda k, o=obj: getattr(o, k, None)
            action = str(getattr(get("action"), "name", get("action")) or "").upper()
            if action not in HANDLED_ACTIONS and action not in PRESENT_ACTIONS:
                continue
            label = str(get("label") or "")
            ident = str(get("id") or label)
            functional = get("functional_class") or self.classes.get(ident)
            column = self.model.column_of(label, functional)
            if column is None:
                continue
            key = ident if column.startswith("class:") else base_label(label)
            handled = action in HANDLED_ACTIONS or items.get(key, ("", False))[1]
            items[key] = (column, handled)
        return items

    def state(self, event: Any, in_episode: bool) -> None:
        """A new analysed static state (an events.jsonl record or its objects)."""
        items = self._items(event)
        self._present = items
        self._active = set()
        if not in_episode:
            return
        together = "+".join(sorted({column for column, handled in items.values() if handled}))
        if together:
            self._signatures[together] = self._signatures.get(together, 0.0) + 1.0
        for key, (column, handled) in items.items():
            if handled:
                self._leftover.discard(key)
                self._active.add(key)
            elif key in self._leftover:
                continue
            before = self._handled.get(key, (column, 0))[1]
            self._handled[key] = (column, before + handled)

    @property
    def active(self) -> bool:
        """Whether the latest state added or moved something (its time then counts)."""
        return bool(self._active)

    def active_columns(self) -> dict[str, float]:
        """``{column: objects}`` the latest state added or moved."""
        columns: dict[str, float] = {}
        for key in self._active:
            column = self._handled[key][0]
            columns[column] = columns.get(column, 0.0) + 1.0
        return columns

    def tick(self, seconds: float) -> None:
        """A frame of the episode passed: the objects the latest state added or moved
        were handled that much longer."""
        for key in self._active:
            self._seconds[key] = self._seconds.get(key, 0.0) + seconds

    def signatures(self) -> dict[str, float]:
        """``{objects handled together ("egg+pan"): states}`` of the episode so far."""
        return dict(self._signatures)

    def parts(self) -> tuple[dict[str, float], ...]:
        """``({column: objects handled}, {column: handlings after each one's first},
        {column: seconds handled}, {column: objects only present}, {action column:
        states})`` so far."""
        handled: dict[str, float] = {}
        repeats: dict[str, float] = {}
        seconds: dict[str, float] = {}
        present: dict[str, float] = {}
        for key, (column, times) in self._handled.items():
            if times:
                handled[column] = handled.get(column, 0.0) + 1.0
                if times > 1:
                    repeats[column] = repeats.get(column, 0.0) + times - 1.0
                if key in self._seconds:
                    seconds[column] = seconds.get(column, 0.0) + self._seconds[key]
            else:
                present[column] = present.get(column, 0.0) + 1.0
        actions: dict[str, float] = {}
        if self.model.actions:
            for together, count in self._signatures.items():
                column = self.model.actions.get(together, OTHER_ACTION)
                actions[column] = actions.get(column, 0.0) + count
        return handled, repeats, seconds, present, actions

    def evidence(self) -> dict[str, float]:
        """``{column: x}`` of the episode so far: 1 per object handled, ``repeat_weight``
        per further handling, ``time_weight`` per second handled, ``present_weight`` per
        object only present, ``action_weight`` per state by the set of objects it handled
        together."""
        handled, repeats, seconds, present, actions = self.parts()
        for weight, part in ((self.repeat_weight, repeats), (self.time_weight, seconds),
                             (self.present_weight, present), (self.action_weight, actions)):
            for column, count in part.items():
                handled[column] = handled.get(column, 0.0) + weight * count
        return handled


@dataclass(frozen=True, slots=True)
class LikelihoodFrame:
    """One line of ``frames.jsonl`` with method likelihood.

    Attributes:
        frame, t, motion, episode: as with the formulas.
        confidence: ``P(j)`` of every recipe and ``P(none)`` under :data:`NONE` (sum 1).
        accumulated: ``S_j``, the evidence of the episode so far for each recipe.
        activity: the most probable recipe, ``None`` while "none yet" is.
    """

    frame: int
    t: float
    motion: str
    episode: int | None
    confidence: dict[str, float]
    accumulated: dict[str, float]
    activity: str | None

    @property
    def instant(self) -> dict[str, float]:
        """The recipes' confidences (what the plots draw as the frame's scores)."""
        return {k: v for k, v in self.confidence.items() if k != NONE}

    def to_record(self) -> dict[str, Any]:
        """The frames.jsonl line (docs/activity.md): the formula's keys, ``instant`` the
        recipes' confidences, plus ``confidence`` with ``none``."""
        return {
            "frame": self.frame,
            "t": round(self.t, 6),
            "motion": self.motion,
            "episode": self.episode,
            "instant": {k: round(v, 6) for k, v in self.instant.items()},
            "accumulated": {k: round(v, 6) for k, v in self.accumulated.items()},
            "confidence": {k: round(v, 6) for k, v in self.confidence.items()},
            "activity": self.activity,
        }


class LikelihoodScorer:
    """Frame-by-frame confidences of every recipe (method likelihood).

    Same interface as :class:`~kitchenact_cli.activity.scoring.ActivityScorer`, which
    hands over to it; ``functional_classes`` maps object ids to their functional class
    (objects.json) for objects not enrolled.
    """

    def __init__(
        self, recipes: Sequence[Recipe], config: ActivityConfig, fps: float,
        static_confirm: float = 0.0, functional_classes: Mapping[str, str] | None = None,
    ) -> None:
        from kitchenact_cli.activity.scoring import EpisodeTracker

        self.recipes = tuple(recipes)
        self.config = config
        self.model = LikelihoodModel.from_recipes(self.recipes, config)
        self._tracker = EpisodeTracker(config.episode_gap, static_confirm)
        self._evidence = EpisodeEvidence(self.model, config.present_weight, functional_classes,
                                         config.repeat_weight, config.time_weight,
                                         config.action_weight)
        self._frame_s = 1.0 / fps
        self._zeros = {name: 0.0 for name in self.model.names}
        self._outside = {**self._zeros, NONE: 1.0}
        self._episodes: list[Any] = []
        self._open: dict[str, Any] | None = None
        self._current: tuple[dict[str, float], dict[str, float], str | None] = (
            self._zeros, self._outside, None)
        self._leader: int | None = None  # the episode's most probable recipe so far

    @property
    def episodes(self) -> tuple[Any, ...]:
        """The episodes closed so far."""
        return tuple(self._episodes)

    @property
    def idle_choice(self) -> str | None:
        """The recipe most likely while nothing has been handled (``activity.idle_prior``),
        ``None`` when all are alike: a session's activity when nothing was handled in it."""
        choice = idle_choice(self.model.idle)
        return None if choice < 0 else self.model.names[choice]

    def _rescore(self) -> None:
        evidence = self._evidence.evidence()
        scores = self.model.scores(self.model.vector(evidence))
        idle = not any(weight > 0 for weight in evidence.values())
        recipes, none = self.model.confidence(scores, idle)
        accumulated = {n: float(s) for n, s in zip(self.model.names, scores, strict=True)}
        confidence = {n: float(p) for n, p in zip(self.model.names, recipes, strict=True)}
        confidence[NONE] = none
        top = keep_lead(recipes, self._leader)
        self._leader = None if idle else top  # nothing handled yet leads nothing
        activity = self.model.names[top] if recipes[top] > none else None
        self._current = (accumulated, confidence, activity)

    def update(self, frame_index: int, t: float, moving: bool, event: Any = None
               ) -> LikelihoodFrame:
        """Score one frame (arguments as :meth:`ActivityScorer.update`)."""
        episode, started, closed = self._tracker.update(t, moving)
        if closed is not None:
            self._close()
        if started:
            self._evidence.episode_started()
            self._leader = None
            self._open = {"index": episode, "start_t": t, "start_frame": frame_index}
        if event is not None:
            self._evidence.state(event, in_episode=self._open is not None)
        # with time_weight 0 the seconds handled change nothing: no need to score again
        ticking = self._open is not None and self._evidence.active and self.config.time_weight > 0
        if ticking:
            self._evidence.tick(self._frame_s)
        if started or ticking or (event is not None and self._open is not None):
            self._rescore()
        if self._open is None:
            accumulated, confidence, activity = self._zeros, self._outside, None
        else:
            accumulated, confidence, activity = self._current
            self._open["end_t"], self._open["end_frame"] = t, frame_index
        return LikelihoodFrame(frame_index, t, "moving" if moving else "static", episode,
                               dict(confidence), dict(accumulated), activity)

    def _close(self) -> None:
        from kitchenact_cli.activity.scoring import Episode

        if self._open is None:
            return
        o = self._open
        accumulated, confidence, activity = self._current
        self._episodes.append(Episode(
            index=o["index"], start_t=o["start_t"], end_t=o["end_t"],
            start_frame=o["start_frame"], end_frame=o["end_frame"], activity=activity,
            accumulated=dict(accumulated), confidence=dict(confidence),
        ))
        self._open = None

    def finish(self) -> tuple[Any, ...]:
        """Close an episode still open at the end of the session; every episode."""
        self._close()
        return self.episodes
