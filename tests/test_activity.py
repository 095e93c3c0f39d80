"""The seed's activity formulas on tiny cases computed by hand."""

from __future__ import annotations

import dataclasses

import pytest

from kitchenact_cli.activity.scoring import (
    ActivityScorer,
    EpisodeTracker,
    ObjectLists,
    best,
    level,
    object_lists,
    session_activity,
)
from kitchenact_cli.config import ActivityConfig
from kitchenact_cli.errors import ConfigError
from kitchenact_cli.activity.recipes import Recipe

CFG = ActivityConfig(method="formula", a=0.5, b=0.3, c=0.2, min_cont=0.1, average_time=2.0, episode_gap=1.0)
COFFEE = Recipe("coffee", ingredients=("coffee", "milk"), utensils=("cup",), substitutes=("glass",))


def obj(label: str, action: str) -> dict[str, object]:
    return {"id": label, "label": label, "action": action}


def test_level_is_weighted_share_of_each_role() -> None:
    assert level(COFFEE, frozenset({"coffee"}), CFG) == pytest.approx(0.25)
    assert level(COFFEE, frozenset({"coffee", "milk", "cup", "glass"}), CFG) == pytest.approx(1.0)
    weighted = dataclasses.replace(COFFEE, weights=(("milk", 3.0),))
    # milk weighs 3 of the 4 ingredient units
    assert level(weighted, frozenset({"milk"}), CFG) == pytest.approx(0.5 * 0.75)


def test_object_lists_strip_ids_and_ignore_unknown_and_removed() -> None:
    lists = object_lists(
        {
            "objects": [
                obj("cup#2", "MOVE"),
                obj("unknown", "ADD"),
                obj("milk#1", "REMOVE"),
                obj("sugar", "UNDETERMINED"),
                obj("coffee", "ADD"),
            ]
        }
    )
    assert lists == ObjectLists(
        moved=frozenset({"cup"}), added=frozenset({"coffee"}), unchanged=frozenset({"sugar"})
    )


def test_dec_time_grows_by_one_over_average_time_times_fps_and_caps() -> None:
    # fps 2, average_time 2 s: dec_time grows 0.25 a frame, reaches 1 at the 4th frame.
    scorer = ActivityScorer([COFFEE], CFG, fps=2.0)
    event = {"objects": [obj("coffee", "ADD"), obj("cup", "UNCHANGED")]}
    values = []
    for i in range(6):
        record = scorer.update(i, i / 2, moving=i < 3, event=event if i == 0 else None)
        values.append(record.instant["coffee"])
    # Act = dec/2 * Lv(A) + ((1 - dec) + min_cont) * Lv(U), Lv(A) = 0.25, Lv(U) = 0.3
    expected = [
        1.1 * 0.3,
        0.125 * 0.25 + 0.85 * 0.3,
        0.25 * 0.25 + 0.6 * 0.3,
        0.375 * 0.25 + 0.35 * 0.3,
        0.5 * 0.25 + 0.1 * 0.3,
        0.5 * 0.25 + 0.1 * 0.3,  # capped at 1
    ]
    assert values == pytest.approx(expected)


def test_gamma_uses_min_cont_and_scales_apply() -> None:
    cfg = dataclasses.replace(CFG, min_cont=0.4, unchanged_scale=2.0, added_scale=3.0)
    scorer = ActivityScorer([COFFEE], cfg, fps=2.0)
    first = scorer.update(0, 0.0, True, {"objects": [obj("cup", "UNCHANGED")]})
    assert first.instant["coffee"] == pytest.approx(2.0 * 1.4 * 0.3)
    scorer.update(1, 0.5, True, None)
    third = scorer.update(2, 1.0, True, {"objects": [obj("coffee", "ADD")]})
    assert third.instant["coffee"] == pytest.approx(3.0 * 0.25 * 0.25)


def test_reset_at_episode_start_and_lists_become_unchanged() -> None:
    # the seed's reading: what an earlier episode left counts as unchanged in the next
    scorer = ActivityScorer([COFFEE], dataclasses.replace(CFG, forget_leftovers=False), fps=2.0)
    scorer.update(0, 0.0, True, {"objects": [obj("coffee", "ADD"), obj("cup", "MOVE")]})
    for i in range(1, 8):  # static 3.5 s > gap 1 s: the episode ends
        record = scorer.update(i, i / 2, False, None)
    assert record.episode is None and record.activity is None
    assert record.instant["coffee"] == pytest.approx(0.5 * (0.25 + 0.3))  # dec capped
    again = scorer.update(8, 4.0, True, None)
    assert again.episode == 1
    # dec_time back to 0, coffee and cup now unchanged: gamma 1.1 * Lv(U) 0.55
    assert again.instant["coffee"] == pytest.approx(1.1 * 0.55)
    assert again.accumulated["coffee"] == pytest.approx(1.1 * 0.55)


