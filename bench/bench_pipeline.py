"""End-to-end speed and memory of ``run`` against reading the same frames.

    python bench/bench_pipeline.py SESSION [--calib F --models F] [--repeat 10] [--rounds 3]

1. Speed: the time to only read and decode the session's frames (the same reader, on one
   thread), and the time of the whole pipeline on them (motion, states, activity, result
   files), in one run: the ratio is what the pipeline adds (goal <= 1.5x). The pipeline is
   timed twice: decoding on the analysis thread, one frame after the other (sequential),
   and decoding ahead on a reader thread (as ``run`` does), which overlaps the two on a
   second core. CPU seconds (all threads) beside: what the analysis costs whatever the
   machine's load; with a second core free the wall time nears the larger of the two.
   Beside them, the motion test alone (the detector the seed runs on every frame, fed
   the frames the way ``run`` does, reading ahead): the least any frame-by-frame analysis
   of the session adds to the decoding.
2. Memory: peak traced Python memory (tracemalloc) of the pipeline on the session once and
   on the session played ``--repeat`` times in a row (a longer session): bounded memory
   means the two peaks are close. Measured with decoding on the analysis thread: ahead,
   how many decoded frames wait in the queue when the peak comes depends on the timing
   (up to ``run.ahead.frames_ahead`` of them and the two in hand, printed as a bound beside).
   Beside it, the peak resident memory of the whole process (``run`` as a user starts it,
   reading ahead, in a process of its own) for the two lengths.
"""

from __future__ import annotations

import argparse
import itertools
import json
import resource
import subprocess
import sys
import tempfile
import time
import tracemalloc
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

from kitchenact_cli.vision.motion import MotionDetector
from kitchenact_cli.run.pipeline import Resources, analyse, motion_stream
from kitchenact_cli.records import Frame
from kitchenact_cli.run.session import RunOptions, load_resources
from kitchenact_cli.sources import open_source
from kitchenact_cli.run.ahead import frames_ahead


class Repeated:
    """A source played ``times`` times in a row, time running on."""

    def __init__(self, path: Path, times: int) -> None:
        self.path = path
        self.times = times
        self._info = open_source(path).info()

    def info(self):  # noqa: ANN201 - the SourceInfo of the longer session
        return replace(self._info, frames=self._info.frames * self.times,
                       duration=self._info.duration * self.times)

    def frames(self) -> Iterator[Frame]:
        period = self._info.frames / self._info.fps
        index = itertools.count()
        for loop in range(self.times):
            for frame in open_source(self.path).frames():
                yield replace(frame, index=next(index), t=frame.t + loop * period)


def motion_only(session: Path, resources: Resources) -> None:
    """The motion detector alone on every frame of the session, read ahead as in ``run``."""
    detector = MotionDetector(resources.config.motion)
    for frame, reduced in motion_stream(open_source(session).frames(), detector):
        detector.update(frame.bgr, reduced)


def timed(fn) -> tuple[float, float, float]:  # noqa: ANN001
    """Wall seconds, CPU seconds of every thread of the process and of this thread alone,
    of one call."""
    start, cpu, own = time.perf_counter(), time.process_time(), time.thread_time()
    fn()
    return (time.perf_counter() - start, time.process_time() - cpu,
            time.thread_time() - own)


