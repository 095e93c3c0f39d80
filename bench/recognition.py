"""Recognition accuracy and speed on the object regions of the synth sessions.

For every frame of every session that has ground truth (``NAME.truth.yaml``, docs/truth.md)
the true mask of each visible object (drifting light, partial occlusion by neighbours and
the arm) is cut out and recognised against the model file, by the seed's colour-only
method and by colour+. Prints:

1. per object, the seed's Table 4.1 layout: TP, FN, FP, TN, precision, recall,
   specificity, accuracy (one-vs-rest over all regions; a region recognised as another
   object or ``unknown`` is a FN for its object);
2. the seed's comparison of OpenCV's four histogram comparisons (correlation, chi-square,
   intersection, Bhattacharyya) on the same regions: 1-NN error rate and time per region,
   every pair through ``cv2.compareHist`` as the seed did;
3. the time to recognise 5 regions (histograms included) with the vectorised recogniser,
   both methods taking turns, and their ratio.

    python bench/recognition.py [--models models/objects.yaml] [--sessions sample_videos]
        [--per-state 3] [--min-px 150] [--calib calib/camera.yaml] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections import Counter
from dataclasses import dataclass, replace
from pathlib import Path

import cv2
import numpy as np

from kitchenact_cli.config import load_config
from kitchenact_cli.vision.recognise import METHODS, UNKNOWN, HistogramRecogniser

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Sample:
    """One truth region: the object's label and a crop of the frame with its mask."""

    session: str
    frame: int
    label: str
    bgr: np.ndarray
    mask: np.ndarray
    area_mm2: float = 0.0


# ----------------------------------------------------------------------------- tables


def table_4_1(truth: list[str], predicted: list[str], labels: list[str]) -> list[dict]:
    """Per object one-vs-rest counts and rates (the seed's Table 4.1)."""
    rows = []
    t = np.array(truth, dtype=object)
    p = np.array(predicted, dtype=object)
    for label in labels:
        tp = int(np.sum((t == label) & (p == label)))
        fn = int(np.sum((t == label) & (p != label)))
        fp = int(np.sum((t != label) & (p == label)))
        tn = int(np.sum((t != label) & (p != label)))
        rows.append(
            {
                "object": label,
                "TP": tp,
                "FN": fn,
                "FP": fp,
                "TN": tn,
                "precision": tp / (tp + fp) if tp + fp else float("nan"),
                "recall": tp / (tp + fn) if tp + fn else float("nan"),
                "specificity": tn / (tn + fp) if tn + fp else float("nan"),
                "accuracy": (tp + tn) / len(t) if len(t) else float("nan"),
            }
        )
    return rows


