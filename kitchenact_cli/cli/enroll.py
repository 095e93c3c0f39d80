"""``kitchenact enroll``: object models from views of each object on the empty counter."""

from __future__ import annotations

import logging
from collections.abc import Iterable
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.table import Table

from kitchenact_cli.cli.common import out, reports_errors, task_progress
from kitchenact_cli.errors import ConfigError, KitchenactError, ModelError

if TYPE_CHECKING:  # loaded where used, so the CLI starts light
    from kitchenact_cli.config import AnalysisConfig
    from kitchenact_cli.vision.enroll import EnrollResult

log = logging.getLogger("kitchenact")


def _view_count(folder: Path, add: list[Path]) -> int:
    from kitchenact_cli.vision.enroll import IMAGE_SUFFIXES, scan_folder

    if add:
        return sum(
            len([p for p in a.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES])
            for a in add
            if a.is_dir()
        )
    try:
        return sum(len(v) for v in scan_folder(folder).objects.values())
    except ModelError:
        return 0  # enroll() reports the problem itself


def _heights_line(models: Any) -> str:
    """The heights measured from the views (model file's height_mm), each +- its spread;
    those whose views disagreed (``height_rough``) apart; and
    the objects whose own shadow was told apart in their views (``shadow_apart``)."""
    def listed(labels: Iterable[str]) -> str:
        return ", ".join(f"{label} {models.objects[label].height_mm:.0f} +- "
                         f"{models.objects[label].height_spread_mm or 0.0:.0f}" for label in labels)

    measured = [label for label, obj in models.objects.items()
                if obj.height_mm is not None and not obj.height_rough]
    rough = [label for label, obj in models.objects.items()
             if obj.height_mm is not None and obj.height_rough]
    missing = [label for label, obj in models.objects.items() if obj.height_mm is None]
    text = "heights measured from the views (mm, in the model file): " + (
        listed(measured) or "none")
    if rough:
        text += f"; rough (its views disagree): {listed(rough)}"
    if missing:
        text += (f"; not measured (too few views measured, or their outlines reach the point "
                 f"under the camera, or enroll.height_rough off; see docs/untuned.md): "
                 f"{', '.join(missing)}")
    if rough or missing:
        text += " - give them in heights.yaml beside the models"
    apart = [label for label, obj in models.objects.items() if obj.shadow_apart]
    if apart:
        text += f"; measured, and placed by run, without their own shadows: {', '.join(apart)}"
    return text


def _warn_heights_beside(out_path: Path, models: Any) -> None:
    """Warn when a heights file beside the models written will override their heights in
    ``run`` (one left there by another kitchen's models would place these objects by its)."""
    heights = out_path.parent / "heights.yaml"
    if not heights.is_file():
        return
    from kitchenact_cli.outputs.results import read_yaml

    try:
        data = read_yaml(heights, "heights file")
    except KitchenactError:
        return  # run reports a bad heights file itself
    named = sorted(str(k) for k in data if str(k) in models.objects) \
        if isinstance(data, dict) else []
    if named:
        log.warning("%s beside the models gives the heights run will use for %s, over those "
                    "measured here; remove it if it was written for other objects", heights,
                    ", ".join(named))


def _resolve_add(folder: Path, add: list[Path]) -> list[Path]:
    resolved = []
    for item in add:
        path = item if item.is_dir() else folder / item
        if not path.is_dir():
            raise ModelError(f"--add {item}: no such object folder (nor {folder / item})")
        resolved.append(path)
    return resolved


def _table(result: EnrollResult) -> Table:
    from kitchenact_cli.vision.recognition import METHODS

    models = result.models
    table = Table(title="leave-one-view-out check", title_justify="left")
    table.add_column("object")
    table.add_column("views", justify="right")
    table.add_column("area px", justify="right")
    with_mm2 = any(obj.area_mm2 > 0 for obj in models.objects.values())
    if with_mm2:
        table.add_column("area mm²", justify="right")
    table.add_column("lightness", justify="right")
    for method in METHODS:
        table.add_column(f"{method} ok", justify="right")
        table.add_column(f"{method} confused with")
    checks = {m: {o.label: o for o in result.checks[m].objects} for m in METHODS}
    for label, obj in models.objects.items():
        row = [label, str(len(obj.views)), f"{obj.area_px:.0f}"]
        if with_mm2:
            row.append(f"{obj.area_mm2:.0f}")
        row.append(f"{obj.mean_lightness:.0f}")
        for method in METHODS:
            check = checks[method][label]
            confused = ", ".join(f"{k} x{v}" for k, v in check.confused.items())
            style = "" if check.correct == check.total else "[yellow]"
            row += [f"{style}{check.correct}/{check.total}", confused or "-"]
        table.add_row(*row)
    caption = []
    for method in METHODS:
        loo = result.checks[method]
        caption.append(
            f"{method}: {loo.correct}/{loo.total} = {100 * loo.rate:.1f}%, unknown beyond "
            f"{models.unknown_distance[method]:.3f}"
        )
    table.caption = "; ".join(caption)
    return table


