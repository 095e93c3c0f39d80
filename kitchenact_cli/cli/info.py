"""``kitchenact info``: what a recording holds and what ``run`` would use of it."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.table import Table

from kitchenact_cli.cli.common import check_time_range, finite, out, reports_errors

if TYPE_CHECKING:  # loaded where used, so the CLI starts light
    from kitchenact_cli.records import SourceInfo


def _table(info: SourceInfo) -> Table:
    table = Table(title=f"{info.path}  ({info.kind})", title_justify="left")
    for column in ("topic", "schema", "encoding", "messages", "size", "used as"):
        # long ROS names wrap instead of being cut: the name is what a user copies
        table.add_column(
            column, justify="right" if column == "messages" else "left", overflow="fold"
        )
    for topic in info.topics:
        size = f"{topic.width}x{topic.height}" if topic.width else ""
        table.add_row(
            topic.name,
            topic.schema,
            topic.image_encoding or topic.encoding,
            str(topic.count),
            size,
            topic.role,
        )
    table.caption = (
        f"{info.frames} frames, {info.fps:.2f} fps, {info.duration:.2f} s, "
        f"{info.width}x{info.height}"
    )
    return table


@reports_errors
def info(
    sessions: Annotated[
        list[Path], typer.Argument(help="Recordings: video, MCAP, .bag, ROS 2 bag folder.")
    ],
    topic: Annotated[
        str | None, typer.Option(help="Colour image topic (default: auto-detected).")
    ] = None,
    depth_topic: Annotated[
        str | None, typer.Option(help="Depth topic (default: auto-detected).")
    ] = None,
    fps: Annotated[
        float | None, typer.Option(help="Frame rate of a folder of images.", min=0.001,
                                    callback=finite)
    ] = None,
    start: Annotated[
        float | None, typer.Option(help="Count frames from this second on.", min=0.0,
                                    callback=finite)
    ] = None,
    end: Annotated[
        float | None, typer.Option(help="Count frames up to this second.", callback=finite)
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON instead of tables.")] = False,
) -> None:
    """Show topics, schemas, message counts, image size, fps and duration of recordings.

    Examples:

        kitchenact info sample_videos/sessions/coffee.mcap

        kitchenact info session.mp4 --json
    """
    from kitchenact_cli.sources import SourceOptions, open_source

    check_time_range(start, end)
    options = SourceOptions(topic=topic, depth_topic=depth_topic, fps=fps, start=start, end=end)
    infos = [open_source(path, options).info() for path in sessions]
    if as_json:
        records = []
        for item in infos:
            record = asdict(item)
            record["path"] = str(item.path)
            records.append(record)
        out.print_json(json.dumps(records if len(records) > 1 else records[0]))
        return
    for item in infos:
        out.print(_table(item))
