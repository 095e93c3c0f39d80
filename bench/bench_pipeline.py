"""End-to-end speed and memory of ``run`` against reading the same frames.

    python bench/bench_pipeline.py SESSION [--calib F --models F] [--repeat 10]

1. Speed: the time to only read and decode the session's frames, and the time of the whole
   pipeline on them (motion, states, activity, result files), in one run: the ratio is
   what the pipeline adds (goal <= 1.5x).
2. Memory: peak traced Python memory (tracemalloc) of the pipeline on the session once and
   on the session played ``--repeat`` times in a row (a longer session): bounded memory
   means the two peaks are close.
"""

from __future__ import annotations

import argparse
import itertools
import tempfile
import time
import tracemalloc
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

from kitchenact_cli.pipeline import analyse
from kitchenact_cli.records import Frame
from kitchenact_cli.session import RunOptions, load_resources
from kitchenact_cli.sources import open_source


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


def timed(fn) -> float:  # noqa: ANN001
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("session", type=Path)
    parser.add_argument("--calib", type=Path, default=None)
    parser.add_argument("--models", type=Path, default=None)
    parser.add_argument("--repeat", type=int, default=10)
    args = parser.parse_args()
    options = RunOptions(calib=args.calib, models=args.models)
    resources = load_resources(options)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        read = min(timed(lambda: sum(1 for _ in open_source(args.session).frames()))
                   for _ in range(2))
        full = min(timed(lambda: analyse(open_source(args.session), resources, out / "a"))
                   for _ in range(2))
        frames = open_source(args.session).info().frames
        print(f"{args.session}: {frames} frames")
        print(f"read and decode only : {read:7.2f} s  ({frames / read:6.0f} frames/s)")
        print(f"whole pipeline       : {full:7.2f} s  ({frames / full:6.0f} frames/s)")
        print(f"ratio                : {full / read:7.2f}x (goal <= 1.5x)")
        report = analyse(open_source(args.session), resources, out / "t")
        print("per stage (mean ms):", ", ".join(f"{k} {v:.2f}" for k, v in
                                                report.timing_ms.items()))
        peaks = {}
        for times in (1, args.repeat):
            tracemalloc.start()
            analyse(Repeated(args.session, times), resources, out / f"m{times}")
            peaks[times] = tracemalloc.get_traced_memory()[1] / 2**20
            tracemalloc.stop()
        print(f"peak traced memory: {peaks[1]:.1f} MiB for 1x, {peaks[args.repeat]:.1f} MiB "
              f"for {args.repeat}x the session ({peaks[args.repeat] / peaks[1]:.2f}x)")


if __name__ == "__main__":
    main()