@reports_errors
def enroll(
    folder: Annotated[
        Path,
        typer.Argument(
            help="Enrollment folder: background.* (the empty counter) and one folder of "
            "views per object, named after it."
        ),
    ],
    out_path: Annotated[
        Path, typer.Option("--out", "-o", help="Model file to write (YAML).")
    ] = Path("models/objects.yaml"),
    add: Annotated[
        list[Path] | None,
        typer.Option(
            "--add",
            help="Only (re-)enroll this object folder (a path, or a name inside FOLDER) and "
            "merge it into the existing --out file; repeatable.",
        ),
    ] = None,
    preview: Annotated[
        Path | None, typer.Option(help="Write a PNG grid of every view with its mask.")
    ] = None,
    calib: Annotated[
        Path | None,
        typer.Option(help="Calibration file (kitchenact calibrate): areas in mm² too."),
    ] = None,
    config: Annotated[
        Path | None, typer.Option("--config", help="YAML config (histogram, segment, ...).")
    ] = None,
    bins: Annotated[
        int | None, typer.Option(help="Histogram bins per axis (default: config, 10).", min=2)
    ] = None,
    positions: Annotated[
        Path | None,
        typer.Option(
            help="Where each object stood in its views (views: [{image: LABEL/FILE, x_mm, "
            "y_mm}], counter mm; synth's enroll_truth.yaml): with --calib, each object's "
            "visible-centre height is measured, which places tall objects in run.",
        ),
    ] = None,
) -> None:
    """Build object models from views of each object, and check them leave-one-view-out.

    Each view is compared with background.*; the object's mask is the largest changed
    region (shadows and noise ignored, holes filled), and its rg-chromaticity histogram
    (plus the colour+ cues) goes into the model file. The table shows, per object, how
    many of its views are recognised from the other views, under the thesis' colour-only
    method and under colour+; pairs of objects too close to tell apart are warned about.

    Examples:
        kitchenact enroll sample_videos/enroll --out models/objects.yaml

        kitchenact enroll sample_videos/enroll --out models/objects.yaml --add milk

        kitchenact enroll DIR --out objects.yaml --preview masks.png --calib calib/camera.yaml

        kitchenact enroll DIR --calib calib/camera.yaml --positions DIR/enroll_truth.yaml

    """
    from kitchenact_cli.calibration import load_calibration
    from kitchenact_cli.config import load_config
    from kitchenact_cli.vision.enroll import enroll as run_enroll
    from kitchenact_cli.vision.enroll import load_positions, preview_image, write_png
    from kitchenact_cli.vision.recognition import (
        METHODS,
        DescriptorParams,
        load_models,
        save_models,
    )

    cfg: AnalysisConfig = load_config(config)
    if bins is not None:
        cfg = replace(cfg, histogram=replace(cfg.histogram, bins=bins))
    if positions is not None and calib is None:
        raise ConfigError(
            f"--positions {positions}: needs --calib (the counter's pose) to measure heights"
        )
    camera = load_calibration(calib) if calib is not None else None
    to_counter = camera.pixels_to_counter if camera is not None else None
    where = load_positions(positions) if positions is not None else None
    only = _resolve_add(folder, add) if add else None
    base = None
    if only is not None:
        if not out_path.is_file():
            raise ModelError(
                f"--add: {out_path} does not exist yet; enroll the whole folder first "
                f"(kitchenact enroll {folder} --out {out_path})"
            )
        expected = DescriptorParams.from_config(cfg.histogram, cfg.recognition)
        base = load_models(out_path, expected)

    total = _view_count(folder, only or [])
    with task_progress("enrolling") as bar:
        task = bar.add_task("", total=total or None)
        result = run_enroll(
            folder,
            cfg,
            to_counter=to_counter,
            calibration=str(calib) if calib is not None else None,
            only=only,
            base=base,
            progress=lambda name: bar.update(task, advance=1, description=name),
            positions=where,
            camera=camera,
        )
    save_models(out_path, result.models)
    if preview is not None:
        write_png(preview, preview_image(result.views))
    out.print(_table(result))
    for method in METHODS:
        for pair in result.checks[method].close_pairs:
            log.warning(
                "%s: %s and %s are hard to tell apart (nearest views %.3f apart, own views "
                "up to %.3f)",
                method,
                pair.a,
                pair.b,
                pair.between,
                pair.spread,
            )
    if camera is not None and camera.rvec is not None:
        out.print(_heights_line(result.models))
    _warn_heights_beside(out_path, result.models)
    out.print(f"wrote {out_path} ({len(result.models.objects)} objects)")
    if preview is not None:
        out.print(f"wrote {preview}")
