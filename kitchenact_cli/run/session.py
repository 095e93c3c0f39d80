"""One ``run`` of a batch: resources loaded once, each session analysed into its folder."""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import logging
import math
import os
import shutil
import time
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

from kitchenact_cli.calibration import load_calibration
from kitchenact_cli.config import AnalysisConfig, load_config
from kitchenact_cli.run.defaults import resolve_file
from kitchenact_cli.errors import (
    CalibrationError,
    ConfigError,
    KitchenactError,
    ModelError,
    OutputError,
    SourceError,
)
from kitchenact_cli.run.pipeline import Resources, analyse
from kitchenact_cli.activity.recipes import load_recipes, resolve_recipes_dir, unknown_objects
from kitchenact_cli.vision.recognition import HistogramRecogniser
from kitchenact_cli.outputs.results import make_dirs, output_error, write_json_atomic
from kitchenact_cli.user_files import (
    display_name,
    forget_library_reports,
    quote,
    read_image,
    read_json,
    read_jsonl,
    read_yaml,
    shorten,
)
from kitchenact_cli.records import Frame, SourceInfo
from kitchenact_cli.run.ahead import OpenedAhead
from kitchenact_cli.sources import FrameSource, SourceOptions, open_source
from kitchenact_cli.sources.prefetch import ReadAhead

log = logging.getLogger("kitchenact")

# Written last into a session's folder: which recording and settings its results are of.
COMPLETE = "complete.json"
# Where a session's folder is written before it is moved into place (inside --out).
PARTIAL = ".partial"
# The lock file of a results folder (the process id of the run that holds it).
LOCK = ".lock"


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
    if recogniser.models.counter is None:
        log.info("%s holds no empty counter (enrolled before kitchenact kept one): a session's "
                 "levels are not matched to the enrollment's; enroll again to have them",
                 models_path)
    recipes = load_recipes(options.recipes)
    for recipe, missing in unknown_objects(recipes, recogniser.labels).items():
        log.warning("recipe %s names objects no model knows: %s", recipe, ", ".join(missing))
    background = None
    if options.background is not None:
        background = read_image(options.background, "--background", ConfigError)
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
           if isinstance(v, bool) or not isinstance(v, int | float)
           or not 0 <= v < math.inf]  # NaN fails this too
    if not isinstance(data, dict) or bad:
        raise ConfigError(
            f"{path}: expected 'label: height in mm' lines with numbers >= 0"
            + (f"; check {quote(bad[0])}" if bad else "")
        )
    if given is None and data:
        log.info("heights of %d objects from %s (over those measured at enrollment)",
                 len(data), path)
    return {**(measured or {}), **{str(k): float(v) for k, v in data.items()}}


def session_dirs(sessions: Sequence[Path], out_dir: Path) -> list[tuple[Path, Path]]:
    """Each session with its result folder, one folder per recording.

    ``out_dir/<stem>`` (the bytes of a name that is not UTF-8 escaped); ``<stem>_<suffix>``
    where two sessions of the batch share a stem (``coffee.mp4`` and ``coffee.mcap``);
    ``<stem>_<suffix>_2``, ``_3``... in the order given where they share both
    (``a/juice.mp4`` and ``b/juice.mp4``). The same recording named twice is analysed once.
    """
    unique: dict[Path, Path] = {}
    for path in sessions:
        key = path.resolve() if path.exists() else path
        if key in unique:
            log.warning("%s is named twice; analysed once", display_name(path))
            continue
        unique[key] = path
    paths = list(unique.values())
    # a name that is not UTF-8 gets its bytes escaped (bad\xffname): OpenCV's video writer
    # cannot take such a path (a segmentation fault), and no console can show it
    stems = Counter(display_name(p.stem) for p in paths)
    names: list[str] = []
    for path in paths:
        stem = display_name(path.stem)
        name = stem if stems[stem] == 1 else f"{stem}_{display_name(path.suffix.lstrip('.'))}"
        names.append(name)
    taken = Counter(names)
    seen: Counter[str] = Counter()
    pairs = []
    for path, name in zip(paths, names, strict=True):
        if taken[name] > 1:
            seen[name] += 1
            name = name if seen[name] == 1 else f"{name}_{seen[name]}"
        pairs.append((path, out_dir / name))
    return pairs


