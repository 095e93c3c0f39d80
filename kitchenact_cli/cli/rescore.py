"""``kitchenact rescore``: activity scores again from the events of earlier runs."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from kitchenact_cli.cli.common import err, fail, out, reports_errors
from kitchenact_cli.errors import KitchenactError

if TYPE_CHECKING:  # loaded where used, so the CLI starts light
    from kitchenact_cli.activity.recipes import Recipe
    from kitchenact_cli.activity.rescore import RecordedSession, RescoreResult
    from kitchenact_cli.config import ActivityConfig


def progress_bar() -> Progress:
    """The progress bar of a batch of sessions (on stderr)."""
    return Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=err,
    )


def activity_config(config: Path | None, episode_gap: float | None = None) -> ActivityConfig:
    """The activity section of a config file (defaults without one), checked."""
    from kitchenact_cli.activity.scoring import check_config
    from kitchenact_cli.config import load_config

    activity = load_config(config).activity
    if episode_gap is not None:
        activity = dataclasses.replace(activity, episode_gap=episode_gap)
    check_config(activity)
    return activity


def summary_table(title: str, results: Sequence[tuple[RecordedSession, RescoreResult]]) -> Table:
    """Session, frames, episodes, their activities, the session's activity (and truth)."""
    table = Table(title=title, title_justify="left")
    with_truth = any(s.truth is not None for s, _ in results)
    columns = ["session", "frames", "episodes", "episode activities", "session activity"]
    for column in columns + (["truth"] if with_truth else []):
        table.add_column(column, justify="right" if column in ("frames", "episodes") else "left")
    right = 0
    for session, result in results:
        activities = ", ".join(e.activity or "-" for e in result.episodes) or "-"
        row = [
            session.name,
            str(session.frames),
            str(len(result.episodes)),
            activities,
            result.activity or "-",
        ]
        if with_truth:
            ok = session.truth == result.activity
            right += ok
            row.append(f"{session.truth}" + ("" if ok else " [red]x[/]"))
        table.add_row(*row)
    if with_truth and results:
        table.caption = (
            f"{right} of {len(results)} sessions right ({100 * right / len(results):.1f}%)"
        )
    return table


def score_batch(
    sessions: Sequence[RecordedSession],
    recipes: Sequence[Recipe],
    activity: ActivityConfig,
    out_dir: Path,
    write_events: bool,
) -> list[tuple[RecordedSession, RescoreResult]]:
    """Score and write every session, with a progress bar."""
    from kitchenact_cli.activity.rescore import rescore_to

    results = []
    with progress_bar() as progress:
        task = progress.add_task("scoring", total=len(sessions))
        for session in sessions:
            progress.update(task, description=session.name)
            result = rescore_to(session, recipes, activity, out_dir / session.name, write_events)
            results.append((session, result))
            progress.advance(task)
    return results


@reports_errors
def rescore(
    events: Annotated[
        list[Path],
        typer.Argument(help="events.jsonl files, session result folders, or a results folder."),
    ],
    recipes: Annotated[
        Path | None, typer.Option(help="Recipe folder (default: ./recipes, then packaged).")
    ] = None,
    config: Annotated[
        Path | None, typer.Option(help="Config YAML (its activity section is used).")
    ] = None,
    out_dir: Annotated[Path, typer.Option("--out", help="Results folder.")] = Path("rescored"),
    fps: Annotated[
        float | None,
        typer.Option(
            help="Frame rate when neither frames.jsonl nor activities.json give it.", min=0.001
        ),
    ] = None,
    motion_s: Annotated[
        float,
        typer.Option(
            help="Without frames.jsonl: seconds of movement assumed before each event.", min=0.0
        ),
    ] = 1.0,
    episode_gap: Annotated[
        float | None, typer.Option(help="Override activity.episode_gap (s).", min=0.0)
    ] = None,
) -> None:
    """Score activities again from events.jsonl of earlier runs, with other recipes or weights.

    The motion of every frame comes from the frames.jsonl next to each events.jsonl;
    without it, each event is taken to close --motion-s seconds of movement. Each session
    gets a folder in --out with new frames.jsonl and activities.json.

    Examples:

        kitchenact rescore results/coffee/events.jsonl --recipes my_recipes

        kitchenact rescore results --config tuned.yaml --out rescored

        kitchenact rescore old/events.jsonl --fps 30 --motion-s 2
    """
    from kitchenact_cli.activity.recipes import load_recipes
    from kitchenact_cli.activity.rescore import find_event_files, load_recorded

    activity = activity_config(config, episode_gap)
    recipe_list = load_recipes(recipes)
    files = find_event_files(events)
    sessions: list[RecordedSession] = []
    failures: list[str] = []
    for path in files:
        try:
            sessions.append(load_recorded(path, fps=fps, motion_before_event=motion_s))
        except KitchenactError as exc:
            if len(files) == 1:
                raise
            failures.append(str(exc))
    names = [s.name for s in sessions]
    if len(set(names)) != len(names):
        # Two inputs from folders of the same name would overwrite each other's results.
        sessions = [dataclasses.replace(s, name=f"{s.name}_{i}") for i, s in enumerate(sessions)]
    results = score_batch(sessions, recipe_list, activity, out_dir, write_events=False)
    out.print(summary_table(f"kitchenact rescore -> {out_dir}", results))
    for message in failures:
        err.print(f"[bold red]error:[/] {message}", highlight=False, soft_wrap=True)
    if failures:
        raise fail(f"{len(failures)} of {len(files)} sessions failed", code=1)
