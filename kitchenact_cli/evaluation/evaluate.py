"""Results of ``run`` against ground truth: recognition, actions, positions, activities.

The truth is a session's ``NAME.truth.yaml`` (docs/truth.md), read by
:func:`kitchenact_cli.synth.truth.load_truth`. Truth states are matched to analysed states
by time (the first analysed state at or after the truth state's first static frame, within
``evaluation.max_state_delay_s``); objects within a state by position (optimal assignment,
gated at ``evaluation.match_mm``). A true object hidden from the camera (fewer visible
pixels than the smallest region ``run`` keeps, ``segment.min_area_px`` of the run's
config, e.g. behind a tall box) is matched like the others, so what is found in its place
is not spurious, but it is not scored; the summary counts such objects. Recognition is
scored per object in Table 4.1 of the thesis' colour-histogram method (TP, FN, FP, TN over
every matched or missed object), actions by their confusion, positions by their error in
mm, activities per episode (the true segment's label against the analysed episode
overlapping it most) and per frame.
"""

from __future__ import annotations

import logging
from collections import Counter
from collections.abc import Collection, Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
from scipy.optimize import linear_sum_assignment

from kitchenact_cli.config import AnalysisConfig, TuneConfig
from kitchenact_cli.errors import SourceError
from kitchenact_cli.records import UNKNOWN
from kitchenact_cli.state.actions import ActionKind
from kitchenact_cli.synth.truth import (
    TruthObject,
    TruthRemoved,
    TruthSegment,
    TruthState,
    load_truth,
)
from kitchenact_cli.user_files import read_json, read_jsonl

log = logging.getLogger("kitchenact")

MISSED = "(missed)"
SPURIOUS = "(none)"


@dataclass(slots=True)
class Scores:
    """Counts gathered over one or many sessions."""

    labels: Counter[tuple[str, str]] = field(default_factory=Counter)  # (true, predicted)
    actions: Counter[tuple[str, str]] = field(default_factory=Counter)
    errors_mm: list[float] = field(default_factory=list)
    errors_mm_by_object: dict[str, list[float]] = field(default_factory=dict)  # true label
    states_matched: int = 0
    states_total: int = 0
    episodes: list[tuple[str, str | None]] = field(default_factory=list)  # (true, found)
    frames_right: int = 0
    frames_total: int = 0
    # frames whose episode's label (activities.json, known when it ends) is the truth's
    frames_hindsight: int = 0
    hidden: int = 0  # true objects out of view, not scored
    # per share of each true segment observed: (right, total) of the activity then
    early: dict[float, list[int]] = field(default_factory=dict)

    def merge(self, other: Scores) -> None:
        """Add another session's counts."""
        self.labels.update(other.labels)
        self.actions.update(other.actions)
        self.errors_mm.extend(other.errors_mm)
        for label, errors in other.errors_mm_by_object.items():
            self.errors_mm_by_object.setdefault(label, []).extend(errors)
        self.states_matched += other.states_matched
        self.states_total += other.states_total
        self.episodes.extend(other.episodes)
        self.frames_right += other.frames_right
        self.frames_total += other.frames_total
        self.frames_hindsight += other.frames_hindsight
        self.hidden += other.hidden
        for share, (right, total) in other.early.items():
            counts = self.early.setdefault(share, [0, 0])
            counts[0] += right
            counts[1] += total

    def per_object(self) -> list[dict[str, Any]]:
        """Table 4.1 of the thesis' colour-histogram method: per object TP, FN, FP, TN,
        precision, recall, specificity, accuracy (over every truth object and every spurious
        detection), and the localisation error (mm) of the object wherever it was found."""
        names = sorted({t for t, _ in self.labels if t != SPURIOUS})
        total = sum(self.labels.values())
        rows = []
        for name in names:
            tp = self.labels[(name, name)]
            fn = sum(n for (t, p), n in self.labels.items() if t == name and p != name)
            fp = sum(n for (t, p), n in self.labels.items() if p == name and t != name)
            tn = total - tp - fn - fp
            rows.append({
                "object": name, "TP": tp, "FN": fn, "FP": fp, "TN": tn,
                "precision": _ratio(tp, tp + fp), "recall": _ratio(tp, tp + fn),
                "specificity": _ratio(tn, tn + fp), "accuracy": _ratio(tp + tn, total),
                "localisation_mm": _median_p95(self.errors_mm_by_object.get(name, [])),
            })
        return rows

    def distractors(self) -> dict[str, Any]:
        """The true objects of no enrolled label (scored as ``unknown``): how many, the
        share kept ``unknown``, and what the others were reported as."""
        found = Counter({p: n for (t, p), n in self.labels.items() if t == UNKNOWN})
        count = sum(found.values())
        return {"count": count, "kept_unknown": _ratio(found[UNKNOWN], count),
                "reported_as": {p: n for p, n in sorted(found.items()) if p != UNKNOWN}}

    def lowest_precision(self) -> dict[str, Any] | None:
        """The enrolled label whose reports were least often that object (reported at
        least once), ``None`` when none was reported."""
        rows = [r for r in self.per_object() if r["object"] != UNKNOWN and r["TP"] + r["FP"]]
        if not rows:
            return None
        worst = min(rows, key=lambda r: r["precision"])
        return {"object": worst["object"], "precision": worst["precision"]}

    def recognition_rate(self) -> float:
        """Share of truth objects found and given their label."""
        truth = [(t, p) for (t, p), n in self.labels.items() for _ in range(n) if t != SPURIOUS]
        return _ratio(sum(t == p for t, p in truth), len(truth))

    def action_accuracy(self) -> float:
        """Share of truth objects' actions found (missed objects count as wrong)."""
        return _ratio(sum(n for (t, p), n in self.actions.items() if t == p),
                      sum(self.actions.values()))

    def summary(self) -> dict[str, Any]:
        """Every figure as plain data (``--json``)."""
        return {
            "recognition": {"rate": self.recognition_rate(), "per_object": self.per_object(),
                            "lowest_precision": self.lowest_precision(),
                            "distractors": self.distractors()},
            "actions": {
                "accuracy": self.action_accuracy(),
                "confusion": [
                    {"true": t, "found": p, "count": n}
                    for (t, p), n in sorted(self.actions.items())
                ],
            },
            "localisation_mm": _median_p95(self.errors_mm),
            "states": {"matched": self.states_matched, "total": self.states_total},
            "hidden_objects": self.hidden,
            "episodes": {
                "accuracy": _ratio(sum(t == f for t, f in self.episodes), len(self.episodes)),
                "count": len(self.episodes),
                "pairs": [{"true": t, "found": f} for t, f in self.episodes],
            },
            "frames": {"accuracy": _ratio(self.frames_right, self.frames_total),
                       "count": self.frames_total,
                       "hindsight": _ratio(self.frames_hindsight, self.frames_total)},
            "early": {str(share): _ratio(right, total)
                      for share, (right, total) in sorted(self.early.items())},
        }


