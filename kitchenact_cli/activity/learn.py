"""Learning the likelihood model from labelled sessions (``kitchenact tune`` with
``activity.method: likelihood``).

Each recipe's share of every object it names is the share of the training sessions' handled
objects that fell on it, shrunk towards the recipe file's shares by a prior of ``kappa``
pseudo-objects (docs/activity.md)::

    pi_j(o) = (n_j(o) + kappa * pi0_j(o)) / (sum_o' n_j(o') + kappa)     o named by j

n_j(o) sums the evidence x_o of o (docs/activity.md) over the training sessions of j, whole
sessions. ``smoothing``, ``present_weight``, ``repeat_weight``, ``time_weight`` and ``kappa`` are
chosen on a small grid by the accuracy at every observed share (10-100%) cross-validated
by group inside the training data; the temperature then by the log-loss of the same
predictions, so that the confidences are calibrated. The learned shares are written as the
recipes' ``weights`` (``pi_j(o) / role weight``), the rest as config settings: a model a
user reads and edits as YAML.

Everything is linear in the evidence, so the sessions are compiled once into evidence
vectors at each observed share (:class:`EvidenceSessions`).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from kitchenact_cli.activity.likelihood import (
    ACTION,
    EpisodeEvidence,
    LikelihoodModel,
    action_log_ratios,
    idle_choice,
    idle_prior_text,
    log_ratios,
    recipe_shares,
    role_weights,
    stand_in_columns,
)
from kitchenact_cli.activity.recipes import ROLES, Recipe, with_weights
from kitchenact_cli.activity.rescore import RecordedSession
from kitchenact_cli.activity.scoring import EpisodeTracker
from kitchenact_cli.config import ActivityConfig, TuneConfig
from kitchenact_cli.errors import ConfigError

CHANNELS = ("handled", "repeats", "seconds", "present")
"""The parts of the evidence, weighted 1, repeat_weight, time_weight, present_weight."""


def temperatures(tune: TuneConfig) -> tuple[float, ...]:
    """The temperatures :func:`fit` tries: log-spaced, rounded to 4 decimals."""
    spaced = np.geomspace(tune.temperature_min, tune.temperature_max, tune.temperature_steps)
    return tuple(float(t) for t in np.round(spaced, 4))


def evidence_at(
    session: RecordedSession, model: LikelihoodModel, config: ActivityConfig,
    fractions: Sequence[float],
) -> tuple[npt.NDArray[np.float64], list[dict[str, float]]]:
    """The session's evidence summed over its episodes at each observed share.

    Returns:
        ``(channels, fractions, columns)``: per :data:`CHANNELS`, the objects handled, their
        further handlings, the seconds they were handled and the objects only present,
        summed over the episodes seen by the share's last frame; and per share, the
        states by the set of objects they handled together.
    """
    tracker = EpisodeTracker(config.episode_gap, session.static_confirm)
    evidence = EpisodeEvidence(model, config.present_weight, session.functional_classes)
    events = session.raw_events() or dict(session.events)
    cuts = [max(1, math.ceil(f * session.frames - 1e-9)) for f in fractions]
    out = np.zeros((len(CHANNELS), len(fractions), len(model.columns)))
    closed = np.zeros((len(CHANNELS), len(model.columns)))
    current = np.zeros_like(closed)
    closed_sets: dict[str, float] = {}
    current_sets: dict[str, float] = {}
    sets_at: list[dict[str, float]] = [{} for _ in fractions]
    active = np.zeros(len(model.columns))
    frame_s = 1.0 / session.fps
    in_episode = False
    moving = session.moving.tolist()
    times = session.times.tolist()
    pending = sorted(range(len(cuts)), key=lambda i: cuts[i])
    for index in range(session.frames):
        _, started, ended = tracker.update(times[index], moving[index])
        if ended is not None:
            closed, current = closed + current, np.zeros_like(current)
            for together, count in current_sets.items():
                closed_sets[together] = closed_sets.get(together, 0.0) + count
            current_sets = {}
            active = np.zeros_like(active)
            in_episode = False
        if started:
            evidence.episode_started()
            in_episode = True
        event = events.get(index)
        if event is not None:
            evidence.state(event, in_episode)
        if in_episode and (started or event is not None):
            seconds = current[2].copy() if not started else np.zeros_like(active)
            current = np.array([model.vector(part) for part in evidence.parts()[:4]])
            current[2] = seconds  # kept here, frame by frame, not by EpisodeEvidence
            current_sets = evidence.signatures()
            active = model.vector(evidence.active_columns())
        if in_episode:
            current[2] += frame_s * active  # as EpisodeEvidence.tick
        while pending and cuts[pending[0]] == index + 1:
            i = pending.pop(0)
            out[:, i] = closed + current
            sets_at[i] = _summed(closed_sets, current_sets)
    for i in pending:
        out[:, i] = closed + current
        sets_at[i] = _summed(closed_sets, current_sets)
    return out, sets_at


def _summed(a: dict[str, float], b: dict[str, float]) -> dict[str, float]:
    total = dict(a)
    for key, value in b.items():
        total[key] = total.get(key, 0.0) + value
    return total


class EvidenceSessions:
    """Labelled sessions as evidence vectors at each observed share.

    Args:
        sessions: recorded sessions with ``truth`` (and ``group`` for cross-validation).
        recipes: the recipes (their order is the tie order).
        config: the activity settings (episodes, stand-ins).
        fractions: the observed shares compiled (``None``: tune.observed_shares' default).
        signatures: the sets of objects handled together to keep apart (others count
            together, as ``action:other`` does); ``None``: every set the sessions show.
    """

    def __init__(
        self, sessions: Sequence[RecordedSession], recipes: Sequence[Recipe],
        config: ActivityConfig, fractions: Sequence[float] | None = None,
        signatures: Sequence[str] | None = None,
    ) -> None:
        self.recipes = tuple(recipes)
        self.config = config
        self.fractions = tuple(TuneConfig().observed_shares if fractions is None else fractions)
        model = LikelihoodModel.from_recipes(self.recipes, config)
        self.names = model.names
        # objects and classes; the sets handled together are kept apart (self.actions)
        self.columns = tuple(c for c in model.columns if not c.startswith(ACTION))
        self.vocabulary = tuple(c for c in self.columns if not c.startswith("class:"))
        self.stand_ins = list(stand_in_columns(config, self.vocabulary).values())
        self.groups = tuple(s.group for s in sessions)
        self.truth = np.array([self.names.index(s.truth) if s.truth in self.names else -1
                               for s in sessions], dtype=np.int64)
        shape = (len(sessions), len(CHANNELS), len(self.fractions), len(self.columns))
        compiled = [evidence_at(s, model, config, self.fractions) for s in sessions]
        self.parts = np.array([c[..., : len(self.columns)] for c, _ in compiled]).reshape(shape)
        if signatures is None:
            signatures = sorted({a for _, sets in compiled for at in sets for a in at})
        self.signatures = tuple(signatures)
        where = {a: i for i, a in enumerate(self.signatures)}
        # the last column: every set not in self.signatures
        self.actions = np.zeros((len(sessions), len(self.fractions), len(self.signatures) + 1))
        for s, (_, sets) in enumerate(compiled):
            for f, at in enumerate(sets):
                for together, count in at.items():
                    self.actions[s, f, where.get(together, len(self.signatures))] += count
        self.prior = np.zeros((len(self.recipes), len(self.vocabulary)))
        self.named = np.zeros_like(self.prior, dtype=bool)
        index = {o: i for i, o in enumerate(self.vocabulary)}
        for j, recipe in enumerate(self.recipes):
            for obj, share in recipe_shares(recipe, config).items():
                self.prior[j, index[obj]] = share
                self.named[j, index[obj]] = True

    def evidence(self, present_weight: float, repeat_weight: float, time_weight: float
                 ) -> npt.NDArray[np.float64]:
        """``x`` per session and share, ``(sessions, fractions, columns)``."""
        weights = np.array([1.0, repeat_weight, time_weight, present_weight])
        return np.einsum("c,scfo->sfo", weights, self.parts)

    def subset(self, chosen: npt.NDArray[np.int64]) -> EvidenceSessions:
        """The same data for some sessions only."""
        new = object.__new__(EvidenceSessions)
        new.__dict__.update(self.__dict__)
        new.groups = tuple(self.groups[i] for i in chosen)
        new.truth = self.truth[chosen]
        new.parts = self.parts[chosen]
        new.actions = self.actions[chosen]
        return new


@dataclass(frozen=True)
class LearnedModel:
    """What :func:`fit` learns.

    Attributes:
        shares: ``pi_j(o)`` per recipe and vocabulary object, ``(recipes, vocabulary)``.
        action_shares: per recipe, the share of its states that handled each of the
            data's sets of objects together, ``(recipes, signatures)``.
        smoothing, present_weight, repeat_weight, time_weight, temperature: the config
            settings.
        kappa: the prior's strength it was fitted with (pseudo-objects).
        idle: ``{recipe: P(j | nothing handled yet)}`` (``activity.idle_prior``);
            ``None``: all alike (a session with nothing handled is "none yet").
    """

    shares: npt.NDArray[np.float64]
    action_shares: npt.NDArray[np.float64]
    action_weight: float
    smoothing: float
    present_weight: float
    repeat_weight: float
    time_weight: float
    temperature: float
    kappa: float
    idle: Mapping[str, float] | None = None

    def ratio(self, data: EvidenceSessions) -> npt.NDArray[np.float64]:
        """``log(p_j / q) / T`` over the data's columns."""
        return log_ratios(self.shares, self.smoothing, data.stand_ins, self.temperature)

    def action_ratio(self) -> npt.NDArray[np.float64]:
        """``log(p_j(a) / q_a) / T`` over the data's sets, then the others: those no recipe
        learned count as ``action:other``, as in the written recipes."""
        known = self.action_shares.sum(axis=0) > 0
        ratio = action_log_ratios(self.action_shares[:, known], self.smoothing,
                                  self.temperature)
        out = np.repeat(ratio[:, -1:], self.action_shares.shape[1] + 1, axis=1)
        out[:, np.flatnonzero(known)] = ratio[:, :-1]
        return out

    def scores(self, data: EvidenceSessions) -> npt.NDArray[np.float64]:
        """``S_j`` per session and share, ``(sessions, fractions, recipes)``."""
        x = data.evidence(self.present_weight, self.repeat_weight, self.time_weight)
        scores = x @ self.ratio(data).T
        if self.action_weight > 0 and self.action_shares.any():
            scores = scores + self.action_weight * (data.actions @ self.action_ratio().T)
        return scores

    def idle_mask(self, data: EvidenceSessions) -> npt.NDArray[np.bool_]:
        """``(sessions, fractions)``: nothing in evidence yet."""
        x = data.evidence(self.present_weight, self.repeat_weight, self.time_weight)
        return np.asarray(~(x > 0).any(axis=-1))

    def predict(self, data: EvidenceSessions) -> npt.NDArray[np.int64]:
        """Recipe index per session and share; where nothing has been handled yet, the
        recipe most likely so (-1 when the idle prior holds them all alike)."""
        fallback = -1 if self.idle is None else idle_choice(
            np.array([self.idle[n] for n in data.names]))
        return predictions(self.scores(data), self.idle_mask(data), fallback)

    def config(self, base: ActivityConfig) -> ActivityConfig:
        """The config section with these settings (method likelihood)."""
        return dataclasses.replace(
            base, method="likelihood", smoothing=self.smoothing,
            present_weight=self.present_weight, repeat_weight=self.repeat_weight,
            time_weight=self.time_weight, action_weight=self.action_weight,
            temperature=self.temperature,
            idle_prior=base.idle_prior if self.idle is None else idle_prior_text(
                list(self.idle), np.array(list(self.idle.values()))),
        )

    def recipes(self, data: EvidenceSessions) -> tuple[Recipe, ...]:
        """The recipes whose ``weights`` give these shares (mean weight 1 per recipe)."""
        weights = role_weights(data.config)
        index = {o: i for i, o in enumerate(data.vocabulary)}
        out = []
        for j, recipe in enumerate(data.recipes):
            raw = {o: self.shares[j, index[o]] / weights[role] if weights[role] > 0 else 0.0
                   for role in ROLES for o in recipe.role(role)}
            mean = sum(raw.values()) / len(raw)
            learned = with_weights(recipe, {o: round(w / mean, 6) for o, w in raw.items()})
            actions = tuple((a, round(float(v), 6)) for a, v in zip(
                data.signatures, self.action_shares[j], strict=True) if round(float(v), 6) > 0)
            out.append(dataclasses.replace(learned, actions=actions))
        return tuple(out)


def predictions(scores: npt.NDArray[np.float64], idle: npt.NDArray[np.bool_] | None = None,
                fallback: int = -1) -> npt.NDArray[np.int64]:
    """Argmax over the last axis, the first of equal maxima; ``fallback`` where every
    score is 0 or where ``idle`` (nothing handled yet) says so."""
    top = scores.max(axis=-1, keepdims=True)
    choice = np.argmax(scores >= top - 1e-9 * np.abs(top), axis=-1)
    nothing = top[..., 0] <= 0 if idle is None else (top[..., 0] <= 0) | idle
    return np.where(nothing, fallback, choice)


def learned_idle(data: EvidenceSessions, idle: npt.NDArray[np.bool_], pseudo_count: float
                 ) -> dict[str, float]:
    """``P(j | nothing handled yet)``: each recipe's share of the training states (session
    and observed share) with nothing handled, with ``pseudo_count`` more for every recipe.

    Args:
        data: the training sessions (their truths).
        idle: ``(sessions, fractions)``, nothing in evidence.
        pseudo_count: states added for every recipe (``tune.idle_pseudo_count``).
    """
    counts = np.array([idle[data.truth == j].sum() for j in range(len(data.names))],
                      dtype=np.float64) + pseudo_count
    total = counts.sum()
    shares = counts / total if total > 0 else np.full(len(counts), 1.0 / len(counts))
    return {n: float(v) for n, v in zip(data.names, shares, strict=True)}




def learned_shares(data: EvidenceSessions, present_weight: float, repeat_weight: float,
                   time_weight: float, kappa: float) -> npt.NDArray[np.float64]:
    """``pi_j`` from the data's whole sessions (the last share compiled)."""
    x = data.evidence(present_weight, repeat_weight, time_weight)[:, :,
                                                                   : len(data.vocabulary)].mean(axis=1)
    counts = np.zeros_like(data.prior)
    for j in range(len(data.recipes)):
        counts[j] = x[data.truth == j].sum(axis=0)
    counts = np.where(data.named, counts, 0.0)
    total = counts.sum(axis=1, keepdims=True) + kappa
    mixed = np.divide(counts + kappa * data.prior, total, out=data.prior.copy(),
                      where=total > 0)
    return mixed


def learned_action_shares(data: EvidenceSessions) -> npt.NDArray[np.float64]:
    """Per recipe, the share of its training states that handled each set of objects
    together (mean over the shares compiled, as :func:`learned_shares`)."""
    x = data.actions[:, :, :-1].mean(axis=1)
    counts = np.array([x[data.truth == j].sum(axis=0) for j in range(len(data.recipes))])
    totals = counts.sum(axis=1, keepdims=True)
    return np.divide(counts, totals, out=np.zeros_like(counts), where=totals > 0)


def truth_log_probability(scores: npt.NDArray[np.float64], truth: npt.NDArray[np.int64],
                          none_prior: float, priors: npt.NDArray[np.float64] | None = None
                          ) -> float:
    """Mean log-confidence of the true recipe ("none" one of the classes), over
    ``(sessions, fractions, recipes)`` scores; ``priors``: the recipes' weights before the
    evidence, the same shape (``None``: all alike; the idle prior where nothing is handled)."""
    if priors is None:
        logs = scores + math.log((1.0 - none_prior) / scores.shape[-1])
    else:
        with np.errstate(divide="ignore"):
            logs = scores + np.log((1.0 - none_prior) * priors)
    none = np.full(scores.shape[:-1] + (1,), math.log(max(none_prior, 1e-12)))
    every = np.concatenate([logs, none], axis=-1)
    top = every.max(axis=-1, keepdims=True)
    norm = top[..., 0] + np.log(np.exp(every - top).sum(axis=-1))
    true = logs[np.arange(len(truth)), :, truth]
    return float((true - norm).mean())


def _folds(groups: Sequence[str | None], folds: int) -> list[tuple[npt.NDArray[np.int64],
                                                                   npt.NDArray[np.int64]]]:
    from sklearn.model_selection import GroupKFold

    if any(g is None for g in groups):
        raise ConfigError("cross-validation needs every session's group (person)")
    labels = np.array(groups)
    count = len(set(groups))
    if count < 2:
        raise ConfigError(f"cross-validation by group needs at least 2 groups, got {count}")
    splitter = GroupKFold(n_splits=min(folds, count))
    return [(np.asarray(a), np.asarray(b)) for a, b in splitter.split(labels, groups=labels)]


def _held_out(data: EvidenceSessions, folds: int, idle_pseudo_count: float,
              smoothing: float, present: float, repeat: float, time: float, kappa: float,
              action: float
              ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64], npt.NDArray[np.float64]]:
    """Every session by a model fitted without its group: its scores (T = 1), its
    predictions and the recipes' prior weights (the idle prior where nothing is handled),
    ``(sessions, fractions[, recipes])``."""
    out = np.zeros((len(data.truth), len(data.fractions), len(data.recipes)))
    priors = np.full_like(out, 1.0 / len(data.recipes))
    predicted = np.zeros(out.shape[:2], dtype=np.int64)
    for train, test in _folds(data.groups, folds):
        training = data.subset(train)
        shares = learned_shares(training, present, repeat, time, kappa)
        model = LearnedModel(shares, learned_action_shares(training), action, smoothing,
                             present, repeat, time, 1.0, kappa)
        model = dataclasses.replace(model, idle=learned_idle(
            training, model.idle_mask(training), idle_pseudo_count))
        held = data.subset(test)
        out[test] = model.scores(held)
        predicted[test] = model.predict(held)
        assert model.idle is not None
        idle = model.idle_mask(held)
        prior = priors[test]
        prior[idle] = [model.idle[n] for n in data.names]
        priors[test] = prior
    return out, predicted, priors


