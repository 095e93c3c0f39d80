"""The whole analysis of one session: frames in, per-frame and per-episode results out.

Per frame: motion, and on moving frames the lifted test. On each new static state: the
state analysis (kitchenact_cli/state: segment -> the rules of the previous state ->
recognise, split, join -> position -> object actions). Per frame again: activity scores.
Results are written as they are produced (``frames.jsonl`` and ``events.jsonl`` line by
line, the rest atomically at the end), so an interrupted run keeps what it finished.
"""

from __future__ import annotations

import logging
import time
from collections import Counter, defaultdict
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from kitchenact_cli.activity.recipes import Recipe
from kitchenact_cli.activity.scoring import ActivityScorer, Episode
from kitchenact_cli.calibration import CameraCalibration
from kitchenact_cli.config import AnalysisConfig
from kitchenact_cli.errors import SourceError
from kitchenact_cli.functional.interaction import InteractionRecorder
from kitchenact_cli.outputs.results import JsonlWriter, write_json_atomic
from kitchenact_cli.records import Frame, SourceInfo
from kitchenact_cli.run.ahead import frames_ahead, unreduced
from kitchenact_cli.sources.base import FrameSource
from kitchenact_cli.sources.prefetch import DEPTH, ReadAhead, drained, prefetched
from kitchenact_cli.state.actions import ObjectState, ObjectTracker
from kitchenact_cli.state.lift import LiftDetector
from kitchenact_cli.state.memory import StateMemory
from kitchenact_cli.state.stage import StateResult, analyse_state, check_steps
from kitchenact_cli.state.steps import StateTools
from kitchenact_cli.vision.levels import changes_levels, counter_grid, level_offsets
from kitchenact_cli.vision.motion import MotionDetector, ReducedFrame
from kitchenact_cli.vision.recognise import HistogramRecogniser
from kitchenact_cli.vision.segment import Segmenter

if TYPE_CHECKING:  # scikit-learn loads only with a functional model
    from kitchenact_cli.functional.classify import FunctionalModel
    from kitchenact_cli.outputs.annotate import Annotator
    from kitchenact_cli.outputs.results_mcap import ResultsMcap

log = logging.getLogger("kitchenact")

# per frame, per moving frame tested for lifted objects (every other), per analysed state
STAGES = ("read", "motion", "lifted", "segment", "recognise", "position", "actions", "activity")


@dataclass(frozen=True, slots=True)
class Resources:
    """What a session is analysed with, loaded once for a batch.

    Attributes:
        config: every setting.
        recogniser: the enrolled object models.
        recipes: the activities to score.
        calibration: the camera and the counter (positions in mm).
        heights_mm: object heights for the footprint estimate, by label.
        background: the empty counter, BGR, instead of the session's first frames.
        functional_model: classifies the objects' interaction strings (objects.json).
    """

    config: AnalysisConfig
    recogniser: HistogramRecogniser
    recipes: Sequence[Recipe]
    calibration: CameraCalibration
    heights_mm: dict[str, float] = field(default_factory=dict)
    background: npt.NDArray[np.uint8] | None = None
    functional_model: FunctionalModel | None = None


@dataclass(frozen=True, slots=True)
class SessionReport:
    """What a finished session produced."""

    session: str
    out_dir: Path
    fps: float
    frames: int
    states: int
    episodes: tuple[Episode, ...]
    objects: tuple[ObjectState, ...]
    timing_ms: dict[str, float]
    truncated: bool = False


class _Timer:
    def __init__(self) -> None:
        self.total: dict[str, float] = defaultdict(float)
        self.count: dict[str, int] = defaultdict(int)

    def add(self, stage: str, seconds: float) -> None:
        self.total[stage] += seconds
        self.count[stage] += 1

    def means_ms(self) -> dict[str, float]:
        return {
            stage: round(1000.0 * self.total[stage] / self.count[stage], 3)
            for stage in STAGES
            if self.count[stage]
        }


