"""Functional classes from strings made of the synth truth: what perfect tracking would give.

The same states as ``run`` (interaction.py: the closest hand's 3-D distance to an upright
segment at the object's place, minus ``functional.object_radius_m``; D1 and D2 from the defaults),
but every object's place comes from the truth's static states and it counts as held
(d = 0, moving: U) for the whole of each hand visit that handles it (``manipulations``).
Objects are the truth instances with a functional class; a string runs from the object's
first to its last frame in the truth. ``subject`` is the kitchen (the folder below the
root), as in ``functional_synth.py``. Input: synth folders, one per seed, each holding
``data/sessions/*.truth.yaml`` (``kitchenact synth all DIR/data --seed N``)::

    python bench/functional_synth_truth.py /work/scratch/func/seed{2,3,4,5,6} --out truth.jsonl

It writes the strings file and prints the random-split and leave-one-kitchen-out
accuracies of ``kitchenact functional evaluate`` (500 splits) as one Markdown row each.
``--run-strings S.jsonl`` (the ``synth_one.jsonl`` of ``functional_synth.py``, same
sessions under ``seedN/``) adds the rows of ``run``'s strings restricted to the objects
whose id is a truth instance (``seed2/coffee/milk#1``): without the regions ``run`` made
up or labelled wrongly, what is left is the difference in the strings themselves.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from kitchenact_cli.config import FunctionalConfig
from kitchenact_cli.functional.states import states_from_distances
from kitchenact_cli.functional.strings import REQUIRED
from kitchenact_cli.synth import load_truth

KITCHENACT = [sys.executable, "-m", "kitchenact_cli"]


def truth_strings(path: Path, kitchen: str, config: FunctionalConfig) -> list[dict]:
    """One strings record per truth instance with a functional class."""
    truth = load_truth(path)
    rotation, shift = np.asarray(truth.camera.R), np.asarray(truth.camera.t_mm)
    hands = np.asarray(truth.hands_xyz, np.float64).reshape(truth.frames, -1, 3)
    session = path.name.split(".")[0]
    records = []
    for instance in truth.labels:
        cls = truth.classes.get(instance)
        if cls is None:
            continue
        distance = np.full(truth.frames, np.nan)
        held = np.zeros(truth.frames, bool)
        known = np.zeros(truth.frames, bool)
        for k, state in enumerate(truth.states):
            end = truth.states[k + 1].first_frame if k + 1 < len(truth.states) else truth.frames
            for obj in state.objects:
                if obj.id != instance:
                    continue
                # until the next state, the object stands where this state saw it
                base = (rotation @ [obj.x_mm, obj.y_mm, 0.0] + shift) / 1000.0
                axis = rotation @ [0.0, 0.0, -obj.height_mm] / 1000.0  # up is -z
                h = hands[state.first_frame:end]  # (frames, hands, 3)
                along = np.clip(((h - base) @ axis) / max(float(axis @ axis), 1e-12), 0, 1)
                gaps = np.linalg.norm(h - (base + along[..., None] * axis), axis=2)
                distance[state.first_frame:end] = np.maximum(gaps.min(axis=1) - config.object_radius_m,
                                                             0.0)
                known[state.first_frame:end] = True
        for visit in truth.manipulations:
            if visit.id == instance:
                first = int(visit.start_t * truth.fps)
                last = min(int(visit.end_t * truth.fps) + 1, truth.frames)
                distance[first:last], held[first:last], known[first:last] = 0.0, True, True
        frames = np.flatnonzero(known)
        if len(frames) == 0:
            continue
        span = slice(frames[0], frames[-1] + 1)
        records.append({
            "id": f"{kitchen}/{session}/{instance}",
            "class": cls,
            "string": states_from_distances(distance[span], config.d1, config.d2, held[span]),
            "group": f"{kitchen}/{session}",
            "subject": kitchen,
        })
    return records


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("kitchens", type=Path, nargs="+", help="synth folders, one per seed")
    parser.add_argument("--out", type=Path, default=Path("synth_truth.jsonl"))
    parser.add_argument("--splits", type=int, default=500)
    parser.add_argument("--run-strings", type=Path, help="run's strings of the same sessions")
    args = parser.parse_args()
    config = FunctionalConfig()
    records = [
        r
        for kitchen in args.kitchens
        for path in sorted(kitchen.rglob("*.truth.yaml"))
        for r in truth_strings(path, kitchen.name, config)
    ]
    with args.out.open("w", encoding="utf-8") as f:
        f.writelines(json.dumps(r) + "\n" for r in records)
    rows = [("truth strings", args.out)]
    if args.run_strings is not None:
        ids = {r["id"] for r in records}
        kept = [{key: r[key] for key in REQUIRED}  # the strings alone, no appearance
                for r in map(json.loads, args.run_strings.read_text().splitlines())
                if r["class"] and r["id"] in ids]
        matched = args.out.with_name(args.out.stem + "_run_matched.jsonl")
        matched.write_text("".join(json.dumps(r) + "\n" for r in kept), encoding="utf-8")
        rows.append((f"run strings of the truth instances ({len(kept)})", matched))
    header = False
    for name, path in rows:
        done = subprocess.run(
            [*KITCHENACT, "functional", "evaluate", str(path), "--json", "--splits",
             str(args.splits)],
            check=True, capture_output=True, text=True,
        )
        report = json.loads(done.stdout)
        kernels = [r["kernel"] for r in report["random_splits"]]
        if not header:
            print("| strings (majority %) | " + " | ".join(kernels) + " |")
            print("| --- |" + " ---: |" * len(kernels))
            header = True
        majority = 100 * report["majority"]["share"]
        print(f"| {name}, random splits ({majority:.1f}) | " + " | ".join(
            f"{100 * r['mean']:.1f} +- {100 * r['std']:.1f}" for r in report["random_splits"])
            + " |")
        print("| leave-one-kitchen-out | " + " | ".join(
            f"{100 * r['mean']:.1f}" for r in report["leave_one_subject_out"]) + " |")
    print(f"{len(records)} strings from the truth", file=sys.stderr)


if __name__ == "__main__":
    main()
