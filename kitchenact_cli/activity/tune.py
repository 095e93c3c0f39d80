"""Learning the activity weights from labelled sessions (``kitchenact tune``).

What the thesis' method left as future work: ``a, b, c``, the scales of alpha, beta, gamma
(``moved_scale``, ``added_scale``, ``unchanged_scale``), ``min_cont``, how fast
``dec_time`` grows (``time_scale``) and each object's relevance within a recipe.

Fitting scores every candidate on every training session and several observed fractions
(early recognition is part of the aim), so it runs on a compact form of the sessions:
the frames of an episode between two static states share their lists M, A, U, and
``dec_time`` grows by a known step, so the sum of the instantaneous scores over such a run
of frames has a closed form (:func:`dec_sum`). :class:`CompiledSessions` holds those runs
as arrays; its scores equal :class:`~kitchenact_cli.activity.scoring.ActivityScorer`'s accumulated
scores (the tests check it), at a fraction of the cost.

The search is coordinate ascent over small grids (the weights' simplex, the scales, each
object weight in turn), maximising accuracy plus a small share of the normalised margin
(which breaks the plateaus of plain accuracy). Cross-validation is by group (a person):
every session is predicted by parameters fitted without any session of its group.
"""

from __future__ import annotations

import dataclasses
import itertools
import logging
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from kitchenact_cli.activity.scoring import EpisodeTracker, ListKeeper, ObjectLists
from kitchenact_cli.config import ActivityConfig, TuneConfig
from kitchenact_cli.errors import ConfigError
from kitchenact_cli.activity.recipes import ROLES, Recipe, with_weights
from kitchenact_cli.activity.rescore import RecordedSession
from kitchenact_cli.outputs.results import read_yaml

log = logging.getLogger("kitchenact")

