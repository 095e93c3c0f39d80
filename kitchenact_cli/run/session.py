"""One ``run`` of a batch: resources loaded once, each session analysed into its folder."""

from __future__ import annotations

import logging
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import cv2

from kitchenact_cli.calibration import load_calibration
from kitchenact_cli.config import AnalysisConfig, load_config
from kitchenact_cli.run.defaults import resolve_file
from kitchenact_cli.errors import CalibrationError, ConfigError, ModelError, SourceError
from kitchenact_cli.run.pipeline import Resources, analyse
from kitchenact_cli.activity.recipes import load_recipes, unknown_objects
from kitchenact_cli.vision.recognition import HistogramRecogniser
from kitchenact_cli.outputs.results import make_dirs, read_jsonl, read_yaml
from kitchenact_cli.sources import SourceOptions, open_source

log = logging.getLogger("kitchenact")


@dataclass(frozen=True, slots=True)
class RunOptions:
    """What ``kitchenact run`` was asked (plain values, so it crosses process borders)."""

    calib: Path | None = None
    models: Path | None = None
    recipes: Path | None = None
    config: Path | None = None
    topic: str | None = None
    depth_topic: str | None = None
    fps: float | None = None
    start: float | None = None
    end: float | None = None
    background: Path | None = None
    method: str | None = None
    truth: Path | None = None
    video: bool = False
    heights: Path | None = None
    functional_model: Path | None = None
    mcap: bool = False
    # decode on a reader thread while analysing; off when every core runs a session
    read_ahead: bool = True

    def source_options(self) -> SourceOptions:
        """The reading options of each session."""
        return SourceOptions(
            topic=self.topic, depth_topic=self.depth_topic, fps=self.fps,
            start=self.start, end=self.end,
        )


_cache: dict[RunOptions, Resources] = {}


def load_resources(options: RunOptions) -> Resources:
    """Config, calibration, models, recipes and background, loaded once per process.

    Raises:
        ConfigError, CalibrationError, ModelError: a file is missing or bad.
    """
    if options in _cache:
        return _cache[options]
    config: AnalysisConfig = load_config(options.config)
    if options.method is not None:
        config = replace(config, recognition=replace(config.recognition, method=options.method))
    calib_path = resolve_file("calib", options.calib)
    if calib_path is None:
        raise CalibrationError(
            "no calibration: pass --calib FILE or make calib/camera.yaml with kitchenact calibrate"
        )
    calibration = load_calibration(calib_path)
    if calibration.homography is None:
        raise CalibrationError(
            f"{calib_path}: the calibration has no counter plane; "
            "run kitchenact calibrate with --table IMG"
        )
    models_path = resolve_file("models", options.models)
    if models_path is None:
        raise ModelError(
            "no object models: pass --models FILE or make models/objects.yaml with "
            "kitchenact enroll"
        )
    recogniser = HistogramRecogniser(models_path, config.recognition, config.histogram)
    recipes = load_recipes(options.recipes)
    for recipe, missing in unknown_objects(recipes, recogniser.labels).items():
        log.warning("recipe %s names objects no model knows: %s", recipe, ", ".join(missing))
    background = None
    if options.background is not None:
        background = cv2.imread(str(options.background), cv2.IMREAD_COLOR)
        if background is None:
            raise ConfigError(f"{options.background}: cannot read this image as --background")
    heights = load_heights(options.heights, models_path, {
        label: obj.height_mm for label, obj in recogniser.models.objects.items()
        if obj.height_mm is not None})
    functional = None
    if options.functional_model is not None:  # scikit-learn loads only for this model
        from kitchenact_cli.functional.classify import FunctionalModel

        functional = FunctionalModel.load(options.functional_model)
    resources = Resources(
        config=config, recogniser=recogniser, recipes=recipes, calibration=calibration,
        heights_mm=heights, background=background, functional_model=functional,
    )
    _cache[options] = resources
    return resources


