"""``kitchenact rescore``: activity scores again from the events of earlier runs."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from kitchenact_cli.cli.common import err, fail, finite, out, reports_errors
from kitchenact_cli.errors import KitchenactError

if TYPE_CHECKING:  # loaded where used, so the CLI starts light
    from kitchenact_cli.activity.recipes import Recipe
    from kitchenact_cli.activity.rescore import RecordedSession, RescoreResult
    from kitchenact_cli.config import ActivityConfig

CORRUPT_MODES = ("drop", "wrong")
"""How events are corrupted: dropped, or one object given a wrong label."""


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
    fractions: Sequence[float] = (),
) -> list[tuple[RecordedSession, RescoreResult]]:
    """Score and write every session, with a progress bar."""
    from kitchenact_cli.activity.rescore import rescore_to

    results = []
    with progress_bar() as progress:
        task = progress.add_task("scoring", total=len(sessions))
        for session in sessions:
            progress.update(task, description=session.name)
            result = rescore_to(session, recipes, activity, out_dir / session.name, write_events,
                                fractions)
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
            help="Frame rate when neither frames.jsonl nor activities.json give it.", min=0.001,
            callback=finite,
        ),
    ] = None,
    motion_s: Annotated[
        float,
        typer.Option(
            help="Without frames.jsonl: seconds of movement assumed before each event.", min=0.0,
            callback=finite,
        ),
    ] = 1.0,
    episode_gap: Annotated[
        float | None, typer.Option(help="Override activity.episode_gap (s).", min=0.0,
                                    callback=finite)
    ] = None,
    truth: Annotated[
        Path | None,
        typer.Option(help="Truth YAML (session -> activity, as import breakfast writes): "
                          "sessions right, also after 10, 25, 50, 75% of their frames."),
    ] = None,
    corrupt: Annotated[
        float | None,
        typer.Option(help="With --truth: the same with this share of the events dropped, and "
                          "relabelled (mean and spread of --draws).", min=0.0, max=1.0),
    ] = None,
    draws: Annotated[int, typer.Option(help="Seeded draws of --corrupt.", min=1)] = 5,
    seed: Annotated[int, typer.Option(help="Seed of the --corrupt draws.")] = 0,
) -> None:
    """Score activities again from events.jsonl of earlier runs, with other recipes or weights.

    The motion of every frame comes from the frames.jsonl next to each events.jsonl;
    without it, each event is taken to close --motion-s seconds of movement. Each session
    gets a folder in --out with new frames.jsonl and activities.json.

    Examples:

        kitchenact rescore results/coffee/events.jsonl --recipes my_recipes

        kitchenact rescore results --config tuned.yaml --out rescored

        kitchenact rescore old/events.jsonl --fps 30 --motion-s 2

        kitchenact rescore breakfast --recipes t_recipes --config t.yaml --truth
        breakfast/truth.yaml --corrupt 0.2
    """
    from kitchenact_cli.activity.recipes import load_recipes
    from kitchenact_cli.activity.rescore import (
        check_recipes_name_labels,
        find_event_files,
        load_recorded,
    )
    from kitchenact_cli.config import load_config
    from kitchenact_cli.errors import ConfigError

    activity = activity_config(config, episode_gap)
    observed = load_config(config).tune.observed_shares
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
    unnamed = check_recipes_name_labels(recipe_list, sessions)
    if unnamed:
        err.print(f"[yellow]warning:[/] no recipe names {len(unnamed)} of the events' objects "
                  f"({', '.join(unnamed[:8])}{', ...' if len(unnamed) > 8 else ''}); they count "
                  "for no activity", highlight=False, soft_wrap=True)
    if corrupt is not None and truth is None:
        raise ConfigError("--corrupt needs --truth TRUTH.yaml to score against")
    if truth is not None:
        sessions = with_truth(sessions, truth)
    shares = observed if truth is not None else ()
    results = score_batch(sessions, recipe_list, activity, out_dir, False, shares)
    out.print(summary_table(f"kitchenact rescore -> {out_dir}", results))
    if truth is not None:
        noisy = {} if corrupt is None else corrupted_early(
            sessions, recipe_list, activity, corrupt, draws, seed, observed)
        out.print(early_table(results, noisy, observed))
    for message in failures:
        err.print(f"[bold red]error:[/] {escape(message)}", highlight=False, soft_wrap=True)
    if failures:
        raise fail(f"{len(failures)} of {len(files)} sessions failed", code=1)


def with_truth(sessions: Sequence[RecordedSession], truth: Path) -> list[RecordedSession]:
    """The sessions with their true activity and group from a truth file.

    Raises:
        ConfigError: the file names none of the sessions.
    """
    from kitchenact_cli.activity.tune import load_truth
    from kitchenact_cli.errors import ConfigError

    truths = load_truth(truth)
    known = [s for s in sessions if s.name in truths]
    if not known:
        raise ConfigError(f"{truth}: names none of the sessions given; check the session names")
    missing = len(sessions) - len(known)
    if missing:
        err.print(f"[yellow]warning:[/] {missing} session(s) without a truth in {truth}")
    return [dataclasses.replace(s, truth=truths[s.name].activity, group=truths[s.name].group)
            if s.name in truths else s for s in sessions]


def _right(truth: Sequence[str | None], found: Sequence[str | None]) -> float:
    pairs = [(t, f) for t, f in zip(truth, found, strict=True) if t is not None]
    return sum(t == f for t, f in pairs) / len(pairs) if pairs else float("nan")


def early_shares(results: Sequence[tuple[RecordedSession, RescoreResult]],
                 shares: Sequence[float]) -> list[float]:
    """Share of sessions right after each of ``shares`` (those scored at) of their frames."""
    truth = [s.truth for s, _ in results]
    return [_right(truth, [r.early[i] for _, r in results]) for i in range(len(shares))]


def corrupted_early(
    sessions: Sequence[RecordedSession], recipes: Sequence[Recipe], activity: ActivityConfig,
    rate: float, draws: int, seed: int, shares: Sequence[float],
) -> dict[str, tuple[list[float], list[float]]]:
    """Per corruption mode: mean and spread over draws of :func:`early_shares`."""
    import numpy as np

    from kitchenact_cli.activity.rescore import score_session
    from kitchenact_cli.activity.tune import corrupt

    vocabulary = sorted(set().union(*(r.objects for r in recipes)))
    rng = np.random.default_rng(seed)
    figures = {}
    for mode in CORRUPT_MODES:
        runs = []
        for _ in range(draws):
            noisy = [corrupt(s, rate, mode, rng, vocabulary) for s in sessions]
            runs.append(early_shares([
                (s, score_session(s, recipes, activity, fractions=shares))
                for s in noisy], shares))
        figures[f"{mode} {100 * rate:g}%"] = (
            np.mean(runs, axis=0).tolist(), np.std(runs, axis=0).tolist())
    return figures


def early_table(results: Sequence[tuple[RecordedSession, RescoreResult]],
                corrupted: dict[str, tuple[list[float], list[float]]],
                shares: Sequence[float]) -> Table:
    """Sessions right after each of ``shares`` of their frames; with corrupted events too."""
    table = Table(title="sessions right after a share of their frames", title_justify="left")
    table.add_column("events")
    for share in shares:
        table.add_column(f"{100 * share:g}%", justify="right")
    table.add_row("as recorded", *(f"{100 * v:.1f}%" for v in early_shares(results, shares)))
    for name, (mean, spread) in corrupted.items():
        table.add_row(name, *(f"{100 * m:.1f}% ± {100 * d:.1f}"
                              for m, d in zip(mean, spread, strict=True)))
    return table
