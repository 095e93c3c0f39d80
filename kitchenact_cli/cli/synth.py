"""``kitchenact synth``: render calibration views, enrollment views and sessions with truth."""

from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from kitchenact_cli.cli.common import err, finite, out, reports_errors

app = typer.Typer(
    name="synth",
    help="Render a virtual kitchen with ground truth: calibration views, enrollment views, "
    "sessions (mp4 + MCAP with RGB, depth, hand tf). Truth format: docs/truth.md.\n\n"
    "Examples:\n\n"
    "  kitchenact synth all out --seed 1\n\n"
    "  kitchenact synth calibration out/calibration\n\n"
    "  kitchenact synth enroll out/enroll\n\n"
    "  kitchenact synth session out/sessions --scenario coffee --duration 60",
    no_args_is_help=True,
    rich_markup_mode="rich",
)

SeedOpt = Annotated[int, typer.Option("--seed", "-s", help="Chooses camera, light, counter, "
                                      "object poses; same seed, same bytes.")]
FormatOpt = Annotated[str, typer.Option("--image-format", help="Still image format: png or jpg.")]
LookOpt = Annotated[str, typer.Option("--look", help="default, or second: another kitchen made "
                                      "apart, unregistered depth (docs/worlds.md).")]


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
    views: Annotated[
        int, typer.Option(help="Held-board views (aimed at the corners and edges in turn).",
                          min=3, max=40)] = 18,
    image_format: FormatOpt = "png",
    look: LookOpt = "default",
) -> None:
    """Chessboard views (9x6 inner corners, 25 mm), table views and camera_truth.yaml.

    table.png: the board at the counter origin; table_2 ...: elsewhere on the counter.

    Examples:
        kitchenact synth calibration cal --seed 1

        kitchenact calibrate cal --table cal/table.png --table cal/table_2.png
    """
    from kitchenact_cli.synth import kitchen_for, render_calibration

    start = time.perf_counter()
    with err.status("rendering chessboard views"):
        paths = render_calibration(out_dir, seed, views, kitchen_for(seed, look),
                                   image_format=_check_format(image_format))
    _summary(f"calibration views, seed {seed} ({time.perf_counter() - start:.1f} s)",
             [("views", str(sum(p.name.startswith("view_") for p in paths))),
              ("table views", ", ".join(p.name for p in paths if p.name.startswith("table"))),
              ("truth", str(out_dir / "camera_truth.yaml"))])


@app.command("enroll")
@reports_errors
def enroll(
    out_dir: Annotated[Path, typer.Argument(help="Folder to write background and views into.")],
    seed: SeedOpt = 1,
    image_format: FormatOpt = "png",
    look: LookOpt = "default",
) -> None:
    """Background image and five views of each of the 11 objects alone on the counter.

    Examples:
        kitchenact synth enroll out/enroll --seed 1

        kitchenact enroll out/enroll --out models/objects.yaml
    """
    from kitchenact_cli.synth import RECIPE_OBJECTS, kitchen_for, render_enrollment

    start = time.perf_counter()
    with err.status("rendering enrollment views"):
        paths = render_enrollment(out_dir, seed, kitchen=kitchen_for(seed, look),
                                  image_format=_check_format(image_format))
    _summary(f"enrollment views, seed {seed} ({time.perf_counter() - start:.1f} s)",
             [("objects", ", ".join(RECIPE_OBJECTS)), ("images", str(len(paths))),
              ("truth", str(out_dir / "enroll_truth.yaml"))])


ScenarioOpt = Annotated[str, typer.Option(
    "--scenario", help="coffee, chocolate, juice, cereal, morning (coffee+cereal), breakfast "
    "(juice+chocolate+cereal), or activities joined by '+'.")]
DurationOpt = Annotated[float | None, typer.Option(
    "--duration", "-d", help="Seconds (default: the script's natural length).", min=1.0,
    callback=finite)]
McapFormatOpt = Annotated[str, typer.Option(
    "--format", "-f", help="MCAP flavour: ros1 (CompressedImage JPEG), ros2 (raw rgb8) or "
    "foxglove (protobuf).")]
FpsOpt = Annotated[float, typer.Option(help="Colour frames per second.", min=1.0, max=60.0,
                                               callback=finite)]
DepthRateOpt = Annotated[float, typer.Option(
    "--depth-rate", help="Depth images per second (0: none).", min=0.0, max=60.0,
    callback=finite)]
QualityOpt = Annotated[int, typer.Option(
    "--jpeg-quality", help="JPEG quality of the MCAP colour images.", min=10, max=100)]
KbpsOpt = Annotated[int | None, typer.Option(
    "--mp4-kbps", help="mp4 bit rate in kbit/s (default: OpenCV's, about 380).", min=50)]


def _fitted_duration(seed: int, scenario: str, duration: float | None, name: str,
                     look: str = "default") -> float | None:
    """The duration to render: ``duration``, or the shortest that holds the script.

    Planned before anything is drawn, so a bad scenario fails and a short duration is
    said (and lengthened) before the first frame.
    """
    from kitchenact_cli.synth import kitchen_for, plan_session
    from kitchenact_cli.synth.scenario import DurationTooShort

    try:
        plan_session(kitchen_for(seed, look), scenario, seed, duration)
    except DurationTooShort as exc:
        logging.getLogger("kitchenact").warning("%s; rendering %s with %g s", exc, name,
                                                exc.needed)
        return exc.needed
    return duration