def peak_resident_mib(args: argparse.Namespace, times: int) -> float:
    """Peak resident memory (MiB) of a process of its own that runs the pipeline on the
    session played ``times`` times, reading ahead."""
    command = [sys.executable, __file__, str(args.session), "--resident-only", str(times)]
    for name in ("calib", "models"):
        if getattr(args, name) is not None:
            command += [f"--{name}", str(getattr(args, name))]
    output = subprocess.run(command, check=True, capture_output=True, text=True).stdout
    return float(json.loads(output.splitlines()[-1])["peak_resident_mib"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("session", type=Path)
    parser.add_argument("--calib", type=Path, default=None)
    parser.add_argument("--models", type=Path, default=None)
    parser.add_argument("--repeat", type=int, default=10)
    parser.add_argument("--rounds", type=int, default=3, help="timed runs of each, the best kept")
    parser.add_argument("--resident-only", type=int, default=None, metavar="TIMES",
                        help=argparse.SUPPRESS)
    args = parser.parse_args()
    options = RunOptions(calib=args.calib, models=args.models)
    resources = load_resources(options)
    if args.resident_only is not None:
        with tempfile.TemporaryDirectory() as tmp:
            analyse(Repeated(args.session, args.resident_only), resources, Path(tmp) / "r")
        # ru_maxrss is in KiB on Linux
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(json.dumps({"peak_resident_mib": peak}))
        return
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        jobs = {
            "read and decode only": lambda: sum(1 for _ in open_source(args.session).frames()),
            "pipeline, sequential": lambda: analyse(open_source(args.session), resources,
                                                    out / "s", read_ahead=False),
            "pipeline, read ahead": lambda: analyse(open_source(args.session), resources,
                                                    out / "a"),
            "motion test only": lambda: motion_only(args.session, resources),
        }
        # the four in turn, the best of each: the machine's load drifts alike for all
        times: dict[str, list[tuple[float, float]]] = {name: [] for name in jobs}
        for _ in range(args.rounds):
            for name, job in jobs.items():
                times[name].append(timed(job))
        best = {name: min(runs) for name, runs in times.items()}
        read, sequential, full, motion = best.values()
        frames = open_source(args.session).info().frames
        print(f"{args.session}: {frames} frames")
        for name, (wall, cpu, _) in best.items():
            print(f"{name:<21}: {wall:7.2f} s  ({frames / wall:6.0f} frames/s)  "
                  f"{wall / read[0]:5.2f}x  CPU {cpu:6.2f} s  {cpu / read[1]:5.2f}x")
        print(f"ratio                : {full[0] / read[0]:7.2f}x (goal <= 1.5x; "
              f"sequential {sequential[0] / read[0]:.2f}x; the motion test alone, read "
              f"ahead, {motion[0] / read[0]:.2f}x)")
        # what the read-ahead run's wall time nears with a second core free: the busier of
        # the analysis thread and the rest (the reader, OpenCV's and the decoder's threads)
        analysis, rest = full[2], full[1] - full[2]
        print(f"read ahead, CPU by thread: analysis {analysis:.2f} s, reader and the rest "
              f"{rest:.2f} s; on two free cores about {max(analysis, rest) / read[1]:.2f}x "
              "the decoding's CPU time")
        report = analyse(open_source(args.session), resources, out / "t")
        print("per stage (mean ms):", ", ".join(f"{k} {v:.2f}" for k, v in
                                                report.timing_ms.items()))
        peaks = {}
        for times in (1, args.repeat):
            tracemalloc.start()
            analyse(Repeated(args.session, times), resources, out / f"m{times}",
                    read_ahead=False)
            peaks[times] = tracemalloc.get_traced_memory()[1] / 2**20
            tracemalloc.stop()
        source = open_source(args.session)
        frame = next(source.frames())
        queue_mib = (frames_ahead(source.info()) + 2) * frame.bgr.nbytes / 2**20
        print(f"peak traced memory: {peaks[1]:.1f} MiB for 1x, {peaks[args.repeat]:.1f} MiB "
              f"for {args.repeat}x the session ({peaks[args.repeat] / peaks[1]:.2f}x); "
              f"reading ahead adds up to {queue_mib:.1f} MiB of decoded frames")
    resident = {times: peak_resident_mib(args, times) for times in (1, args.repeat)}
    print(f"peak resident memory of the process: {resident[1]:.0f} MiB for 1x, "
          f"{resident[args.repeat]:.0f} MiB for {args.repeat}x "
          f"({resident[args.repeat] / resident[1]:.2f}x)")


if __name__ == "__main__":
    main()
