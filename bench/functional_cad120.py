"""What else was tried on CAD-120, and how far the relations go (docs/functional.md).

    python bench/functional_cad120.py [--splits 40]
        [--only diagnose|ceiling|variants|nested] [--nested-splits 100]

1. Variants of the relation -> state rules and of the clean-up (the importer's rules are
   ``kitchenact_cli.functional.cad120``; the extra ones are written here), each evaluated
   with SSK K = 2, 3, 5 and the histogram on the same random splits by instance (seed 0)
   and leave-one-subject-out, name classes.
2. The ceiling: a random forest on per-object statistics of the same relations, left one
   subject out, with the hand statistics alone, + the head, + the object-object relations;
   and the best any description of *what is done with the object* can do: every object
   labelled by the sequence of its annotated affordances (Segmentation_labeling.txt),
   with and without the activity, each such description answered by its most frequent
   name class (an oracle that sees the test labels: an upper bound, not a result).
3. Diagnosis (``diagnose``): strings per class and subject, the majority baselines, the
   share of each state per class and how often the U rule fires, the cleaned strings'
   lengths against K.
4. Honest choice of the options (``nested``): the importer's rules, the clean-up and
   lambda are chosen *inside the training subjects* (leave one of them out in turn), per
   kernel, then tested on the held-out subject; and on ``--nested-splits`` random splits
   by instance, chosen inside each training half by leave-one-subject-out there. The
   majority baseline (the training side's largest class) is given on the same splits.

Needs ../shared/data/cad120.
"""

from __future__ import annotations

import argparse
import itertools
import sys
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sklearn.ensemble import RandomForestClassifier  # noqa: E402

from kitchenact_cli.functional.cad120 import (  # noqa: E402
    NAME_CLASSES,
    Cad120Options,
    QsrVideo,
    _dilate,
    _true_runs,
    object_states,
    read_affordances,
    read_qsr,
)
from kitchenact_cli.functional.classify import fit_predict, select_c  # noqa: E402
from kitchenact_cli.functional.evaluate import (  # noqa: E402
    default_kernels,
    evaluate_kernel,
    evaluate_majority,
    leave_one_out_splits,
    random_splits,
)
from kitchenact_cli.functional.kernel import ALPHABET, StringKernel  # noqa: E402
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


def _oracle(keys: list, classes: list[str]) -> tuple[dict, int]:
    """``{key: Counter of classes}``, and how many strings each key's largest class gets right.

    That count is an oracle's (it sees the labels): an upper bound, not a result.
    """
    by_key: dict = {}
    for key, c in zip(keys, classes, strict=True):
        by_key.setdefault(key, Counter())[c] += 1
    return by_key, sum(max(c.values()) for c in by_key.values())


def affordance_oracle(items) -> None:
    """Upper bound of any description of what is done with each object (module docstring)."""
    table = read_affordances(CAD120 / "labels" / "Segmentation_labeling.txt")
    descriptions: dict[str, list[tuple]] = {"affordance sequence": [],
                                            "activity + affordance sequence": []}  # fmt: skip
    for video, obj, _ in items:
        seq = [seg[obj - 3] for seg in table[video.video_id]]
        runs = tuple(a for i, a in enumerate(seq) if i == 0 or seq[i - 1] != a)
        descriptions["affordance sequence"].append(runs)
        descriptions["activity + affordance sequence"].append((video.activity, runs))
    classes = [NAME_CLASSES[name] for _, _, name in items]
    oracles = {name: _oracle(keys, classes) for name, keys in descriptions.items()}
    for name, (by_key, best) in oracles.items():
        mixed = sum(1 for c in by_key.values() if len(c) > 1)
        print(f"  oracle by {name}: {best}/{len(classes)} = {best / len(classes):.1%} "
              f"({len(by_key)} descriptions, {mixed} shared by several classes)")  # fmt: skip
    for key, c in oracles["activity + affordance sequence"][0].items():
        if len(c) > 1:
            print(f"    {key[0]}: {' > '.join(key[1])}: {dict(c)}")