def settings_digest(options: RunOptions) -> str:
    """A digest of everything a session's results depend on besides the recording.

    The options and the content of every file they name (config, calibration, models,
    recipes, heights, background, functional model, truth).

    ``--resume`` keeps a session only when its results were made with the same digest.
    """
    digest = hashlib.sha256()
    files = {
        "calib": resolve_file("calib", options.calib),
        "models": resolve_file("models", options.models),
        "recipes": resolve_recipes_dir(options.recipes),
    }
    for name in sorted(f.name for f in fields(options)):
        if name == "read_ahead":  # how the frames are read, not what is made of them
            continue
        value = files.get(name, getattr(options, name))
        # a file counts by its content (the same file named relative or absolute is one)
        shown = "file" if isinstance(value, Path) else repr(value)
        digest.update(f"{name}={shown}\n".encode())
        if isinstance(value, Path):
            for file in sorted(value.iterdir()) if value.is_dir() else [value]:
                if file.is_file():
                    digest.update(hashlib.sha256(file.read_bytes()).digest())
    return digest.hexdigest()


def _recording_stamp(session: Path) -> dict[str, int]:
    """Size and modification time of a recording (a folder: of its newest file)."""
    stat = session.stat()
    if not session.is_dir():
        return {"size": stat.st_size, "mtime_ns": stat.st_mtime_ns}
    files = [p.stat() for p in session.iterdir() if p.is_file()]
    return {"size": sum(f.st_size for f in files),
            "mtime_ns": max([stat.st_mtime_ns, *(f.st_mtime_ns for f in files)])}


def is_complete(session: Path, out_dir: Path, settings: str | None = None) -> bool:
    """Whether ``out_dir`` holds the finished results of ``session`` (for ``--resume``).

    A session's folder is written aside and moved into place whole, with
    :data:`COMPLETE` written last; it counts as complete when that marker names this
    recording as it is now (size and modification time) and, given ``settings``, the
    same :func:`settings_digest`. A folder without the marker (cut short, or written by
    an older version) is redone.
    """
    marker = out_dir / COMPLETE
    try:
        done = read_json(marker, "completion marker")
        stamp = _recording_stamp(session)
    except (OSError, KitchenactError):  # no results yet (or the recording is gone)
        return False
    if not isinstance(done, dict) or done.get("recording") != stamp:
        return False
    return settings is None or done.get("settings") == settings


@contextlib.contextmanager
def lock_folder(out_dir: Path) -> Iterator[None]:
    """Hold ``out_dir`` for this run: a second run into it at once is refused.

    An advisory lock (``flock``) on ``out_dir/.lock``, let go when the run ends however
    it ends (the system drops it when the process dies).

    Raises:
        OutputError: another run holds the folder, or the lock file cannot be written.
    """
    path = out_dir / LOCK
    try:
        handle = path.open("a+")
    except OSError as exc:
        raise output_error(path, exc) from exc
    with handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.seek(0)
            holder = handle.read().strip() or "?"
            raise OutputError(
                f"{display_name(out_dir)}: another kitchenact run (process {shorten(holder, 12)})"
                " is writing into this folder; wait for it to end or pass another --out"
            ) from None
        handle.seek(0)
        handle.truncate()
        handle.write(f"{os.getpid()}\n")
        handle.flush()
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _staging(out_dir: Path) -> Path:
    """An empty folder to write ``out_dir``'s results in: ``<out>/.partial/<name>``.

    What an earlier run that failed left there is removed first.
    """
    staging = out_dir.parent / PARTIAL / out_dir.name
    if staging.exists():
        shutil.rmtree(staging)
    return make_dirs(staging)


def _publish(staging: Path, out_dir: Path) -> None:
    """Move a finished ``staging`` folder into place as ``out_dir``.

    An earlier folder of that name is replaced whole: nothing of it stays beside the new
    files.
    """
    old = staging.parent / f"{out_dir.name}.old"
    if old.exists():
        shutil.rmtree(old)
    try:
        if out_dir.exists():
            os.replace(out_dir, old)
        os.replace(staging, out_dir)
    except OSError as exc:
        raise output_error(out_dir, exc) from exc
    shutil.rmtree(old, ignore_errors=True)
    with contextlib.suppress(OSError):
        staging.parent.rmdir()  # .partial, when no other session failed


