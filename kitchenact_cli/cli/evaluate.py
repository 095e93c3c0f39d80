"""``kitchenact evaluate``: results of ``run`` against ground truth."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.table import Table

from kitchenact_cli.cli.common import out, reports_errors

if TYPE_CHECKING:  # loaded where used, so the CLI starts light
    from collections.abc import Sequence

    from kitchenact_cli.evaluation.evaluate import Scores

CORRUPT_MODES = ("drop", "wrong")
"""How events are corrupted: dropped, or one object given a wrong label."""


def _pct(value: float | None) -> str:
    return "-" if value is None or math.isnan(value) else f"{100 * value:.1f}%"


def _mm(value: float | None) -> str:
    return "-" if value is None else f"{value:.1f}"


def _tables(summary: dict[str, Any], sessions: list[str]) -> list[Table]:
    recognition = Table(
        title="Object recognition (Table 4.1 of the thesis' colour-histogram method)",
        title_justify="left",
    )
    for column in ("object", "TP", "FN", "FP", "TN", "precision", "recall", "specificity",
                   "accuracy"):
        recognition.add_column(column, justify="left" if column == "object" else "right")
    for row in summary["recognition"]["per_object"]:
        recognition.add_row(
            row["object"], *(str(row[k]) for k in ("TP", "FN", "FP", "TN")),
            *(_pct(row[k]) for k in ("precision", "recall", "specificity", "accuracy")),
        )
    recognition.caption = f"objects recognised: {_pct(summary['recognition']['rate'])}"

    placed = Table(title="Localisation per true object (mm)", title_justify="left")
    for column in ("object", "count", "median", "p95"):
        placed.add_column(column, justify="left" if column == "object" else "right")
    for row in summary["recognition"]["per_object"]:
        loc = row["localisation_mm"]
        placed.add_row(row["object"], str(loc["count"]), _mm(loc["median"]), _mm(loc["p95"]))

    actions = Table(title="Actions (true -> found)", title_justify="left")
    for column in ("true", "found", "count"):
        actions.add_column(column, justify="right" if column == "count" else "left")
    for row in summary["actions"]["confusion"]:
        actions.add_row(row["true"], row["found"], str(row["count"]))
    actions.caption = f"actions correct: {_pct(summary['actions']['accuracy'])}"

    count = f"{len(sessions)} session{'s' if len(sessions) != 1 else ''}"
    overall = Table(title=f"Summary ({count})", title_justify="left")
    overall.add_column("measure")
    overall.add_column("value", justify="right")
    loc = summary["localisation_mm"]
    rows = [
        ("objects recognised", _pct(summary["recognition"]["rate"])),
        ("actions correct", _pct(summary["actions"]["accuracy"])),
        ("localisation median (mm)", _mm(loc["median"])),
        ("localisation p95 (mm)", _mm(loc["p95"])),
        ("static states found",
         f"{summary['states']['matched']} / {summary['states']['total']}"),
        ("true objects hidden, not scored", str(summary["hidden_objects"])),
        ("episodes right", f"{_pct(summary['episodes']['accuracy'])} "
                           f"of {summary['episodes']['count']}"),
        ("frame-wise activity", _pct(summary["frames"]["accuracy"])),
        ("frame-wise, each frame its episode's label (hindsight)",
         _pct(summary["frames"].get("hindsight"))),
    ]
    lowest = summary["recognition"].get("lowest_precision")
    if lowest is not None:
        rows.insert(1, ("lowest precision (reports of a label that were it)",
                        f"{lowest['object']} {_pct(lowest['precision'])}"))
    distractors = summary["recognition"].get("distractors", {})
    if distractors.get("count"):
        rows.insert(2, ("distractors kept unknown",
                        f"{_pct(distractors['kept_unknown'])} of {distractors['count']}"))
    for name, value in rows:
        overall.add_row(name, value)
    return [recognition, placed, actions, overall]


def activity_figures(scores: Scores) -> dict[str, float]:
    """Episode, frame-wise and early accuracy of some scores, as plain data."""
    summary = scores.summary()
    figures = {"episodes": summary["episodes"]["accuracy"],
               "frames": summary["frames"]["accuracy"]}
    figures.update({f"early {share}": value for share, value in summary["early"].items()})
    return figures


def _mean_spread(runs: list[dict[str, float]]) -> dict[str, dict[str, float]]:
    import numpy as np

    return {key: {"mean": float(np.nanmean([r[key] for r in runs])),
                  "std": float(np.nanstd([r[key] for r in runs]))} for key in runs[0]}


def activity_table(clean: dict[str, float], corrupted: dict[str, Any],
                   shares: Sequence[float]) -> Table:
    """Episodes, frame-wise, early accuracy at ``shares``; clean and corrupted (mean +- sd)."""
    table = Table(title="Activities: clean and with corrupted events", title_justify="left")
    keys = ["episodes", "frames", *(f"early {s}" for s in shares)]
    table.add_column("events")
    for key in keys:
        label = key if not key.startswith("early") else f"{float(key.split()[1]) * 100:g}% seen"
        table.add_column(label, justify="right")
    table.add_row("as run", *(_pct(clean.get(k)) for k in keys))
    for name, figures in corrupted.items():
        table.add_row(name, *(f"{_pct(figures[k]['mean'])} ± {100 * figures[k]['std']:.1f}"
                              for k in keys))
    table.caption = ("early: the activity once that share of each true segment was seen; "
                     "frames: inside true segments")
    return table


@reports_errors
def evaluate(
    results: Annotated[Path, typer.Argument(help="The --out folder of run, or one session's.")],
    truth: Annotated[Path, typer.Argument(help="A truth YAML, or a folder of NAME.truth.yaml.")],
    models: Annotated[
        Path | None,
        typer.Option(help="Object models (default: models/objects.yaml); true objects not "
                          "enrolled (distractors) are right when found unknown."),
    ] = None,
    config: Annotated[
        Path | None,
        typer.Option(help="The config YAML the results were run with (run --config); its "
                          "segment.min_area_px tells which true objects are too hidden to be "
                          "found, its evaluation section how truth and results are matched, "
                          "its activity section how --corrupt rescores. Default: the "
                          "defaults, as run uses without --config."),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON instead of tables.")] = False,
    corrupt: Annotated[
        float | None,
        typer.Option(help="Also rescore the activities with this share of the events dropped, "
                          "and with it relabelled (mean and spread of --draws).", min=0.0,
                     max=1.0),
    ] = None,
    draws: Annotated[int, typer.Option(help="Seeded draws of --corrupt.", min=1)] = 5,
    seed: Annotated[int, typer.Option(help="Seed of the --corrupt draws.")] = 0,
    recipes: Annotated[
        Path | None, typer.Option(help="With --corrupt: recipe folder (default: ./recipes, "
                                       "then packaged).")
    ] = None,
) -> None:
    """Score run results against ground truth: recognition per object (TP, FN, FP, TN,
    precision, recall, specificity, accuracy), actions, localisation (mm), episodes, frames,
    and early accuracy (the activity after 10, 25, 50, 75, 100% of each true segment).

    Examples:

        kitchenact evaluate results sample_videos/sessions

        kitchenact evaluate results/coffee sample_videos/sessions/coffee.truth.yaml --json

        kitchenact evaluate results sample_videos/sessions --config my.yaml
        kitchenact evaluate results sample_videos/sessions --corrupt 0.2 --recipes recipes
    """
    import numpy as np

    from kitchenact_cli.activity.recipes import load_recipes
    from kitchenact_cli.cli.rescore import activity_config
    from kitchenact_cli.config import load_config
    from kitchenact_cli.evaluation.evaluate import (
        Scores,
        corrupted_activity_scores,
        evaluate_session,
        pair_results_with_truth,
    )
    from kitchenact_cli.run.defaults import resolve_file
    from kitchenact_cli.vision.recognition import load_models

    settings = load_config(config)
    pairs = pair_results_with_truth(results, truth)
    models_path = resolve_file("models", models)
    known = load_models(models_path).labels if models_path is not None else None
    total = Scores()
    per_session = {}
    for folder, truth_file in pairs:
        scores = evaluate_session(folder, truth_file, known, settings)
        per_session[folder.name] = scores.summary()
        total.merge(scores)
    summary = total.summary()
    corrupted: dict[str, Any] = {}
    if corrupt is not None:
        activity = activity_config(config)
        recipe_list = load_recipes(recipes)
        rng = np.random.default_rng(seed)
        for mode in CORRUPT_MODES:
            runs = []
            for _ in range(draws):
                noisy = Scores()
                for folder, truth_file in pairs:
                    noisy.merge(corrupted_activity_scores(
                        folder, truth_file, recipe_list, activity, corrupt, mode, rng,
                        settings.tune.observed_shares))
                runs.append(activity_figures(noisy))
            corrupted[f"{mode} {100 * corrupt:g}%"] = _mean_spread(runs)
    if as_json:
        out.print_json(json.dumps({"total": summary, "sessions": per_session,
                                   "corrupted": corrupted}))
        return
    for table in _tables(summary, list(per_session)):
        out.print(table)
    out.print(activity_table(activity_figures(total), corrupted, settings.tune.observed_shares))