def test_leftovers_of_an_earlier_episode_count_only_once_handled() -> None:
    juice = Recipe("juice", ingredients=("juice",), utensils=("glass",))
    cereal = Recipe("cereal", ingredients=("cereal", "milk"), utensils=("bowl", "spoon"))
    scorer = ActivityScorer([juice, cereal], CFG, fps=2.0)  # forget_leftovers (default)
    # present before anything moved: the first episode counts them as unchanged
    scorer.update(0, 0.0, False, {"objects": [obj("milk", "UNCHANGED")]})
    first = scorer.update(1, 0.5, True, None)
    assert first.instant["cereal"] == pytest.approx(1.1 * 0.5 * 0.5)
    scorer.update(2, 1.0, False, {"objects": [obj("milk", "UNCHANGED"), obj("juice", "ADD"),
                                              obj("glass", "ADD")]})
    for i in range(3, 8):  # the juice episode ends
        scorer.update(i, i / 2, False, None)
    second = scorer.update(8, 4.0, True, None)
    assert second.episode == 1
    assert second.instant == {"juice": 0.0, "cereal": 0.0}  # juice, glass, milk: leftovers
    left = {"objects": [obj("juice", "UNCHANGED"), obj("glass", "UNCHANGED"),
                        obj("milk", "MOVE"), obj("bowl", "ADD")]}
    record = scorer.update(9, 4.5, False, left)
    assert record.instant["juice"] == 0.0  # still untouched in this episode
    # handled again (milk moved) it counts, and stays counted once unchanged
    assert record.instant["cereal"] > 0
    later = scorer.update(10, 5.0, False, {"objects": [obj("milk", "UNCHANGED")]})
    assert later.instant["cereal"] > 0 and later.instant["juice"] == 0.0


def test_episode_ends_only_after_more_than_the_gap() -> None:
    scorer = ActivityScorer([COFFEE], CFG, fps=2.0)
    episodes = [scorer.update(i, i / 2, i == 0, None).episode for i in range(5)]
    assert episodes == [0, 0, 0, None, None]  # t = 1.0 is not more than 1 s after t = 0
    (episode,) = scorer.finish()
    assert (episode.start_frame, episode.end_frame, episode.end_t) == (0, 2, 1.0)


def test_episode_activity_is_argmax_of_summed_instant_scores() -> None:
    plate = Recipe("plate_task", ingredients=("plate",))
    bowl = Recipe("bowl_task", ingredients=("bowl",))
    cfg = dataclasses.replace(CFG, average_time=1.0, episode_gap=100.0)  # dec +0.5 a frame
    scorer = ActivityScorer([plate, bowl], cfg, fps=2.0)
    event = {"objects": [obj("plate", "UNCHANGED"), obj("bowl", "ADD")]}
    records = [scorer.update(i, i / 2, True, event if i == 0 else None) for i in range(6)]
    # instant plate: .55 .30 .05 .05 ...; bowl: 0 .125 .25 .25 ...
    assert records[2].instant["bowl_task"] > records[2].instant["plate_task"]
    assert records[2].accumulated == pytest.approx({"plate_task": 0.9, "bowl_task": 0.375})
    assert records[2].activity == "plate_task"
    assert records[5].accumulated == pytest.approx({"plate_task": 1.05, "bowl_task": 1.125})
    assert records[5].activity == "bowl_task"
    (episode,) = scorer.finish()
    assert episode.activity == "bowl_task"
    assert session_activity([episode]) == "bowl_task"


def test_ties_go_to_the_first_recipe_and_zero_to_none() -> None:
    assert best({"a": 1.0, "b": 1.0}) == "a"
    assert best({"a": 0.0, "b": 0.0}) is None


def test_frame_record_matches_contract() -> None:
    scorer = ActivityScorer([COFFEE], CFG, fps=2.0)
    record = scorer.update(0, 0.0, True, {"objects": [obj("cup", "ADD")]}).to_record()
    assert set(record) == {"frame", "t", "motion", "episode", "instant", "accumulated", "activity"}
    assert record["motion"] == "moving" and record["episode"] == 0


def test_tracker_counts_episodes() -> None:
    tracker = EpisodeTracker(gap=0.5)
    flags = [True, False, False, False, True, False]
    out = [tracker.update(i * 0.4, m) for i, m in enumerate(flags)]
    assert [o[0] for o in out] == [0, 0, None, None, 1, 1]
    assert [o[2] for o in out] == [None, None, 0, None, None, None]


def test_pause_counts_the_frames_the_detector_waited_for() -> None:
    # frames at 1 Hz; moving 0..2, then static: the detector took 2 s to confirm it, so
    # the scene has been still since t = 1 (the clamp: not before this movement began)
    flags = [True, True, True] + [False] * 6
    plain = EpisodeTracker(gap=3.0)
    confirmed = EpisodeTracker(gap=3.0, static_confirm=2.0)
    plain_closed = [i for i, m in enumerate(flags) if plain.update(float(i), m)[2] is not None]
    confirmed_closed = [
        i for i, m in enumerate(flags) if confirmed.update(float(i), m)[2] is not None
    ]
    assert plain_closed == [6]  # 6 - 2 > 3
    assert confirmed_closed == [5]  # still since 3 - 2 = 1: 5 - 1 > 3
    short = EpisodeTracker(gap=1.5, static_confirm=10.0)
    out = [short.update(float(i), m) for i, m in enumerate([False, True, False, False, False])]
    # still since the movement began at t = 1, not 10 s before the first static frame
    assert [o[2] for o in out] == [None, None, None, 0, None]


@pytest.mark.parametrize(
    ("changes", "match"),
    [({"a": 0.6}, "a \\+ b \\+ c must be 1"), ({}, "frame rate")],
)
def test_bad_settings_raise_config_error(changes: dict[str, float], match: str) -> None:
    cfg = dataclasses.replace(CFG, **changes)
    with pytest.raises(ConfigError, match=match):
        ActivityScorer([COFFEE], cfg, fps=0.0 if not changes else 2.0)
    with pytest.raises(ConfigError, match="no recipe"):
        ActivityScorer([], CFG, fps=2.0)