def diagnose(items, splits: int) -> None:
    """Strings per class and subject, majority baselines, state shares, U firing, lengths."""
    classes = [NAME_CLASSES[name] for _, _, name in items]
    subjects = [video.subject for video, _, _ in items]
    ids = instance_ids(items)
    names = sorted(set(classes))
    print("strings (instances) per class and subject:")
    for c in names:
        row = [sum(1 for k, s in zip(classes, subjects, strict=True) if k == c and s == subj)
               for subj in sorted(set(subjects))]  # fmt: skip
        inst = len({i for i, k in zip(ids, classes, strict=True) if k == c})
        print(
            f"  {c:13s} {sum(row):3d} ({inst:2d})  "
            + "  ".join(
                f"{subj} {n:2d}" for subj, n in zip(sorted(set(subjects)), row, strict=True)
            )
        )
    share = Counter(classes).most_common(1)[0]
    print(f"always {share[0]!r}: {share[1] / len(classes):.1%} of all strings")
    for title, chosen in (
        (f"{splits} random splits by instance", random_splits(classes, ids, splits, 0)),
        ("leave-one-subject-out", [s for _, s in leave_one_out_splits(subjects)]),
    ):
        base = evaluate_majority(classes, ids, chosen)
        print(f"  majority of the training side, {title}: {base.mean:.1%}")
    raw = [object_states(v, o, Cad120Options()) for v, o, _ in items]
    cleaned = [StringOptions(10, True).apply(t) for t in raw]
    print(
        "state shares per class (default rules; %), U share of the touch frames, median "
        "cleaned length (flicker 10 + compression), share shorter than K = 3, 5, 7:"
    )
    for c in names:
        texts = [t for t, k in zip(raw, classes, strict=True) if k == c]
        short = [t for t, k in zip(cleaned, classes, strict=True) if k == c]
        joined = "".join(texts)
        shares = " ".join(f"{ch} {100 * joined.count(ch) / len(joined):4.1f}" for ch in ALPHABET)
        touch = joined.count("C") + joined.count("U")
        lengths = np.array([len(t) for t in short])
        print(
            f"  {c:13s} {shares}  U/touch {joined.count('U') / max(touch, 1):.0%}  "
            f"median {np.median(lengths):.0f}  <K "
            + "/".join(f"{np.mean(lengths < k):.0%}" for k in (3, 5, 7))
        )
    by_string, best = _oracle(cleaned, classes)
    print(
        f"{len(by_string)} distinct cleaned strings; identical strings get one class, so at "
        f"most {best}/{len(cleaned)} = {best / len(cleaned):.1%} (an oracle on the labels)"
    )
    print("most frequent cleaned strings per object name:")
    for name in sorted({n for _, _, n in items}):
        texts = Counter(t for t, (_, _, n) in zip(cleaned, items, strict=True) if n == name)
        print(f"  {name:11s} " + ", ".join(f"{t} x{n}" for t, n in texts.most_common(6)))
    # who is confused with whom: SSK K = 5 on the defaults, left one subject out
    y, g = np.asarray(classes), np.asarray(ids)
    labels, codes = np.unique(y, return_inverse=True)
    gram = StringKernel("ssk", 5, 0.9).gram(cleaned)
    predicted = np.empty(len(items), dtype=object)
    for _, (train, test) in leave_one_out_splits(subjects):
        sub = gram[np.ix_(train, train)]
        c = select_c(sub, codes[train], g[train])
        predicted[test] = labels[fit_predict(sub, codes[train], gram[np.ix_(test, train)], c)]
    print("SSK K=5, flicker 10 + compression, leave-one-subject-out, per object name:")
    for name in sorted({n for _, _, n in items}):
        got = Counter(p for p, (_, _, n) in zip(predicted, items, strict=True) if n == name)
        total = sum(got.values())
        print(f"  {name:11s} ({NAME_CLASSES[name]}) {got[NAME_CLASSES[name]] / total:4.0%} of "
              f"{total}: " + ", ".join(f"{k} {v}" for k, v in got.most_common()))  # fmt: skip
    right: dict[str, list[int]] = {}
    for p, c, (video, _, _) in zip(predicted, classes, items, strict=True):
        right.setdefault(video.activity, []).append(int(p == c))
    print("  per activity: " + ", ".join(f"{a} {sum(v)}/{len(v)}" for a, v in right.items()))


RULES = {  # the importer's rules: the options the nested choice picks from (defaults first)
    "default": Cad120Options(),
    "plain": Cad120Options(attribute=False, head_use=False),
    "busy idle": Cad120Options(busy_idle=True),
    "lookahead": Cad120Options(lookahead=True),
    "busy idle + lookahead": Cad120Options(busy_idle=True, lookahead=True),
}
CLEANUPS = {
    "flicker 10 + compression": StringOptions(10, True),
    "raw": StringOptions(),
    "flicker 6 + compression": StringOptions(6, True),
    "flicker 20 + compression": StringOptions(20, True),
    "flicker 10 + run unit 30": StringOptions(10, True, 30),
}


