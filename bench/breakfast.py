"""Activity recognition on the Breakfast Actions labels: the figures of docs/breakfast.md.

Imports every session of ../shared/data/breakfast (labels -> object events), scores the
ten dishes with recipes/breakfast/ and reports, with the seed's default weights and with
weights tuned by ``kitchenact tune`` cross-validated by person (each session predicted by
parameters fitted without any session of its person):

- accuracy when only the first 10, 25, 50, 75, 100% of each session has been seen;
- the confusion matrix of the ten dishes at 100%;
- the same accuracies with 10, 20, 30% of the events dropped or given a wrong object
  (corruption of the held-out sessions only, seeded, mean of --repeats draws);
- the seed's four shipped recipes on the four dishes they model.

Usage:
    python bench/breakfast.py [--data DIR] [--event-at start|end] [--folds 4]
        [--sweeps 2] [--repeats 5] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

from kitchenact_cli.activity import breakfast as bf
from kitchenact_cli.config import ActivityConfig, TuneConfig
from kitchenact_cli.activity.recipes import PACKAGED_RECIPES, load_recipes
from kitchenact_cli.activity.tune import CompiledSessions, corrupt, cross_validate

ROOT = Path(__file__).resolve().parents[1]
FRACTIONS = TuneConfig().observed_shares
SEED_NAMES = {"cereals": "cereal", "coffee": "coffee", "juice": "juice", "milk": "chocolate"}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=ROOT.parent / "shared/data/breakfast")
    parser.add_argument("--event-at", choices=bf.EVENT_AT, default="start")
    parser.add_argument("--folds", type=int, default=4)
    parser.add_argument("--sweeps", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=5, help="corruption draws averaged")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    console = Console(width=150)
    if not args.data.is_dir():
        console.print(f"no Breakfast data at {args.data}")
        return 2
    clock = time.perf_counter()
    mapping = bf.load_mapping()
    recipes = load_recipes(ROOT / "recipes" / "breakfast")
    cfg = ActivityConfig()
    sessions = [bf.to_recorded(s, mapping, args.event_at) for s in bf.iter_sessions(args.data)]
    data = CompiledSessions(sessions, recipes, cfg.episode_gap, cfg.average_time)
    names = data.names
    default = data.start_params(cfg)
    report: dict[str, object] = {"sessions": len(sessions), "event_at": args.event_at}

    def accuracies(predicted_by_fraction: dict[float, np.ndarray], truth: np.ndarray) -> list:
        return [float((predicted_by_fraction[f] == truth).mean()) for f in FRACTIONS]

    default_pred = {f: data.predict(default, f) for f in FRACTIONS}
    cv = cross_validate(
        data,
        default,
        folds=args.folds,
        sweeps=args.sweeps,
        progress=lambda note: console.print(f"  {note}", style="dim"),
    )
    tuned_pred = {f: cv.predicted[:, i] for i, f in enumerate(FRACTIONS)}
    rows = {
        "default weights": accuracies(default_pred, data.truth),
        f"tuned, CV by person ({len(cv.folds)} folds)": accuracies(tuned_pred, data.truth),
    }

    rng = np.random.default_rng(args.seed)
    corrupted_rows: dict[str, list[float]] = {}
    spread: dict[str, list[float]] = {}
    for mode in ("drop", "wrong"):
        for rate in (0.1, 0.2, 0.3):
            runs_default, runs_tuned = [], []
            for _ in range(args.repeats):
                noisy = [corrupt(s, rate, mode, rng, data.vocabulary) for s in sessions]
                noisy_data = CompiledSessions(noisy, recipes, cfg.episode_gap, cfg.average_time)
                d = {f: noisy_data.predict(default, f) for f in FRACTIONS}
                t: dict[float, np.ndarray] = {f: np.full(len(noisy), -1) for f in FRACTIONS}
                for test, params in cv.folds:
                    held = noisy_data.subset(test)
                    for f in FRACTIONS:
                        t[f][test] = held.predict(params, f)
                runs_default.append(accuracies(d, data.truth))
                runs_tuned.append(accuracies(t, data.truth))
            label = f"{mode} {int(rate * 100)}%"
            corrupted_rows[f"default, {label}"] = np.mean(runs_default, axis=0).tolist()
            corrupted_rows[f"tuned, {label}"] = np.mean(runs_tuned, axis=0).tolist()
            spread[f"tuned, {label}"] = np.std(runs_tuned, axis=0).tolist()

    table = Table(
        title=f"Breakfast: sessions right ({len(sessions)} sessions, 10 dishes, "
        f"events at action {args.event_at})",
        title_justify="left",
    )
    table.add_column("weights")
    for f in FRACTIONS:
        table.add_column(f"{int(f * 100)}% seen", justify="right")
    for name, values in {**rows, **corrupted_rows}.items():
        table.add_row(name, *(f"{100 * v:.1f}" for v in values))
    console.print(table)
    report["accuracy"] = {
        k: dict(zip(map(str, FRACTIONS), v, strict=True)) for k, v in rows.items()
    }
    report["corrupted_repeats"] = args.repeats
    report["corrupted_std_tuned"] = {
        k: dict(zip(map(str, FRACTIONS), v, strict=True)) for k, v in spread.items()
    }
    report["corrupted"] = {
        k: dict(zip(map(str, FRACTIONS), v, strict=True)) for k, v in corrupted_rows.items()
    }

    for title, predicted in (
        ("default, 100% seen", default_pred[1.0]),
        ("tuned (CV), 100% seen", tuned_pred[1.0]),
        ("tuned (CV), 25% seen", tuned_pred[0.25]),
    ):
        matrix = np.zeros((len(names), len(names) + 1), dtype=int)
        for true, pred in zip(data.truth, predicted, strict=True):
            matrix[true, pred if pred >= 0 else len(names)] += 1
        confusion = Table(title=f"confusion, {title} (rows: truth)", title_justify="left")
        confusion.add_column("truth")
        for name in (*names, "none"):
            confusion.add_column(name[:6], justify="right")
        for i, name in enumerate(names):
            confusion.add_row(name, *(str(v) if v else "." for v in matrix[i]))
        console.print(confusion)
        report[f"confusion {title}"] = {
            "labels": list(names) + ["none"],
            "matrix": matrix.tolist(),
        }

    seed_recipes = load_recipes(PACKAGED_RECIPES)
    four = [s for s in sessions if s.truth in SEED_NAMES]
    seed_data = CompiledSessions(four, seed_recipes, cfg.episode_gap, cfg.average_time)
    seed_truth = np.array([seed_data.names.index(SEED_NAMES[s.truth]) for s in four])
    seed_pred = seed_data.predict(seed_data.start_params(cfg), 1.0)
    seed_acc = float((seed_pred == seed_truth).mean())
    console.print(
        f"seed's four recipes on their four dishes ({len(four)} sessions), default weights, "
        f"100% seen: {100 * seed_acc:.1f}%"
    )
    report["seed_recipes_four_dishes"] = seed_acc
    report["tuned_parameters"] = [
        {
            "held_out": sorted({sessions[i].group or "" for i in test}),
            "a": p.a,
            "b": p.b,
            "c": p.c,
            "min_cont": p.min_cont,
            "moved_scale": p.moved_scale,
            "added_scale": p.added_scale,
            "unchanged_scale": p.unchanged_scale,
            "time_scale": p.time_scale,
        }
        for test, p in cv.folds
    ]
    report["seconds"] = time.perf_counter() - clock
    console.print(f"{report['seconds']:.1f} s")
    if args.json:
        args.json.write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
