"""``kitchenact run``: sessions through the whole pipeline."""

from __future__ import annotations

import gc
import logging
import os
import traceback
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.markup import escape
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
)
from rich.table import Table

from kitchenact_cli.cli.common import (
    check_time_range,
    debugging,
    err,
    fail,
    finite,
    out,
    reports_errors,
)
from kitchenact_cli.errors import KitchenactError, OutputError
from kitchenact_cli.user_files import printable  # loaded with the CLI (cli.common)

if TYPE_CHECKING:
    from kitchenact_cli.outputs.results import make_dirs
    from kitchenact_cli.run.ahead import OpenedAhead
    from kitchenact_cli.run.pipeline import Resources
    from kitchenact_cli.run.session import (
        RunOptions,
        bug_line,
        is_complete,
        load_resources,
        lock_folder,
        run_session,
        session_dirs,
        settings_digest,
    )
    from kitchenact_cli.user_files import display_name

log = logging.getLogger("kitchenact")

_ANALYSIS = {
    "make_dirs": "kitchenact_cli.outputs.results",
    "RunOptions": "kitchenact_cli.run.session",
    "is_complete": "kitchenact_cli.run.session",
    "load_resources": "kitchenact_cli.run.session",
    "run_session": "kitchenact_cli.run.session",
    "session_dirs": "kitchenact_cli.run.session",
    "lock_folder": "kitchenact_cli.run.session",
    "settings_digest": "kitchenact_cli.run.session",
    "Resources": "kitchenact_cli.run.pipeline",
    "display_name": "kitchenact_cli.user_files",
    "bug_line": "kitchenact_cli.run.session",
}


def _load_analysis() -> None:
    """Bind the analysis (numpy, OpenCV, the readers) when a run starts, not with the CLI;
    a name bound already (a test's stand-in) is kept."""
    import importlib

    for name, module in _ANALYSIS.items():
        if name not in globals():
            globals()[name] = getattr(importlib.import_module(module), name)


def __getattr__(name: str) -> Any:
    if name not in _ANALYSIS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    _load_analysis()
    return globals()[name]


@dataclass(frozen=True, slots=True)
class _Outcome:
    path: Path
    summary: dict[str, object] | None
    error: str | None
    kept: bool = False  # --resume: complete results of an earlier run, not analysed again
    trace: str | None = None  # the traceback of a failed session, shown with --debug


def _worker(path: Path, out_dir: Path, options: RunOptions) -> _Outcome:
    _load_analysis()
    try:
        resources = load_resources(options)
    except KitchenactError as exc:
        return _Outcome(path, None, str(exc), trace=traceback.format_exc())
    return _attempt(path, out_dir, resources, options)


def _summary_table(outcomes: list[_Outcome]) -> Table:
    table = Table(title="kitchenact run", title_justify="left")
    for column in ("session", "frames", "fps", "states", "episodes", "activities",
                   "on counter at end", "speed"):
        table.add_column(column, justify="left" if column in ("session", "activities") else "right",
                         no_wrap=column == "session")
    for outcome in outcomes:
        if outcome.kept:
            table.add_row(str(outcome.path.name), "", "", "", "", "[green]kept[/] (--resume)",
                          "", "")
            continue
        if outcome.summary is None:
            table.add_row(str(outcome.path.name), "", "", "", "", "[red]failed[/]", "", "")
            continue
        s = outcome.summary
        table.add_row(
            printable(str(s["session"])), str(s["frames"]), f"{s['fps']:.1f}", str(s["states"]),
            str(s["episodes"]), ", ".join(s["activities"]) or "-",  # type: ignore[arg-type]
            str(s["objects"]), f"{s['speed']:.0f} fps",
        )
    return table


