"""Time the analysis of the static states of real sessions on the path ``run`` takes.

Each session is read and fed frame by frame to ``run.pipeline.SessionAnalyser`` -- the
object ``kitchenact run`` analyses a session with, with the same resources
(``run.session.load_resources``: calibration, models, recipes, config) -- on this thread
(no reader thread); every call of its ``_analyse_state`` (``state.stage.analyse_state``,
the steps of ``state.steps``) is timed, wall and CPU, with the time of each step
(``StateResult.step_seconds``). Each session is replayed ``--repeat`` times in one process
(the states are the same each time); a state's figure is its median over the replays,
beside the first replay's (what a ``run`` process pays, one-off imports included).

Printed: per state (session, frame, objects present, ms, CPU ms, the first replay's ms,
its slowest steps); over all states the median and max, and the same over the states with
five objects or more (also of each state's fastest replay, the figure other work on a
shared machine adds least to); per step its median, max and share of the states' time,
over all states and over the five-object ones, and which step dominates.

    PYTHONPATH=. python bench/bench_state.py [SESSION ...] [--repeat 5]
        [--calib calib/camera.yaml] [--models models/objects.yaml] [--recipes recipes]
        [--constructed 50] [--profile 25]

Sessions default to the committed samples coffee.mp4 and juice_cereal.mp4.
``--constructed N``: also the former figure, a snapshot built from the enrollment views
(five objects pasted apart on the empty counter, models enrolled in memory), analysed N
times as a first state and as a state after one like it. ``--profile N``: the N functions
that take most time inside the timed states (cProfile; the timings are then slower).
The thesis reports 252.9 ms for a whole state (its Table 5.2).
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import statistics
import time
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from kitchenact_cli.config import AnalysisConfig
from kitchenact_cli.records import Frame
from kitchenact_cli.run.pipeline import SessionAnalyser, motion_stream
from kitchenact_cli.run.session import RunOptions, load_resources
from kitchenact_cli.sources import open_source
from kitchenact_cli.state.memory import StateMemory
from kitchenact_cli.state.stage import analyse_state
from kitchenact_cli.state.steps import StateTools
from kitchenact_cli.vision.enroll import enroll, object_mask
from kitchenact_cli.vision.recognise import HistogramRecogniser

ROOT = Path(__file__).resolve().parents[1]
SESSIONS = ROOT / "sample_videos" / "sessions"
ENROLL = ROOT / "sample_videos" / "enroll"
OBJECTS = ("cereal", "milk", "coffee", "bowl", "juice")
OFFSETS = ((-200, -80), (-60, 120), (120, -100), (220, 100), (0, 0))
FIVE = 5


@dataclass(slots=True)
class StateTiming:
    """One static state of a session over the replays."""

    session: str
    frame: int
    objects: int
    dismissed_by: str | None
    wall: list[float] = field(default_factory=list)
    cpu: list[float] = field(default_factory=list)
    steps: dict[str, list[float]] = field(default_factory=lambda: defaultdict(list))

    @property
    def ms(self) -> float:
        return 1000 * statistics.median(self.wall)

    def step_ms(self, name: str) -> float:
        return 1000 * statistics.median(self.steps[name]) if name in self.steps else 0.0


class TimedAnalyser(SessionAnalyser):
    """``run``'s analyser, its states timed."""

    def __init__(self, *args, profile: cProfile.Profile | None = None, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.profile = profile
        self.timed: list[tuple[int, int, str | None, float, float, dict[str, float]]] = []

    def _analyse_state(self, frame: Frame) -> dict[str, object] | None:
        clock, used = time.perf_counter(), time.process_time()
        if self.profile is not None:
            self.profile.enable()
        event = super()._analyse_state(frame)
        if self.profile is not None:
            self.profile.disable()
        wall, cpu = time.perf_counter() - clock, time.process_time() - used
        result = self.last_state
        assert result is not None
        present = sum(1 for state in result.states if state.action.value != "REMOVE")
        self.timed.append((frame.index, present, result.dismissed_by, wall, cpu,
                           dict(result.step_seconds)))
        return event


def replay(path: Path, options: RunOptions, profile: cProfile.Profile | None):
    """The timed states of one pass over a session: (frame, objects, dismissed by, wall,
    cpu, steps)."""
    resources = load_resources(options)
    source = open_source(path, options.source_options())
    analyser = TimedAnalyser(resources, source.info().fps, profile=profile)
    for frame, reduced in motion_stream(source.frames(), analyser.motion, read_ahead=False):
        analyser.feed(frame, reduced)
    analyser.flush()
    return analyser.timed


def run_path(paths: list[Path], options: RunOptions, repeat: int,
             profile: cProfile.Profile | None) -> None:
    states: list[StateTiming] = []
    first_pass: list[float] = []
    for path in paths:
        passes = [replay(path, options, profile) for _ in range(repeat)]
        for k, (frame, objects, dismissed_by, *_rest) in enumerate(passes[0]):
            timing = StateTiming(path.name, frame, objects, dismissed_by)
            for timed in passes:
                *_, wall, cpu, steps = timed[k]
                timing.wall.append(wall)
                timing.cpu.append(cpu)
                for name, seconds in steps.items():
                    timing.steps[name].append(seconds)
            states.append(timing)
            first_pass.append(passes[0][k][3])
    names = list(dict.fromkeys(name for state in states for name in state.steps))
    print(f"states of {', '.join(p.name for p in paths)} on the path `run` takes "
          f"(median of {repeat} replays; ms)")
    print(f"  {'session':<18} {'frame':>5} {'obj':>3} {'ms':>7} {'CPU':>7} {'1st':>7}"
          "  slowest steps (obj -: dismissed, an arm over the counter)")
    for timing, first in zip(states, first_pass, strict=True):
        slowest = sorted(names, key=lambda n: -timing.step_ms(n))[:3]
        objects = "-" if timing.dismissed_by else str(timing.objects)
        print(f"  {timing.session:<18} {timing.frame:5d} {objects:>3} {timing.ms:7.2f}"
              f" {1000 * statistics.median(timing.cpu):7.2f} {1000 * first:7.2f}  "
              + ", ".join(f"{n} {timing.step_ms(n):.2f}" for n in slowest))
    five = [s for s in states if s.objects >= FIVE and not s.dismissed_by]
    for title, group in (("all states", states), (f"states with {FIVE}+ objects", five)):
        if not group:
            continue
        values = [s.ms for s in group]
        cpu = [1000 * statistics.median(s.cpu) for s in group]
        # each state's fastest replay: what other work on the machine adds least to
        best = [1000 * min(s.wall) for s in group]
        print(f"{title} ({len(group)}): median {statistics.median(values):.2f} ms, "
              f"max {max(values):.2f} ms, mean {statistics.mean(values):.2f} ms; CPU median "
              f"{statistics.median(cpu):.2f}, max {max(cpu):.2f} ms; fastest replays: median "
              f"{statistics.median(best):.2f}, max {max(best):.2f} ms")
    total = sum(s.ms for s in states)
    total_five = sum(s.ms for s in five) or 1.0
    print(f"  {'step':<22} {'median':>7} {'max':>7} {'share':>6}   {FIVE}+ objects: "
          f"{'median':>7} {'share':>6}")
    shares = {n: sum(s.step_ms(n) for s in states) for n in names}
    for name in sorted(names, key=lambda n: -shares[n]):
        values = [s.step_ms(name) for s in states]
        in_five = [s.step_ms(name) for s in five] or [0.0]
        print(f"  {name:<22} {statistics.median(values):7.2f} {max(values):7.2f}"
              f" {100 * shares[name] / total:5.1f}%   {'':12} {statistics.median(in_five):7.2f}"
              f" {100 * sum(in_five) / total_five:5.1f}%")
    top = max(names, key=lambda n: shares[n])
    print(f"dominant step: {top} ({100 * shares[top] / total:.0f}% of the states' time)")


def snapshot(config: AnalysisConfig) -> tuple[np.ndarray, np.ndarray]:
    background = cv2.imread(str(next(ENROLL.glob("background.*"))))
    image = background.copy()
    for label, (dx, dy) in zip(OBJECTS, OFFSETS, strict=True):
        view = cv2.imread(str(next((ENROLL / label).glob("view_1.*"))))
        mask = object_mask(view, background, config)
        ys, xs = np.nonzero(mask)
        ys2, xs2 = ys + dy, xs + dx
        inside = (ys2 >= 0) & (ys2 < image.shape[0]) & (xs2 >= 0) & (xs2 < image.shape[1])
        image[ys2[inside], xs2[inside]] = view[ys[inside], xs[inside]]
    return background, image


def constructed(calib: Path, n: int) -> None:
    """The five enrollment views pasted on the empty counter, as a first state and as a
    state after one like it."""
    from kitchenact_cli.calibration import load_calibration

    config = AnalysisConfig()
    calibration = load_calibration(calib)
    models = enroll(ENROLL, config, to_counter=calibration.pixels_to_counter).models
    recogniser = HistogramRecogniser(models, config.recognition, config.histogram)
    background, image = snapshot(config)
    # every object placed at 100 mm
    tools = StateTools.build(config, recogniser, calibration, background,
                             {label: 100.0 for label in recogniser.labels})
    frame = Frame(0, 0.0, 0, image)
    for title, fresh in (("a first state", True), ("a state after one like it", False)):
        memory = StateMemory(config.actions)
        analyse_state(frame, memory, tools, config)  # the state before, for the second
        walls, cpus = [], []
        for _ in range(n):
            if fresh:
                memory = StateMemory(config.actions)
            clock, used = time.perf_counter(), time.process_time()
            result = analyse_state(frame, memory, tools, config)
            walls.append(time.perf_counter() - clock)
            cpus.append(time.process_time() - used)
        print(f"constructed snapshot, {title}: {len(result.pieces)} regions, median "
              f"{1000 * statistics.median(walls):.2f} ms (CPU "
              f"{1000 * statistics.median(cpus):.2f})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sessions", nargs="*", type=Path,
                        default=[SESSIONS / "coffee.mp4", SESSIONS / "juice_cereal.mp4"])
    parser.add_argument("--repeat", type=int, default=5, help="Replays of each session.")
    parser.add_argument("--calib", type=Path, default=ROOT / "calib" / "camera.yaml")
    parser.add_argument("--models", type=Path, default=ROOT / "models" / "objects.yaml")
    parser.add_argument("--recipes", type=Path, default=ROOT / "recipes")
    parser.add_argument("--constructed", type=int, default=0, metavar="N",
                        help="Also time the constructed five-object snapshot N times.")
    parser.add_argument("--profile", type=int, default=0, metavar="N",
                        help="Print the N functions that take most time in the states.")
    args = parser.parse_args()
    profile = cProfile.Profile() if args.profile else None
    options = RunOptions(calib=args.calib, models=args.models, recipes=args.recipes,
                         read_ahead=False)
    run_path(args.sessions, options, max(1, args.repeat), profile)
    if args.constructed:
        constructed(args.calib, args.constructed)
    if profile is not None:
        pstats.Stats(profile).sort_stats("tottime").print_stats(args.profile)


if __name__ == "__main__":
    main()