class SessionAnalyser:
    """The stages of one session, fed frame by frame (bounded memory)."""

    def __init__(self, resources: Resources, fps: float) -> None:
        self.resources = resources
        cfg = resources.config
        check_steps(cfg.state.steps)
        self.motion = MotionDetector(cfg.motion)
        self.tools = StateTools.build(cfg, resources.recogniser, resources.calibration,
                                      resources.background, resources.heights_mm)
        self.memory = StateMemory(cfg.actions)
        self.lift = LiftDetector(cfg, resources.calibration)
        self.static_confirm = cfg.motion.static_window / fps
        self.scorer = ActivityScorer(resources.recipes, cfg.activity, fps, self.static_confirm)
        self.timer = _Timer()
        self.interaction = InteractionRecorder(
            resources.calibration, resources.heights_mm, cfg.functional
        )
        self._present: dict[str, tuple[str, float, float]] = {}
        self.states = 0
        self.dismissed: Counter[str] = Counter()  # still scenes dismissed, by step
        self.last_state: StateResult | None = None  # the last analysed state (its timings)
        self._pending_first = resources.background is None
        # a recording's depth may come at a lower rate than its colour: a state's first
        # frame without depth waits (while the scene stays still) for the next depth image
        self._depth_seen = False
        self._held: Frame | None = None
        self._levels_note: tuple[int, str] | None = None  # what finish says of the levels
        if not self._pending_first:
            self._match_levels()

    def _match_levels(self) -> None:
        """The offsets that bring the session's levels to the enrollment's, from the empty
        counter seen by both (:mod:`kitchenact_cli.vision.levels`)."""
        enrolled = self.resources.recogniser.models.counter
        reference = self.segmenter.reference
        if enrolled is None or reference is None:
            return
        height, width = reference.shape[:2]
        if (width, height) != enrolled.size:
            self._levels_note = (
                logging.INFO, f"its frames are {width}x{height} px, the enrollment's "
                f"background.* {enrolled.size[0]}x{enrolled.size[1]}: another view of the "
                "counter, so its levels are not matched to the enrollment's")
            return
        limit = self.resources.config.recognition.level_offset_max
        offsets = level_offsets(counter_grid(reference, *enrolled.means.shape[:2]),
                                enrolled.means, limit)
        if offsets is None:
            self._levels_note = (
                logging.WARNING, f"its empty counter differs from the enrollment's background.* "
                f"by more than {limit:g} grey levels (recognition.level_offset_max): colours are "
                "compared as they are; enroll again in this light if objects go unknown")
            return
        if changes_levels(offsets):
            self._levels_note = (logging.INFO, "colours brought to the enrollment's levels: "
                                 + " ".join(f"{v:+.1f}" for v in offsets) + " (B G R)")
            self.tools = replace(self.tools, levels=offsets)

    @property
    def segmenter(self) -> Segmenter:
        """The session's segmenter (its reference of the empty counter)."""
        return self.tools.segmenter

    @property
    def tracker(self) -> ObjectTracker:
        """The session's objects, their ids and actions."""
        return self.memory.tracker

    def feed(
        self, frame: Frame, reduced: ReducedFrame | None = None
    ) -> tuple[dict[str, object], dict[str, object] | None]:
        """Analyse one frame: its ``frames.jsonl`` record and, at a new static state, its
        ``events.jsonl`` record. ``reduced``: the motion detector's
        :meth:`~MotionDetector.prepare` of the frame, when the reader did it.
        """
        clock = time.perf_counter()
        update = self.motion.update(frame.bgr, reduced)
        self.timer.add("motion", time.perf_counter() - clock)
        self._depth_seen = self._depth_seen or frame.depth is not None
        event = self._held_state(frame, update.moving)
        analyse = update.became_static
        if update.became_static:
            self.memory.movement_covered(self.motion.covered_sides())
        if self._pending_first:
            # the reference of the empty counter: the first static frames of the session
            if not update.moving and not self.segmenter.ready:
                self.segmenter.learn(frame.bgr)
                analyse = self.segmenter.ready
            else:
                analyse = analyse and self.segmenter.ready
            if self.segmenter.ready:
                self._pending_first = False
                self._match_levels()
        if update.moving and self.memory.regions and frame.index % 2 == 0:
            clock = time.perf_counter()
            reference = self.segmenter.reference
            assert reference is not None
            self.lift.check(frame.bgr, frame.hands, self.memory, reference)
            self.timer.add("lifted", time.perf_counter() - clock)
        if analyse and self.segmenter.ready and not update.moving:
            if (frame.depth is None and self._depth_seen
                    and self.resources.config.position.depth_wait_s > 0):
                self._held = frame
            else:
                event = self._analyse_state(frame)
        self.interaction.update(
            frame, self._present, self.memory.lifted if update.moving else (), update.moving
        )
        if event is not None:
            self._present = self.tracker.present()
        clock = time.perf_counter()
        score = self.scorer.update(frame.index, frame.t, update.moving, event)
        self.timer.add("activity", time.perf_counter() - clock)
        return score.to_record(), event

    def _held_state(self, frame: Frame, moving: bool) -> dict[str, object] | None:
        """The held state's event, analysed with this frame's depth when it has some and
        the scene is still; without depth once it moves or ``position.depth_wait_s`` has
        passed; ``None`` while it keeps waiting (or nothing is held)."""
        held = self._held
        if held is None:
            return None
        if not moving and frame.depth is not None:
            self._held = None
            return self._analyse_state(replace(held, depth=frame.depth))
        if moving or frame.t - held.t > self.resources.config.position.depth_wait_s:
            self._held = None
            return self._analyse_state(held)
        return None

    def flush(self) -> dict[str, object] | None:
        """At the end of the recording: the event of a state still waiting for depth."""
        held, self._held = self._held, None
        return self._analyse_state(held) if held is not None else None

    def _analyse_state(self, frame: Frame) -> dict[str, object] | None:
        result = self.last_state = analyse_state(frame, self.memory, self.tools,
                                                 self.resources.config)
        for stage, seconds in result.seconds.items():
            self.timer.add(stage, seconds)
        if result.event is not None:
            self.states += 1
        elif result.dismissed_by is not None:
            self.dismissed[result.dismissed_by] += 1
            log.debug("%.2f s: the still scene is dismissed by the %s step", frame.t,
                      result.dismissed_by)
        return result.event

    def last_masks(self) -> dict[str, npt.NDArray[np.bool_]]:
        """Full-frame masks of the last analysed state's objects, by id."""
        return {object_id: r.mask for object_id, r in self.memory.regions.items()}

    def finish(self, session: str) -> tuple[Episode, ...]:
        """Close the last episode; say how its levels were matched and how many still
        scenes were dismissed, by step."""
        if self._levels_note is not None:
            log.log(self._levels_note[0], "%s: %s", session, self._levels_note[1])
        if self.dismissed:
            log.info("%s: %d still scenes analysed, %d dismissed as no static state (%s; "
                     "docs/steps.md says what each step looks for, -v lists them)", session,
                     self.states, sum(self.dismissed.values()),
                     ", ".join(f"{step} {n}" for step, n in self.dismissed.most_common()))
        return self.scorer.finish()


