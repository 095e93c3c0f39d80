"""Whole processes as a user waits for them, from the shell prompt back to the prompt.

Each case runs its commands in turns (A B A B ...), ``--repeat`` rounds, and prints per
command the median wall time, the median CPU time (user + system of the process and the
workers it waited for, from ``wait4``), the load average while it ran, and both as a ratio
to the case's first command (its floor):

- ``startup``: ``python -c "import typer, rich"`` | ``kitchenact --version`` | ``--help``;
- ``mcap``, ``mp4``: ``bench/decode_only.py`` of the session's colour frames |
  ``kitchenact run`` of it (calibration, models and recipes given, the plot drawn);
- ``reader``: ``bench/decode_only.py`` | kitchenact's reader alone (``open_source().frames()``);
- ``batch``: ``kitchenact run`` of ``--sessions`` copies of the mp4 with ``--jobs 1`` |
  ``--jobs 2`` (the ratio is then how many times faster 2 jobs are).

On a machine shared with other work the wall times are disturbed by whatever else runs;
CPU time is not (much), so read the CPU ratio there and the wall ratio on an idle machine.
Run from the repository root:

    python bench/bench_process.py                       # every case, 5 rounds
    python bench/bench_process.py startup mcap --repeat 9
    python bench/bench_process.py mcap --before ../base   # the code before, in the same turns
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SESSIONS = ROOT / "sample_videos" / "sessions"
PY = sys.executable
KITCHENACT = [PY, "-m", "kitchenact_cli"]
CASES = ("startup", "mcap", "mp4", "reader", "batch")
READER = (
    "import sys\nfrom kitchenact_cli.sources import open_source\n"
    "print(sum(1 for _ in open_source(__import__('pathlib').Path(sys.argv[1])).frames()))"
)


@dataclass
class Timing:
    name: str
    argv: list[str]
    code: Path = ROOT  # the checkout whose kitchenact_cli the command runs (from there)
    wall: list[float] = field(default_factory=list)
    cpu: list[float] = field(default_factory=list)
    load: list[float] = field(default_factory=list)


def run_once(timing: Timing) -> None:
    env = {**os.environ, "PYTHONPATH": str(timing.code)}
    started = time.perf_counter()
    process = subprocess.Popen(timing.argv, cwd=timing.code, env=env, stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE)
    stderr = process.stderr.read() if process.stderr else b""
    _, status, usage = os.wait4(process.pid, 0)
    timing.wall.append(time.perf_counter() - started)
    timing.cpu.append(usage.ru_utime + usage.ru_stime)
    timing.load.append(os.getloadavg()[0])
    process.returncode = os.waitstatus_to_exitcode(status)
    if process.returncode != 0:
        sys.exit(f"{timing.name} failed ({process.returncode}):\n{stderr.decode()[-2000:]}")


def run_inputs(out: Path) -> list[str]:
    return ["--calib", str(ROOT / "calib" / "camera.yaml"), "--models",
            str(ROOT / "models" / "objects.yaml"), "--recipes", str(ROOT / "recipes"),
            "--out", str(out)]


def case_commands(case: str, work: Path, sessions: int) -> list[Timing]:
    decode = [PY, str(ROOT / "bench" / "decode_only.py")]
    mcap, mp4 = SESSIONS / "coffee.mcap", SESSIONS / "coffee.mp4"
    if case == "startup":
        return [Timing("python -c 'import typer, rich'", [PY, "-c", "import typer, rich"]),
                Timing("kitchenact --version", [*KITCHENACT, "--version"]),
                Timing("kitchenact --help", [*KITCHENACT, "--help"])]
    if case in ("mcap", "mp4"):
        path = mcap if case == "mcap" else mp4
        return [Timing(f"decode_only {path.name}", [*decode, str(path)]),
                Timing(f"kitchenact run {path.name}",
                       [*KITCHENACT, "run", str(path), *run_inputs(work / case)])]
    if case == "reader":
        return [Timing(f"decode_only {mcap.name}", [*decode, str(mcap)]),
                Timing(f"open_source({mcap.name}).frames()", [PY, "-c", READER, str(mcap)])]
    if case == "batch":
        folder = work / "batch_in"
        folder.mkdir(exist_ok=True)
        copies = []
        for i in range(sessions):
            copy = folder / f"coffee_{i:02d}.mp4"
            if not copy.exists():  # a copy, not a link: run analyses a file named twice once
                shutil.copyfile(mp4, copy)
            copies.append(str(copy))
        return [Timing(f"run {sessions} sessions --jobs {jobs}",
                       [*KITCHENACT, "run", *copies, *run_inputs(work / f"batch{jobs}"),
                        "--jobs", str(jobs)]) for jobs in (1, 2)]
    raise ValueError(case)


def report(case: str, timings: list[Timing]) -> None:
    floor = timings[0]
    print(f"\n{case}  (medians of {len(floor.wall)} runs in turns; load: 1-min average)")
    print(f"  {'command':42} {'wall s':>7} {'CPU s':>7} {'wall x':>7} {'CPU x':>7} {'load':>5}")
    for t in timings:
        wall, cpu = statistics.median(t.wall), statistics.median(t.cpu)
        wall_x = wall / statistics.median(floor.wall)
        cpu_x = cpu / statistics.median(floor.cpu)
        print(f"  {t.name:42} {wall:7.3f} {cpu:7.3f} {wall_x:7.2f} {cpu_x:7.2f} "
              f"{statistics.median(t.load):5.1f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("cases", nargs="*", default=list(CASES), choices=[[], *CASES])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--sessions", type=int, default=10, help="Sessions of the batch.")
    parser.add_argument("--before", type=Path, help="Another checkout (the code before a "
                        "change): its kitchenact commands run in the same turns, marked.")
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="kitchenact_bench_"))
    try:
        for case in args.cases or CASES:
            timings = case_commands(case, work, args.sessions)
            if args.before is not None:
                # every kitchenact command again (a batch's floor, --jobs 1, is one of them)
                timings += [
                    Timing(f"{t.name} (before)", t.argv, args.before.resolve())
                    for t in timings if t.argv[:len(KITCHENACT)] == KITCHENACT
                ]
            for _ in range(args.repeat):
                for timing in timings:
                    run_once(timing)
            report(case, timings)
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