def load_heights(given: Path | None, models_path: Path,
                 measured: dict[str, float] | None = None) -> dict[str, float]:
    """Object heights (mm) by label: ``given``, else ``heights.yaml`` next to the models,
    over those ``measured`` at enrollment (the model file's ``height_mm``).

    Raises:
        ConfigError: the file is not a mapping of labels to non-negative numbers.
    """
    path = given if given is not None else models_path.parent / "heights.yaml"
    if not path.is_file():
        if given is not None:
            raise ConfigError(f"{path}: heights file not found")
        if measured:
            return dict(measured)
        log.warning(
            "no heights.yaml beside %s: without depth, tall objects are placed where their "
            "visible top is (tens of mm off); give --heights (label: mm)", models_path)
        return {}
    data = read_yaml(path, "heights file")
    if data is None:
        return dict(measured or {})
    bad = [k for k, v in (data.items() if isinstance(data, dict) else [])
           if isinstance(v, bool) or not isinstance(v, int | float) or v < 0]
    if not isinstance(data, dict) or bad:
        raise ConfigError(
            f"{path}: expected 'label: height in mm' lines with numbers >= 0"
            + (f"; check {bad[0]!r}" if bad else "")
        )
    return {**(measured or {}), **{str(k): float(v) for k, v in data.items()}}


def session_dirs(sessions: Sequence[Path], out_dir: Path) -> list[tuple[Path, Path]]:
    """Each session with its result folder: ``out_dir/<stem>``; ``<stem>_<suffix>`` where
    two sessions of the batch share a stem (``coffee.mp4`` and ``coffee.mcap``)."""
    stems = Counter(p.stem for p in sessions)
    pairs = []
    for path in sessions:
        name = path.stem if stems[path.stem] == 1 else f"{path.stem}_{path.suffix.lstrip('.')}"
        pairs.append((path, out_dir / name))
    return pairs


def is_complete(session: Path, out_dir: Path) -> bool:
    """Whether ``out_dir`` holds the finished results of ``session`` (for ``--resume``).

    ``activities.json`` is written atomically once a session's analysis is done, so its
    presence, newer than the recording, means an earlier run finished this session; a
    session cut short leaves none (its JSONL files are redone).
    """
    done = out_dir / "activities.json"
    try:
        return done.stat().st_mtime >= session.stat().st_mtime
    except OSError:  # no results yet (or the recording is gone: let the run say so)
        return False


def run_session(
    path: Path,
    out_dir: Path,
    resources: Resources,
    options: RunOptions,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Analyse one recording into ``out_dir``; a summary for the batch table.

    Raises:
        SourceError: the recording cannot be read.
        OutputError: a result file cannot be written (full disk...).
    """
    source = open_source(path, options.source_options())
    info = source.info()
    size = (info.width, info.height)
    if tuple(resources.calibration.size) != size:
        raise SourceError(
            f"{path}: frames are {size[0]}x{size[1]} but the calibration is for "
            f"{resources.calibration.size[0]}x{resources.calibration.size[1]}; "
            "calibrate this camera or pass --calib"
        )
    make_dirs(out_dir)
    started = time.perf_counter()
    report = analyse(
        source, resources, out_dir,
        progress=None if progress is None else (lambda done: progress(done, info.frames)),
        video=options.video,
        mcap=options.mcap,
        read_ahead=options.read_ahead,
    )
    truth_segments = _truth_segments(options.truth, path)
    from kitchenact_cli.outputs.plot import plot_activity  # matplotlib: only to draw

    plot_activity(
        read_jsonl(out_dir / "frames.jsonl"),
        [e.to_record() for e in report.episodes],
        out_dir / "activity.png",
        title=path.name,
        truth_segments=truth_segments,
    )
    seconds = time.perf_counter() - started
    return {
        "session": report.session,
        "out_dir": str(out_dir),
        "frames": report.frames,
        "fps": report.fps,
        "states": report.states,
        "episodes": len(report.episodes),
        "activities": [e.activity for e in report.episodes if e.activity],
        "objects": len({o.id for o in report.objects if o.action.value != "REMOVE"}),
        "speed": report.frames / seconds if seconds > 0 else 0.0,
    }


def _truth_segments(truth: Path | None, session: Path) -> list[tuple[float, float, str]]:
    if truth is None:
        return []
    from kitchenact_cli.synth.truth import load_truth  # only with --truth

    file = truth / f"{session.stem}.truth.yaml" if truth.is_dir() else truth
    if not file.is_file():
        log.warning("%s: no truth file %s; plotting without true segments", session, file)
        return []
    return [(s.start_t, s.end_t, s.label) for s in load_truth(file).segments]