def _optional_outputs(out_dir: Path, info: SourceInfo, resources: Resources, video: bool,
                      mcap: bool) -> tuple[Annotator | None, ResultsMcap | None]:
    """The writers of ``annotated.mp4`` and ``results.mcap`` that were asked for.

    PyAV, the mcap writer and scipy's rotations are imported only for the files they write.
    """
    recipes = [r.name for r in resources.recipes]
    size = (info.width, info.height)
    annotator = results_mcap = None
    if video:
        from kitchenact_cli.outputs.annotate import Annotator

        annotator = Annotator(out_dir / "annotated.mp4", info.fps, size, recipes)
    if mcap:
        from kitchenact_cli.outputs.results_mcap import ResultsMcap

        results_mcap = ResultsMcap(out_dir / "results.mcap", size, resources.calibration, recipes)
    return annotator, results_mcap


def analyse(
    source: FrameSource,
    resources: Resources,
    out_dir: Path,
    progress: Callable[[int], None] | None = None,
    video: bool = False,
    mcap: bool = False,
    read_ahead: bool = True,
    info: SourceInfo | None = None,
    ahead: ReadAhead[tuple[Frame, object]] | None = None,
) -> SessionReport:
    """Run one session through the pipeline and write its results into ``out_dir``.

    Args:
        source: the opened recording.
        resources: models, recipes, calibration, config.
        out_dir: the session's result folder (created).
        progress: called with the number of frames done, now and then.
        video: also write ``annotated.mp4`` (objects and scores drawn on every frame).
        mcap: also write ``results.mcap`` (images, annotations, scores for Foxglove).
        read_ahead: decode the next frames on a reader thread while this one is analysed
            (False: on this thread, one after the other; the same results).
        info: the source's :meth:`~FrameSource.info`, when known already.
        ahead: the source's frames read ahead already
            (:class:`~kitchenact_cli.run.ahead.OpenedAhead`), instead of reading them here.

    Raises:
        SourceError: the recording holds no frame at all.
    """
    info = source.info() if info is None else info
    out_dir.mkdir(parents=True, exist_ok=True)
    analyser = SessionAnalyser(resources, info.fps)
    annotator, results_mcap = _optional_outputs(out_dir, info, resources, video, mcap)
    frames = 0
    read_clock = time.perf_counter()
    try:
        with JsonlWriter(out_dir / "frames.jsonl") as frame_lines, JsonlWriter(
            out_dir / "events.jsonl"
        ) as event_lines:
            stream = motion_taken(ahead, analyser.motion) if ahead is not None else \
                motion_stream(source.frames(), analyser.motion, read_ahead, frames_ahead(info))
            for frame, reduced in stream:
                analyser.timer.add("read", time.perf_counter() - read_clock)
                record, event = analyser.feed(frame, reduced)
                frame_lines.write(record)
                if event is not None:
                    event_lines.write(event)
                if annotator is not None:
                    if event is not None:
                        annotator.state(event, analyser.last_masks())
                    annotator.frame(frame.bgr, record)
                if results_mcap is not None:
                    results_mcap.frame(frame, record, event,
                                       analyser.last_masks() if event is not None else None)
                frames += 1
                if progress is not None and frames % 10 == 0:
                    progress(frames)
                read_clock = time.perf_counter()
            last = analyser.flush()
            if last is not None:
                event_lines.write(last)
    finally:
        # an interrupted run keeps a valid video and MCAP of what it did analyse
        if annotator is not None:
            annotator.close()
        if results_mcap is not None:
            results_mcap.close()
    if frames == 0:
        raise SourceError(
            f"{source.path}: the recording holds no colour frame (empty, or --start/--end "
            "outside it); check the file and the time range"
        )
    episodes = analyser.finish(out_dir.name)
    timing = analyser.timer.means_ms()
    report = SessionReport(
        session=out_dir.name,
        out_dir=out_dir,
        fps=info.fps,
        frames=frames,
        states=analyser.states,
        episodes=episodes,
        objects=tuple(analyser.tracker.objects),
        timing_ms=timing,
        truncated=frames < info.frames,
    )
    if analyser.interaction.hands_seen:
        write_json_atomic(out_dir / "objects.json",
                          objects_record(analyser.interaction, resources.functional_model))
    write_json_atomic(out_dir / "activities.json", run_activities_record(report, analyser))
    return report


