"""The fuzz properties of tests/test_fuzz.py, run for longer.

Each round runs every property with a fresh seed and ``--examples`` cases, until
``--minutes`` have passed; a property that finds a failing case stops the run with
hypothesis' report (the shrunk input) and exit code 1. At the end it prints the number of
cases tried per loader.

Usage::

    python bench/fuzz.py --minutes 5
    python bench/fuzz.py --minutes 1 --only mcap
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import time
from pathlib import Path

from hypothesis import seed as with_seed

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--minutes", type=float, default=5.0, help="how long to run")
    parser.add_argument("--examples", type=int, default=200,
                        help="cases per property and round")
    parser.add_argument("--only", default="", help="run the properties whose name has this")
    args = parser.parse_args()
    os.environ["KITCHENACT_FUZZ_EXAMPLES"] = str(args.examples)  # read by the test module
    logging.getLogger("kitchenact").setLevel(logging.ERROR)  # damage warnings by the thousand
    from tests import test_fuzz

    properties = [p for p in test_fuzz.PROPERTIES if args.only in p.__name__]
    if not properties:
        parser.error(f"no property matches {args.only!r}")
    stop = time.monotonic() + 60.0 * args.minutes
    started = time.monotonic()
    rounds = 0
    while time.monotonic() < stop:
        for prop in properties:
            if time.monotonic() >= stop:
                break
            try:
                with_seed(rounds * 1000 + properties.index(prop))(prop)()
            except Exception:
                print(f"FAILED: {prop.__name__} (round {rounds})", file=sys.stderr)
                _report(test_fuzz.CASES, started)
                raise
        rounds += 1
    _report(test_fuzz.CASES, started)
    return 0


def _report(cases: dict[str, int], started: float) -> None:
    total = sum(cases.values())
    minutes = (time.monotonic() - started) / 60.0
    print(f"fuzz: {total} cases in {minutes:.1f} min")
    for name, count in sorted(cases.items()):
        print(f"  {name:12s} {count}")


if __name__ == "__main__":
    sys.exit(main())
