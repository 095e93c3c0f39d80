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

from distributed import Client, LocalCluster  # noqa: E402

from kitchenact_cli.cluster import absolute_options, run_on_cluster  # noqa: E402
from kitchenact_cli.session import RunOptions, load_resources, session_dirs  # noqa: E402
from tests.scene import FULL, enroll, make_scene  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sessions", type=int, default=8)
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        names = [f"s{i}" for i in range(args.sessions)]
        scene = make_scene(root, sessions=[(name, FULL) for name in names])
        options = absolute_options(RunOptions(calib=scene["calib"], models=enroll(scene),
                                              recipes=scene["recipes"]))
        frames_per_session = None
        rows = []
        for workers in args.workers:
            targets = session_dirs([scene[n] for n in names], root / f"out_{workers}")
            with LocalCluster(n_workers=workers, processes=True, threads_per_worker=1,
                              dashboard_address=None) as cluster:
                with Client(cluster.scheduler_address) as client:
                    client.run(load_resources, options)  # models loaded before the clock
                start = time.perf_counter()
                results = list(run_on_cluster(cluster.scheduler_address, targets, options))
                seconds = time.perf_counter() - start
            failed = [error for _, summary, error in results if summary is None]
            if failed:
                raise SystemExit(f"{len(failed)} sessions failed: {failed[0]}")
            frames = sum(int(summary["frames"]) for _, summary, _ in results)
            frames_per_session = frames // len(results)
            rows.append((workers, seconds, len(results) / seconds, frames / seconds))
    print(f"{args.sessions} sessions of {frames_per_session} frames (320x240), "
          "LocalCluster processes, 1 thread per worker")
    print(f"{'workers':>8} {'seconds':>8} {'sessions/s':>11} {'frames/s':>9}")
    for workers, seconds, sessions_s, frames_s in rows:
        print(f"{workers:>8} {seconds:>8.2f} {sessions_s:>11.3f} {frames_s:>9.1f}")
    if len(rows) >= 2:
        print(f"throughput ratio {rows[-1][0]} vs {rows[0][0]} workers: "
              f"{rows[-1][2] / rows[0][2]:.2f}")


if __name__ == "__main__":
    main()
