"""``kitchenact import breakfast``: Breakfast Actions labels as kitchenact results."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from kitchenact_cli.cli.common import out, reports_errors
from kitchenact_cli.errors import ConfigError

if TYPE_CHECKING:  # loaded where used, so the CLI starts light
    from kitchenact_cli.activity import breakfast as bf

app = typer.Typer(
    name="import",
    help="Turn datasets' labels into kitchenact results (events, frames, activities).",
    no_args_is_help=True,
    rich_markup_mode="rich",
)


class EventAt(StrEnum):
    """Where an action's event is placed."""

    start = "start"
    end = "end"


def breakfast_recipes(recipes: Path | None) -> Path:
    """The recipe folder for Breakfast: the one given, ./recipes/breakfast, or packaged."""
    from kitchenact_cli.activity.recipes import PACKAGED_RECIPES

    if recipes is not None:
        return recipes
    local = Path.cwd() / "recipes" / "breakfast"
    return local if local.is_dir() else PACKAGED_RECIPES / "breakfast"


def load_breakfast(data: Path, mapping: Path | None, event_at: str) -> list[bf.BreakfastSession]:
    """Read every session, checking the mapping covers every label first.

    Raises:
        SourceError: no session files. ConfigError: labels the mapping lacks.
    """
    from kitchenact_cli.activity import breakfast as bf

    table = bf.load_mapping(mapping)
    sessions = list(bf.iter_sessions(data))
    labels: set[str] = set().union(*(s.labels() for s in sessions))
    missing = bf.unmapped_labels(labels, table)
    if missing:
        raise ConfigError(
            f"{table.source}: no objects for label(s) {', '.join(missing)}; add them to the table"
        )
    return sessions


@app.command(name="breakfast")
@reports_errors
def breakfast(
    data: Annotated[
        Path, typer.Argument(help="Breakfast folder (with segments/) or its segments/.")
    ],
    out_dir: Annotated[Path, typer.Option("--out", help="Results folder.")] = Path("breakfast"),
    recipes: Annotated[
        Path | None,
        typer.Option(help="Recipe folder (default: recipes/breakfast, then the packaged copy)."),
    ] = None,
    config: Annotated[
        Path | None, typer.Option(help="Config YAML (its activity section scores the sessions).")
    ] = None,
    mapping: Annotated[
        Path | None,
        typer.Option(help="Verb/object table (default: the shipped breakfast_objects.yaml)."),
    ] = None,
    event_at: Annotated[
        EventAt,
        typer.Option(help="Event at an action's first frame, or at the first frame after it."),
    ] = EventAt.start,
) -> None:
    """Import Breakfast Actions labels: events, frames and activities per session.

    Every session file P<n>_<dish>.txt gets a folder in --out with events.jsonl (the
    objects on the counter after each action, per the verb/object table), frames.jsonl
    (moving while an action is under way, with the activity scores) and activities.json,
    and --out gets truth.yaml (each session's dish and person) for `kitchenact tune`.

    Examples:

        kitchenact import breakfast data/breakfast --out breakfast

        kitchenact import breakfast DATA --out bf --config tuned.yaml --recipes tuned_recipes
    """
    import yaml

    from kitchenact_cli.activity import breakfast as bf
    from kitchenact_cli.activity.recipes import load_recipes
    from kitchenact_cli.cli.rescore import activity_config, score_batch, summary_table
    from kitchenact_cli.outputs.results import write_text_atomic

    activity = activity_config(config)
    recipe_list = load_recipes(breakfast_recipes(recipes))
    sessions = load_breakfast(data, mapping, event_at.value)
    table = bf.load_mapping(mapping)
    recorded = [bf.to_recorded(s, table, event_at.value) for s in sessions]
    results = score_batch(recorded, recipe_list, activity, out_dir, write_events=True)
    truth = {"sessions": {s.name: {"activity": s.dish, "group": s.person} for s in sessions}}
    write_text_atomic(out_dir / "truth.yaml", yaml.safe_dump(truth, sort_keys=True))
    out.print(summary_table(f"kitchenact import breakfast -> {out_dir}", results))