def _median_p95(errors: Sequence[float]) -> dict[str, Any]:
    """Median and 95th percentile of errors (None without any) and their count."""
    if not errors:
        return {"median": None, "p95": None, "count": 0}
    return {"median": float(np.median(errors)), "p95": float(np.percentile(errors, 95)),
            "count": len(errors)}


def _ratio(a: float, b: float) -> float:
    return float(a) / b if b else float("nan")


def base(label: str) -> str:
    """``cup#2`` -> ``cup``."""
    return label.split("#", 1)[0]


TruthPlaced = TruthObject | TruthRemoved
Placed = TypeVar("Placed", TruthObject, TruthRemoved)


def _action(obj: TruthPlaced) -> str:
    return ActionKind.REMOVE.value if isinstance(obj, TruthRemoved) else obj.action


def _assign(
    truth: Sequence[TruthPlaced], found: Sequence[dict[str, Any]], match_mm: float
) -> list[tuple[int, int]]:
    if not truth or not found:
        return []
    t_xy = np.array([[o.x_mm, o.y_mm] for o in truth])
    f_xy = np.array([[o["x_mm"], o["y_mm"]] for o in found], np.float64)
    distance = np.linalg.norm(t_xy[:, None] - f_xy[None], axis=2)
    same = np.array([[base(o.label) == base(f["label"]) for f in found] for o in truth])
    # prefer the same label among objects in reach, so two neighbours do not swap
    cost = np.where(distance < match_mm, distance - 40.0 * same, 1e6)
    rows, cols = linear_sum_assignment(cost)
    return [(int(r), int(c)) for r, c in zip(rows, cols, strict=True) if cost[r, c] < 1e5]


