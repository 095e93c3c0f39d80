"""``kitchenact report``: one self-contained HTML page for a batch of results."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.table import Table

from kitchenact_cli.cli.common import err, out, reports_errors

if TYPE_CHECKING:  # loaded where used, so the CLI starts light
    from kitchenact_cli.outputs.report import SessionSummary


def _summary_table(page: Path, summaries: list[SessionSummary]) -> Table:
    table = Table(title=f"kitchenact report: {page}", title_justify="left")
    for column in ("session", "frames", "episodes", "activities", "objects seen",
                   "on counter at end", "key frames"):
        table.add_column(column, justify="left" if column in ("session", "activities")
                         else "right", no_wrap=column == "session")
    for s in summaries:
        table.add_row(
            s.name if s.complete else f"{s.name} [yellow](incomplete)[/]", str(s.frames),
            str(s.episodes), ", ".join(s.activities) or "-", str(s.objects_seen),
            str(s.on_counter), str(s.key_frames),
        )
    return table


@reports_errors
def report(
    results_dir: Annotated[
        Path, typer.Argument(help="A `kitchenact run --out` folder (or one session's folder).")
    ],
    out_file: Annotated[
        Path | None, typer.Option("--out", help="The HTML page (default: RESULTS_DIR/report.html).")
    ] = None,
    key_frames: Annotated[
        int, typer.Option(help="Key frames per session (from annotated.mp4 or results.mcap).",
                          min=0)
    ] = 4,
    title: Annotated[str | None, typer.Option(help="The page's title.")] = None,
    truth: Annotated[
        Path | None,
        typer.Option(help="Truth YAML (or a folder of NAME.truth.yaml): the evaluation "
                          "figures beside each session."),
    ] = None,
    models: Annotated[
        Path | None,
        typer.Option(help="Object models (default: models/objects.yaml), with --truth: true "
                          "objects not enrolled are right when found unknown."),
    ] = None,
) -> None:
    """Write one self-contained HTML page for a batch of run results.

    A table of contents, then per session: the activity plot, the episodes, the objects
    and their actions, key frames with annotations, the annotated video, the timings;
    with --truth, the evaluation figures. Images are inlined, so the page is one file
    (videos are linked beside it). Key frames come from annotated.mp4 (run --video) or
    results.mcap (run --mcap).

    Examples:
        kitchenact report results

        kitchenact report results --out batch.html --key-frames 6

        kitchenact report results --truth sample_videos/sessions

    """
    from kitchenact_cli.evaluation.evaluate import pair_results_with_truth
    from kitchenact_cli.outputs.report import build_report
    from kitchenact_cli.run.defaults import resolve_file
    from kitchenact_cli.vision.recognition import load_models

    pairs = dict(pair_results_with_truth(results_dir, truth)) if truth is not None else None
    known = None
    if truth is not None:
        models_path = resolve_file("models", models)
        known = load_models(models_path).labels if models_path is not None else None
    with err.status("writing the report"):
        page, summaries = build_report(results_dir, out_file, key_frames=key_frames,
                                       title=title, truth=pairs, known_labels=known)
    out.print(_summary_table(page, summaries))
