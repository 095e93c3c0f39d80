"""What else was tried on CAD-120, and how far the relations go (docs/functional.md).

    python bench/functional_cad120.py [--splits 40] [--only ceiling|variants]

1. Variants of the relation -> state rules and of the clean-up (the importer's rules are
   ``kitchenact_cli.functional.cad120``; the extra ones are written here), each evaluated
   with SSK K = 2, 3, 5 and the histogram on the same random splits by instance (seed 0)
   and leave-one-subject-out, name classes.
2. The ceiling: a random forest on per-object statistics of the same relations, left one
   subject out, with the hand statistics alone, + the head, + the object-object relations.

Needs ../shared/data/cad120.
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sklearn.ensemble import RandomForestClassifier  # noqa: E402

from kitchenact_cli.functional.cad120 import (  # noqa: E402
    NAME_CLASSES,
    QsrVideo,
    _dilate,
    _true_runs,
    read_qsr,
)
from kitchenact_cli.functional.evaluate import (  # noqa: E402
    default_kernels,
    evaluate_kernel,
    leave_one_out_splits,
    random_splits,
)
from kitchenact_cli.functional.states import StringOptions, states_from_distances  # noqa: E402

CAD120 = ROOT.parent / "shared" / "data" / "cad120"


def variant_states(video: QsrVideo, obj: int, rules: dict) -> str:
    """The importer's rules, plus the variants that were tried and not kept."""
    right, left, head = 1, 2, 0
    rel_r, rel_l, rel_h = video.pair(right, obj), video.pair(left, obj), video.pair(head, obj)
    hand = {"closest": np.minimum(rel_r, rel_l), "right": rel_r, "left": rel_l}[
        rules.get("hand", "closest")
    ].astype(np.float64)
    margin = rules.get("margin", 6)
    others = [i for i in range(3, len(video.entities)) if i != obj]
    change = np.zeros(video.frames, bool)
    for other in others:
        rel = video.pair(obj, other)
        flips = np.zeros(video.frames, bool)
        flips[1:] = rel[1:] != rel[:-1]
        if rules.get("attribute"):
            held = np.minimum(video.pair(right, other), video.pair(left, other)) == 0
            flips &= ~_dilate(held, margin)
        change |= flips
    if rules.get("head_changes"):
        change[1:] |= rel_h[1:] != rel_h[:-1]
    if rules.get("far_from_head_idle"):
        hand = np.where((rel_h == 2) & (hand > 0), 2.0, hand)
    touch = hand == 0
    moving = np.zeros(video.frames, bool)
    for start, stop in _true_runs(touch):
        if change[max(0, start - margin) : stop + margin].any():
            moving[start:stop] = True
    if rules.get("object_contact_use"):
        for other in others:
            moving |= touch & (video.pair(obj, other) == 0)
    if rules.get("both_hands_use"):
        moving |= (rel_r == 0) & (rel_l == 0)
    if rules.get("head_use"):
        moving |= touch & (rel_h == 0)
    return states_from_distances(hand, 2.0, 1.0, moving & touch)


PLAIN = {"head_changes": True, "margin": 6}
ATTR = {"attribute": True, "margin": 15}
VARIANTS: list[tuple] = [  # (name, rules, clean-up[, lambda])
    ("plain rules incl. head-relation changes, margin 6, raw", PLAIN, StringOptions()),
    ("same, flicker 6 + compression", PLAIN, StringOptions(6, True)),
    ("head-relation changes left out", {"margin": 6}, StringOptions(6, True)),
    ("+ attribution, margin 6", {"attribute": True, "margin": 6}, StringOptions(6, True)),
    ("attribution, margin 15", ATTR, StringOptions(6, True)),
    (
        "+ head touch = use, flicker 10 (defaults)",
        {**ATTR, "head_use": True},
        StringOptions(10, True),
    ),  # fmt: skip
    ("alone: both hands = use", {"both_hands_use": True, "margin": 6}, StringOptions(6, True)),
    ("alone: right hand only", {"hand": "right", "margin": 6}, StringOptions(6, True)),
    ("alone: left hand only", {"hand": "left", "margin": 6}, StringOptions(6, True)),
    (
        "alone: attribution + object contact = use",
        {**ATTR, "object_contact_use": True},
        StringOptions(6, True),
    ),  # fmt: skip
    (
        "alone: attribution + far from head = idle",
        {**ATTR, "far_from_head_idle": True},
        StringOptions(6, True),
    ),  # fmt: skip
    *[(f"alone: attribution, flicker {f}", ATTR, StringOptions(f, True)) for f in (0, 3, 20)],
    *[(f"alone: attribution, run unit {u}", ATTR, StringOptions(6, True, u)) for u in (10, 30)],
    *[
        (f"alone: attribution, lambda {lam}", ATTR, StringOptions(6, True), lam)
        for lam in (0.5, 0.99)
    ],  # fmt: skip
    ("alone: attribution, flicker 6, no compression, lambda 1", ATTR, StringOptions(6), 1.0),
]