def score_states(
    truth: Sequence[TruthState],
    events: Sequence[dict[str, Any]],
    known_labels: Collection[str] | None = None,
    config: AnalysisConfig | None = None,
) -> Scores:
    """Recognition, action and position scores of one session's analysed states.

    Args:
        truth: the true static states.
        events: the analysed states (``events.jsonl`` records).
        known_labels: the enrolled objects; a true object of another label (a distractor)
            is right when found as ``unknown``. ``None``: every label is expected as it is.
        config: the run's config: ``segment.min_area_px`` (a true object showing fewer
            pixels is hidden) and the ``evaluation`` gates; None: the defaults.
    """
    config = config or AnalysisConfig()
    gates, min_area_px = config.evaluation, config.segment.min_area_px
    if known_labels is not None:
        known = set(known_labels)

        def expected(obj: Placed) -> Placed:
            return obj if base(obj.label) in known else replace(obj, label=UNKNOWN)

        truth = [replace(s, objects=tuple(expected(o) for o in s.objects),
                         removed=tuple(expected(o) for o in s.removed)) for s in truth]

    def hidden(obj: TruthPlaced) -> bool:
        return isinstance(obj, TruthObject) and obj.visible_px < min_area_px

    scores = Scores()
    times = np.array([e["t"] for e in events]) if events else np.zeros(0)
    for state in truth:
        scores.states_total += 1
        later = np.nonzero((times >= state.start_t - 0.5)
                           & (times <= state.start_t + gates.max_state_delay_s))[0]
        scores.hidden += sum(hidden(o) for o in state.objects)
        if later.size == 0:
            placed: tuple[TruthPlaced, ...] = (*state.objects, *state.removed)
            for obj in placed:
                if not hidden(obj):
                    scores.labels[(base(obj.label), MISSED)] += _action(obj) != ActionKind.REMOVE
                    scores.actions[(_action(obj), MISSED)] += 1
            continue
        scores.states_matched += 1
        event = events[int(later[0])]
        present_truth = state.objects
        present_found = [o for o in event["objects"] if o["action"] != ActionKind.REMOVE]
        pairs = _assign(present_truth, present_found, gates.match_mm)
        matched_truth = {i for i, _ in pairs}
        matched_found = {j for _, j in pairs}
        for i, j in pairs:
            t, f = present_truth[i], present_found[j]
            if hidden(t):
                continue
            scores.labels[(base(t.label), base(f["label"]))] += 1
            scores.actions[(t.action, f["action"])] += 1
            error = float(np.hypot(t.x_mm - f["x_mm"], t.y_mm - f["y_mm"]))
            scores.errors_mm.append(error)
            scores.errors_mm_by_object.setdefault(base(t.label), []).append(error)
        for i, t in enumerate(present_truth):
            if i not in matched_truth and not hidden(t):
                scores.labels[(base(t.label), MISSED)] += 1
                scores.actions[(t.action, MISSED)] += 1
        for j, f in enumerate(present_found):
            if j not in matched_found:
                scores.labels[(SPURIOUS, base(f["label"]))] += 1
        removed_found = [o for o in event["objects"] if o["action"] == ActionKind.REMOVE]
        found_removed = {i for i, _ in _assign(state.removed, removed_found, gates.match_mm)}
        remove = ActionKind.REMOVE.value
        for i in range(len(state.removed)):
            scores.actions[(remove, remove if i in found_removed else MISSED)] += 1
    return scores


def score_activities(
    segments: Sequence[TruthSegment],
    episodes: Sequence[dict[str, Any]],
    frames: Iterable[dict[str, Any]],
    shares: Sequence[float] | None = None,
) -> Scores:
    """Episode accuracy (each true segment against the episode overlapping it most),
    frame-wise accuracy (frames inside true segments; the frame's own, causal ``activity``,
    and in hindsight its episode's label), and early accuracy (the frame's activity once
    each of ``shares`` of a true segment has been seen; ``None``: the default
    tune.observed_shares)."""
    shares = TuneConfig().observed_shares if shares is None else shares
    scores = Scores()
    label_of = {e.get("index"): e.get("activity") for e in episodes}
    for segment in segments:
        best, overlap = None, 0.0
        for episode in episodes:
            shared = min(segment.end_t, episode["end_t"]) - max(segment.start_t, episode["start_t"])
            if shared > overlap:
                best, overlap = episode, shared
        scores.episodes.append((segment.label, None if best is None else best["activity"]))
    # the activity at each share of each true segment: the first frame at or after it
    targets = sorted((s.start_t + share * (s.end_t - s.start_t), share, s.label)
                     for s in segments for share in shares)
    for share in shares:
        scores.early.setdefault(share, [0, 0])
    waiting = 0
    for record in frames:
        t = record["t"]
        while waiting < len(targets) and targets[waiting][0] <= t + 1e-9:
            _, share, label = targets[waiting]
            scores.early[share][0] += record.get("activity") == label
            scores.early[share][1] += 1
            waiting += 1
        truth = next((s.label for s in segments if s.start_t <= t <= s.end_t), None)
        if truth is None:
            continue
        scores.frames_total += 1
        scores.frames_right += record.get("activity") == truth
        in_episode = record.get("episode")
        scores.frames_hindsight += in_episode is not None and label_of.get(in_episode) == truth
    for _, share, _ in targets[waiting:]:  # past the last frame: nothing was found
        scores.early[share][1] += 1
    return scores


