"""Speed of the functional stage: the string-kernel Gram matrix and the repeated splits.

    python bench/bench_kernel.py [--strings 800] [--length 1000] [--k 3] [--json]

1. Gram matrix of N random strings of length L (explicit features + matrix product),
   best of 3 runs (target: 800 x 1000, K = 3 in < 0.5 s).
2. The same kernel through Lodhi's textbook recursion (tests/test_kernel.py) on a subset
   (few short strings, every pair), against the explicit features on that same subset,
   in the same run: the ratio of the two, and the recursion's cost extrapolated to the
   full Gram matrix (it grows as K * len^3 per pair).
3. 500 random half/half splits (C chosen inside each training half) on a precomputed Gram
   matrix, for SSK K = 3 and the histogram kernel (target: < 5 s), on the CAD-120 strings
   when ../shared/data is present, else on 160 generated strings of 4 classes.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from kitchenact_cli.functional.cad120 import cad120_records  # noqa: E402
from kitchenact_cli.functional.evaluate import evaluate_kernel, random_splits  # noqa: E402
from kitchenact_cli.functional.kernel import ALPHABET, StringKernel  # noqa: E402
from kitchenact_cli.functional.states import StringOptions  # noqa: E402
from tests.test_kernel import lodhi_kernel  # noqa: E402

CAD120 = ROOT.parent / "shared" / "data" / "cad120"


def timed(fn) -> tuple[float, float]:
    """(wall s, CPU s of this process) of one call: the machine may be shared."""
    wall, cpu = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - wall, time.process_time() - cpu


def best_of(runs: int, fn) -> tuple[float, float]:
    results = [timed(fn) for _ in range(runs)]
    return min(r[0] for r in results), min(r[1] for r in results)


def split_data(seed: int) -> tuple[str, list[str], list[str], list[str]]:
    if (CAD120 / "qsr").is_dir():
        records = cad120_records(
            [CAD120 / "qsr"], CAD120 / "labels" / "Segmentation_labeling.txt"
        )
        records = [r for r in records if r["class"] is not None]
        options = StringOptions(flicker=10, compress=True)
        strings = [options.apply(r["string"]) for r in records]
        return "CAD-120", strings, [r["class"] for r in records], [r["id"] for r in records]
    rng = np.random.default_rng(seed)
    strings, classes, ids = [], [], []
    for c in range(4):
        order = rng.permutation(list(ALPHABET))
        for i in range(40):
            runs = [s * int(rng.integers(1, 4)) for _ in range(3) for s in order]
            strings.append("".join(runs))
            classes.append(f"class{c}")
            ids.append(f"class{c}#{i % 8}")
    return "generated", strings, classes, ids


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--strings", type=int, default=800)
    parser.add_argument("--length", type=int, default=1000)
    parser.add_argument("--k", type=int, default=3)
    parser.add_argument("--lam", type=float, default=0.9)
    parser.add_argument("--splits", type=int, default=500)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    kernel = StringKernel("ssk", args.k, args.lam)
    strings = ["".join(rng.choice(list(ALPHABET), args.length)) for _ in range(args.strings)]
    gram_s, gram_cpu = best_of(3, lambda: kernel.gram(strings))

    # the textbook recursion on a subset, and the explicit features on the same subset
    sys.setrecursionlimit(100000)
    sub_n, sub_len = 5, 40
    subset = [s[:sub_len] for s in strings[:sub_n]]
    ref = np.zeros((sub_n, sub_n))

    def recursion() -> None:
        for i in range(sub_n):
            for j in range(i, sub_n):
                ref[i, j] = ref[j, i] = lodhi_kernel(subset[i], subset[j], args.k, args.lam)

    recursion_s, recursion_cpu = timed(recursion)
    ref = ref / np.sqrt(np.outer(np.diag(ref), np.diag(ref)))
    features_sub_s, features_sub_cpu = best_of(3, lambda: kernel.gram(subset))
    max_rel = float(np.max(np.abs(kernel.gram(subset) - ref) / np.abs(ref)))
    pairs_sub = sub_n * (sub_n + 1) // 2
    pairs_full = args.strings * (args.strings + 1) // 2
    extrapolated_s = recursion_s / pairs_sub * pairs_full * (args.length / sub_len) ** 3

    name, texts, classes, ids = split_data(args.seed)
    splits = random_splits(classes, ids, args.splits, args.seed)
    split_rows = []
    for kern in (StringKernel("ssk", 3, 0.9), StringKernel("hist")):
        wall, cpu = time.perf_counter(), time.process_time()
        gram = kern.gram(texts)
        gram_time = time.perf_counter() - wall
        wall, cpu = time.perf_counter(), time.process_time()
        result = evaluate_kernel(gram, classes, ids, splits, kern.label)
        split_rows.append(
            {
                "kernel": kern.label,
                "gram_s": gram_time,
                "splits_s": time.perf_counter() - wall,
                "splits_cpu_s": time.process_time() - cpu,
                "accuracy": result.mean,
            }
        )

    report = {
        "gram": {"strings": args.strings, "length": args.length, "k": args.k,
                 "lam": args.lam, "seconds": gram_s, "cpu_seconds": gram_cpu},  # fmt: skip
        "recursion_subset": {
            "strings": sub_n,
            "length": sub_len,
            "recursion_s": recursion_s,
            "recursion_cpu_s": recursion_cpu,
            "features_s": features_sub_s,
            "features_cpu_s": features_sub_cpu,
            "ratio": recursion_s / features_sub_s,
            "ratio_cpu": recursion_cpu / features_sub_cpu,
            "max_relative_difference": max_rel,
            "recursion_full_gram_extrapolated_s": extrapolated_s,
            "ratio_full_extrapolated": extrapolated_s / gram_s,
        },
        "splits": {"data": name, "strings": len(texts), "splits": args.splits,
                   "kernels": split_rows},  # fmt: skip
    }
    report["load_average_1min"] = os.getloadavg()[0]
    if args.json:
        print(json.dumps(report, indent=2))
        return
    g = report["gram"]
    r = report["recursion_subset"]
    print(f"Gram {g['strings']} strings x {g['length']}, K={g['k']}, lambda {g['lam']}: "
          f"{gram_s:.3f} s wall, {gram_cpu:.3f} s CPU (best of 3)")  # fmt: skip
    print(f"textbook recursion, {sub_n} strings x {sub_len} ({pairs_sub} pairs): "
          f"{recursion_s:.2f} s; explicit features on the same subset {features_sub_s*1e3:.2f}"
          f" ms; ratio {r['ratio']:.0f}x wall, {r['ratio_cpu']:.0f}x CPU; max relative "
          f"difference {max_rel:.1e}")  # fmt: skip
    print(f"recursion extrapolated to the full Gram matrix: {extrapolated_s:.2e} s "
          f"({r['ratio_full_extrapolated']:.1e}x the explicit features)")  # fmt: skip
    print(f"load average (1 min) during the run: {report['load_average_1min']:.1f} "
          f"on {os.cpu_count()} cores")  # fmt: skip
    for row in split_rows:
        print(f"{args.splits} splits on {len(texts)} {name} strings, {row['kernel']}: "
              f"{row['splits_s']:.2f} s wall, {row['splits_cpu_s']:.2f} s CPU "
              f"(+ Gram {row['gram_s'] * 1e3:.1f} ms), "
              f"accuracy {row['accuracy']:.1%}")  # fmt: skip


if __name__ == "__main__":
    main()