@reports_errors
def run(
    sessions: Annotated[
        list[Path],
        typer.Argument(help="Recordings: video, MCAP, .bag, ROS 2 bag folder, folder of images."),
    ],
    calib: Annotated[
        Path | None, typer.Option(help="Calibration YAML (default: calib/camera.yaml).")
    ] = None,
    models: Annotated[
        Path | None, typer.Option(help="Object models (default: models/objects.yaml).")
    ] = None,
    recipes: Annotated[
        Path | None, typer.Option(help="Recipe folder (default: recipes/).")
    ] = None,
    config: Annotated[Path | None, typer.Option(help="Config YAML (see `config show`).")] = None,
    out_dir: Annotated[Path, typer.Option("--out", help="Results folder.")] = Path("results"),
    topic: Annotated[str | None, typer.Option(help="Colour image topic.")] = None,
    depth_topic: Annotated[str | None, typer.Option(help="Depth topic.")] = None,
    fps: Annotated[
        float | None,
        typer.Option(help="Frame rate of an image folder.", min=0.001, callback=finite),
    ] = None,
    start: Annotated[
        float | None, typer.Option(help="First second to analyse.", min=0.0, callback=finite)
    ] = None,
    end: Annotated[
        float | None, typer.Option(help="Last second to analyse.", callback=finite)
    ] = None,
    background: Annotated[
        Path | None, typer.Option(help="Image of the empty counter (default: first frames).")
    ] = None,
    heights: Annotated[
        Path | None,
        typer.Option(help="Object heights YAML (label: mm; default: heights.yaml beside the "
                          "models) to place tall objects without depth."),
    ] = None,
    functional_model: Annotated[
        Path | None,
        typer.Option(help="Functional model (functional train) to classify each object's "
                          "interaction string in objects.json."),
    ] = None,
    method: Annotated[
        str | None, typer.Option(help="Recognition method: colour (the thesis' histogram "
                                       "alone) or colour+ (with extra cues).")
    ] = None,
    truth: Annotated[
        Path | None, typer.Option(help="Truth YAML (or folder) to draw true segments in the plot.")
    ] = None,
    jobs: Annotated[int, typer.Option(help="Sessions analysed in parallel.", min=1)] = 1,
    video: Annotated[
        bool, typer.Option("--video", help="Also write annotated.mp4 (objects and scores drawn).")
    ] = False,
    mcap: Annotated[
        bool, typer.Option("--mcap", help="Also write results.mcap for Foxglove (images, "
                           "object annotations, scores, counter scene, calibration).")
    ] = False,
    scheduler: Annotated[
        str | None, typer.Option(help="Dask scheduler address (tcp://host:8786): analyse the "
                                 "sessions on that cluster (pip install 'kitchenact\\[cluster]').")
    ] = None,
    resume: Annotated[
        bool, typer.Option("--resume", help="Skip sessions whose results in --out are complete "
                           "(complete.json of this recording and these settings): finish a "
                           "batch that was interrupted.")
    ] = False,
) -> None:
    """Analyse sessions: per-frame and per-episode activity, object events, a plot.

    Each session gets a folder in --out named after its file: frames.jsonl, events.jsonl,
    activities.json, activity.png.

    Examples:

        kitchenact run sample_videos/sessions/coffee.mcap

        kitchenact run a.mcap b.mp4 --out results --jobs 2

        kitchenact run sessions/*.mcap --mcap --scheduler tcp://10.0.0.5:8786

        kitchenact run session.mcap --calib calib/camera.yaml --models models/objects.yaml

        kitchenact run sessions/*.mcap --out results --resume
    """
    check_time_range(start, end)
    if video and printable(str(out_dir.absolute())) != str(out_dir.absolute()):
        # a video writer may crash on such a path (OpenCV's did: a segmentation fault)
        raise OutputError(f"--out {printable(str(out_dir))}: annotated.mp4 (--video) cannot "
                          "be written under a name that is not UTF-8; pass another --out")
    # the first session decodes while the analysis loads
    opened = _open_first(sessions, jobs, scheduler, resume, topic=topic,
                         depth_topic=depth_topic, fps=fps, start=start, end=end)
    try:
        _load_analysis()
        options = RunOptions(
            calib=calib, models=models, recipes=recipes, config=config, topic=topic,
            depth_topic=depth_topic, fps=fps, start=start, end=end, background=background,
            method=method, truth=truth, video=video, mcap=mcap, heights=heights,
            functional_model=functional_model,
        )
        make_dirs(out_dir)  # a file in the way or no permission: say so before any work
        with lock_folder(out_dir):
            _run_batch(sessions, out_dir, options, jobs, scheduler, resume, opened)
    finally:
        if opened is not None:
            opened.close()


