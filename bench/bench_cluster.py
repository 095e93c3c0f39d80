"""Throughput of `run --scheduler`: 8 generated sessions on a Dask LocalCluster of 1 and of
2 worker processes (one thread each), and the ratio, measured in one run.

    /work/venv/bin/python bench/bench_cluster.py [--sessions 8] [--workers 1 2]

Sessions are the tests' generated scene (tests/scene.py: 320x240, 15 fps, ~17 s each,
blocks carried by an arm). Each worker loads the models once before the clock starts, so
the figure is analysis throughput, not start-up.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import cv2  # noqa: E402
from distributed import Client, LocalCluster  # noqa: E402

from kitchenact_cli.run.cluster import absolute_options, run_on_cluster  # noqa: E402
from kitchenact_cli.run.session import RunOptions, load_resources, session_dirs  # noqa: E402
from tests.scene import FULL, enroll, make_scene  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sessions", type=int, default=8)
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--repeat", type=int, default=2,
                        help="rounds, in alternating order (1 2, 2 1, ...) so load drift cancels")
    parser.add_argument("--cv-threads", type=int, default=None,
                        help="cv2.setNumThreads on each worker (default: OpenCV's own)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        names = [f"s{i}" for i in range(args.sessions)]
        scene = make_scene(root, sessions=[(name, FULL) for name in names])
        options = absolute_options(RunOptions(calib=scene["calib"], models=enroll(scene),
                                              recipes=scene["recipes"]))
        frames_per_session = None
        times: dict[int, list[float]] = {w: [] for w in args.workers}
        frames = 0
        rounds = [args.workers if r % 2 == 0 else args.workers[::-1] for r in range(args.repeat)]
        for workers in (w for order in rounds for w in order):
            targets = session_dirs([scene[n] for n in names], root / f"out_{workers}")
            with LocalCluster(n_workers=workers, processes=True, threads_per_worker=1,
                              dashboard_address=None) as cluster:
                with Client(cluster.scheduler_address) as client:
                    client.run(load_resources, options)  # models loaded before the clock
                    if args.cv_threads is not None:
                        client.run(cv2.setNumThreads, args.cv_threads)
                start = time.perf_counter()
                results = list(run_on_cluster(cluster.scheduler_address, targets, options))
                seconds = time.perf_counter() - start
            failed = [error for _, summary, error in results if summary is None]
            if failed:
                raise SystemExit(f"{len(failed)} sessions failed: {failed[0]}")
            frames = sum(int(summary["frames"]) for _, summary, _ in results)
            frames_per_session = frames // len(results)
            times[workers].append(seconds)
    print(f"{args.sessions} sessions of {frames_per_session} frames (320x240), "
          f"LocalCluster processes, 1 thread per worker, best of {args.repeat}, "
          f"OpenCV threads per worker: {args.cv_threads or 'default'}")
    print(f"{'workers':>8} {'seconds':>8} {'sessions/s':>11} {'frames/s':>9}  all rounds (s)")
    best = {w: min(ts) for w, ts in times.items()}
    for workers, seconds in best.items():
        rounds_s = " ".join(f"{t:.2f}" for t in times[workers])
        print(f"{workers:>8} {seconds:>8.2f} {args.sessions / seconds:>11.3f} "
              f"{frames / seconds:>9.1f}  {rounds_s}")
    if len(best) >= 2:
        first, last = args.workers[0], args.workers[-1]
        print(f"throughput ratio {last} vs {first} workers: {best[first] / best[last]:.2f}")


if __name__ == "__main__":
    main()