def _render_sessions(out_dir: Path, jobs: list[tuple[str, str, float | None]], seed: int,
                     fmt: str, fps: float, depth_rate: float, jpeg_quality: int, mp4: bool,
                     mcap: bool, mp4_kbps: int | None = None,
                     look: str = "default") -> list[tuple[str, str]]:
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    from kitchenact_cli.synth import load_truth, render_session

    rows = []
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/"
                  "{task.total} frames"), TimeRemainingColumn(), console=err) as bar:
        for name, scenario, duration in jobs:
            task = bar.add_task(f"rendering {name}", total=None)

            def progress(done: int, total: int, task=task) -> None:
                bar.update(task, completed=done, total=total)

            start = time.perf_counter()
            paths = render_session(out_dir, scenario, seed, duration, fmt, fps=fps,
                                   depth_rate=depth_rate, jpeg_quality=jpeg_quality, mp4=mp4,
                                   mcap=mcap, name=name, progress=progress,
                                   mp4_kbps=mp4_kbps, look=look)
            truth = load_truth(paths["truth"])
            files = ", ".join(p.name for k, p in paths.items() if k != "truth")
            rows.append((name, f"{truth.duration_s:.1f} s, {truth.frames} frames, "
                         f"{len(truth.states)} static states, segments "
                         f"{', '.join(s.label for s in truth.segments)}; {files} "
                         f"({time.perf_counter() - start:.1f} s)"))
    return rows


@app.command("session")
@reports_errors
def session(
    out_dir: Annotated[Path, typer.Argument(
        help="Folder for NAME.mp4, NAME.mcap, NAME.truth.yaml.")],
    scenario: ScenarioOpt = "coffee",
    duration: DurationOpt = None,
    seed: SeedOpt = 1,
    fmt: McapFormatOpt = "ros1",
    name: Annotated[str | None, typer.Option(help="File stem (default: the scenario).")] = None,
    fps: FpsOpt = 15.0,
    depth_rate: DepthRateOpt = 5.0,
    jpeg_quality: QualityOpt = 80,
    mp4_kbps: KbpsOpt = None,
    no_mp4: Annotated[bool, typer.Option("--no-mp4", help="Write no mp4.")] = False,
    no_mcap: Annotated[bool, typer.Option("--no-mcap", help="Write no MCAP.")] = False,
    look: LookOpt = "default",
) -> None:
    """A session (arm, manipulations, pauses) as mp4 + MCAP (RGB, depth, hand tf) + truth.

    A --duration too short for the scenario's script is lengthened to the shortest that
    holds it (with a warning).

    Examples:
        kitchenact synth session out/sessions --scenario coffee --duration 60

        kitchenact synth session out/sessions --scenario juice+cereal --format foxglove

        kitchenact run out/sessions/coffee.mcap
    """
    stem = name or scenario.replace("+", "_")
    duration = _fitted_duration(seed, scenario, duration, stem, look)
    rows = _render_sessions(out_dir, [(stem, scenario, duration)], seed, fmt, fps, depth_rate,
                            jpeg_quality, not no_mp4, not no_mcap, mp4_kbps, look)
    _summary(f"session, seed {seed}", rows)


@app.command("all")
@reports_errors
def render_all(
    out_dir: Annotated[Path, typer.Argument(help="Folder for calibration/, enroll/, sessions/.")],
    seed: SeedOpt = 1,
    duration: Annotated[float, typer.Option(help="Seconds per isolated activity.", min=10,
                                              callback=finite)] = 45,
    fmt: McapFormatOpt = "ros1",
    image_format: FormatOpt = "png",
    fps: FpsOpt = 15.0,
    depth_rate: DepthRateOpt = 5.0,
    jpeg_quality: QualityOpt = 80,
    mp4_kbps: KbpsOpt = None,
    mcap_only: Annotated[list[str] | None, typer.Option(
        "--mcap-for", help="Write MCAP only for these sessions (repeatable; default all).")] = None,
    look: LookOpt = "default",
) -> None:
    """Everything for one seed: calibration views, enrollment views, five sessions.

    Sessions: coffee, chocolate, juice, cereal (one activity each) and juice_cereal
    (juice then cereal with an idle gap and distractors, twice --duration); a script that
    needs longer gets the shortest duration that holds it.

    Examples:
        kitchenact synth all out --seed 1

        kitchenact synth all samples --image-format jpg --mp4-kbps 250 --mcap-for coffee
    """
    from kitchenact_cli.synth import kitchen_for, render_calibration, render_enrollment

    fmt_img = _check_format(image_format)
    rows = []
    with err.status("rendering calibration and enrollment views"):
        kitchen = kitchen_for(seed, look)
        cal = render_calibration(out_dir / "calibration", seed, kitchen=kitchen,
                                 image_format=fmt_img)
        enr = render_enrollment(out_dir / "enroll", seed, kitchen=kitchen, image_format=fmt_img)
    rows.append(("calibration", f"{len(cal)} images + camera_truth.yaml"))
    rows.append(("enroll", f"{len(enr)} images + enroll_truth.yaml"))
    jobs = [(s, s, duration) for s in ("coffee", "chocolate", "juice", "cereal")]
    jobs.append(("juice_cereal", "juice+cereal", 2 * duration))
    for name, scenario, wanted in jobs:
        want_mcap = mcap_only is None or name in mcap_only
        length = _fitted_duration(seed, scenario, wanted, name, look)
        rows += _render_sessions(out_dir / "sessions", [(name, scenario, length)], seed, fmt,
                                 fps, depth_rate, jpeg_quality, True, want_mcap, mp4_kbps,
                                 look)
    _summary(f"virtual kitchen, seed {seed}", rows)
