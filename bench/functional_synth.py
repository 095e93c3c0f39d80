"""Functional classes on rendered sessions: string kernels, appearance, and both combined.

Input: a folder of ``run`` results, one sub-folder per kitchen (synth seed), each holding
the session folders of ``kitchenact run`` (``objects.json``, ``events.jsonl``) and
``appearance.npz`` from ``kitchenact functional appearance``. For example::

    for s in 2 3 4 5 6; do
        kitchenact run seed$s/sessions/*.mcap --calib seed$s/camera.yaml \\
            --models seed$s/objects.yaml --out results/seed$s
        kitchenact functional appearance seed$s/sessions/*.mcap --results results/seed$s
    done
    python bench/functional_synth.py results --out bench_out

It learns one 300-word vocabulary over all sessions, writes the strings files (appearance
from one random view per object, and from all views), sets each string's ``subject`` to
its kitchen (the first folder below the results root) and runs ``kitchenact functional
evaluate`` on several variants, printing one Markdown table (accuracy %, mean +- std over
the splits; leave-one-kitchen-out in its own rows).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

from kitchenact_cli.functional.appearance import FEATURES_FILE, SessionFeatures, Vocabulary
from kitchenact_cli.functional.strings import (
    load_class_table,
    read_strings,
    run_records,
    write_strings,
)

KITCHENACT = [sys.executable, "-m", "kitchenact_cli"]


def _evaluate(strings: Path, extra: list[str], plots: Path | None = None) -> dict:
    command = [*KITCHENACT, "functional", "evaluate", str(strings), "--json", *extra]
    if plots is not None:
        command += ["--plots", str(plots)]
    done = subprocess.run(command, check=True, capture_output=True, text=True)
    return json.loads(done.stdout)


def _cell(result: dict) -> str:
    return f"{100 * result['mean']:.1f} +- {100 * result['std']:.1f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path, help="run results, one folder per kitchen")
    parser.add_argument("--out", type=Path, default=Path("bench_functional_synth"))
    parser.add_argument("--splits", type=int, default=500)
    parser.add_argument("--words", type=int, default=300)
    parser.add_argument("--only", choices=("main", "all"), default="all")
    parser.add_argument("--strings-only", action="store_true",
                        help="no appearance (no appearance.npz needed): the string kernels")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    import numpy as np

    vocab = None
    if not args.strings_only:
        clock = time.perf_counter()
        files = sorted(args.results.rglob(FEATURES_FILE))
        descriptors = np.concatenate([SessionFeatures.load(f).descriptors for f in files])
        vocab = Vocabulary.learn(descriptors, args.words, 20000, 0, {"sessions": len(files)})
        vocab.save(args.out / "vocab.npz")
        print(
            f"vocabulary: {len(files)} sessions, {descriptors.shape[0]} SIFT features, "
            f"{time.perf_counter() - clock:.1f} s",
            file=sys.stderr,
        )

    strings = {}
    for frames in ("one", "all"):
        records = run_records([args.results], load_class_table(None), vocab, frames, seed=0)
        for r in records:
            r["subject"] = r["group"].split("/", 1)[0]  # the kitchen (synth seed)
        path = args.out / f"synth_{frames}.jsonl"
        write_strings(path, records)
        strings[frames] = path
    labelled = [r for r in read_strings(strings["one"]) if r["class"]]
    handled = [r for r in labelled if set(r["string"]) & {"C", "U"}]
    write_strings(args.out / "synth_handled.jsonl", handled)
    strings["handled"] = args.out / "synth_handled.jsonl"
    print(
        f"{len(labelled)} labelled strings, {len(handled)} with C or U, "
        f"{len({r['subject'] for r in labelled})} kitchens",
        file=sys.stderr,
    )

    n = str(args.splits)
    variants = [
        ("one view, raw strings", strings["one"], ["--splits", n], args.out / "plots"),
    ]
    if args.only == "all":
        variants += [
            (
                "one view, flicker 10 + compression",
                strings["one"],
                ["--splits", n, "--flicker", "10", "--compress"],
                None,
            ),
            ("all views, raw strings", strings["all"], ["--splits", n], None),
            (
                "one view, splits by kitchen",
                strings["one"],
                ["--splits", n, "--by", "subject"],
                None,
            ),
            ("handled objects only (C or U), one view", strings["handled"], ["--splits", n], None),
        ]
    header = None
    rows = []
    for name, path, extra, plots in variants:
        start = time.perf_counter()
        report = _evaluate(path, extra, plots)
        took = time.perf_counter() - start
        kernels = [r["kernel"] for r in report["random_splits"]]
        header = header or kernels
        majority = 100 * report["majority"]["share"]
        rows.append(
            f"| {name} ({report['strings']} strings; majority {majority:.1f}) | "
            + " | ".join(_cell(r) for r in report["random_splits"])
            + " |"
        )
        if report["leave_one_subject_out"] and "by kitchen" not in name:
            rows.append(
                "| leave-one-kitchen-out | "
                + " | ".join(f"{100 * r['mean']:.1f}" for r in report["leave_one_subject_out"])
                + " |"
            )
        combined = report["random_splits"][-1]
        if "weight" in combined:
            w = np.array(combined["weight"], dtype=float)
            w = w[np.isfinite(w)]
            values, counts = np.unique(w, return_counts=True)
            print(
                f"{name}: combined weight chosen "
                + ", ".join(f"{v:g} x{c}" for v, c in zip(values, counts, strict=True))
                + f"; {took:.0f} s",
                file=sys.stderr,
            )
    assert header is not None
    print("| strings, splits | " + " | ".join(header) + " |")
    print("| --- |" + " ---: |" * len(header))
    print("\n".join(rows))


if __name__ == "__main__":
    main()
