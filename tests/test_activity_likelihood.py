"""Method likelihood: each recipe's likelihood of the objects handled in the episode."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

from kitchenact_cli.activity.likelihood import NONE, LikelihoodModel, idle_shares, parse_stand_ins
from kitchenact_cli.activity.recipes import Recipe, load_recipes
from kitchenact_cli.activity.scoring import ActivityScorer, session_activity
from kitchenact_cli.config import ActivityConfig
from kitchenact_cli.errors import ConfigError

CFG = ActivityConfig(method="likelihood", episode_gap=1.0)
FORMULA = dataclasses.replace(CFG, method="formula", average_time=5.0)
JUICE = Recipe("juice", ingredients=("juice",), utensils=("glass",), substitutes=("cup",))
CHOCOLATE = Recipe("chocolate", ingredients=("chocolate", "milk"), utensils=("glass", "spoon"),
                   substitutes=("cup",))
RECIPES = (JUICE, CHOCOLATE)


def obj(label: str, action: str, ident: str | None = None, **extra: object) -> dict:
    return {"id": ident or f"{label}#1", "label": label, "action": action, **extra}


def state(*objects: dict) -> dict:
    return {"objects": list(objects)}


def run(scorer: ActivityScorer, plan: dict[int, dict], frames: int, moving_until: int):
    records = [scorer.update(i, i / 2.0, i < moving_until, plan.get(i)).to_record()
               for i in range(frames)]
    return records, scorer.finish()


def test_scores_are_the_log_likelihood_ratios_computed_by_hand() -> None:
    model = LikelihoodModel.from_recipes(RECIPES, CFG)
    # vocabulary: chocolate, cup, glass, juice, milk, spoon -> |V| = 6, eps = 0.05
    floor = 0.05 / 6
    juice_glass = 0.95 * 0.6 / (1.0 + 0.6 + 0.2) + floor
    chocolate_glass = 0.95 * 0.6 / (2.0 + 1.2 + 0.2) + floor
    scores = model.scores(model.vector({"glass": 1.0, "milk": 1.0}))
    assert scores[0] == pytest.approx(math.log(juice_glass / floor))  # milk: juice's floor
    chocolate_milk = 0.95 * 1.0 / 3.4 + floor
    assert scores[1] == pytest.approx(math.log(chocolate_glass / floor)
                                      + math.log(chocolate_milk / floor))
    recipes, none = model.confidence(scores)
    assert recipes.sum() + none == pytest.approx(1.0)
    assert none == pytest.approx(0.5 / (0.5 + 0.25 * sum(math.exp(s) for s in scores)))


def test_smaller_recipe_leads_only_until_an_object_of_the_larger_one_comes() -> None:
    # the glass 17 s (34 frames) before the chocolate carton, then milk
    plan = {2: state(obj("glass", "ADD")),
            36: state(obj("glass", "UNCHANGED"), obj("chocolate", "ADD")),
            40: state(obj("glass", "UNCHANGED"), obj("chocolate", "UNCHANGED"),
                      obj("milk", "ADD"))}
    records, episodes = run(ActivityScorer(RECIPES, CFG, fps=2.0), plan, 44, 42)
    assert records[10]["activity"] == "juice"
    assert records[37]["activity"] == "chocolate"
    assert [e.activity for e in episodes] == ["chocolate"]
    # the thesis' formulas integrate over time: juice, filled first, keeps the lead
    _, formula = run(ActivityScorer(RECIPES, FORMULA, fps=2.0), plan, 44, 42)
    assert [e.activity for e in formula] == ["juice"]


def test_confidences_sum_to_one_with_none_yet() -> None:
    plan = {3: state(obj("phone", "ADD")), 5: state(obj("phone", "UNCHANGED"),
                                                   obj("cup", "ADD"))}
    records, _ = run(ActivityScorer(RECIPES, CFG, fps=2.0), plan, 12, 8)
    before = records[0]
    assert before["confidence"][NONE] == pytest.approx(CFG.none_prior)
    assert before["activity"] is None
    assert records[3]["confidence"] == before["confidence"]  # the phone is in no recipe
    for record in records:
        assert sum(record["confidence"].values()) == pytest.approx(1.0, abs=1e-5)
        assert set(record["confidence"]) == {"juice", "chocolate", NONE}
        assert record["instant"] == {k: v for k, v in record["confidence"].items() if k != NONE}
    assert records[5]["activity"] == "juice"  # a cup alone: juice has fewer objects
    assert records[-1]["episode"] is None and records[-1]["confidence"][NONE] == 1.0


def test_leftovers_count_only_once_handled_again() -> None:
    first = state(obj("juice", "ADD"), obj("glass", "ADD"))
    plan = {1: first,
            10: state(obj("juice", "UNCHANGED"), obj("glass", "UNCHANGED"),
                      obj("spoon", "ADD")),
            14: state(obj("juice", "UNCHANGED"), obj("glass", "MOVE"), obj("spoon", "UNCHANGED"))}
    scorer = ActivityScorer(RECIPES, CFG, fps=2.0)
    records = []
    for i in range(18):
        moving = i < 2 or 8 <= i < 15
        records.append(scorer.update(i, i / 2.0, moving, plan.get(i)).to_record())
    episodes = scorer.finish()
    assert [e.activity for e in episodes] == ["juice", "chocolate"]
    # in the second episode the juice left behind is no evidence: only the spoon, then the glass
    model = LikelihoodModel.from_recipes(RECIPES, CFG)
    expected = model.scores(model.vector({"spoon": 1.0, "glass": 1.0}))
    assert episodes[1].accumulated["chocolate"] == pytest.approx(expected[1])


def test_objects_present_before_the_first_episode_weigh_present_weight() -> None:
    plan = {0: state(obj("milk", "UNCHANGED"))}
    scorer = ActivityScorer(RECIPES, CFG, fps=2.0)
    for i in range(6):
        scorer.update(i, i / 2.0, 1 <= i < 3, plan.get(i))
    episode = scorer.finish()[0]
    model = LikelihoodModel.from_recipes(RECIPES, CFG)
    assert episode.accumulated["chocolate"] == pytest.approx(
        model.scores(model.vector({"milk": CFG.present_weight}))[1])


def test_an_unknown_container_stands_for_a_cup_or_glass_when_switched_on() -> None:
    spoon = Recipe("stir", ingredients=("milk",), utensils=("spoon",))
    recipes = (JUICE, spoon)
    plan = {1: state(obj("unknown", "ADD", "unknown#4"))}
    on = ActivityScorer(recipes, CFG, fps=2.0, functional_classes={"unknown#4": "container"})
    records, episodes = run(on, plan, 6, 3)
    assert episodes[0].activity == "juice"
    off = ActivityScorer(recipes, dataclasses.replace(CFG, functional_roles=False), fps=2.0,
                         functional_classes={"unknown#4": "container"})
    _, episodes = run(off, plan, 6, 3)
    assert episodes[0].activity is None
    # the class may come with the event's object as well
    tagged = {1: state(obj("unknown", "ADD", "unknown#4", functional_class="container"))}
    _, episodes = run(ActivityScorer(recipes, CFG, fps=2.0), tagged, 6, 3)
    assert episodes[0].activity == "juice"


def test_session_activity_sums_the_episodes_evidence() -> None:
    plan = {1: state(obj("glass", "ADD")), 9: state(obj("glass", "UNCHANGED"),
                                                   obj("milk", "ADD"))}
    scorer = ActivityScorer(RECIPES, CFG, fps=2.0)
    for i in range(14):
        scorer.update(i, i / 2.0, i < 2 or 8 <= i < 10, plan.get(i))
    episodes = scorer.finish()
    assert len(episodes) == 2
    assert session_activity(episodes) == "chocolate"


@pytest.mark.parametrize("changes, match", [
    ({"method": "bayes"}, "activity.method"),
    ({"functional_stand_ins": "container cup glass"}, "functional_stand_ins"),
    ({"idle_prior": "juice 0.4"}, "idle_prior"),
    ({"idle_prior": "juice: -1"}, "idle_prior"),
    ({"idle_prior": "juice: 0; chocolate: 0"}, "idle_prior"),
])
def test_bad_settings_are_config_errors(changes: dict, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        ActivityScorer(RECIPES, dataclasses.replace(CFG, **changes), fps=2.0)


def test_stand_ins_table() -> None:
    assert parse_stand_ins("container: cup glass; tool: spoon,knife") == {
        "container": ("cup", "glass"), "tool": ("spoon", "knife")}


def test_idle_prior_weighs_the_recipes_before_anything_is_handled() -> None:
    idle = dataclasses.replace(CFG, idle_prior="chocolate: 3; juice: 1")
    plan = {6: state(obj("glass", "ADD"))}
    records, episodes = run(ActivityScorer(RECIPES, idle, fps=2.0), plan, 12, 8)
    before = records[1]["confidence"]
    # "none yet" keeps its prior; the recipes share the rest by the idle prior
    assert before[NONE] == pytest.approx(idle.none_prior)
    assert before["chocolate"] == pytest.approx(3 * before["juice"], rel=1e-4)
    assert records[1]["activity"] is None
    # once the glass is handled the evidence decides, the recipes alike again: as without it
    plain, _ = run(ActivityScorer(RECIPES, CFG, fps=2.0), plan, 12, 8)
    assert records[7]["confidence"] == plain[7]["confidence"]
    assert records[7]["activity"] == "juice"
    assert idle_shares("juice: 0.2", ["juice", "chocolate", "tea"]) == pytest.approx(
        [1 / 3, 1 / 3, 1 / 3])  # the recipes it does not name: the mean of those it does
    assert idle_shares("", ["juice", "chocolate"]) == pytest.approx([0.5, 0.5])


SHIPPED = Path(__file__).resolve().parents[1] / "recipes"


def continuous_stream(episodes: list[list[str]], fps: float = 2.0, handle_s: float = 1.0,
                      pause_s: float = 2.0, break_s: float = 8.0, late_s: float = 0.0):
    """Frames ``(t, moving, event)`` of one continuous session: each episode handles its
    objects one state at a time (ADD the first time in the session, MOVE after), short
    pauses inside an episode, ``break_s`` of stillness between episodes; what earlier
    episodes left lies UNCHANGED. The last episode's last object comes ``late_s`` later,
    the person busy with other things meanwhile (no pause long enough to end it)."""
    frames: list[tuple[bool, dict | None]] = []
    on_counter: list[str] = []
    for number, objects in enumerate(episodes):
        for k, label in enumerate(objects):
            if number == len(episodes) - 1 and k == len(objects) - 1:
                frames += [(i % 8 < 4, None) for i in range(int(late_s * fps))]
            frames += [(True, None)] * int(handle_s * fps)
            action = "MOVE" if label in on_counter else "ADD"
            if action == "ADD":
                on_counter.append(label)
            frames.append((False, state(*(obj(o, action if o == label else "UNCHANGED")
                                          for o in on_counter))))
            frames += [(False, None)] * int(pause_s * fps)
        if number < len(episodes) - 1:
            frames += [(False, None)] * int(break_s * fps)
    frames += [(False, None)] * int(break_s * fps)
    return [(i / fps, moving, event) for i, (moving, event) in enumerate(frames)]


def score_stream(recipes, config, stream, fps: float = 2.0):
    scorer = ActivityScorer(recipes, config, fps=fps)
    records = [scorer.update(i, t, moving, event).to_record()
               for i, (t, moving, event) in enumerate(stream)]
    return records, scorer.finish()


def test_continuous_session_the_glass_17_s_before_the_chocolate() -> None:
    # juice first; then chocolate milk: the glass again, 17 s later the carton, then milk
    recipes = load_recipes(SHIPPED)
    cfg = dataclasses.replace(ActivityConfig(), method="likelihood")
    stream = continuous_stream([["juice", "glass"], ["glass", "milk", "chocolate"]], late_s=17)
    carton = next(i for i, (_, _, e) in enumerate(stream) if e and any(
        o["label"] == "chocolate" and o["action"] == "ADD" for o in e["objects"]))
    records, episodes = score_stream(recipes, cfg, stream)
    assert [e.activity for e in episodes] == ["juice", "chocolate"]
    # before the carton, the glass and milk: chocolate's and coffee's, not juice's
    assert records[carton - 1]["activity"] in {"chocolate", "coffee"}
    assert records[carton]["activity"] == "chocolate"
    assert records[-1]["episode"] is None
    second = [r for r in records if r["episode"] == 1]
    assert second[-1]["activity"] == "chocolate"
    # the episode's label is the recipe under which its handled objects are most probable
    model = LikelihoodModel.from_recipes(recipes, cfg)
    handled = model.scores(model.vector({"glass": 1.0, "chocolate": 1.0, "milk": 1.0}))
    assert episodes[1].activity == model.names[int(handled.argmax())]
    assert episodes[1].accumulated[episodes[1].activity] == pytest.approx(float(handled.max()))
    # the thesis' formulas, integrating over time, keep the recipe that filled first
    _, formula = score_stream(recipes, dataclasses.replace(cfg, method="formula"), stream)
    assert [e.activity for e in formula] == ["juice", "juice"]


@pytest.mark.parametrize("first", ["cereal", "chocolate", "coffee", "juice"])
@pytest.mark.parametrize("second", ["cereal", "chocolate", "coffee", "juice"])
def test_continuous_episode_is_the_best_explanation_when_its_deciding_object_comes_last(
        first: str, second: str) -> None:
    recipes = {r.name: r for r in load_recipes(SHIPPED)}
    cfg = dataclasses.replace(ActivityConfig(), method="likelihood")
    model = LikelihoodModel.from_recipes(tuple(recipes.values()), cfg)
    # the second recipe's objects, the ingredient no other recipe names last
    others = set().union(*(r.objects for n, r in recipes.items() if n != second))
    deciding = [o for o in recipes[second].ingredients if o not in others]
    shared = [o for o in (*recipes[second].utensils, *recipes[second].ingredients)
              if o not in deciding]
    plan = [list(recipes[first].ingredients + recipes[first].utensils), shared + deciding]
    stream = continuous_stream(plan, late_s=17)
    _, episodes = score_stream(tuple(recipes.values()), cfg, stream)
    assert len(episodes) == 2
    for objects, episode, truth in zip(plan, episodes, (first, second), strict=True):
        scores = model.scores(model.vector({o: 1.0 for o in objects}))
        assert episode.activity == model.names[int(scores.argmax())] == truth


@pytest.mark.parametrize(("container", "expected"), [
    ("cup", "coffee"), ("glass", "juice"), ("bowl", "cereal"), ("plate", "cereal")])
def test_a_container_alone_is_the_recipe_it_is_a_utensil_of_not_a_substitute_of(
        container: str, expected: str) -> None:
    # a cup is coffee's utensil and juice's substitute (taken instead of the glass now and
    # then): alone it is coffee, although juice names fewer objects; a glass is the utensil
    # of both juice and chocolate milk: the smaller recipe
    recipes = load_recipes(SHIPPED)
    cfg = dataclasses.replace(ActivityConfig(), method="likelihood")
    plan = {2: state(obj(container, "ADD"))}
    records, _ = run(ActivityScorer(recipes, cfg, fps=2.0), plan, 8, 6)
    assert records[1]["activity"] is None
    assert records[4]["activity"] == expected
    # with a substitute at half a utensil's weight the cup alone was juice
    heavier = dataclasses.replace(cfg, substitute_weight=0.3)
    if container == "cup":
        records, _ = run(ActivityScorer(recipes, heavier, fps=2.0), plan, 8, 6)
        assert records[4]["activity"] == "juice"


COFFEE = Recipe("coffee", ingredients=("coffee", "milk"), utensils=("cup", "spoon"),
                substitutes=("glass",))
MIRRORED = (CHOCOLATE, COFFEE)  # alike but for chocolate / coffee and glass / cup swapped


@pytest.mark.parametrize("first, second", [("coffee", "chocolate"), ("chocolate", "coffee")])
def test_on_equal_evidence_the_recipe_that_led_keeps_the_lead(first: str, second: str) -> None:
    """With both the cup and the glass out, coffee and chocolate milk are equally likely;
    the one whose ingredient came first led, and keeps the lead, whatever the load order."""
    plan = {2: state(obj("cup", "ADD"), obj("glass", "ADD"), obj("milk", "ADD"),
                     obj("spoon", "ADD"), obj(first, "ADD")),
            8: state(obj("cup", "UNCHANGED"), obj("glass", "UNCHANGED"),
                     obj("milk", "UNCHANGED"), obj("spoon", "UNCHANGED"),
                     obj(first, "UNCHANGED"), obj(second, "ADD"))}
    for recipes in (MIRRORED, MIRRORED[::-1]):
        records, episodes = run(ActivityScorer(recipes, CFG, fps=2.0), plan, 14, 12)
        last = records[-1]["accumulated"]
        assert last["coffee"] == pytest.approx(last["chocolate"])
        assert records[5]["activity"] == first
        assert records[-1]["activity"] == first
        assert [e.activity for e in episodes] == [first]
