"""``kitchenact calibrate``: intrinsics from chessboard views, the counter plane, a preview."""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.table import Table

from kitchenact_cli.cli.common import finite, out, reports_errors, task_progress
from kitchenact_cli.errors import CalibrationError, SourceError
from kitchenact_cli.user_files import read_image

if TYPE_CHECKING:  # OpenCV and numpy load when the command runs, not with the CLI
    import numpy as np

    from kitchenact_cli.config import CalibrationConfig

    from kitchenact_cli import calibration as cal

log = logging.getLogger("kitchenact")


def _views_table(fit: cal.IntrinsicsFit, views: list[cal.View]) -> Table:
    table = Table(title="calibration views", title_justify="left")
    for column, justify in (("view", "left"), ("board", "left"), ("error px", "right")):
        table.add_column(column, justify=justify)  # type: ignore[arg-type]
    errors = dict(zip(fit.used, fit.per_view, strict=True))
    for view in views:
        if view.corners is None:
            table.add_row(Path(view.name).name, "[yellow]not found[/]", "-")
        elif view.name in errors:
            flag = " [yellow](outlier)[/]" if view.name in fit.outliers else ""
            table.add_row(Path(view.name).name, view.detector, f"{errors[view.name]:.3f}{flag}")
        else:
            table.add_row(Path(view.name).name, view.detector, "[yellow]dropped (outlier)[/]")
    K, d = fit.K, fit.dist
    table.caption = (
        f"RMS {fit.rms:.4f} px over {len(fit.used)} views covering {100 * fit.coverage:.0f}% "
        f"of the image; fx {K[0, 0]:.2f} fy {K[1, 1]:.2f} "
        f"cx {K[0, 2]:.2f} cy {K[1, 2]:.2f}; dist [{', '.join(f'{v:.5f}' for v in d)}]"
    )
    return table


def _plane_from_depth(path: Path, camera: cal.CameraCalibration, settings: Any) -> cal.TableFit:
    """The counter plane from the depth of a recording's first frames (``plane_frames``)."""
    from kitchenact_cli.calibration.depth_plane import table_from_depth
    from kitchenact_cli.sources import SourceOptions, open_source

    source = open_source(path, SourceOptions())
    depths = []
    for frame in source.frames():
        if frame.depth is not None:
            if frame.depth.shape[::-1] != tuple(camera.size):
                raise CalibrationError(
                    f"--plane-from-depth {path}: depth is {frame.depth.shape[1]}x"
                    f"{frame.depth.shape[0]}, the camera {camera.size[0]}x{camera.size[1]}")
            depths.append(frame.depth)
            if len(depths) >= settings.plane_frames:
                break
    if not depths:
        raise CalibrationError(
            f"--plane-from-depth {path}: no depth registered to the colour image in this "
            "recording (kitchenact info lists its topics); use --table or --points")
    return table_from_depth(depths, camera.K, camera.dist, settings)


def _table_table(fit: cal.TableFit, camera: cal.CameraCalibration) -> Table:
    import numpy as np

    table = Table(title=f"counter plane (from {fit.source})", title_justify="left")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    distance = float(np.linalg.norm(fit.tvec))
    height = float(camera.camera_to_counter(np.zeros((1, 3)))[0, 2])
    # a plane fitted to depth has no board to reproject
    table.add_row("pose reprojection RMS",
                  f"{fit.rms_px:.3f} px" if math.isfinite(fit.rms_px) else "- (no board)")
    table.add_row(
        "counter residual RMS / max",
        f"{fit.rms_mm:.3f} / {fit.residuals_mm[fit.inliers].max():.3f} mm",
    )
    table.add_row("points used", f"{int(fit.inliers.sum())} of {len(fit.inliers)}")
    if fit.boards > 1:
        table.add_row("table boards fitted together", str(fit.boards))
    table.add_row("camera to origin", f"{distance:.1f} mm")
    table.add_row("camera height above counter", f"{height:.1f} mm")
    return table


def _points_table(fit: cal.TableFit, mm: np.ndarray) -> Table:
    table = Table(title="points through the homography", title_justify="left")
    for column in ("#", "pixel", "mm", "residual mm", "inlier"):
        table.add_column(column, justify="right")
    for i, (px, xy, r, ok) in enumerate(
        zip(fit.corners, mm, fit.residuals_mm, fit.inliers, strict=True)
    ):
        table.add_row(
            str(i),
            f"{px[0]:.1f}, {px[1]:.1f}",
            f"{xy[0]:.1f}, {xy[1]:.1f}",
            f"{r:.2f}",
            "yes" if ok else "[yellow]no[/]",
        )
    return table