def load() -> list[tuple[QsrVideo, int, str]]:
    """(video, object index, name) of every object with a name class."""
    items = []
    for path in sorted((CAD120 / "qsr").rglob("*.txt")):
        video = read_qsr(path)
        for k, name in enumerate(video.objects):
            if NAME_CLASSES.get(name) is not None:
                items.append((video, 3 + k, name))
    return items


def instance_ids(items) -> list[str]:
    ids, count = [], Counter()
    for video, obj, name in items:
        if obj == 3:
            count = Counter()
        count[name] += 1
        ids.append(f"{video.subject}/{name}#{count[name]}")
    return ids


def variants(items, splits: int) -> None:
    classes = [NAME_CLASSES[name] for _, _, name in items]
    ids = instance_ids(items)
    subjects = [video.subject for video, _, _ in items]
    chosen = random_splits(classes, ids, splits, 0)
    loso = [s for _, s in leave_one_out_splits(subjects)]
    labels = [k.label for k in default_kernels(0.9, (2, 3, 5))]
    print("| variant | " + " | ".join(labels) + " |")
    print("| --- |" + " --- |" * len(labels))
    for name, rules, options, *lam in VARIANTS:
        kernels = default_kernels(lam[0] if lam else 0.9, (2, 3, 5))
        texts = [options.apply(variant_states(v, o, rules)) for v, o, _ in items]
        cells = []
        for kern in kernels:
            gram = kern.gram(texts)
            a = evaluate_kernel(gram, classes, ids, chosen, kern.label)
            b = evaluate_kernel(gram, classes, ids, loso, kern.label)
            cells.append(f"{a.mean:.1%} / {b.mean:.1%}")
        print(f"| {name} | " + " | ".join(cells) + " |", flush=True)


def statistics(video: QsrVideo, obj: int) -> list[float]:
    rel_r, rel_l, rel_h = video.pair(1, obj), video.pair(2, obj), video.pair(0, obj)
    others = [i for i in range(3, len(video.entities)) if i != obj]
    touch_r, touch_l = rel_r == 0, rel_l == 0
    touch = touch_r | touch_l
    flips = sum(int(np.sum(video.pair(obj, o)[1:] != video.pair(obj, o)[:-1])) for o in others)
    hand = [touch_r.mean(), touch_l.mean(), (touch_r & touch_l).mean(), touch.mean(),
            (np.minimum(rel_r, rel_l) == 2).mean(),
            float(np.sum(np.diff(touch.astype(int)) == 1))]  # fmt: skip
    head = [(rel_h == 0).mean(), (rel_h == 2).mean(), float(np.sum(rel_h[1:] != rel_h[:-1]))]
    objects = [
        float(flips),
        np.mean([np.mean(video.pair(obj, o)) for o in others]) if others else 2.0,
        np.mean([np.mean(video.pair(obj, o) == 0) for o in others]) if others else 0.0,
        float(len(others)),
        float(video.frames),
    ]
    return hand + head + objects


def ceiling(items) -> None:
    x = np.array([statistics(v, o) for v, o, _ in items])
    y = np.array([NAME_CLASSES[name] for _, _, name in items])
    subjects = np.array([v.subject for v, _, _ in items])
    sets = {"hand relations (6)": slice(0, 6), "+ head (9)": slice(0, 9),
            "+ object-object relations (14)": slice(0, 14)}  # fmt: skip
    majority = Counter(y.tolist()).most_common(1)[0][1] / len(y)
    print(f"random forest, leave one subject out (always the largest class {majority:.1%}):")
    for name, cols in sets.items():
        accuracies = []
        for s in np.unique(subjects):
            forest = RandomForestClassifier(300, random_state=0)
            forest.fit(x[subjects != s][:, cols], y[subjects != s])
            accuracies.append(
                np.mean(forest.predict(x[subjects == s][:, cols]) == y[subjects == s])
            )
        print(f"  {name}: {np.mean(accuracies):.1%} ({', '.join(f'{a:.0%}' for a in accuracies)})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--splits", type=int, default=40)
    parser.add_argument("--only", choices=("ceiling", "variants"))
    args = parser.parse_args()
    if not (CAD120 / "qsr").is_dir():
        sys.exit(f"{CAD120} is absent")
    items = load()
    if args.only != "variants":
        ceiling(items)
    if args.only != "ceiling":
        variants(items, args.splits)


if __name__ == "__main__":
    main()