def _open_first(sessions: list[Path], jobs: int, scheduler: str | None, resume: bool,
                **reading: Any) -> OpenedAhead | None:
    """The first session opened and read ahead on a reader thread from now on, when the
    batch is analysed here one session at a time with a reader thread: not on a cluster,
    nor with sessions in parallel, nor with --resume (the first may be kept)."""
    if scheduler is not None or resume or not sessions or not reads_ahead(1, 1):
        return None
    if jobs > 1 and len(set(sessions)) > 1:
        return None
    from kitchenact_cli.run.ahead import OpenedAhead
    from kitchenact_cli.sources import SourceOptions

    try:
        options = SourceOptions(**reading)
    except KitchenactError:  # said where the session reads it
        return None
    return OpenedAhead(sessions[0], options)


def _run_batch(sessions: list[Path], out_dir: Path, options: RunOptions, jobs: int,
               scheduler: str | None, resume: bool, opened: OpenedAhead | None = None) -> None:
    """Analyse the batch into ``out_dir`` (locked), print the summary and exit as it went;
    ``opened``: the first session, read ahead already."""
    targets = session_dirs(sessions, out_dir)
    options = replace(options, read_ahead=reads_ahead(jobs, len(targets)))
    # bad models, calibration or recipes: fail before any session; loaded with the options
    # the sessions use, so they and the --jobs workers forked from here reuse them
    load_resources(options)
    # what is loaded now lives as long as the run: the collector need not walk it again at
    # every full collection nor at exit (0.1-0.2 s a run), and forked workers share its pages
    gc.freeze()
    make_dirs(out_dir)  # a file in the way or no permission: say so before any work
    outcomes: list[_Outcome] = []
    if resume:
        settings = settings_digest(options)
        outcomes = [_Outcome(p, None, None, kept=True) for p, t in targets
                    if is_complete(p, t, settings)]
        kept = {o.path for o in outcomes}
        targets_to_do = [(p, t) for p, t in targets if p not in kept]
        if kept:
            log.info("--resume: %d of %d sessions already complete in %s",
                     len(kept), len(targets), out_dir)
    else:
        targets_to_do = list(targets)
    try:
        _analyse(targets_to_do, options, jobs, scheduler, outcomes, opened)
    except KeyboardInterrupt:
        done = {o.path for o in outcomes}
        missing = [p.name for p, _ in targets if p not in done]
        _finish(targets, outcomes)
        err.print(
            f"[bold red]interrupted:[/] {len(outcomes)} of {len(targets)} sessions finished "
            f"and kept in {out_dir}; not done: {', '.join(missing)}; "
            "run the same command with --resume to finish",
            highlight=False, soft_wrap=True,
        )
        raise typer.Exit(code=130) from None
    failed = _finish(targets, outcomes)
    if failed:
        if len(failed) == len(outcomes) and len(outcomes) == 1:
            raise typer.Exit(code=2)
        raise fail(f"{len(failed)} of {len(outcomes)} sessions failed", code=1)


def reads_ahead(jobs: int, sessions: int, cores: int | None = None) -> bool:
    """Whether each session decodes on a reader thread of its own: not when the sessions
    analysed at once already keep every core busy (the thread would only add switching)."""
    cores = cores or os.cpu_count() or 1
    return min(jobs, sessions) < cores


