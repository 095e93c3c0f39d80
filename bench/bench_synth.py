"""Speed of ``kitchenact synth``: a session rendered and written, per stage and in total.

Run: ``python bench/bench_synth.py [--duration 60] [--fps 15] [--seed 1]``. Prints the
set-up time (kitchen, plan), the time per frame of rendering alone, and the wall time of
the whole session with mp4 + MCAP + truth written, against real time.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from kitchenact_cli.synth.scenario import plan_session
from kitchenact_cli.synth.scene import Kitchen
from kitchenact_cli.synth.session import SessionRenderer, write_session
from kitchenact_cli.synth.views import truth_frame


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--fps", type=float, default=15.0)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--scenario", default="coffee+juice")
    parser.add_argument("--depth-rate", type=float, default=5.0)
    args = parser.parse_args()

    t0 = time.perf_counter()
    kitchen = Kitchen(args.seed)
    truth_frame(kitchen)
    t1 = time.perf_counter()
    plan = plan_session(kitchen, args.scenario, args.seed, args.duration)
    t2 = time.perf_counter()
    renderer = SessionRenderer(kitchen, plan, args.fps, args.depth_rate)
    n = min(150, renderer.frames_total)
    step = max(renderer.frames_total // n, 1)
    for i in range(0, renderer.frames_total, step):
        renderer.frame(i)
    t3 = time.perf_counter()
    per_frame = (t3 - t2) / len(range(0, renderer.frames_total, step))
    renderer = SessionRenderer(kitchen, plan, args.fps, args.depth_rate)
    with tempfile.TemporaryDirectory() as tmp:
        t4 = time.perf_counter()
        c4 = time.process_time()
        paths = write_session(renderer, Path(tmp), "bench")
        t5 = time.perf_counter()
        c5 = time.process_time()
        sizes = {k: p.stat().st_size / 1e6 for k, p in paths.items()}
    total = (t1 - t0) + (t2 - t1) + (t5 - t4)
    print(f"scenario {args.scenario}, {args.duration:.0f} s at {args.fps:g} fps "
          f"({renderer.frames_total} frames), depth {args.depth_rate:g} Hz, seed {args.seed}")
    print(f"kitchen set-up (camera maps, counter, table view): {t1 - t0:6.2f} s")
    print(f"plan (script, placements, keyframes):              {t2 - t1:6.2f} s")
    print(f"render only, sampled frames (incl. static layers): {per_frame * 1000:6.1f} ms/frame")
    print(f"render + write mp4, MCAP (ros1), truth:            {t5 - t4:6.2f} s "
          f"({(t5 - t4) / renderer.frames_total * 1000:.1f} ms/frame)")
    print(f"total wall time:                                   {total:6.2f} s "
          f"= {total / args.duration:.2f} x real time (target: < 30 s for 60 s)")
    print(f"CPU time of render + write (one core, load-independent): {c5 - c4:6.2f} s "
          f"({(c5 - c4) / renderer.frames_total * 1000:.1f} ms/frame)")
    print(f"load average during the run: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print("sizes (MB): " + ", ".join(f"{k} {v:.1f}" for k, v in sizes.items()))


if __name__ == "__main__":
    main()
