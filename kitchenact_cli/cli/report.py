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
    for column in ("session", "frames", "episodes", "activities", "objects", "key frames"):
        table.add_column(column, justify="left" if column in ("session", "activities")
                         else "right")
    for s in summaries:
        table.add_row(
            s.name if s.complete else f"{s.name} [yellow](incomplete)[/]", str(s.frames),
            str(s.episodes), ", ".join(s.activities) or "-", str(s.objects), str(s.key_frames),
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
) -> None:
    """Write one self-contained HTML page for a batch of run results.

    Per session: the activity plot, the episodes, the objects and their actions, key
    frames with annotations, the timings. Images are inlined, so the page is one file.
    Key frames come from annotated.mp4 (run --video) or results.mcap (run --mcap).

    Examples:
        kitchenact report results

        kitchenact report results --out batch.html --key-frames 6

    """
    from kitchenact_cli.outputs.report import build_report

    with err.status("writing the report"):
        page, summaries = build_report(results_dir, out_file, key_frames=key_frames,
                                       title=title)
    out.print(_summary_table(page, summaries))
