"""Fast scoring equals the per-frame scorer; fitting improves; CV never sees held-out groups."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kitchenact_cli.activity import tune as tune_module
from kitchenact_cli.config import ActivityConfig
from kitchenact_cli.activity.recipes import Recipe
from kitchenact_cli.activity.rescore import RecordedSession, score_session
from kitchenact_cli.activity.tune import CompiledSessions, corrupt, cross_validate, dec_sum, fit

RECIPES = (
    Recipe("tea", ("teabag", "water"), ("cup", "spoon"), ("glass",), average_time=3.0),
    Recipe("juice", ("orange",), ("glass", "knife"), ("cup",)),
    Recipe("toast", ("bread", "butter"), ("knife", "plate"), ()),
)
OBJECTS = ("teabag", "water", "cup", "spoon", "glass", "orange", "knife", "bread", "butter")


def random_session(rng: np.random.Generator, name: str, fps: float = 5.0) -> RecordedSession:
    frames = int(rng.integers(40, 120))
    moving = rng.random(frames) < 0.3
    moving[rng.integers(0, frames, 5)] = True
    events = []
    for frame in sorted(rng.choice(frames, size=int(rng.integers(1, 8)), replace=False)):
        chosen = rng.choice(OBJECTS, size=int(rng.integers(1, 5)), replace=False)
        actions = rng.choice(["ADD", "MOVE", "UNCHANGED", "REMOVE"], size=len(chosen))
        events.append(
            {
                "frame": int(frame),
                "objects": [
                    {"id": f"{o}#1", "label": str(o), "action": str(a)}
                    for o, a in zip(chosen, actions, strict=True)
                ],
            }
        )
    return RecordedSession.from_records(name, fps, moving, events, group=name[:2], truth="tea",
                                        static_confirm=float(rng.choice([0.0, 0.8, 3.0])))


def accumulated(session, recipes, cfg, last_frame=None) -> np.ndarray:
    result = score_session(session, recipes, cfg, last_frame=last_frame)
    total = np.zeros(len(recipes))
    for episode in result.episodes:
        total += [episode.accumulated[r.name] for r in recipes]
    return total


def test_dec_sum_closed_form_matches_loop() -> None:
    for inc in (0.3, 0.25, 0.01, 1.5):
        for m in range(0, 30):
            expected = sum(min(1.0, k * inc) for k in range(m))
            assert dec_sum(np.array(float(m)), np.array(inc)) == pytest.approx(expected)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_compiled_scores_equal_the_scorer(seed: int) -> None:
    rng = np.random.default_rng(seed)
    sessions = [random_session(rng, f"s{i}") for i in range(6)]
    cfg = ActivityConfig(method="formula", episode_gap=float(rng.uniform(0.5, 4.0)), average_time=5.0)
    data = CompiledSessions(sessions, RECIPES, cfg.episode_gap, cfg.average_time)
    start = data.start_params(cfg)
    weights = start.weights * rng.choice([0.0, 0.5, 1.0, 3.0], size=start.weights.shape)
    params = tune_module.Params(0.6, 0.3, 0.1, 0.05, 2.0, 0.5, 1.5, 0.5, weights)
    tuned_cfg = params.config(cfg)
    tuned_recipes = params.recipes(RECIPES, data.vocabulary)
    for fraction in (1.0, 0.5):
        fast = data.scores(params, fraction)
        for i, session in enumerate(sessions):
            last = math.ceil(fraction * session.frames) - 1
            slow = accumulated(session, tuned_recipes, tuned_cfg, last_frame=last)
            np.testing.assert_allclose(fast[i], slow, rtol=1e-9, atol=1e-9)


def separable_sessions() -> list[RecordedSession]:
    """Tea sessions show teabag and cup; juice sessions a glass and a cup (no orange seen).

    With the seed's weights juice sessions tie (tea's utensil cup, juice's utensil glass:
    Lv = b each) and ties go to tea, the first recipe: half the sessions are wrong until
    the cup stops counting for tea.
    """
    sessions = []
    for person in range(4):
        for k in range(2):
            for truth, objects in (("tea", ("teabag", "cup")), ("juice", ("glass", "cup"))):
                moving = np.zeros(60, dtype=bool)
                moving[5:15] = True
                records = [
                    {"frame": 15 + k, "objects": [{"label": o, "action": "ADD"} for o in objects]}
                ]
                sessions.append(
                    RecordedSession.from_records(
                        f"P{person}_{truth}{k}",
                        5.0,
                        moving,
                        records,
                        group=f"P{person}",
                        truth=truth,
                    )
                )
    return sessions


def test_fit_improves_and_cv_holds_out_groups(monkeypatch) -> None:
    recipes = (Recipe("tea", ("teabag",), ("cup",)), Recipe("juice", ("orange",), ("glass",)))
    sessions = separable_sessions()
    cfg = ActivityConfig(method="formula", a=0.5, b=0.3, c=0.2)
    data = CompiledSessions(sessions, recipes, cfg.episode_gap, cfg.average_time)
    start = data.start_params(cfg)
    before = (data.predict(start) == data.truth).mean()
    params = fit(data, start, fractions=(1.0,), sweeps=2)
    after = (data.predict(params) == data.truth).mean()
    assert before == 0.5 and after == 1.0
    assert params.weights[0, data.vocabulary.index("cup")] == 0.0

    seen_groups: list[set[str]] = []
    real_fit = tune_module.fit

    def spy(train, *args, **kwargs):
        seen_groups.append(set(train.groups))
        return real_fit(train, *args, **kwargs)

    monkeypatch.setattr(tune_module, "fit", spy)
    cv = cross_validate(data, start, folds=4, fractions=(1.0,), sweeps=1)
    assert len(cv.folds) == 4
    for (test, _), trained_on in zip(cv.folds, seen_groups, strict=True):
        held = {data.groups[i] for i in test}
        assert held and not held & trained_on
    assert cv.accuracy(data.truth)[1.0] == 1.0


def test_corrupt_drops_or_relabels_the_share_asked() -> None:
    rng = np.random.default_rng(3)
    session = random_session(rng, "s0")
    records = [
        {"frame": i, "objects": [{"id": "cup#1", "label": "cup", "action": "ADD"}]}
        for i in range(10)
    ]
    session = RecordedSession.from_records("s", 5.0, np.ones(20, bool), records)
    dropped = corrupt(session, 0.3, "drop", rng, OBJECTS)
    assert len(dropped.events) == 7
    wrong = corrupt(session, 0.2, "wrong", rng, OBJECTS)
    labels = [next(iter(lists.added)) for _, lists in wrong.events]
    assert len(labels) == 10 and sum(label != "cup" for label in labels) == 2
    with pytest.raises(ValueError):
        corrupt(session, 0.2, "shuffle", rng, OBJECTS)


def test_load_truth_both_layouts(tmp_path) -> None:
    from kitchenact_cli.errors import ConfigError
    from kitchenact_cli.activity.tune import Truth, load_truth

    plain = tmp_path / "plain.yaml"
    plain.write_text("P16_coffee: coffee\nkitchen2_tea: tea\n")
    assert load_truth(plain) == {
        "P16_coffee": Truth("coffee", "P16"),
        "kitchen2_tea": Truth("tea", "kitchen2"),
    }
    nested = tmp_path / "nested.yaml"
    nested.write_text("sessions:\n  a: {activity: juice, group: anna}\n")
    assert load_truth(nested) == {"a": Truth("juice", "anna")}
    bad = tmp_path / "bad.yaml"
    bad.write_text("sessions:\n  a: {group: anna}\n")
    with pytest.raises(ConfigError, match="session 'a' has no activity"):
        load_truth(bad)
    bad.write_text("a: [\n")
    with pytest.raises(ConfigError, match="bad.yaml line 2: not valid YAML"):
        load_truth(bad)