def run_activities_record(
    report: SessionReport, analyser: SessionAnalyser
) -> dict[str, object]:
    """The session's activities.json (docs/formats.md)."""
    return {
        "session": report.session,
        "fps": round(report.fps, 6),  # a rate from stamps: 15.000000000084842 says 15
        "frames": report.frames,
        "episodes": [e.to_record() for e in report.episodes],
        "timing_ms": report.timing_ms,
        "static_confirm_s": round(analyser.static_confirm, 6),
        "still_scenes": still_scenes_record(analyser.states, analyser.dismissed),
    }


def still_scenes_record(analysed: int, dismissed: Mapping[str, int]) -> dict[str, object]:
    """activities.json's ``still_scenes``: how many were analysed as static states, and
    how many each step dismissed (most first)."""
    return {"analysed": analysed,
            "dismissed": [{"step": step, "count": count}
                          for step, count in Counter(dismissed).most_common()]}


def motion_stream(
    frames: Iterator[Frame], motion: MotionDetector, read_ahead: bool = True,
    depth: int = DEPTH,
) -> Iterator[tuple[Frame, ReducedFrame | None]]:
    """Each frame with its motion detector's reduced images (None: not made yet).

    :meth:`MotionDetector.update` makes what is missing. Read ahead (``depth`` frames at
    most), decoding the next frames overlaps the analysis of this one, and reducing a frame
    for the motion test goes to the reader while it is ahead, else to the analysis.
    """
    stream = unreduced(frames)
    if not read_ahead:
        return stream  # type: ignore[return-value]
    return prefetched(stream, depth, _preparer(motion))  # type: ignore[return-value]


def motion_taken(
    frames: ReadAhead[tuple[Frame, object]], motion: MotionDetector
) -> Iterator[tuple[Frame, ReducedFrame | None]]:
    """:func:`motion_stream` of frames read ahead already: the reader makes the motion
    images from now on."""
    frames.prepare = _preparer(motion)
    return drained(frames)  # type: ignore[return-value]


def _preparer(motion: MotionDetector) -> Callable[[tuple[Frame, object]], tuple[Frame, object]]:
    return lambda item: (item[0], motion.prepare(item[0].bgr))


def objects_record(
    interaction: InteractionRecorder, model: FunctionalModel | None
) -> dict[str, object]:
    """``objects.json``: each object's interaction string and, with a model, its class."""
    strings = interaction.strings()
    classes = model.predict([s for _, s in strings.values()]) if model is not None else []
    objects = []
    for k, (object_id, (label, string)) in enumerate(strings.items()):
        objects.append({
            "id": object_id, "label": label, "string": string,
            "functional_class": classes[k] if classes else None,
        })
    return {"objects": objects}
