"""``kitchenact tune``: learn the activity weights from labelled sessions."""

from __future__ import annotations

import dataclasses
import logging
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.table import Table

from kitchenact_cli.cli.breakfast import EventAt
from kitchenact_cli.cli.common import out, reports_errors
from kitchenact_cli.errors import ConfigError

if TYPE_CHECKING:  # loaded where used, so the CLI starts light
    from kitchenact_cli.activity.recipes import Recipe
    from kitchenact_cli.activity.rescore import RecordedSession
    from kitchenact_cli.config import AnalysisConfig

log = logging.getLogger("kitchenact")


class From(StrEnum):
    """What the inputs are."""

    run = "run"
    breakfast = "breakfast"


def _labelled_sessions(
    inputs: list[Path], truth: Path | None, group_pattern: str
) -> list[RecordedSession]:
    from kitchenact_cli.activity.rescore import find_event_files, load_recorded
    from kitchenact_cli.activity.tune import load_truth

    if truth is None:
        raise ConfigError("tune needs the true activities: pass --truth TRUTH.yaml")
    truths = load_truth(truth, group_pattern)
    sessions = []
    skipped = []
    for path in find_event_files(inputs):
        session = load_recorded(path)
        known = truths.get(session.name)
        if known is None:
            skipped.append(session.name)
            continue
        sessions.append(dataclasses.replace(session, truth=known.activity, group=known.group))
    if skipped:
        log.warning("no truth for %d session(s), left out: %s", len(skipped), ", ".join(skipped))
    if not sessions:
        raise ConfigError(f"{truth}: names none of the sessions given; check the session names")
    return sessions