def dec_sum(m: npt.NDArray[np.float64], inc: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """``sum(min(1, k * inc) for k in range(m))``, elementwise.

    Args:
        m: frame counts (any shape, broadcast with ``inc``).
        inc: ``dec_time``'s growth per frame (> 0).

    Returns:
        The summed ``dec_time`` over frames 0 ... m-1 after a reset.
    """
    c = np.ceil(1.0 / inc)  # first k with k * inc >= 1
    ramp = inc * m * (m - 1) / 2.0
    full = inc * c * (c - 1) / 2.0 + (m - c)
    return np.where(m <= c, ramp, full)


@dataclass(frozen=True)
class Params:
    """Everything ``tune`` learns.

    Attributes:
        a, b, c: weights of ingredients, utensils, substitutes (sum 1).
        min_cont, moved_scale, added_scale, unchanged_scale, time_scale: as in
            :class:`~kitchenact_cli.config.ActivityConfig`.
        weights: object relevance per recipe, ``float64``, shape ``(recipes, objects)``
            over :attr:`CompiledSessions.vocabulary` (only entries of objects the recipe
            names matter).
    """

    a: float
    b: float
    c: float
    min_cont: float
    moved_scale: float
    added_scale: float
    unchanged_scale: float
    time_scale: float
    weights: npt.NDArray[np.float64]

    def config(self, base: ActivityConfig) -> ActivityConfig:
        """The config section with these values."""
        return dataclasses.replace(
            base,
            a=round(self.a, 6),
            b=round(self.b, 6),
            c=max(0.0, round(1.0 - round(self.a, 6) - round(self.b, 6), 6)) + 0.0,
            min_cont=self.min_cont,
            moved_scale=self.moved_scale,
            added_scale=self.added_scale,
            unchanged_scale=self.unchanged_scale,
            time_scale=self.time_scale,
        )

    def recipes(self, recipes: Sequence[Recipe], vocabulary: Sequence[str]) -> tuple[Recipe, ...]:
        """The recipes with these per-object weights."""
        index = {o: i for i, o in enumerate(vocabulary)}
        return tuple(
            with_weights(r, {o: float(self.weights[j, index[o]]) for o in sorted(r.objects)})
            for j, r in enumerate(recipes)
        )


class CompiledSessions:
    """Sessions as runs of frames with constant lists, for fast scoring.

    Args:
        sessions: recorded sessions (motion and events).
        recipes: the recipes scored (their order is the tie order).
        episode_gap: seconds without movement that end an episode.
        average_time: the config's average time for recipes that set none (s).
        forget_leftovers: ``activity.forget_leftovers`` (see
            :class:`~kitchenact_cli.activity.scoring.ListKeeper`).
    """

    def __init__(
        self,
        sessions: Sequence[RecordedSession],
        recipes: Sequence[Recipe],
        episode_gap: float,
        average_time: float,
        forget_leftovers: bool = True,
    ) -> None:
        self.sessions = tuple(sessions)
        self.recipes = tuple(recipes)
        self.names = tuple(r.name for r in self.recipes)
        self.vocabulary = tuple(sorted(set().union(*(r.objects for r in self.recipes))))
        index = {o: i for i, o in enumerate(self.vocabulary)}
        self.roles = np.zeros((len(self.recipes), len(self.vocabulary)), dtype=np.int8)
        for j, recipe in enumerate(self.recipes):
            for r, role in enumerate(ROLES, 1):
                for obj in recipe.role(role):
                    self.roles[j, index[obj]] = r
        self.average = np.array(
            [r.average_time if r.average_time is not None else average_time for r in recipes]
        )
        self.fps = np.array([s.fps for s in self.sessions], dtype=np.float64)
        self.frames = np.array([s.frames for s in self.sessions], dtype=np.int64)
        self.truth = np.array(
            [self.names.index(s.truth) if s.truth in self.names else -1 for s in self.sessions]
        )
        self.groups = tuple(s.group for s in self.sessions)
        self._cache: dict[tuple[float, ...], npt.NDArray[np.float64]] = {}
        rows: list[tuple[int, int, int, int, ObjectLists]] = []
        for number, session in enumerate(self.sessions):
            rows.extend((number, *run)
                        for run in _runs(session, episode_gap, forget_leftovers))
        count = len(rows)
        self.piece_session = np.array([r[0] for r in rows], dtype=np.int64)
        self.piece_start = np.array([r[1] for r in rows], dtype=np.float64)
        self.piece_k0 = np.array([r[2] for r in rows], dtype=np.float64)
        self.piece_n = np.array([r[3] for r in rows], dtype=np.float64)
        self.moved = np.zeros((count, len(self.vocabulary)))
        self.added = np.zeros_like(self.moved)
        self.unchanged = np.zeros_like(self.moved)
        for p, row in enumerate(rows):
            lists = row[4]
            for target, labels in (
                (self.moved, lists.moved),
                (self.added, lists.added),
                (self.unchanged, lists.unchanged),
            ):
                for label in labels:
                    if label in index:
                        target[p, index[label]] = 1.0

    def start_params(self, config: ActivityConfig) -> Params:
        """The parameters of a config and of the recipes' own weights."""
        weights = np.ones(self.roles.shape)
        for j, recipe in enumerate(self.recipes):
            for o, obj in enumerate(self.vocabulary):
                weights[j, o] = recipe.weight(obj)
        return Params(
            a=config.a,
            b=config.b,
            c=config.c,
            min_cont=config.min_cont,
            moved_scale=config.moved_scale,
            added_scale=config.added_scale,
            unchanged_scale=config.unchanged_scale,
            time_scale=config.time_scale,
            weights=weights,
        )

    def relevance(self, params: Params) -> npt.NDArray[np.float64]:
        """``R[j, o]``: what object o adds to ``Lv_j`` when present, ``(recipes, objects)``."""
        out = np.zeros(self.roles.shape)
        for r, share in enumerate((params.a, params.b, params.c), 1):
            w = np.where(self.roles == r, params.weights, 0.0)
            total = w.sum(axis=1, keepdims=True)
            out += share * np.divide(w, total, out=np.zeros_like(w), where=total > 0)
        return out

    def scores(
        self,
        params: Params,
        fraction: float = 1.0,
        relevance: npt.NDArray[np.float64] | None = None,
    ) -> npt.NDArray[np.float64]:
        """Accumulated scores over every episode, ``(sessions, recipes)``.

        Args:
            params: the weights.
            fraction: share of each session observed (its first ``ceil(fraction*frames)``
                frames).
            relevance: ``self.relevance(params)`` when the caller has it already.
        """
        if relevance is None:
            relevance = self.relevance(params)
        return np.einsum("sjo,jo->sj", self.features(params, fraction), relevance)

    def features(self, params: Params, fraction: float = 1.0) -> npt.NDArray[np.float64]:
        """``X[s, j, o]``: what object o's relevance is multiplied by in session s's score.

        The scores are linear in ``R[j, o]`` (:meth:`relevance`):
        ``score[s, j] = sum_o X[s, j, o] * R[j, o]``, with X depending only on the scales,
        ``min_cont``, ``time_scale`` and the fraction observed, so it is cached: trying
        another a, b, c or object weight costs one small product.

        Returns:
            ``float64``, shape ``(sessions, recipes, objects)``.
        """
        key = (
            params.moved_scale,
            params.added_scale,
            params.unchanged_scale,
            params.min_cont,
            params.time_scale,
            fraction,
        )
        cached = self._cache.get(key)
        if cached is not None:
            return cached
        cut = np.ceil(fraction * self.frames - 1e-9)[self.piece_session]
        n = np.clip(cut - self.piece_start, 0.0, self.piece_n)[:, None]
        inc = 1.0 / (self.average[None, :] * params.time_scale * self.fps[self.piece_session, None])
        k0 = self.piece_k0[:, None]
        dec = dec_sum(k0 + n, inc) - dec_sum(k0, inc)  # (pieces, recipes)
        per_piece = (
            ((params.moved_scale / 2.0) * dec)[:, :, None] * self.moved[:, None, :]
            + ((params.added_scale / 2.0) * dec)[:, :, None] * self.added[:, None, :]
            + (params.unchanged_scale * ((n - dec) + params.min_cont * n))[:, :, None]
            * self.unchanged[:, None, :]
        )
        out = np.zeros((len(self.sessions), len(self.recipes), len(self.vocabulary)))
        np.add.at(out, self.piece_session, per_piece)
        if len(self._cache) > 64:
            self._cache.clear()
        self._cache[key] = out
        return out

    def predict(self, params: Params, fraction: float = 1.0) -> npt.NDArray[np.int64]:
        """Index of each session's activity (-1 when every score is 0), ``(sessions,)``."""
        return predictions(self.scores(params, fraction))

    def subset(self, indices: Sequence[int] | npt.NDArray[np.int64]) -> CompiledSessions:
        """The same data restricted to some sessions (no recompilation)."""
        chosen = np.asarray(indices, dtype=np.int64)
        new = object.__new__(CompiledSessions)
        new.__dict__.update(self.__dict__)
        remap = -np.ones(len(self.sessions), dtype=np.int64)
        remap[chosen] = np.arange(len(chosen))
        keep = remap[self.piece_session] >= 0
        new.sessions = tuple(self.sessions[i] for i in chosen)
        new.fps, new.frames, new.truth = self.fps[chosen], self.frames[chosen], self.truth[chosen]
        new.groups = tuple(self.groups[i] for i in chosen)
        new._cache = {}
        new.piece_session = remap[self.piece_session[keep]]
        for name in ("piece_start", "piece_k0", "piece_n", "moved", "added", "unchanged"):
            setattr(new, name, getattr(self, name)[keep])
        return new


def _runs(
    session: RecordedSession, gap: float, forget_leftovers: bool
) -> list[tuple[int, int, int, ObjectLists]]:
    """Runs of in-episode frames with the same lists: ``(start, k0, length, lists)``.

    ``k0`` is the number of frames since the episode started (``dec_time``'s clock), the
    same bookkeeping as :class:`~kitchenact_cli.activity.scoring.ActivityScorer`.
    """
    tracker = EpisodeTracker(gap, session.static_confirm)
    keeper = ListKeeper(forget_leftovers)
    events = dict(session.events)
    lists = ObjectLists()
    version = 0
    since = 0
    runs: list[tuple[int, int, int, ObjectLists]] = []
    current: tuple[int, int] | None = None  # (episode, version)
    start = k0 = 0
    held = lists
    moving = session.moving.tolist()
    times = session.times.tolist()
    for index in range(session.frames):
        episode, started, _ = tracker.update(times[index], moving[index])
        if started:
            since = 0
            lists = keeper.episode_started()
            version += 1
        event = events.get(index)
        if event is not None:
            lists = keeper.state(event)
            version += 1
        key = None if episode is None else (episode, version)
        if key != current:
            if current is not None:
                runs.append((start, k0, index - start, held))
            current, start, k0, held = key, index, since, lists
        since += 1
    if current is not None:
        runs.append((start, k0, session.frames - start, held))
    return runs


def predictions(scores: npt.NDArray[np.float64]) -> npt.NDArray[np.int64]:
    """Argmax per row, the first of (numerically) equal maxima; -1 where all are 0."""
    top = scores.max(axis=1, keepdims=True)
    near = scores >= top - 1e-9 * np.abs(top)
    choice = np.argmax(near, axis=1)
    return np.where(top[:, 0] > 0, choice, -1)


def objective(data: CompiledSessions, params: Params, fractions: Sequence[float],
              margin_share: float) -> float:
    """Mean accuracy over the fractions plus ``margin_share`` of the mean margin.

    The margin of a session is ``(true - best other) / max(true, best other)`` in [-1, 1].
    """
    rows = np.arange(len(data.truth))
    total = 0.0
    relevance = data.relevance(params)
    for fraction in fractions:
        scores = data.scores(params, fraction, relevance)
        true = scores[rows, data.truth]
        others = scores.copy()
        others[rows, data.truth] = -np.inf
        other = others.max(axis=1)
        scale = np.maximum(np.maximum(true, other), 1e-12)
        margin = np.clip((true - other) / scale, -1.0, 1.0)
        correct = predictions(scores) == data.truth
        total += correct.mean() + margin_share * margin.mean()
    return total / len(fractions)


def fit(
    data: CompiledSessions,
    start: Params,
    fractions: Sequence[float] | None = None,
    sweeps: int = 3,
    learn_weights: bool = True,
    progress: Callable[[str], None] | None = None,
    *,
    tune: TuneConfig | None = None,
) -> Params:
    """Coordinate ascent of :func:`objective` from ``start``.

    Args:
        data: the training sessions (each with a truth among the recipes).
        start: where the search starts (the config's values).
        fractions: observed shares the objective averages over (``None``:
            ``tune.observed_shares``).
        sweeps: passes over every parameter (stops early when a pass changes nothing).
        learn_weights: also learn each object's relevance within each recipe.
        progress: called with a short note after every pass.
        tune: the objective's margin share and the values tried (``None``: the defaults).

    Raises:
        ConfigError: a training session without a truth among the recipes.
    """
    if len(data.truth) == 0 or (data.truth < 0).any():
        raise ConfigError("every training session needs a true activity among the recipes")
    tune = TuneConfig() if tune is None else tune
    shares = tune.observed_shares if fractions is None else fractions
    best = start
    best_value = objective(data, best, shares, tune.margin_share)

    def consider(candidate: Params) -> None:
        nonlocal best, best_value
        value = objective(data, candidate, shares, tune.margin_share)
        if value > best_value + 1e-9:
            best, best_value = candidate, value

    steps = np.round(np.arange(0.0, 1.0001, 0.1), 6)
    cells = [(float(a), float(b)) for a, b in itertools.product(steps, steps) if a + b <= 1.0001]
    entries = np.argwhere(data.roles > 0)
    for sweep in range(sweeps):
        before = best_value
        for a, b in cells:
            consider(dataclasses.replace(best, a=a, b=b, c=max(0.0, 1.0 - a - b)))
        for value in tune.min_cont_grid:
            consider(dataclasses.replace(best, min_cont=value))
        for name in ("moved_scale", "added_scale", "unchanged_scale"):
            for value in tune.scale_grid:
                consider(dataclasses.replace(best, **{name: value}))  # type: ignore[arg-type]
        for value in tune.time_scale_grid:
            consider(dataclasses.replace(best, time_scale=value))
        if learn_weights:
            for j, o in entries:
                for value in tune.object_weight_grid:
                    weights = best.weights.copy()
                    weights[j, o] = value
                    consider(dataclasses.replace(best, weights=weights))
        if progress is not None:
            progress(f"pass {sweep + 1}: objective {best_value:.4f}")
        if best_value <= before + 1e-9:
            break
    return best


@dataclass(frozen=True)
class CrossValidation:
    """Predictions of every session by parameters fitted without its group.

    Attributes:
        fractions: the observed shares evaluated.
        predicted: recipe index per session and fraction, ``int64``, ``(sessions,
            fractions)`` (-1: no activity).
        folds: ``(held-out session indices, fitted parameters)`` per fold.
    """

    fractions: tuple[float, ...]
    predicted: npt.NDArray[np.int64]
    folds: tuple[tuple[npt.NDArray[np.int64], Params], ...]

    def accuracy(self, truth: npt.NDArray[np.int64]) -> dict[float, float]:
        """Share of sessions right at each fraction."""
        return {
            f: float((self.predicted[:, i] == truth).mean()) for i, f in enumerate(self.fractions)
        }


def cross_validate(
    data: CompiledSessions,
    start: Params,
    folds: int = 4,
    fractions: Sequence[float] | None = None,
    learn_weights: bool = True,
    sweeps: int = 3,
    progress: Callable[[str], None] | None = None,
    *,
    tune: TuneConfig | None = None,
) -> CrossValidation:
    """Fit on some groups, predict the others, for every fold of the groups.

    Args:
        data: sessions with truths and groups.
        start: where each fit starts.
        folds: number of folds (at most the number of groups).
        fractions: observed shares evaluated (and fitted on; ``None``:
            ``tune.observed_shares``).
        learn_weights: also learn per-object relevance.
        sweeps: passes of each fit.
        progress: called with a note after each fold.
        tune: what each fit tries (``None``: the defaults).

    Raises:
        ConfigError: sessions without a group, or fewer than two groups.
    """
    from sklearn.model_selection import GroupKFold

    if any(g is None for g in data.groups):
        raise ConfigError("cross-validation needs every session's group (person)")
    groups = np.array(data.groups)
    count = len(set(data.groups))
    if count < 2:
        raise ConfigError(f"cross-validation by group needs at least 2 groups, got {count}")
    tune = TuneConfig() if tune is None else tune
    fractions = tune.observed_shares if fractions is None else fractions
    splitter = GroupKFold(n_splits=min(folds, count))
    predicted = np.full((len(groups), len(fractions)), -1, dtype=np.int64)
    fitted: list[tuple[npt.NDArray[np.int64], Params]] = []
    for number, (train, test) in enumerate(splitter.split(groups, groups=groups), 1):
        params = fit(data.subset(train), start, fractions, sweeps, learn_weights, tune=tune)
        held = data.subset(test)
        for i, fraction in enumerate(fractions):
            predicted[test, i] = held.predict(params, fraction)
        fitted.append((np.asarray(test), params))
        if progress is not None:
            progress(f"fold {number}: held out {', '.join(sorted(set(groups[test])))}")
    return CrossValidation(tuple(fractions), predicted, tuple(fitted))


CORRUPTIONS = ("drop", "wrong")
"""Recognition errors simulated on events: an event lost, or an object given a wrong label."""


def corrupt(
    session: RecordedSession,
    rate: float,
    mode: str,
    rng: np.random.Generator,
    vocabulary: Sequence[str],
) -> RecordedSession:
    """A copy of a session with a share of its events corrupted.

    Args:
        session: the clean session (its ``records`` are used).
        rate: share of events corrupted, in [0, 1] (rounded to a whole number of events).
        mode: ``drop`` removes the events; ``wrong`` gives one object of each (one the
            person touched, ADD or MOVE, where there is one) a label drawn from the other
            objects of ``vocabulary``, as a recognition error would.
        rng: the random generator (seeded by the caller).
        vocabulary: labels a wrong object is drawn from.

    Raises:
        ValueError: an unknown mode or a rate outside [0, 1].
    """
    if mode not in CORRUPTIONS or not 0.0 <= rate <= 1.0:
        raise ValueError(f"corrupt: mode {mode!r} / rate {rate!r} not supported")
    records = [dict(r) for r in session.records]
    count = int(round(rate * len(records)))
    chosen = set(rng.choice(len(records), size=count, replace=False).tolist()) if count else set()
    kept: list[dict[str, object]] = []
    for number, record in enumerate(records):
        if number not in chosen:
            kept.append(record)
            continue
        if mode == "drop":
            continue
        objects = [dict(o) for o in record.get("objects", [])]
        if objects:
            touched = [i for i, o in enumerate(objects) if o.get("action") in ("ADD", "MOVE")]
            pick = int(rng.choice(touched if touched else range(len(objects))))
            label = str(objects[pick].get("label"))
            others = [v for v in vocabulary if v != label]
            if others:
                new = str(rng.choice(others))
                objects[pick]["label"] = new
                objects[pick]["id"] = f"{new}#9"
        kept.append({**record, "objects": objects})
    return RecordedSession.from_records(
        name=session.name,
        fps=session.fps,
        moving=session.moving,
        events=kept,
        times=session.times,
        group=session.group,
        truth=session.truth,
        static_confirm=session.static_confirm,
        functional_classes=session.functional_classes,
    )


def load_truth(path: Path | str, group_pattern: str = r"^([^_]+)_") -> dict[str, Truth]:
    """Read a truth file: the activity (and group) of each session.

    Two layouts are accepted::

        sessions:                      # what `kitchenact import breakfast` writes
          P16_coffee: {activity: coffee, group: P16}
        P17_tea: tea                   # or plain: session -> activity

    Args:
        path: the YAML file.
        group_pattern: regular expression whose first group, searched in the session's
            name, is its group where the file gives none (default: the text before the
            first ``_``, the person of ``P16_coffee``).

    Raises:
        ConfigError: unreadable, not YAML, or an entry without an activity.
    """
    path = Path(path)
    data = read_yaml(path, "truth file")
    if isinstance(data, dict) and isinstance(data.get("sessions"), dict):
        data = data["sessions"]
    if not isinstance(data, dict) or not data:
        raise ConfigError(f"{path}: expected a mapping of session names to activities")
    pattern = re.compile(group_pattern)
    truths: dict[str, Truth] = {}
    for name, entry in data.items():
        group: str | None = None
        if isinstance(entry, dict):
            activity, group = entry.get("activity"), entry.get("group")
        else:
            activity = entry
        if not isinstance(activity, str) or not activity:
            raise ConfigError(f"{path}: session {name!r} has no activity")
        if group is None:
            match = pattern.search(str(name))
            group = match.group(1) if match and match.groups() else None
        truths[str(name)] = Truth(activity, None if group is None else str(group))
    return truths


@dataclass(frozen=True, slots=True)
class Truth:
    """A session's true activity and its cross-validation group (a person)."""

    activity: str
    group: str | None
