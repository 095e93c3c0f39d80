"""Learning the likelihood model: compiled evidence equals the scorer's, the shares follow
the counts, cross-validation never sees a held-out group, the written model scores alike."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from kitchenact_cli.activity import learn
from kitchenact_cli.activity.learn import EvidenceSessions, LearnedModel, cross_validate, fit
from kitchenact_cli.activity.recipes import Recipe
from kitchenact_cli.activity.rescore import RecordedSession, score_session
from kitchenact_cli.config import ActivityConfig, TuneConfig

CFG = ActivityConfig(method="likelihood", episode_gap=1.5, present_weight=0.5,
                     repeat_weight=0.5, time_weight=0.2)
RECIPES = (
    Recipe("tea", ("teabag", "water"), ("cup", "spoon"), ("glass",)),
    Recipe("juice", ("orange",), ("glass", "knife"), ("cup",)),
    Recipe("toast", ("bread", "butter"), ("knife", "plate"), ()),
)
OBJECTS = ("teabag", "water", "cup", "spoon", "glass", "orange", "knife", "bread", "butter",
           "unknown")


def random_session(rng: np.random.Generator, name: str, truth: str = "tea",
                   objects: tuple[str, ...] = OBJECTS) -> RecordedSession:
    frames = int(rng.integers(40, 120))
    moving = rng.random(frames) < 0.3
    events = []
    for frame in sorted(rng.choice(frames, size=int(rng.integers(1, 8)), replace=False)):
        chosen = rng.choice(objects, size=int(rng.integers(1, min(5, len(objects)))),
                            replace=False)
        actions = rng.choice(["ADD", "MOVE", "UNCHANGED", "REMOVE"], size=len(chosen))
        events.append({"frame": int(frame), "objects": [
            {"id": f"{o}#{n}", "label": str(o), "action": str(a)}
            for n, (o, a) in enumerate(zip(chosen, actions, strict=True))]})
    return RecordedSession.from_records(
        name, 5.0, moving, events, group=name[:2], truth=truth,
        static_confirm=float(rng.choice([0.0, 0.8])),
        functional_classes={f"unknown#{n}": "container" for n in range(5)})


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_compiled_evidence_scores_equal_the_scorer(seed: int) -> None:
    rng = np.random.default_rng(seed)
    sessions = [random_session(rng, f"s{i}") for i in range(6)]
    fractions = (0.3, 0.6, 1.0)
    data = EvidenceSessions(sessions, RECIPES, CFG, fractions)
    # learned actions for tea and juice (toast has none: it says nothing of them)
    tables = np.zeros((len(RECIPES), len(data.signatures)))
    tables[0, : len(data.signatures) // 2] = 1.0
    tables[1, len(data.signatures) // 3:] = 0.5
    model = LearnedModel(data.prior, tables / tables.sum(axis=1, keepdims=True).clip(1e-9),
                         CFG.action_weight, CFG.smoothing, CFG.present_weight,
                         CFG.repeat_weight, CFG.time_weight, CFG.temperature, 0.0)
    written = model.recipes(data)
    assert written[0].actions and not written[2].actions
    compiled = model.scores(data)
    for s, session in enumerate(sessions):
        for f, fraction in enumerate(fractions):
            last = max(1, math.ceil(fraction * session.frames - 1e-9)) - 1
            result = score_session(session, written, CFG, last_frame=last)
            total = np.zeros(len(RECIPES))
            for episode in result.episodes:
                total += [episode.accumulated[r.name] for r in RECIPES]
            assert compiled[s, f] == pytest.approx(total, abs=1e-6)


def test_shares_follow_the_counts_and_the_written_recipes_give_them() -> None:
    rng = np.random.default_rng(3)
    # tea made with the glass, never the cup: the learned tea moves its mass to the glass
    sessions = [random_session(rng, f"p{i % 3}{i}", "tea", ("teabag", "water", "glass"))
                for i in range(9)]
    data = EvidenceSessions(sessions, RECIPES, CFG)
    shares = learn.learned_shares(data, 0.5, 0.5, 0.2, kappa=0.0)
    index = data.vocabulary.index
    assert shares[0, index("cup")] == 0.0
    assert shares[0, index("glass")] > data.prior[0, index("glass")]
    assert shares[0].sum() == pytest.approx(1.0)
    model = LearnedModel(shares, learn.learned_action_shares(data), 1.0, 0.1, 0.5, 0.5, 0.2,
                         1.3, 0.0)
    written = dataclasses.replace(model.config(CFG))
    again = EvidenceSessions(sessions, model.recipes(data), written)
    assert again.prior[0] == pytest.approx(shares[0], abs=1e-5)
    assert written.temperature == 1.3 and written.method == "likelihood"


def test_fit_learns_a_swapped_use_and_cross_validation_holds_out_groups(monkeypatch) -> None:
    rng = np.random.default_rng(4)
    # in this kitchen juice is drunk from the cup and tea from the glass
    sessions = []
    for i in range(24):
        group = f"g{i % 4}"
        if i % 2:
            sessions.append(random_session(rng, f"{group}j{i}", "juice", ("orange", "cup")))
        else:
            sessions.append(random_session(rng, f"{group}t{i}", "tea", ("glass", "teabag")))
    data = EvidenceSessions(sessions, RECIPES, CFG)
    seen: list[set[str]] = []
    original = learn.fit

    def spy(subset, folds=4, progress=None, *, tune=None):
        seen.append(set(subset.groups))
        return original(subset, folds, progress, tune=tune)

    monkeypatch.setattr(learn, "fit", spy)
    cv = cross_validate(data, folds=4)
    for (test, _), groups in zip(cv.folds, seen, strict=True):
        assert not groups & {data.groups[i] for i in test}
    assert cv.accuracy(data.truth)[1.0] >= 0.9
    model = original(data)
    assert (model.predict(data)[:, -1] == data.truth).mean() >= 0.9
    assert model.kappa in TuneConfig().kappa_grid
    assert model.temperature in learn.temperatures(TuneConfig())


def test_fit_chooses_among_the_tune_settings_grids() -> None:
    rng = np.random.default_rng(3)
    sessions = [random_session(rng, f"g{i % 2}j{i}", "juice", ("orange", "cup")) if i % 2
                else random_session(rng, f"g{i % 2}t{i}", "tea", ("glass", "teabag"))
                for i in range(8)]
    data = EvidenceSessions(sessions, RECIPES, CFG)
    tune = TuneConfig(smoothing_grid=(0.07,), kappa_grid=(3.0,), action_weight_grid=(0.25,))
    model = fit(data, folds=2, tune=tune)
    assert (model.smoothing, model.kappa, model.action_weight) == (0.07, 3.0, 0.25)
    # one group only: nothing to choose by, the single-group kappa
    alone = EvidenceSessions([dataclasses.replace(s, group="g0") for s in sessions], RECIPES, CFG)
    assert fit(alone, tune=TuneConfig(single_group_kappa=9.0)).kappa == 9.0


def test_idle_prior_is_learned_from_the_states_with_nothing_handled() -> None:
    rng = np.random.default_rng(5)
    sessions = []
    for i in range(24):
        session = random_session(rng, f"g{i % 4}x{i}", ("tea", "juice", "toast")[i % 3])
        if session.truth == "juice":  # juice starts late: nothing handled in its first half
            late = [r for r in session.records if r["frame"] >= session.frames // 2]
            session = RecordedSession.from_records(
                session.name, session.fps, session.moving,
                late or [{"frame": session.frames - 1, "objects": [
                    {"id": "orange#1", "label": "orange", "action": "ADD"}]}],
                group=session.group, truth=session.truth)
        sessions.append(session)
    data = EvidenceSessions(sessions, RECIPES, CFG, (0.1, 0.3, 1.0))
    model = fit(data, folds=2)
    assert model.idle is not None and max(model.idle.items(), key=lambda kv: kv[1])[0] == "juice"
    assert sum(model.idle.values()) == pytest.approx(1.0)
    idle = model.idle_mask(data)
    predicted = model.predict(data)
    assert idle.any() and (predicted[idle] == data.names.index("juice")).all()
    # the written config holds it, and a session with nothing handled is scored so
    written = model.config(CFG)
    assert "juice: " in written.idle_prior
    quiet = RecordedSession.from_records("quiet", 5.0, np.zeros(30, dtype=bool), [],
                                         group="g9", truth="juice")
    assert score_session(quiet, model.recipes(data), written).activity == "juice"
    assert score_session(quiet, model.recipes(data), CFG).activity is None
    # without the idle prior a state with nothing handled is "none yet"
    plain = dataclasses.replace(model, idle=None)
    assert (plain.predict(data)[idle] == -1).all()