def fit(data: EvidenceSessions, folds: int = 4,
        progress: Callable[[str], None] | None = None, *, tune: TuneConfig | None = None
        ) -> LearnedModel:
    """Choose smoothing, present, repeat, time and action weights and kappa by accuracy
    cross-validated by group inside ``data``, the temperature by the same predictions'
    log-loss, then learn the shares from all of ``data`` (with one group only: the config's
    settings and ``tune.single_group_kappa``). ``tune``: the grids tried (``None``: the
    defaults).

    Raises:
        ConfigError: a session without a truth among the recipes, or without a group.
    """
    if len(data.truth) == 0 or (data.truth < 0).any():
        raise ConfigError("every training session needs a true activity among the recipes")
    none_prior = data.config.none_prior
    tune = TuneConfig() if tune is None else tune
    if len(set(data.groups)) < 2:
        # nothing to cross-validate the settings by: the config's, the shares learned
        cfg = data.config
        choice = (cfg.smoothing, cfg.present_weight, cfg.repeat_weight, cfg.time_weight)
        single = LearnedModel(learned_shares(data, *choice[1:], tune.single_group_kappa),
                              learned_action_shares(data), cfg.action_weight, *choice,
                              cfg.temperature, tune.single_group_kappa)
        return dataclasses.replace(single, idle=learned_idle(
            data, single.idle_mask(data), tune.idle_pseudo_count))
    best: tuple[float, ...] | None = None
    best_value = -math.inf
    kept: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]] | None = None
    grids = (tune.smoothing_grid, tune.present_weight_grid, tune.repeat_weight_grid,
             tune.time_weight_grid, tune.kappa_grid, tune.action_weight_grid)
    for choice in itertools.product(*grids):
        scores, predicted, priors = _held_out(data, folds, tune.idle_pseudo_count, *choice)
        right = (predicted == data.truth[:, None]).mean()
        value = right + tune.log_loss_share * truth_log_probability(scores, data.truth,
                                                                    none_prior, priors)
        if value > best_value + 1e-12:
            best, best_value, kept = choice, value, (scores, priors)
    assert best is not None and kept is not None
    smoothing, present, repeat, time, kappa, action = best
    temperature = max(temperatures(tune), key=lambda t: truth_log_probability(
        kept[0] / t, data.truth, none_prior, kept[1]))
    if progress is not None:
        progress(f"smoothing {smoothing:g}, present weight {present:g}, repeat weight "
                 f"{repeat:g}, time weight {time:g}, kappa {kappa:g}, action weight "
                 f"{action:g}, temperature {temperature:g}")
    model = LearnedModel(learned_shares(data, present, repeat, time, kappa),
                         learned_action_shares(data), action, smoothing, present, repeat, time,
                         temperature, kappa)
    return dataclasses.replace(model, idle=learned_idle(data, model.idle_mask(data),
                                                        tune.idle_pseudo_count))


