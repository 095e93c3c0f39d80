"""Where the per-frame activity is wrong inside true segments, by kind (method likelihood).

Reads a batch of results (``kitchenact run`` or ``rescore``: frames.jsonl, events.jsonl,
activities.json per session) and their truth files, and sorts every frame of a true
segment whose ``activity`` is not the segment's label into the first kind that applies:

- ``outside``: the frame is in no episode of the run (before it starts, after it ends);
- ``carried``: the frame's episode also holds an earlier true segment (two activities
  taken for one episode);
- ``before first``: no object of any recipe has been handled (added or moved) in the
  segment yet, by the truth;
- ``ambiguous``: the truth's own states, fed to the same model at their first static frame
  with the true segments as episodes, give another recipe at that frame (what has been
  handled fits another recipe better: a glass, milk and sugar before the coffee);
- ``latency``: the truth's states give the right recipe, but the run has not yet analysed
  the latest true state that handled something (the motion detector's static_window
  and the state's analysis);
- ``recognition``: the run has analysed it and still decides otherwise (objects missed,
  taken for others, wrong actions).

It also prints the share of every segment's frames before its first object (no causal
decision from the objects can know the activity there), the frame-wise accuracy of the
truth's states (``truth-fed``: the bound of a perfect vision stage), the best any decision
from the set of recipe objects handled so far in the segment could do on these very
sessions (each set given the label most of its frames have: an in-sample bound of every
causal decision from the handled objects; also with each true state known only once the
run analysed it, the motion detector's wait included), and the accuracy of the episode's
label given to each of its frames (``hindsight``: activities.json, not causal).

Usage:
    python bench/activity_frame_errors.py RESULTS TRUTHS [--recipes DIR] [--config YAML]
        [--json OUT.json]
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from kitchenact_cli.activity.likelihood import EpisodeEvidence, LikelihoodModel
from kitchenact_cli.activity.recipes import base_label, load_recipes
from kitchenact_cli.config import ActivityConfig, load_config
from kitchenact_cli.evaluation.evaluate import pair_results_with_truth
from kitchenact_cli.outputs.results import read_json, read_jsonl
from kitchenact_cli.synth.truth import TruthState, load_truth

KINDS = ("outside", "carried", "before first", "ambiguous", "latency", "recognition")
HANDLED = {"ADD", "MOVE"}


def decide(model: LikelihoodModel, evidence: EpisodeEvidence) -> str | None:
    """The likelihood scorer's decision for this evidence (LikelihoodScorer._rescore)."""
    x = evidence.evidence()
    scores = model.scores(model.vector(x))
    recipes, none = model.confidence(scores, not any(w > 0 for w in x.values()))
    top = int(np.argmax(recipes))
    return model.names[top] if recipes[top] > none else None


def state_record(state: TruthState) -> dict[str, Any]:
    return {"objects": [{"id": o.id, "label": o.label, "action": o.action}
                        for o in state.objects]}


def truth_fed(truth: Any, model: LikelihoodModel, config: ActivityConfig,
              times: np.ndarray) -> list[str | None]:
    """Per frame, the decision from the truth's states (at their first static frame), the
    true segments as episodes."""
    evidence = EpisodeEvidence(model, config.present_weight, None, config.repeat_weight,
                               0.0, config.action_weight)
    states = sorted(truth.states, key=lambda s: s.start_t)
    out: list[str | None] = []
    k = 0
    current = None
    decision: str | None = None
    for t in times:
        segment = next((i for i, s in enumerate(truth.segments)
                        if s.start_t <= t <= s.end_t), None)
        if segment is not None and segment != current:
            evidence.episode_started()
            decision = decide(model, evidence)
        current = segment
        while k < len(states) and states[k].start_t <= t + 1e-9:
            evidence.state(state_record(states[k]), in_episode=segment is not None)
            k += 1
            if segment is not None:
                decision = decide(model, evidence)
        out.append(decision if segment is not None else None)
    return out


def handled_set(states: list[TruthState], since: float, until: float, vocabulary: set[str],
                known: dict[int, float] | None = None) -> tuple[str, ...]:
    """The recipe objects the true states from ``since`` to ``until`` added or moved (with
    ``known``: only the states the run had analysed by ``until``)."""
    return tuple(sorted({
        base_label(ob.label) for st in states
        if since <= st.start_t and (st.start_t if known is None else known[st.index])
        <= until + 1e-9
        for ob in st.objects if ob.action in HANDLED and base_label(ob.label) in vocabulary}))