def _inner_loso(gram, classes, ids, subjects, train) -> float:
    """Mean accuracy leaving each subject of ``train`` out in turn, inside ``train`` only."""
    accuracies = []
    for subject in np.unique(subjects[train]):
        fit, held = train[subjects[train] != subject], train[subjects[train] == subject]
        if fit.size and held.size:
            accuracies.append(evaluate_kernel(gram, classes, ids, [(fit, held)], "").mean)
    return float(np.mean(accuracies)) if accuracies else 0.0


def nested(items, n_splits: int, ks=(2, 3, 5, 7)) -> None:
    """Options chosen inside the training subjects only, per kernel (module docstring)."""
    classes = [NAME_CLASSES[name] for _, _, name in items]
    ids = instance_ids(items)
    subjects = np.array([video.subject for video, _, _ in items])
    loso = [s for _, s in leave_one_out_splits(subjects.tolist())]
    rand = random_splits(classes, ids, n_splits, 0)
    for title, chosen in (("leave-one-subject-out", loso), (f"{n_splits} random splits", rand)):
        base = evaluate_majority(classes, ids, chosen)
        print(f"majority of the training side, {title}: {base.mean:.1%}")
    raw = {rule: [object_states(v, o, opt) for v, o, _ in items] for rule, opt in RULES.items()}
    print(
        "| kernel | defaults LOSO | nested LOSO (per subject) | chosen per held-out subject "
        f"| best on the test subjects | defaults, {n_splits} splits | nested, {n_splits} splits |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for k in (*ks, None):
        configs = []
        for rule, clean, lam in itertools.product(RULES, CLEANUPS, (0.9, 0.5)):
            if k is None and lam != 0.9:
                continue  # the histogram has no lambda
            kern = StringKernel("hist") if k is None else StringKernel("ssk", k, lam)
            configs.append(((rule, clean, lam), kern.gram([CLEANUPS[clean].apply(t)
                                                            for t in raw[rule]])))  # fmt: skip
        # configs[0] is the importer's defaults: it wins ties
        outer = np.array([[evaluate_kernel(g, classes, ids, [s], "").mean for s in loso]
                          for _, g in configs])  # fmt: skip
        picks, scores = [], []
        for j, (train, _) in enumerate(loso):
            inner = [_inner_loso(g, classes, ids, subjects, train) for _, g in configs]
            best = int(np.argmax(inner))
            picks.append(configs[best][0])
            scores.append(outer[best, j])
        on_test = int(np.argmax(outer.mean(axis=1)))
        split_scores, default_scores = [], []
        for train, test in rand:
            inner = [_inner_loso(g, classes, ids, subjects, train) for _, g in configs]
            gram = configs[int(np.argmax(inner))][1]
            split_scores.append(evaluate_kernel(gram, classes, ids, [(train, test)], "").mean)
            default_scores.append(
                evaluate_kernel(configs[0][1], classes, ids, [(train, test)], "").mean
            )
        label = "hist" if k is None else f"ssk K={k}"
        shown = "; ".join(f"{r}, {c}" + ("" if k is None else f", lambda {lam}")
                          for r, c, lam in picks)  # fmt: skip
        print(
            f"| {label} | {outer[0].mean():.1%} | {np.mean(scores):.1%} ("
            + ", ".join(f"{a:.0%}" for a in scores)
            + f") | {shown} | "
            f"{outer[on_test].mean():.1%} ({', '.join(map(str, configs[on_test][0]))}) | "
            f"{np.mean(default_scores):.1%} +- {np.std(default_scores):.1%} | "
            f"{np.mean(split_scores):.1%} +- {np.std(split_scores):.1%} |",
            flush=True,
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--splits", type=int, default=40)
    parser.add_argument("--only", choices=("diagnose", "ceiling", "variants", "nested"))
    parser.add_argument("--nested-splits", type=int, default=100)
    args = parser.parse_args()
    if not (CAD120 / "qsr").is_dir():
        sys.exit(f"{CAD120} is absent")
    items = load()
    if args.only in (None, "diagnose"):
        diagnose(items, args.splits)
    if args.only in (None, "ceiling"):
        ceiling(items)
        affordance_oracle(items)
    if args.only in (None, "variants"):
        variants(items, args.splits)
    if args.only in (None, "nested"):
        nested(items, args.nested_splits)


if __name__ == "__main__":
    main()