def run_session(
    path: Path,
    out_dir: Path,
    resources: Resources,
    options: RunOptions,
    progress: Callable[[int, int], None] | None = None,
    opened: OpenedAhead | None = None,
    analysed: Callable[[], None] | None = None,
) -> dict[str, Any]:
    """Analyse one recording into ``out_dir``; a summary for the batch table.

    ``opened``: the recording opened and read ahead already, used when it is this
    session's (path and reading options); ``analysed`` is called once the frames are
    analysed, before the plot is drawn (to open the next session meanwhile).

    Raises:
        SourceError: the recording cannot be read.
        OutputError: a result file cannot be written (full disk...).
    """
    ahead = None
    if opened is not None and opened.is_for(path, options.source_options()):
        source, info, ahead = opened.take()
    else:
        forget_library_reports(path)  # libjpeg's and ffmpeg's warnings, once per session
        source = open_source(path, options.source_options())
        info = source.info()
    try:
        return _analysed_session(path, out_dir, resources, options, progress, source, info,
                                 ahead, analysed)
    finally:
        if ahead is not None:  # stopped also when the session ends before its frames
            ahead.close()


def _analysed_session(
    path: Path, out_dir: Path, resources: Resources, options: RunOptions,
    progress: Callable[[int, int], None] | None, source: FrameSource, info: SourceInfo,
    ahead: ReadAhead[tuple[Frame, object]] | None, analysed: Callable[[], None] | None,
) -> dict[str, Any]:
    """:func:`run_session` once its recording is open."""
    size = (info.width, info.height)
    if tuple(resources.calibration.size) != size:
        raise SourceError(
            f"{path}: frames are {size[0]}x{size[1]} but the calibration is for "
            f"{resources.calibration.size[0]}x{resources.calibration.size[1]}; "
            "calibrate this camera or pass --calib"
        )
    background = resources.background
    if background is not None and background.shape[1::-1] != size:
        raise ConfigError(
            f"{display_name(options.background or '--background')}: the --background is "
            f"{background.shape[1]}x{background.shape[0]} but {display_name(path)}'s frames "
            f"are {size[0]}x{size[1]}; pass an image of the empty counter from this camera"
        )
    settings = settings_digest(options)
    final_dir, out_dir = out_dir, _staging(out_dir)
    started = time.perf_counter()
    report = analyse(
        source, resources, out_dir,
        progress=None if progress is None else (lambda done: progress(done, info.frames)),
        video=options.video,
        mcap=options.mcap,
        read_ahead=options.read_ahead,
        info=info,
        ahead=ahead,
    )
    if analysed is not None:
        analysed()
    truth_segments = _truth_segments(options.truth, path)
    from kitchenact_cli.outputs.plot import plot_activity  # matplotlib: only to draw

    plot_activity(
        read_jsonl(out_dir / "frames.jsonl"),
        [e.to_record() for e in report.episodes],
        out_dir / "activity.png",
        title=display_name(path.name),
        truth_segments=truth_segments,
    )
    write_json_atomic(out_dir / COMPLETE, {
        "recording": _recording_stamp(path), "settings": settings,
        "path": display_name(path.resolve()),
    })
    _publish(out_dir, final_dir)
    seconds = time.perf_counter() - started
    return {
        "session": report.session,
        "out_dir": str(final_dir),
        "frames": report.frames,
        "fps": report.fps,
        "states": report.states,
        "episodes": len(report.episodes),
        "activities": [e.activity for e in report.episodes if e.activity],
        "objects": len({o.id for o in report.objects if o.action.value != "REMOVE"}),
        "speed": report.frames / seconds if seconds > 0 else 0.0,
    }


def bug_line(path: Path, exc: BaseException) -> str:
    """The one line of a session that failed on a bug, not on its input.

    The batch goes on; the line says so and where to look.
    """
    return (f"{display_name(path)}: kitchenact failed on this session ({type(exc).__name__}: "
            f"{shorten(str(exc))}); this is a bug: run with --debug for the traceback and "
            "report it")


def _truth_segments(truth: Path | None, session: Path) -> list[tuple[float, float, str]]:
    if truth is None:
        return []
    from kitchenact_cli.synth.truth import load_truth  # only with --truth

    file = truth / f"{session.stem}.truth.yaml" if truth.is_dir() else truth
    if not file.is_file():
        log.warning("%s: no truth file %s; plotting without true segments", session, file)
        return []
    return [(s.start_t, s.end_t, s.label) for s in load_truth(file).segments]