@reports_errors
def tune(
    inputs: Annotated[
        list[Path],
        typer.Argument(help="Results folders / events.jsonl (or Breakfast folders with --from)."),
    ],
    out_path: Annotated[Path, typer.Option("--out", help="Tuned config YAML to write.")],
    truth: Annotated[
        Path | None,
        typer.Option(
            help="Truth YAML: session -> activity (and group); not with --from breakfast."
        ),
    ] = None,
    source: Annotated[From, typer.Option("--from", help="What the inputs are.")] = From.run,
    recipes: Annotated[
        Path | None,
        typer.Option(help="Recipe folder (default: ./recipes; with --from breakfast, breakfast/)."),
    ] = None,
    config: Annotated[
        Path | None, typer.Option(help="Config YAML to start from (default: the defaults).")
    ] = None,
    recipes_out: Annotated[
        Path | None,
        typer.Option(
            help="Folder for the recipes with learned object weights "
            "(default: <out stem>_recipes next to --out)."
        ),
    ] = None,
    folds: Annotated[int, typer.Option(help="Cross-validation folds, by group.", min=2)] = 4,
    sweeps: Annotated[int, typer.Option(help="Passes of the coordinate search.", min=1)] = 2,
    object_weights: Annotated[
        bool, typer.Option(help="Also learn each object's relevance within its recipe.")
    ] = True,
    group_pattern: Annotated[
        str, typer.Option(help="Regex whose group 1 in a session's name is its person.")
    ] = r"^([^_]+)_",
    event_at: Annotated[
        EventAt, typer.Option(help="With --from breakfast: where each action's event is placed.")
    ] = EventAt.start,
    method: Annotated[
        str | None,
        typer.Option(help="likelihood or formula (default: the config's activity.method)."),
    ] = None,
) -> None:
    """Learn the activity model from labelled sessions, for the config's activity.method.

    likelihood (the default): each recipe's share of every object it names (written as
    the recipes' weights), smoothing, present, repeat and time weights, and the temperature
    that calibrates the confidences. formula: a, b, c, alpha/beta/gamma scales, min_cont
    and object weights. Accuracy is cross-validated by group (a person: each session is
    predicted by a model fitted without any session of its person) at 10, 25, 50, 75 and
    100% of each session observed; the model written is then fitted on every session.

    Examples:

        kitchenact tune data/breakfast --from breakfast --out tuned.yaml

        kitchenact tune bf --truth bf/truth.yaml --recipes recipes/breakfast --out t.yaml

        kitchenact tune results --truth truth.yaml --out tuned.yaml --method formula
    """
    from kitchenact_cli.activity import breakfast as bf
    from kitchenact_cli.activity.recipes import load_recipes, write_recipes
    from kitchenact_cli.activity.scoring import check_config
    from kitchenact_cli.activity.tune import CompiledSessions, cross_validate, fit
    from kitchenact_cli.cli.breakfast import breakfast_recipes, load_breakfast
    from kitchenact_cli.cli.config_cmd import config_yaml
    from kitchenact_cli.cli.rescore import progress_bar
    from kitchenact_cli.config import load_config
    from kitchenact_cli.outputs.results import write_text_atomic

    base = load_config(config)
    if method is not None:
        base = dataclasses.replace(
            base, activity=dataclasses.replace(base.activity, method=method))
    check_config(base.activity)
    if source is From.breakfast:
        if truth is not None:
            raise ConfigError("--truth is not used with --from breakfast (the file names tell)")
        recipe_list = load_recipes(breakfast_recipes(recipes))
        table = bf.load_mapping()
        sessions = [
            bf.to_recorded(s, table, event_at.value)
            for data in inputs
            for s in load_breakfast(data, None, event_at.value)
        ]
    else:
        recipe_list = load_recipes(recipes)
        sessions = _labelled_sessions(inputs, truth, group_pattern)
    names = {r.name for r in recipe_list}
    unknown = sorted({str(s.truth) for s in sessions if s.truth not in names})
    if unknown:
        raise ConfigError(
            f"true activities without a recipe: {', '.join(unknown)}; "
            "add recipes for them or pass --recipes"
        )
    if base.activity.method == "likelihood":
        _tune_likelihood(base, sessions, recipe_list, out_path, recipes_out, folds)
        return
    data = CompiledSessions(
        sessions, recipe_list, base.activity.episode_gap, base.activity.average_time,
        base.activity.forget_leftovers,
    )
    start = data.start_params(base.activity)
    shares = base.tune.observed_shares
    with progress_bar() as progress:
        groups = len({s.group for s in sessions})
        task = progress.add_task("cross-validating", total=min(folds, max(groups, 1)) + 1)
        cv = cross_validate(
            data,
            start,
            folds=folds,
            fractions=shares,
            learn_weights=object_weights,
            sweeps=sweeps,
            progress=lambda _note: progress.advance(task),
            tune=base.tune,
        )
        progress.update(task, description="fitting on all sessions")
        params = fit(data, start, shares, sweeps, object_weights, tune=base.tune)
        progress.advance(task)
    tuned = cv.accuracy(data.truth)
    default = {f: float((data.predict(start, f) == data.truth).mean()) for f in shares}

    activity = params.config(base.activity)
    check_config(activity)
    header = [
        f"# tuned by kitchenact tune on {len(sessions)} sessions of {groups} groups;",
        f"# accuracy cross-validated by group ({len(cv.folds)} folds), by share observed: "
        + ", ".join(f"{int(f * 100)}% {100 * tuned[f]:.1f}" for f in shares),
    ]
    written = [out_path]
    if object_weights:
        folder = recipes_out or out_path.parent / f"{out_path.stem}_recipes"
        written += write_recipes(params.recipes(recipe_list, data.vocabulary), folder)
        header.append(f"# use with --recipes {folder}")
    text = "\n".join(header) + "\n" + config_yaml(dataclasses.replace(base, activity=activity))
    write_text_atomic(out_path, text)

    result = Table(
        title=f"kitchenact tune: sessions right ({len(sessions)} sessions)", title_justify="left"
    )
    result.add_column("observed", justify="right")
    result.add_column("start weights", justify="right")
    result.add_column(f"tuned, CV by group ({len(cv.folds)} folds)", justify="right")
    for f in shares:
        result.add_row(f"{int(f * 100)}%", f"{100 * default[f]:.1f}%", f"{100 * tuned[f]:.1f}%")
    out.print(result)
    fitted = Table(title="fitted on all sessions", title_justify="left")
    fitted.add_column("setting")
    fitted.add_column("start", justify="right")
    fitted.add_column("tuned", justify="right")
    for name in (
        "a",
        "b",
        "c",
        "min_cont",
        "moved_scale",
        "added_scale",
        "unchanged_scale",
        "time_scale",
    ):
        fitted.add_row(
            f"activity.{name}", f"{getattr(base.activity, name):g}", f"{getattr(activity, name):g}"
        )
    out.print(fitted)
    out.print(
        f"wrote {written[0]}" + (f" and {len(written) - 1} recipes" if len(written) > 1 else "")
    )


