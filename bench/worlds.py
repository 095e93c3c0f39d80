"""The accuracy figures of the README's table, on rendered kitchens, in one command.

For each seed: render it with ``kitchenact synth`` (kept and reused under ``OUT/worlds``),
then calibrate, enroll and run its sessions as a user would, and pool the results with
``kitchenact evaluate``:

- ``--look second``: the README's flow (the board views and one table view, ``enroll``
  with no positions file, ``run`` with no heights file), mp4 and MCAP of every session;
  pooled over the seeds, one row per source;
- ``--look default``: the seeds' own flow (the five table views, ``enroll --positions``),
  the five mp4 sessions and the coffee MCAP; one row per seed, both sources pooled.

Renders as docs/untuned.md's *Commands*: ``--duration 20 --image-format jpg --jpeg-quality
40 --depth-rate 1 --mp4-kbps 170``, with ``--mcap-for coffee`` for the default look and
the second look's 121-123, synth's defaults for the second look's 141 and 142.

Every command runs from ``--code`` (a checkout; default this one), so the same seeds can
be scored by the code before a change and after it, each into its own ``OUT``:

    python bench/worlds.py /tmp/worlds --look second --seeds 101-106,121-123,141,142
    python bench/worlds.py /tmp/worlds --look default --seeds 7,12,25,33 --jobs 2
    python bench/worlds.py /tmp/before --look second --seeds 101 --code ../before \\
        --worlds /tmp/worlds/worlds

Prints one line per row (recognised, actions, median position error, distractors kept
unknown, the lowest per-label precision, isolated and continuous episodes, frame-wise
activity and in hindsight) and writes them to ``OUT/worlds.json``. A seed whose flow
fails is named with its log, and left out of the rows.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable
QUICK = ["--duration", "20", "--image-format", "jpg", "--jpeg-quality", "40",
         "--depth-rate", "1", "--mp4-kbps", "170"]


def render_options(look: str, seed: int) -> list[str]:
    """The ``synth all`` options each seed's figures were measured with."""
    if look == "default":
        return [*QUICK, "--mcap-for", "coffee"]
    if seed in (141, 142):
        return ["--look", "second"]
    extra = ["--mcap-for", "coffee"] if seed in (121, 122, 123) else []
    return ["--look", "second", *QUICK, *extra]


def seeds_of(text: str) -> list[int]:
    """``101-106,121`` -> [101, ..., 106, 121]."""
    seeds: list[int] = []
    for part in text.split(","):
        first, _, last = part.partition("-")
        seeds += list(range(int(first), int(last or first) + 1))
    return seeds


def run_kitchenact(code: Path, args: Sequence[str | Path], **options: Any
                   ) -> subprocess.CompletedProcess[str]:
    """``kitchenact ARGS`` with ``code``'s package, from there; raises on failure."""
    return subprocess.run([PY, "-m", "kitchenact_cli", *map(str, args)], cwd=code, check=True,
                          text=True, env={**os.environ, "PYTHONPATH": str(code)}, **options)


def kitchenact(code: Path, log: Path, *args: str | Path) -> None:
    """One command, its output appended to ``log``."""
    with log.open("a") as out:
        out.write("$ kitchenact " + " ".join(map(str, args)) + "\n")
        out.flush()
        run_kitchenact(code, args, stdout=out, stderr=subprocess.STDOUT)


def flow(look: str, seed: int, world: Path, out: Path, code: Path) -> Path:
    """Render (when missing), calibrate, enroll and run one seed; its results folder."""
    log = out / "log.txt"
    out.mkdir(parents=True, exist_ok=True)
    log.write_text("")
    if not (world / "sessions").is_dir():
        kitchenact(code, log, "synth", "all", world, "--seed", str(seed),
                   *render_options(look, seed))
    views = world / "calibration"
    tables = [views / "table.png"]
    if look == "default":
        tables += sorted(views.glob("table_*.jpg"))
    camera, models = out / "camera.yaml", out / "models" / "objects.yaml"
    kitchenact(code, log, "calibrate", views, "--board", "9x6", "--square-mm", "25",
               *[a for t in tables for a in ("--table", t)], "--out", camera)
    positions = ["--positions", world / "enroll" / "enroll_truth.yaml"] if look == "default" else []
    kitchenact(code, log, "enroll", world / "enroll", "--calib", camera, *positions,
               "--out", models)
    for source in ("mp4", "mcap"):
        kitchenact(code, log, "run", *sorted((world / "sessions").glob(f"*.{source}")),
                   "--calib", camera, "--models", models, "--out", out / source)
    return out


