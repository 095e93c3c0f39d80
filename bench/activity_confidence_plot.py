"""The per-frame confidences of one session (method likelihood) against its truth.

Reads a results folder's frames.jsonl (``kitchenact run`` or ``rescore``) and the
session's truth file, and draws every recipe's confidence and "none yet" over time, the
true activities as bands: docs/figures/activity_confidence.png.

Usage:
    python bench/activity_confidence_plot.py RESULTS_DIR TRUTH.yaml OUT.png
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import yaml  # noqa: E402

from kitchenact_cli.activity.likelihood import NONE  # noqa: E402
from kitchenact_cli.outputs.results import read_jsonl  # noqa: E402


def main() -> int:
    if len(sys.argv) != 4:
        print(__doc__.strip().splitlines()[-1].strip())
        return 2
    results, truth_file, out = map(Path, sys.argv[1:])
    frames = [r for r in read_jsonl(results / "frames.jsonl") if "confidence" in r]
    if not frames:
        print(f"{results}: no confidences in frames.jsonl (method likelihood)")
        return 2
    truth = yaml.safe_load(truth_file.read_text())
    times = [r["t"] for r in frames]
    names = sorted(k for k in frames[0]["confidence"] if k != NONE)
    colours = {n: plt.get_cmap("tab10")(i) for i, n in enumerate(names)}
    figure, axis = plt.subplots(figsize=(10, 3.6))
    for name in names:
        axis.plot(times, [r["confidence"][name] for r in frames], color=colours[name],
                  label=name, lw=1.4)
    axis.plot(times, [r["confidence"][NONE] for r in frames], color="0.5", ls="--",
              label="none yet", lw=1.0)
    for segment in truth.get("segments", []):
        axis.axvspan(segment["start_t"], segment["end_t"], ymin=0, ymax=0.04,
                     color=colours.get(segment["label"], "k"))
        axis.text(segment["start_t"], 0.06, f"truth: {segment['label']}", fontsize=8)
    axis.set_ylim(0, 1.05)
    axis.set_xlabel("time (s)")
    axis.set_ylabel("confidence")
    axis.legend(loc="center right", fontsize=8)
    axis.set_title(f"{results.name}: per-frame confidences (sum 1 with none yet)")
    figure.tight_layout()
    figure.savefig(out, dpi=90)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