def print_table_4_1(method: str, rows: list[dict], top1: float) -> None:
    print(f"\n### {method}: per object (one vs rest), top-1 correct {100 * top1:.1f}%\n")
    print("| object | TP | FN | FP | TN | precision | recall | specificity | accuracy |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for r in rows:
        print(
            f"| {r['object']} | {r['TP']} | {r['FN']} | {r['FP']} | {r['TN']} | "
            f"{100 * r['precision']:.1f}% | {100 * r['recall']:.1f}% | "
            f"{100 * r['specificity']:.1f}% | {100 * r['accuracy']:.1f}% |"
        )
    acc = [r["accuracy"] for r in rows if r["TP"] + r["FN"] > 0]
    rec = [r["recall"] for r in rows if r["TP"] + r["FN"] > 0]
    print(f"| **mean** | | | | | | {100 * np.mean(rec):.1f}% | | **{100 * np.mean(acc):.1f}%** |")
    print(f"\nlowest accuracy: {100 * min(acc):.1f}%, lowest recall: {100 * min(rec):.1f}%")


# ----------------------------------------------------------------------------- OpenCV


COMPARISONS = {
    "correlation": (cv2.HISTCMP_CORREL, True),
    "chi-square": (cv2.HISTCMP_CHISQR, False),
    "intersection": (cv2.HISTCMP_INTERSECT, True),
    "bhattacharyya": (cv2.HISTCMP_BHATTACHARYYA, False),
}


def compare_opencv(
    recogniser: HistogramRecogniser, samples: list[Sample], known: set[str]
) -> list[dict]:
    """1-NN with each OpenCV comparison, every pair through cv2.compareHist (the seed)."""
    views = [(label, v.descriptor.colour) for label, v in recogniser.models.views()]
    samples = [s for s in samples if s.label in known]  # 1-NN has no "unknown" answer
    hists = [recogniser.describe(s.bgr, s.mask).colour for s in samples]
    rows = []
    for name, (flag, higher_better) in COMPARISONS.items():
        wrong = 0
        start = time.perf_counter()
        for sample, hist in zip(samples, hists, strict=True):
            scores = [cv2.compareHist(hist, view, flag) for _, view in views]
            best = int(np.argmax(scores) if higher_better else np.argmin(scores))
            wrong += views[best][0] != sample.label
        elapsed = time.perf_counter() - start
        total = len(samples)
        rows.append(
            {
                "comparison": name,
                "error_rate": wrong / total if total else float("nan"),
                "ms_per_region": 1000 * elapsed / len(samples),
            }
        )
    return rows


# ----------------------------------------------------------------------------- timing


def time_five(
    recognisers: dict[str, HistogramRecogniser], samples: list[Sample], repeat: int
) -> dict[str, dict]:
    """Median time (ms) of each recogniser to recognise 5 regions, histograms included.

    The 5 regions are of 5 different objects (as a counter with 5 objects gives), the
    first region of each enrolled label in session order. The recognisers take turns on
    every repetition, so a change of the machine's load hits them alike and their ratio
    holds even when the absolute times drift.
    """
    labels = next(iter(recognisers.values())).labels
    chosen: dict[str, Sample] = {}
    for sample in samples:
        if sample.label in labels and len(chosen) < 5:
            chosen.setdefault(sample.label, sample)
    picked = list(chosen.values()) or samples[:5]
    five = [(s.bgr, s.mask, s.area_mm2) for s in picked]
    times: dict[str, list[float]] = {name: [] for name in recognisers}
    for recogniser in recognisers.values():
        recogniser.recognise_many(five)  # warm-up
    for _ in range(repeat):
        for name, recogniser in recognisers.items():
            start = time.perf_counter()
            recogniser.recognise_many(five)
            times[name].append(time.perf_counter() - start)
    out = {}
    for name, measured in times.items():
        ms = 1000 * np.array(measured)
        out[name] = {
            "median_ms": float(np.median(ms)),
            "min_ms": float(ms.min()),
            "p95_ms": float(np.percentile(ms, 95)),
            "regions": {s.label: int(np.count_nonzero(s.mask)) for s in picked},
        }
    return out


# ----------------------------------------------------------------------------- samples


def load_samples(sessions: Path, per_state: int, min_px: int, calib: Path | None) -> list[Sample]:
    """Truth regions of every synth session below ``sessions`` (docs/truth.md).

    For each static state of a session, ``per_state`` frames evenly spread over it (the
    light drifts during a session), and in each frame every object with at least
    ``min_px`` visible pixels: its visible outline filled is the mask.
    """
    from kitchenact_cli.synth import load_truth

    to_counter = None
    if calib is not None and calib.is_file():
        from kitchenact_cli.calibration import load_calibration

        to_counter = load_calibration(calib).pixels_to_counter
    samples: list[Sample] = []
    for truth_path in sorted(sessions.rglob("*.truth.yaml")):
        stem = truth_path.name[: -len(".truth.yaml")]
        video = truth_path.with_name(f"{stem}.mp4")
        if not video.is_file():
            print(f"skipping {truth_path}: no {video.name}", file=sys.stderr)
            continue
        truth = load_truth(truth_path)
        wanted: dict[int, list] = {}
        for state in truth.states:
            if not state.objects:
                continue
            frames = np.linspace(state.first_frame, state.last_frame, per_state)
            for frame in sorted({int(round(f)) for f in frames}):
                wanted.setdefault(frame, []).extend(state.objects)
        capture = cv2.VideoCapture(str(video))
        index = 0
        while wanted:
            ok, image = capture.read()
            if not ok:
                break
            for obj in wanted.pop(index, []):
                if obj.bbox is None or obj.visible_px < min_px or len(obj.outline) < 3:
                    continue
                mask = np.zeros(image.shape[:2], np.uint8)
                cv2.fillPoly(mask, [obj.outline.reshape(-1, 1, 2).astype(np.int32)], 1)
                x, y, w, h = cv2.boundingRect(mask)
                area = 0.0
                if to_counter is not None:
                    mm = to_counter(obj.outline.astype(np.float64)).astype(np.float32)
                    area = float(abs(cv2.contourArea(mm)))
                samples.append(
                    Sample(
                        stem,
                        index,
                        obj.label,
                        image[y : y + h, x : x + w].copy(),
                        mask[y : y + h, x : x + w].astype(bool),
                        area,
                    )
                )
            index += 1
        capture.release()
    return samples


def enrollment_samples(folder: Path) -> list[Sample]:
    """The enrollment views themselves with their segmented masks, cropped (for timing)."""
    from kitchenact_cli.vision.enroll import enroll

    result = enroll(folder)
    samples = []
    for view in result.views:
        x, y, w, h = cv2.boundingRect(view.mask.astype(np.uint8))
        samples.append(
            Sample(
                "enroll",
                0,
                view.label,
                view.bgr[y : y + h, x : x + w],
                view.mask[y : y + h, x : x + w],
            )
        )
    return samples


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", type=Path, default=ROOT / "models" / "objects.yaml")
    parser.add_argument("--sessions", type=Path, default=ROOT / "sample_videos")
    parser.add_argument(
        "--per-state", type=int, default=3, help="frames per static state, spread over it"
    )
    parser.add_argument(
        "--min-px",
        type=int,
        default=150,
        help="smallest visible object (px) used, as segmentation's minimum",
    )
    parser.add_argument(
        "--calib",
        type=Path,
        default=ROOT / "calib" / "camera.yaml",
        help="calibration for region areas in mm^2 (skipped if absent)",
    )
    parser.add_argument("--repeat", type=int, default=300, help="timing repetitions")
    parser.add_argument("--json", type=Path, help="also write the numbers as JSON")
    parser.add_argument("--config", type=Path, help="kitchenact config (recognition settings)")
    parser.add_argument(
        "--enroll",
        type=Path,
        help="use an enrollment folder's own views instead (timing, smoke test)",
    )
    args = parser.parse_args(argv)

    if args.enroll is not None:
        samples = enrollment_samples(args.enroll)
    else:
        samples = load_samples(args.sessions, args.per_state, args.min_px, args.calib)
    if not samples:
        print(f"no truth regions found below {args.sessions}", file=sys.stderr)
        return 2
    counts = Counter(s.label for s in samples)
    print(
        f"{len(samples)} regions from {len({s.session for s in samples})} sessions: "
        + ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
    )
    results: dict = {"regions": len(samples), "per_label": dict(counts), "methods": {}}
    cfg = load_config(args.config)
    recognisers = {
        m: HistogramRecogniser(args.models, replace(cfg.recognition, method=m), cfg.histogram)
        for m in METHODS
    }
    labels = recognisers["colour"].labels
    known = set(labels)
    for method, recogniser in recognisers.items():
        predicted = [
            r.label
            for r in recogniser.recognise_many([(s.bgr, s.mask, s.area_mm2) for s in samples])
        ]
        truth = [s.label for s in samples]
        # a region of an object nobody enrolled (a distractor) is right when unknown
        expected = [t if t in known else UNKNOWN for t in truth]
        top1 = float(np.mean([p == e for p, e in zip(predicted, expected, strict=True)]))
        unknown = sum(p == UNKNOWN for p in predicted)
        rows = table_4_1(truth, predicted, labels)
        print_table_4_1(method, rows, top1)
        confusions = Counter(
            (t, p) for t, p, e in zip(truth, predicted, expected, strict=True) if p != e
        )
        print(
            "most frequent confusions (truth -> predicted): "
            + ", ".join(f"{t}->{p} x{n}" for (t, p), n in confusions.most_common(8))
        )
        print(f"regions called unknown: {unknown} (threshold {recogniser.threshold:.3f})")
        results["methods"][method] = {
            "top1": top1,
            "unknown": unknown,
            "rows": rows,
            "threshold": recogniser.threshold,
        }

    print("\n### OpenCV histogram comparisons (rg histogram, 1-NN, cv2.compareHist per pair)\n")
    print("| comparison | error rate | ms per region |")
    print("| --- | ---: | ---: |")
    comparison = compare_opencv(recognisers["colour"], samples, known)
    for row in comparison:
        print(
            f"| {row['comparison']} | {100 * row['error_rate']:.1f}% | {row['ms_per_region']:.3f} |"
        )
    results["opencv"] = comparison

    print("\n### Time to recognise 5 regions (histograms included, vectorised distances)\n")
    timings = time_five(recognisers, samples, args.repeat)
    for method, timing in timings.items():
        results["methods"][method]["five_regions"] = timing
        print(
            f"{method}: median {timing['median_ms']:.3f} ms, fastest {timing['min_ms']:.3f} ms, "
            f"p95 {timing['p95_ms']:.3f} ms (regions in px: {timing['regions']})"
        )
    if {"colour", "colour+"} <= set(timings):
        ratio = timings["colour+"]["median_ms"] / timings["colour"]["median_ms"]
        results["colour_plus_to_colour"] = ratio
        print(f"colour+ / colour (medians, measured in turns): {ratio:.2f}")
    load = " / ".join(f"{v:.1f}" for v in os.getloadavg())
    print(f"(load average while timing: {load} on {os.cpu_count()} cores)")
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