def _intrinsics(
    images: list[Path],
    board: cal.BoardSpec,
    calib: Path | None,
    *,
    every: int,
    detector: str,
    subpix_window: int,
    fix_aspect: bool,
    drop_outliers: bool,
    settings: CalibrationConfig,
    exclude: tuple[Path, ...] = (),
) -> tuple[cal.CameraCalibration, cal.IntrinsicsFit | None, list[cal.View], dict[str, Any]]:
    from kitchenact_cli import calibration as cal

    if not images:
        if calib is None:
            raise CalibrationError(
                "no calibration images: pass chessboard images, a folder or a video, or "
                "--calib FILE to reuse the intrinsics of an existing calibration"
            )
        camera = cal.load_calibration(calib)
        return camera, None, [], {**cal.calibration_section(calib), "intrinsics_from": str(calib)}
    if calib is not None:
        log.warning("--calib %s is not used: the intrinsics come from the images given", calib)
    with task_progress("looking for the board") as bar:
        task = bar.add_task("", total=None)
        views = cal.collect_views(
            images,
            board,
            every=every,
            detector=detector,
            window=subpix_window or None,
            exclude=exclude,
            progress=lambda name: bar.update(task, advance=1, description=Path(name).name),
            config=settings,
        )
    fit = cal.calibrate_intrinsics(
        views, board, fix_aspect=fix_aspect, drop_outliers=drop_outliers, config=settings
    )
    camera = cal.CameraCalibration(fit.K, fit.dist, fit.size)
    return camera, fit, views, fit.summary()