@dataclass(frozen=True)
class CrossValidation:
    """Predictions of every session by a model fitted without its group.

    Attributes:
        predicted: ``(sessions, fractions)`` recipe indices (-1: none yet).
        folds: ``(held-out indices, model)`` per fold.
    """

    fractions: tuple[float, ...]
    predicted: npt.NDArray[np.int64]
    folds: tuple[tuple[npt.NDArray[np.int64], LearnedModel], ...]

    def accuracy(self, truth: npt.NDArray[np.int64]) -> dict[float, float]:
        """Share of sessions right at each share observed."""
        return {f: float((self.predicted[:, i] == truth).mean())
                for i, f in enumerate(self.fractions)}


def cross_validate(data: EvidenceSessions, folds: int = 4,
                   progress: Callable[[str], None] | None = None, *,
                   tune: TuneConfig | None = None) -> CrossValidation:
    """For each fold of the groups: fit (with its own inner cross-validation, over
    ``tune``'s grids) on the other groups, predict the fold."""
    predicted = np.full((len(data.truth), len(data.fractions)), -1, dtype=np.int64)
    fitted = []
    for number, (train, test) in enumerate(_folds(data.groups, folds), 1):
        model = fit(data.subset(train), folds, tune=tune)
        predicted[test] = model.predict(data.subset(test))
        fitted.append((test, model))
        if progress is not None:
            held = sorted({str(data.groups[i]) for i in test})
            progress(f"fold {number}: held out {', '.join(held)}")
    return CrossValidation(data.fractions, predicted, tuple(fitted))