def evaluate_session(
    results_dir: Path,
    truth_file: Path,
    known_labels: Collection[str] | None = None,
    config: AnalysisConfig | None = None,
) -> Scores:
    """Every score of one session's results folder against its truth file.

    ``known_labels``: the enrolled objects; ``config``: the run's (see :func:`score_states`).

    Raises:
        SourceError: a result file is missing, or the truth belongs to another session
            (its frame count differs from the results').
    """
    truth = load_truth(truth_file)
    needed = [results_dir / name for name in ("events.jsonl", "frames.jsonl", "activities.json")]
    missing = [p.name for p in needed if not p.is_file()]
    if missing:
        raise SourceError(
            f"{results_dir}: no {', '.join(missing)}; is this a session folder of kitchenact run?"
        )
    activities = read_json(results_dir / "activities.json")
    frames_truth = truth.frames
    analysed = activities.get("frames")
    if isinstance(analysed, int) and analysed > frames_truth:
        raise SourceError(
            f"{truth_file}: the truth has {frames_truth} frames but {results_dir} analysed "
            f"{analysed}; it belongs to another session: pass that session's truth file"
        )
    if analysed not in (None, frames_truth):
        log.warning(
            "%s: %s frames analysed, the truth %s has %s; a time range or a truncated "
            "recording, or the wrong truth file", results_dir, activities.get("frames"),
            truth_file, frames_truth,
        )
    events = list(read_jsonl(results_dir / "events.jsonl"))
    scores = score_states(truth.states, events, known_labels, config)
    shares = None if config is None else config.tune.observed_shares
    scores.merge(score_activities(truth.segments, activities.get("episodes", []),
                                  read_jsonl(results_dir / "frames.jsonl"), shares))
    return scores


def corrupted_activity_scores(
    results_dir: Path, truth_file: Path, recipes: Sequence[Any], config: Any,
    rate: float, mode: str, rng: np.random.Generator, shares: Sequence[float] | None = None,
) -> Scores:
    """Activity scores of a session rescored with a share of its events corrupted.

    Args:
        results_dir: the session's results (events.jsonl, frames.jsonl for the motion).
        truth_file: its truth (segments).
        recipes, config: the recipes and activity settings to rescore with.
        rate: share of the events corrupted. mode: ``drop`` or ``wrong``
            (:func:`~kitchenact_cli.activity.tune.corrupt`).
        rng: the seeded generator of the draws.
        shares: the shares of each true segment early accuracy is read at (``None``: the
            default tune.observed_shares).
    """
    from kitchenact_cli.activity.rescore import load_recorded, score_session
    from kitchenact_cli.activity.tune import corrupt

    segments = load_truth(truth_file).segments
    session = load_recorded(results_dir)
    vocabulary = sorted(set().union(*(r.objects for r in recipes)))
    noisy = corrupt(session, rate, mode, rng, vocabulary)
    frames: list[dict[str, Any]] = []
    result = score_session(noisy, recipes, config, on_frame=frames.append)
    return score_activities(segments, [e.to_record() for e in result.episodes], frames, shares)


def pair_results_with_truth(results: Path, truth: Path) -> list[tuple[Path, Path]]:
    """Session folders of ``results`` with their truth files.

    ``results`` is one session folder or a batch folder of them; ``truth`` is one truth
    file or a folder of ``<session>.truth.yaml``.

    Raises:
        SourceError: nothing to pair.
    """
    if (results / "events.jsonl").is_file():
        folders = [results]
    else:
        folders = sorted(p for p in results.iterdir() if (p / "events.jsonl").is_file()) \
            if results.is_dir() else []
    if not folders:
        raise SourceError(f"{results}: no session results here (no events.jsonl); "
                          "pass the --out folder of kitchenact run")
    if not truth.exists():
        raise SourceError(f"{truth}: no such truth file or folder; pass a NAME.truth.yaml or "
                          "the folder holding them")
    pairs = []
    for folder in folders:
        if truth.is_file():
            pairs.append((folder, truth))
            continue
        name = folder.name
        candidates = [truth / f"{name}.truth.yaml"]
        if "_" in name:  # coffee_mcap: two sessions of one stem in a batch
            candidates.append(truth / f"{name.rsplit('_', 1)[0]}.truth.yaml")
        found = next((c for c in candidates if c.is_file()), None)
        if found is None:
            log.warning("%s: no truth file %s; skipped", folder, candidates[0])
            continue
        pairs.append((folder, found))
    if not pairs:
        raise SourceError(f"{truth}: no truth file matches the sessions in {results}")
    return pairs
