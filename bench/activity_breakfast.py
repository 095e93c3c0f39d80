"""Breakfast Actions: the likelihood method beside a logistic regression on bags of labels.

Every session of ../shared/data/breakfast (labels -> object events, as ``kitchenact import
breakfast``), persons cross-validated by person (4 folds of 6 persons; GroupKFold, the same
folds for both): each session is predicted by a model fitted without any session of its
person, after 10, 25, 50, 75 and 100% of its frames.

- likelihood: ``kitchenact tune``'s fit of method likelihood (activity/learn.py; its own
  settings chosen by a cross-validation inside the training persons), on the object events;
- logistic regression: scikit-learn's multinomial LogisticRegression on the bag of action
  labels whose event has come by the share's last frame (counts, every label but SIL;
  with --event-at start the actions begun, with end those ended), trained on the training
  persons' bags at every share (so that it knows partial sessions). Both sides see the
  same actions: the likelihood's events are placed at the same frames (the bench checks
  that the sessions with evidence are exactly those with a label in their bag). Where
  nothing has been handled yet, the likelihood answers with its idle prior (learned by
  ``tune`` from the training folds), as the regression answers with its intercept;
- the likelihood with 20% of the events dropped and with 20% given a wrong object
  (held-out sessions only, seeded, mean and standard deviation of --repeats draws).

Usage:
    python bench/activity_breakfast.py [--data DIR] [--event-at start|end] [--folds 4]
        [--repeats 5] [--seed 0] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table
from sklearn.linear_model import LogisticRegression

from kitchenact_cli.activity import breakfast as bf
from kitchenact_cli.activity.learn import EvidenceSessions, _folds, fit
from kitchenact_cli.activity.recipes import load_recipes
from kitchenact_cli.activity.tune import corrupt
from kitchenact_cli.config import ActivityConfig, TuneConfig

ROOT = Path(__file__).resolve().parents[1]
FRACTIONS = TuneConfig().observed_shares


def label_bags(sessions: list[bf.BreakfastSession], labels: list[str], event_at: str
               ) -> np.ndarray:
    """``(sessions, fractions, labels)``: counts of each label whose event (at the action's
    first frame, or the first after it: ``event_at`` as the importer) came by each share's
    last frame."""
    index = {label: i for i, label in enumerate(labels)}
    bags = np.zeros((len(sessions), len(FRACTIONS), len(labels)))
    for s, session in enumerate(sessions):
        for f, fraction in enumerate(FRACTIONS):
            cut = max(1, math.ceil(fraction * session.frames - 1e-9))
            for segment in session.segments:
                frame = segment.start if event_at == "start" else min(segment.end + 1,
                                                                      session.frames - 1)
                if segment.label != bf.BACKGROUND and frame < cut:
                    bags[s, f, index[segment.label]] += 1
    return bags


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=ROOT.parent / "shared/data/breakfast")
    parser.add_argument("--event-at", choices=bf.EVENT_AT, default="start")
    parser.add_argument("--folds", type=int, default=4)
    parser.add_argument("--repeats", type=int, default=5, help="corruption draws")
    parser.add_argument("--rate", type=float, default=0.2, help="share of events corrupted")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    console = Console(width=150)
    if not args.data.is_dir():
        console.print(f"no Breakfast data at {args.data}")
        return 2
    clock = time.perf_counter()
    mapping = bf.load_mapping()
    recipes = load_recipes(ROOT / "recipes" / "breakfast")
    cfg = ActivityConfig(method="likelihood")
    raw = list(bf.iter_sessions(args.data))
    sessions = [bf.to_recorded(s, mapping, args.event_at) for s in raw]
    data = EvidenceSessions(sessions, recipes, cfg)
    truth = data.truth
    folds = _folds(data.groups, args.folds)

    predicted = np.full((len(sessions), len(FRACTIONS)), -1)
    models = []
    for number, (train, test) in enumerate(folds, 1):
        model = fit(data.subset(train), args.folds)
        predicted[test] = model.predict(data.subset(test))
        models.append((test, model))
        console.print(f"  fold {number}: smoothing {model.smoothing:g}, present "
                      f"{model.present_weight:g}, repeat {model.repeat_weight:g}, time "
                      f"{model.time_weight:g}, kappa {model.kappa:g}, action {model.action_weight:g}, "
                      f"temperature {model.temperature:g}, idle prior's first "
                      f"{max(model.idle.items(), key=lambda kv: kv[1])[0] if model.idle else 'none'}",
                      style="dim")

    labels = sorted({seg.label for s in raw for seg in s.segments} - {bf.BACKGROUND})
    bags = label_bags(raw, labels, args.event_at)
    logistic = np.full((len(sessions), len(FRACTIONS)), -1)
    for train, test in folds:
        x = bags[train].reshape(-1, len(labels))
        y = np.repeat(truth[train], len(FRACTIONS))
        regression = LogisticRegression(max_iter=2000).fit(x, y)
        for f in range(len(FRACTIONS)):
            logistic[test, f] = regression.predict(bags[test, f])

    rng = np.random.default_rng(args.seed)
    corrupted: dict[str, tuple[list[float], list[float]]] = {}
    for mode in ("drop", "wrong"):
        runs = []
        for _ in range(args.repeats):
            noisy = [corrupt(s, args.rate, mode, rng, data.vocabulary) for s in sessions]
            noisy_data = EvidenceSessions(noisy, recipes, cfg, signatures=data.signatures)
            guess = np.full_like(predicted, -1)
            for test, model in models:
                guess[test] = model.predict(noisy_data.subset(test))
            runs.append((guess == truth[:, None]).mean(axis=0))
        corrupted[f"likelihood, {int(100 * args.rate)}% events {mode}ped"
                  if mode == "drop" else
                  f"likelihood, {int(100 * args.rate)}% events a wrong object"] = (
            np.mean(runs, axis=0).tolist(), np.std(runs, axis=0).tolist())

    rows = {
        "likelihood (CV by person)": (predicted == truth[:, None]).mean(axis=0).tolist(),
        "logistic regression, bag of labels (same folds)":
            (logistic == truth[:, None]).mean(axis=0).tolist(),
    }
    begun = bags.sum(axis=2) > 0  # an action's event (begun, or ended) by the share's end
    # the same information on both sides: evidence exactly where the bag has a label
    unequal = sum(int((m.idle_mask(data.subset(test)) == begun[test]).sum())
                  for test, m in models)
    if unequal:
        console.print(f"{unequal} session shares where one side has seen an action and "
                      "the other not", style="red")
    for name, guess in (("likelihood", predicted), ("logistic regression", logistic)):
        right = guess == truth[:, None]
        rows[f"{name}, sessions with an event so far"] = [
            float(right[begun[:, f], f].mean()) for f in range(len(FRACTIONS))]
    rows["sessions with an event so far (share)"] = begun.mean(axis=0).tolist()
    table = Table(title=f"Breakfast: sessions right ({len(sessions)} sessions, 10 dishes, "
                  f"{len(folds)} folds by person, events at action {args.event_at})",
                  title_justify="left")
    table.add_column("method")
    for f in FRACTIONS:
        table.add_column(f"{int(f * 100)}% seen", justify="right")
    for name, values in rows.items():
        table.add_row(name, *(f"{100 * v:.1f}" for v in values))
    for name, (mean, spread) in corrupted.items():
        table.add_row(name, *(f"{100 * m:.1f} ± {100 * d:.1f}"
                              for m, d in zip(mean, spread, strict=True)))
    console.print(table)
    names = data.names
    for title, guess in (("likelihood, 25% seen", predicted[:, 1]),
                         ("likelihood, 100% seen", predicted[:, -1])):
        wrong: dict[str, int] = {}
        for t, p in zip(truth, guess, strict=True):
            if t != p:
                key = f"{names[t]} -> {names[p] if p >= 0 else 'none yet'}"
                wrong[key] = wrong.get(key, 0) + 1
        console.print(f"{title}, wrong: " + (", ".join(
            f"{k} {v}" for k, v in sorted(wrong.items(), key=lambda kv: -kv[1])) or "none"))
    report = {
        "sessions": len(sessions), "event_at": args.event_at, "fractions": list(FRACTIONS),
        "accuracy": rows,
        "corrupted": {k: {"mean": m, "std": d} for k, (m, d) in corrupted.items()},
        "corrupted_repeats": args.repeats,
        "folds": [{"held_out": sorted({str(data.groups[i]) for i in test}),
                   "smoothing": m.smoothing, "present_weight": m.present_weight,
                   "repeat_weight": m.repeat_weight, "time_weight": m.time_weight,
                   "kappa": m.kappa, "action_weight": m.action_weight,
                   "temperature": m.temperature, "idle_prior": m.idle} for test, m in models],
        "seconds": time.perf_counter() - clock,
    }
    console.print(f"{report['seconds']:.1f} s")
    if args.json:
        args.json.write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