def _tune_likelihood(
    base: AnalysisConfig,
    sessions: list[RecordedSession],
    recipe_list: tuple[Recipe, ...],
    out_path: Path,
    recipes_out: Path | None,
    folds: int,
) -> None:
    """``tune`` for method likelihood: cross-validate, fit on all, write config + recipes."""
    import numpy as np

    from kitchenact_cli.activity import learn
    from kitchenact_cli.activity.learn import EvidenceSessions
    from kitchenact_cli.activity.recipes import write_recipes
    from kitchenact_cli.activity.scoring import check_config
    from kitchenact_cli.cli.config_cmd import config_yaml
    from kitchenact_cli.cli.rescore import progress_bar
    from kitchenact_cli.outputs.results import write_text_atomic

    data = EvidenceSessions(sessions, recipe_list, base.activity, base.tune.observed_shares)
    groups = len({s.group for s in sessions})
    with progress_bar() as progress:
        task = progress.add_task("cross-validating", total=min(folds, max(groups, 1)) + 1)
        cv = learn.cross_validate(data, folds, progress=lambda _note: progress.advance(task),
                                  tune=base.tune)
        progress.update(task, description="fitting on all sessions")
        model = learn.fit(data, folds, tune=base.tune)
        progress.advance(task)
    tuned = cv.accuracy(data.truth)
    start = learn.LearnedModel(
        data.prior, np.zeros((len(recipe_list), len(data.signatures))), 0.0,
        base.activity.smoothing, base.activity.present_weight,
        base.activity.repeat_weight, base.activity.time_weight, base.activity.temperature, 0.0,
    )
    default = start.predict(data)
    activity = model.config(base.activity)
    check_config(activity)
    folder = recipes_out or out_path.parent / f"{out_path.stem}_recipes"
    written = write_recipes(model.recipes(data), folder)
    header = [
        f"# tuned by kitchenact tune (method likelihood) on {len(sessions)} sessions of "
        f"{groups} groups;",
        f"# accuracy cross-validated by group ({len(cv.folds)} folds), by share observed: "
        + ", ".join(f"{int(f * 100)}% {100 * tuned[f]:.1f}" for f in data.fractions),
        f"# the recipes' weights hold each object's learned share; use with --recipes {folder}",
    ]
    text = "\n".join(header) + "\n" + config_yaml(dataclasses.replace(base, activity=activity))
    write_text_atomic(out_path, text)
    result = Table(title=f"kitchenact tune (likelihood): sessions right ({len(sessions)} "
                   "sessions)", title_justify="left")
    for column in ("observed", "recipes as written", f"tuned, CV by group ({len(cv.folds)} folds)"):
        result.add_column(column, justify="right")
    for i, f in enumerate(data.fractions):
        result.add_row(f"{int(f * 100)}%", f"{100 * (default[:, i] == data.truth).mean():.1f}%",
                       f"{100 * tuned[f]:.1f}%")
    out.print(result)
    fitted = Table(title="fitted on all sessions", title_justify="left")
    fitted.add_column("setting")
    fitted.add_column("start", justify="right")
    fitted.add_column("tuned", justify="right")
    for name in ("smoothing", "present_weight", "repeat_weight", "time_weight", "action_weight",
                 "temperature"):
        fitted.add_row(f"activity.{name}", f"{getattr(base.activity, name):g}",
                       f"{getattr(activity, name):g}")
    out.print(fitted)
    if model.idle:
        first = sorted(model.idle.items(), key=lambda kv: -kv[1])[:3]
        out.print("activity.idle_prior (nothing handled yet): " + ", ".join(
            f"{name} {share:.2f}" for name, share in first) + ", ...")
    out.print(f"wrote {out_path} and {len(written)} recipes")