def _analyse(
    targets: list[tuple[Path, Path]],
    options: RunOptions,
    jobs: int,
    scheduler: str | None,
    outcomes: list[_Outcome],
    opened: OpenedAhead | None = None,
) -> None:
    """Analyse ``targets``, appending each session to ``outcomes`` as it ends.

    An interrupt (Ctrl-C) leaves the finished sessions in ``outcomes``. One session at a
    time, each session's frames decode while the one before writes its plot (the first's
    from ``opened``, read ahead already).
    """
    if not targets:
        return
    # drawn once a session is under way: a file that cannot be opened gets its one line
    # without a bar before it
    progress = Progress(
        TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
        TimeElapsedColumn(), console=err, transient=False,
    )
    try:
        if scheduler is not None:
            from kitchenact_cli.run.cluster import run_on_cluster

            progress.start()
            task = progress.add_task("sessions", total=len(targets))
            for path, summary, error in run_on_cluster(scheduler, targets, options):
                outcomes.append(_Outcome(path, summary, error))
                progress.advance(task)
        elif jobs == 1 or len(targets) == 1:
            resources = load_resources(options)
            pending = opened
            try:
                for k, (path, target) in enumerate(targets):
                    tasks: list[TaskID] = []
                    following = targets[k + 1][0] if k + 1 < len(targets) else None

                    def update(done: int, total: int, name: str = display_name(path.name),
                               tasks: list[TaskID] = tasks) -> None:
                        if not tasks:
                            progress.start()
                            tasks.append(progress.add_task(name, total=None))
                        progress.update(tasks[0], completed=done, total=total)

                    def open_next(following: Path | None = following) -> None:
                        nonlocal pending
                        if following is not None and options.read_ahead:
                            from kitchenact_cli.run.ahead import OpenedAhead

                            pending = OpenedAhead(following, options.source_options())

                    current, pending = pending, None
                    try:
                        outcomes.append(_attempt(path, target, resources, options, update,
                                                 current, open_next))
                    finally:
                        if current is not None:
                            current.close()  # not this session's, or it failed before
                    if tasks:
                        progress.update(tasks[0], total=1, completed=1)
            finally:
                if pending is not None:
                    pending.close()
        else:
            # multiprocessing loads with sessions in parallel only
            from concurrent.futures import ProcessPoolExecutor, as_completed

            progress.start()
            task = progress.add_task("sessions", total=len(targets))
            pool = ProcessPoolExecutor(max_workers=jobs)
            try:
                futures = [pool.submit(_worker, p, t, options) for p, t in targets]
                for future in as_completed(futures):
                    outcomes.append(future.result())
                    progress.advance(task)
            finally:
                # on Ctrl-C: drop the sessions not started; the running ones get it too
                pool.shutdown(wait=True, cancel_futures=True)
    finally:
        if progress.live.is_started:  # stopping one never started prints an empty line
            progress.stop()


def _attempt(path: Path, target: Path, resources: Resources, options: RunOptions,
             progress: Callable[[int, int], None] | None = None,
             opened: OpenedAhead | None = None,
             analysed: Callable[[], None] | None = None) -> _Outcome:
    """One session of a batch; an error ends only this session.

    A bad input is its one line; any other exception (a bug) is named as one, so the
    sessions after it are still analysed. The traceback is kept for ``--debug``.
    """
    try:
        return _Outcome(path, run_session(path, target, resources, options, progress,
                                          opened=opened, analysed=analysed), None)
    except KitchenactError as exc:
        return _Outcome(path, None, str(exc), trace=traceback.format_exc())
    except Exception as exc:  # noqa: BLE001 (a bug in one session must not end the batch)
        return _Outcome(path, None, bug_line(path, exc), trace=traceback.format_exc())


def _finish(targets: list[tuple[Path, Path]], outcomes: list[_Outcome]) -> list[_Outcome]:
    """Print the summary table and each failed session's error; the failed outcomes."""
    order = {path: i for i, (path, _) in enumerate(targets)}
    outcomes.sort(key=lambda o: order[o.path])
    failed = [o for o in outcomes if o.error is not None]
    if not (len(targets) == 1 and failed):  # one session that failed: its line alone
        out.print(_summary_table(outcomes))
    for outcome in failed:
        if debugging() and outcome.trace:
            err.print(outcome.trace, highlight=False, markup=False, soft_wrap=True, end="")
        err.print(f"[bold red]error:[/] {escape(printable(outcome.error or ''))}", highlight=False,
                  soft_wrap=True)
    return failed