@reports_errors
def calibrate(
    images: Annotated[
        list[Path] | None,
        typer.Argument(
            help="Chessboard views: image files, folders of images, or a video/MCAP "
            "(every --every-th frame). May be left out with --calib."
        ),
    ] = None,
    board_text: Annotated[
        str, typer.Option("--board", help="Inner corners COLSxROWS (a 10x7-square board: 9x6).")
    ] = "9x6",
    square_mm: Annotated[float, typer.Option(help="Side of a square (mm).", min=0.001,
                                                  callback=finite)] = 25.0,
    table_images: Annotated[
        list[Path] | None,
        typer.Option(
            "--table",
            help="Image of the board lying flat on the counter; repeat with the board at "
            "other places on the same counter to fit the plane to all of them (the first "
            "defines the origin and axes).",
        ),
    ] = None,
    points: Annotated[
        Path | None,
        typer.Option(
            help="YAML of 4+ pixel/mm pairs on the counter ({pixel: \\[u, v], mm: \\[x, y]}); "
            "gives the counter plane without a board."
        ),
    ] = None,
    plane_from_depth: Annotated[
        Path | None,
        typer.Option(
            "--plane-from-depth",
            help="A recording with depth registered to the colour image (MCAP, bag): the "
            "counter plane fitted to the depth of its first frames (RANSAC), no board "
            "lying on the counter needed.",
        ),
    ] = None,
    calib: Annotated[
        Path | None,
        typer.Option(help="Existing calibration whose intrinsics to reuse (no images)."),
    ] = None,
    fix_aspect: Annotated[
        bool, typer.Option("--fix-aspect", help="Keep fx = fy (CALIB_FIX_ASPECT_RATIO).")
    ] = False,
    world_origin: Annotated[
        str | None,
        typer.Option(
            help="Move the counter origin: X,Y,YAW (mm, mm, degrees, in the board frame) or "
            "a YAML file with a 4x4 world_transform."
        ),
    ] = None,
    preview: Annotated[
        Path | None,
        typer.Option(help="Write the table image with the counter's mm grid and axes (PNG)."),
    ] = None,
    out_path: Annotated[
        Path, typer.Option("--out", "-o", help="Calibration file to write (ROS camera_info YAML).")
    ] = Path("calib/camera.yaml"),
    every: Annotated[
        int, typer.Option(help="Use every n-th frame of a video or recording.", min=1)
    ] = 10,
    detector: Annotated[
        str,
        typer.Option(
            help="Corner detector: auto (classic, sector-based where classic finds no "
            "board), classic, sb."
        ),
    ] = "auto",
    subpix_window: Annotated[
        int,
        typer.Option(
            help="cornerSubPix half-window (px); 0: 11 as OpenCV's sample, smaller on "
            "boards of small squares (half the corner spacing).",
            min=0,
        ),
    ] = 0,
    drop_outliers: Annotated[
        bool, typer.Option("--drop-outliers", help="Calibrate again without outlier views.")
    ] = False,
    ransac_mm: Annotated[
        float, typer.Option(help="RANSAC inlier threshold for --points (mm).", min=0.001,
                            callback=finite)
    ] = 5.0,
    camera_name: Annotated[str, typer.Option(help="camera_name in the file.")] = "camera",
    config: Annotated[
        Path | None,
        typer.Option(help="Config YAML whose calibration section sets the corner refinement, "
                          "the outlier test and the table planes' tolerances (see `config "
                          "show`)."),
    ] = None,
) -> None:
    """Calibrate the camera from chessboard views and find the counter plane.

    Corners by findChessboardCorners + cornerSubPix (findChessboardCornersSB where the
    first finds none), intrinsics by calibrateCamera. With --table, the board lying on
    the counter gives the pose (solvePnP) and the homography from undistorted pixels to
    counter mm, origin at the board's first inner corner (next to a black corner square),
    x along the first board dimension, z into the counter (solvePnP's board frame). With
    --points, pixel/mm pairs give it (findHomography, RANSAC); the intrinsics then come
    from the images or from --calib. Repeat --table with the board lying at other places
    of the counter (far side included): the plane is then fitted to all of them, which
    holds far counter points much better than one small board; the first image still
    defines the origin and axes.
    The file is a ROS camera_info YAML with calibration: and table: sections.

    Examples:
        kitchenact calibrate views/ --table views/table.png --preview preview.png

        kitchenact calibrate left*.jpg --fix-aspect --out left.yaml

        kitchenact calibrate session.mp4 --every 15 --table table.png

        kitchenact calibrate views/ --table views/table.png --table views/table_2.jpg

        kitchenact calibrate --calib calib/camera.yaml --points points.yaml --world-origin 100,50,90

    """
    import numpy as np

    from kitchenact_cli import calibration as cal

    if detector not in cal.DETECTORS:
        raise CalibrationError(f"--detector {detector!r}: choose one of {', '.join(cal.DETECTORS)}")
    tables = list(table_images or [])
    if sum((bool(tables), points is not None, plane_from_depth is not None)) > 1:
        raise CalibrationError(
            "--table, --points and --plane-from-depth each give the counter plane; pass one")
    board = cal.BoardSpec.parse(board_text, square_mm)
    from kitchenact_cli.config import load_config

    settings = load_config(config).calibration
    camera, fit, views, summary = _intrinsics(
        list(images or []),
        board,
        calib,
        every=every,
        detector=detector,
        subpix_window=subpix_window,
        fix_aspect=fix_aspect,
        drop_outliers=drop_outliers,
        settings=settings,
        # the table image is no calibration view, even inside a folder given as views
        exclude=tuple(tables),
    )
    camera = cal.CameraCalibration(camera.K, camera.dist, camera.size, camera_name=camera_name)
    if fit is not None:
        out.print(_views_table(fit, views))
        for name in fit.outliers:
            log.warning(
                "%s: reprojection error %.3f px is an outlier (median %.3f px)%s",
                name,
                fit.per_view[list(fit.used).index(name)] if name in fit.used else float("nan"),
                float(np.median(fit.per_view)),
                "; left out" if name in fit.dropped else "; --drop-outliers leaves it out",
            )
        if fit.coverage < settings.coverage_warn:
            log.warning(
                "the boards cover %.0f%% of the image; towards the uncovered edges and "
                "corners the lens model is extrapolated (add views with the board there)",
                100 * fit.coverage,
            )
        if fit.no_board:
            log.warning(
                "no board found in %d view(s): %s",
                len(fit.no_board),
                ", ".join(Path(n).name for n in fit.no_board),
            )

    table_fit: cal.TableFit | None = None
    table_bgr = None
    if tables:
        found = []
        for path in tables:
            image = np.asarray(read_image(path, "--table", SourceError), np.uint8)
            size = (image.shape[1], image.shape[0])
            if size != camera.size:
                raise CalibrationError(
                    f"--table {path} is {size[0]}x{size[1]}, the calibration "
                    f"{camera.size[0]}x{camera.size[1]}; use an image from the same camera mode"
                )
            corners, _ = cal.find_board(
                image, board, detector, window=subpix_window or None, config=settings
            )
            if corners is None:
                raise CalibrationError(
                    f"--table {path}: no {board.text} chessboard found; the whole board "
                    "must be visible, flat on the counter"
                )
            found.append(corners)
            table_bgr = image if table_bgr is None else table_bgr
        table_fit = cal.fit_table(
            found, board, camera.K, camera.dist, names=[f"--table {p}" for p in tables],
            config=settings,
        )
    elif points is not None:
        pixels, mm = cal.load_points(points)
        table_fit = cal.fit_points(
            pixels, mm, camera.K, camera.dist, ransac_mm=ransac_mm, where=str(points)
        )
    elif plane_from_depth is not None:
        table_fit = _plane_from_depth(plane_from_depth, camera, settings)
    world = cal.parse_world_origin(world_origin) if world_origin is not None else np.eye(4)
    if table_fit is not None:
        camera = cal.CameraCalibration(
            camera.K,
            camera.dist,
            camera.size,
            homography=table_fit.homography,
            world_transform=world,
            rvec=table_fit.rvec,
            tvec=table_fit.tvec,
            camera_name=camera_name,
        )
        out.print(_table_table(table_fit, camera))
        if table_fit.source == "points":
            out.print(_points_table(table_fit, cal.load_points(points)[1]))  # type: ignore[arg-type]
    elif world_origin is not None:
        raise CalibrationError(
            "--world-origin needs --table, --points or --plane-from-depth (a counter plane)")

    cal.save_calibration(
        out_path,
        camera,
        calibration=summary,
        table=table_fit.summary() if table_fit is not None else None,
    )
    out.print(f"wrote {out_path}")
    if preview is not None:
        if table_fit is None:
            raise CalibrationError("--preview needs --table or --points (a counter plane)")
        if table_bgr is None:
            raise CalibrationError("--preview draws on the table image; pass --table IMG")
        # the preview is drawn on the first table image: its own corners only
        image = cal.draw_preview(table_bgr, camera, corners=table_fit.corners[: board.count])
        cal.write_png(preview, image)
        out.print(f"wrote {preview}")