def analyse(results: Path, truth_file: Path, model: LikelihoodModel,
            config: ActivityConfig, vocabulary: set[str]) -> dict[str, Any]:
    truth = load_truth(truth_file)
    frames = list(read_jsonl(results / "frames.jsonl"))
    events = list(read_jsonl(results / "events.jsonl"))
    episodes = read_json(results / "activities.json").get("episodes", [])
    times = np.array([f["t"] for f in frames])
    oracle = truth_fed(truth, model, config, times)
    event_t = np.array(sorted(e["t"] for e in events)) if events else np.zeros(0)
    label_of = {e["index"]: e["activity"] for e in episodes}
    # the true segments each run episode overlaps
    holds: dict[int, set[int]] = {}
    for f in frames:
        if f["episode"] is None:
            continue
        for i, s in enumerate(truth.segments):
            if s.start_t <= f["t"] <= s.end_t:
                holds.setdefault(f["episode"], set()).add(i)
    kinds: Counter[str] = Counter()
    counts: Counter[str] = Counter()
    by_handled: dict[tuple[str, ...], Counter[str]] = {}
    timed: dict[tuple[str, ...], Counter[str]] = {}
    states = sorted(truth.states, key=lambda x: x.start_t)

    def seen_at(state: TruthState) -> float:
        later = event_t[event_t >= state.start_t - 0.5]
        return float(later[0]) if later.size else np.inf

    known = {st.index: seen_at(st) for st in states}
    per_segment = []
    for i, s in enumerate(truth.segments):
        first = next((st.start_t for st in states
                      if s.start_t <= st.start_t <= s.end_t
                      and any(o.action in HANDLED and base_label(o.label) in vocabulary
                              for o in st.objects)), s.end_t)
        right = total = before = oracle_right = hindsight = 0
        wrong: Counter[str] = Counter()
        for f, o in zip(frames, oracle, strict=True):
            t = f["t"]
            if not s.start_t <= t <= s.end_t:
                continue
            total += 1
            before += t < first
            by_handled.setdefault(handled_set(states, s.start_t, t, vocabulary),
                                  Counter())[s.label] += 1
            timed.setdefault(handled_set(states, s.start_t, t, vocabulary, known),
                             Counter())[s.label] += 1
            oracle_right += o == s.label
            hindsight += f["episode"] is not None and label_of.get(f["episode"]) == s.label
            if f["activity"] == s.label:
                right += 1
                continue
            if f["episode"] is None:
                kind = "outside"
            elif min(holds.get(f["episode"], {i})) < i:
                kind = "carried"
            elif t < first:
                kind = "before first"
            elif o != s.label:
                kind = "ambiguous"
            else:
                latest = [st for st in states if st.start_t <= t + 1e-9
                          and any(ob.action in HANDLED for ob in st.objects)]
                kind = "latency" if latest and t < known[latest[-1].index] else "recognition"
            wrong[kind] += 1
        kinds.update(wrong)
        counts.update(frames=total, right=right, before=before, oracle=oracle_right,
                      hindsight=hindsight)
        per_segment.append({"label": s.label, "frames": total, "right": right,
                            "before_first": before, "truth_fed": oracle_right,
                            "hindsight": hindsight, "wrong": dict(wrong)})
    return {"kinds": kinds, "counts": counts, "segments": per_segment,
            "by_handled": by_handled, "timed": timed}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("results", type=Path)
    parser.add_argument("truths", type=Path)
    parser.add_argument("--recipes", type=Path, default=None)
    parser.add_argument("--config", type=Path, default=None)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    config = load_config(args.config).activity
    recipes = load_recipes(args.recipes)
    model = LikelihoodModel.from_recipes(recipes, config)
    vocabulary = set().union(*(r.objects for r in recipes))
    kinds: Counter[str] = Counter()
    counts: Counter[str] = Counter()
    rows = {}
    by_handled: dict[tuple[str, ...], Counter[str]] = {}
    timed: dict[tuple[str, ...], Counter[str]] = {}
    for folder, truth_file in pair_results_with_truth(args.results, args.truths):
        one = analyse(folder, truth_file, model, config, vocabulary)
        kinds.update(one["kinds"])
        counts.update(one["counts"])
        rows[folder.name] = one["segments"]
        for key, labels in one["by_handled"].items():
            by_handled.setdefault(key, Counter()).update(labels)
        for key, labels in one["timed"].items():
            timed.setdefault(key, Counter()).update(labels)
        for seg in one["segments"]:
            n = seg["frames"] or 1
            print(f"{folder.name:16s} {seg['label']:10s} frames {seg['frames']:4d}  "
                  f"right {100 * seg['right'] / n:5.1f}%  before first "
                  f"{100 * seg['before_first'] / n:5.1f}%  truth-fed "
                  f"{100 * seg['truth_fed'] / n:5.1f}%  hindsight "
                  f"{100 * seg['hindsight'] / n:5.1f}%  wrong: " + ", ".join(
                      f"{k} {100 * v / n:.1f}" for k, v in sorted(seg["wrong"].items())))
    n = counts["frames"] or 1
    print(f"frames in true segments {counts['frames']}: right {100 * counts['right'] / n:.1f}%,"
          f" truth-fed {100 * counts['oracle'] / n:.1f}%, hindsight "
          f"{100 * counts['hindsight'] / n:.1f}%, before the first object "
          f"{100 * counts['before'] / n:.1f}%, best decision of the handled set (in sample) "
          f"{100 * sum(max(c.values()) for c in by_handled.values()) / n:.1f}%, the same at the "
          f"run's timing {100 * sum(max(c.values()) for c in timed.values()) / n:.1f}%")
    print("wrong frames by kind (% of the frames in true segments): " + ", ".join(
        f"{k} {100 * kinds[k] / n:.1f}" for k in KINDS))
    if args.json:
        args.json.write_text(json.dumps({
            "kinds": dict(kinds), "counts": dict(counts), "sessions": rows,
            "by_handled": {"+".join(k): dict(v) for k, v in by_handled.items()}}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
