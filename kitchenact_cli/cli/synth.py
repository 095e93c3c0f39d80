"""``kitchenact synth``: render calibration views, enrollment views and sessions with truth."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from kitchenact_cli.cli.common import err, out, reports_errors

app = typer.Typer(
    name="synth",
    help="Render a virtual kitchen with ground truth: calibration views, enrollment views, "
    "sessions (mp4 + MCAP).",
    no_args_is_help=True,
    rich_markup_mode="rich",
)

SeedOpt = Annotated[int, typer.Option("--seed", "-s", help="Chooses camera, light, counter, "
                                      "object poses; same seed, same bytes.")]
FormatOpt = Annotated[str, typer.Option("--image-format", help="Still image format: png or jpg.")]


def _summary(title: str, rows: list[tuple[str, str]]) -> None:
    table = Table(title=title, title_justify="left")
    table.add_column("what")
    table.add_column("written")
    for row in rows:
        table.add_row(*row)
    out.print(table)


def _check_format(image_format: str) -> str:
    from kitchenact_cli.errors import ConfigError

    fmt = image_format.lower().lstrip(".")
    if fmt not in ("png", "jpg", "jpeg"):
        raise ConfigError(f"--image-format {image_format!r}: use png or jpg")
    return fmt


@app.command("calibration")
@reports_errors
def calibration(
    out_dir: Annotated[Path, typer.Argument(help="Folder to write the views into.")],
    seed: SeedOpt = 1,
    views: Annotated[int, typer.Option(help="Held-board views (10-15).", min=3, max=40)] = 12,
    image_format: FormatOpt = "png",
) -> None:
    """Chessboard views (9x6 inner corners, 25 mm), table.png and camera_truth.yaml.

    Examples:

        kitchenact synth calibration out/calibration --seed 1

        kitchenact calibrate out/calibration/view_*.png --board 9x6 --square-mm 25 --table out/calibration/table.png
    """
    from kitchenact_cli.synth import render_calibration

    start = time.perf_counter()
    with err.status("rendering chessboard views"):
        paths = render_calibration(out_dir, seed, views, image_format=_check_format(image_format))
    _summary(f"calibration views, seed {seed} ({time.perf_counter() - start:.1f} s)",
             [("views", str(len(paths) - 1)), ("table view", str(out_dir / "table.png")),
              ("truth", str(out_dir / "camera_truth.yaml"))])


@app.command("enroll")
@reports_errors
def enroll(
    out_dir: Annotated[Path, typer.Argument(help="Folder to write background and views into.")],
    seed: SeedOpt = 1,
    image_format: FormatOpt = "png",
) -> None:
    """background image and five views of each of the 11 objects alone on the counter.

    Examples:

        kitchenact synth enroll out/enroll --seed 1

        kitchenact enroll out/enroll --out models/objects.yaml
    """
    from kitchenact_cli.synth import RECIPE_OBJECTS, render_enrollment

    start = time.perf_counter()
    with err.status("rendering enrollment views"):
        paths = render_enrollment(out_dir, seed, image_format=_check_format(image_format))
    _summary(f"enrollment views, seed {seed} ({time.perf_counter() - start:.1f} s)",
             [("objects", ", ".join(RECIPE_OBJECTS)), ("images", str(len(paths))),
              ("truth", str(out_dir / "enroll_truth.yaml"))])