def pooled(name: str, folders: list[tuple[int, Path, Path]], out: Path, code: Path
           ) -> dict[str, Any]:
    """``evaluate`` over the sessions of ``(seed, results, world)`` triples, linked into one
    folder; the row's figures."""
    pool = out / "pools" / name
    for sub in ("results", "truth"):
        (pool / sub).mkdir(parents=True, exist_ok=True)
        for old in (pool / sub).iterdir():
            old.unlink()
    isolated: set[str] = set()
    for seed, results, world in folders:
        for session in sorted(p for p in results.iterdir() if p.is_dir()):
            truth = world / "sessions" / f"{session.name}.truth.yaml"
            key = f"s{seed}-{results.name}-{session.name}"
            (pool / "results" / key).symlink_to(session.resolve())
            (pool / "truth" / f"{key}.truth.yaml").symlink_to(truth.resolve())
            if len(yaml.safe_load(truth.read_text())["activities"]) == 1:
                isolated.add(key)
    models = folders[0][1].parent / "models" / "objects.yaml"
    done = run_kitchenact(code, ["evaluate", pool / "results", pool / "truth", "--models",
                                 models, "--json"], capture_output=True)
    report = json.loads(done.stdout)
    total, recognition = report["total"], report["total"]["recognition"]
    episodes = {"isolated": [0, 0], "continuous": [0, 0]}
    for key, session in report["sessions"].items():
        kind = episodes["isolated" if key in isolated else "continuous"]
        for pair in session["episodes"]["pairs"]:
            kind[0] += pair["true"] == pair["found"]
            kind[1] += 1
    lowest = recognition["lowest_precision"] or {"object": "-", "precision": float("nan")}
    return {
        "row": name,
        "recognised": recognition["rate"],
        "actions": total["actions"]["accuracy"],
        "median_mm": total["localisation_mm"]["median"],
        "distractors_unknown": recognition["distractors"]["kept_unknown"],
        "lowest_precision": [lowest["object"], lowest["precision"]],
        "isolated_episodes": episodes["isolated"],
        "continuous_episodes": episodes["continuous"],
        "frames": total["frames"]["accuracy"],
        "frames_hindsight": total["frames"]["hindsight"],
    }


def line(row: dict[str, Any]) -> str:
    label, precision = row["lowest_precision"]
    iso, cont = row["isolated_episodes"], row["continuous_episodes"]
    return (f"{row['row']:>14}  recognised {row['recognised']:6.1%}  actions "
            f"{row['actions']:6.1%}  median {row['median_mm']:5.1f} mm  distractors unknown "
            f"{row['distractors_unknown']:5.0%}  lowest precision {label} {precision:.0%}  "
            f"episodes {iso[0]}/{iso[1]} isolated, {cont[0]}/{cont[1]} continuous  "
            f"frame-wise {row['frames']:5.1%} ({row['frames_hindsight']:.1%} in hindsight)")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("out", type=Path, help="results of every seed, the pools, worlds.json")
    parser.add_argument("--look", choices=("default", "second"), default="second")
    parser.add_argument("--seeds", default="101", help="e.g. 101-106,121-123,141,142")
    parser.add_argument("--code", type=Path, default=ROOT, help="the checkout to run")
    parser.add_argument("--worlds", type=Path, help="where renders are kept (OUT/worlds)")
    parser.add_argument("--jobs", type=int, default=1, help="seeds at once")
    args = parser.parse_args()
    out, code = args.out.resolve(), args.code.resolve()
    worlds = (args.worlds or out / "worlds").resolve()
    seeds = seeds_of(args.seeds)

    def one(seed: int) -> tuple[int, Path | None]:
        name = f"{args.look}-{seed}"
        try:
            return seed, flow(args.look, seed, worlds / name, out / name, code)
        except subprocess.CalledProcessError:
            print(f"seed {seed}: failed, see {out / name / 'log.txt'}", file=sys.stderr)
            return seed, None

    with ThreadPoolExecutor(max(1, args.jobs)) as pool:
        done = [(s, r) for s, r in pool.map(one, seeds) if r is not None]
    if not done:
        return 1
    world = {s: worlds / f"{args.look}-{s}" for s, _ in done}
    if args.look == "default":
        rows = [pooled(f"seed {s}", [(s, r / src, world[s]) for src in ("mp4", "mcap")],
                       out, code) for s, r in done]
    else:
        rows = [pooled(src, [(s, r / src, world[s]) for s, r in done], out, code)
                for src in ("mcap", "mp4")]
    for row in rows:
        print(line(row))
    (out / "worlds.json").write_text(json.dumps(
        {"look": args.look, "seeds": [s for s, _ in done], "code": str(code), "rows": rows},
        indent=1))
    return 0 if len(done) == len(seeds) else 1


if __name__ == "__main__":
    sys.exit(main())
