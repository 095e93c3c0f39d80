"""Time the analysis of one static state with 5 objects, per stage (the thesis' Table 5.2).

Builds a snapshot from the committed enrollment views (five objects pasted apart on the
empty counter), enrolls the models in memory, then times ``state.stage.analyse_state`` --
the function ``run`` calls on each static state, every step of ``state.steps`` -- over
many repetitions: as a session's first state (a fresh memory), and as a state after one
just like it (every object still: the rules of the previous state run). The thesis reports
252.9 ms for the whole state.

    python bench/bench_state.py [--repeat 50] [--profile 25]

``--profile N``: also the N functions that take most time inside the timed states
(cProfile; the timings above are then those of the profiled run, slower).
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time
from collections import defaultdict
from pathlib import Path

import cv2
import numpy as np

from kitchenact_cli.calibration import load_calibration
from kitchenact_cli.config import AnalysisConfig
from kitchenact_cli.records import Frame
from kitchenact_cli.state.memory import StateMemory
from kitchenact_cli.state.stage import analyse_state
from kitchenact_cli.state.steps import StateTools
from kitchenact_cli.vision.enroll import enroll, object_mask
from kitchenact_cli.vision.recognise import HistogramRecogniser

ROOT = Path(__file__).resolve().parents[1]
ENROLL = ROOT / "sample_videos" / "enroll"
OBJECTS = ("cereal", "milk", "coffee", "bowl", "juice")
OFFSETS = ((-200, -80), (-60, 120), (120, -100), (220, 100), (0, 0))


def snapshot(config: AnalysisConfig) -> tuple[np.ndarray, np.ndarray]:
    background = cv2.imread(str(next(ENROLL.glob("background.*"))))
    image = background.copy()
    for label, (dx, dy) in zip(OBJECTS, OFFSETS, strict=True):
        view = cv2.imread(str(next((ENROLL / label).glob("view_1.*"))))
        mask = object_mask(view, background, config)
        ys, xs = np.nonzero(mask)
        ys2, xs2 = ys + dy, xs + dx
        inside = (ys2 >= 0) & (ys2 < image.shape[0]) & (xs2 >= 0) & (xs2 < image.shape[1])
        image[ys2[inside], xs2[inside]] = view[ys[inside], xs[inside]]
    return background, image


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=50)
    parser.add_argument("--profile", type=int, default=0, metavar="N",
                        help="Print the N functions that take most time in the states.")
    args = parser.parse_args()
    profile = cProfile.Profile() if args.profile else None
    config = AnalysisConfig()
    calibration = load_calibration(ROOT / "calib" / "camera.yaml")
    models = enroll(ENROLL, config, to_counter=calibration.pixels_to_counter).models
    recogniser = HistogramRecogniser(models, config.recognition, config.histogram)
    background, image = snapshot(config)
    # every object placed at 100 mm, as before
    tools = StateTools.build(config, recogniser, calibration, background,
                             {label: 100.0 for label in recogniser.labels})
    frame = Frame(0, 0.0, 0, image)
    blur_wall = blur_cpu = 0.0
    for _ in range(args.repeat):
        clock, used = time.perf_counter(), time.process_time()
        cv2.GaussianBlur(image, (5, 5), 0)
        blur_wall += time.perf_counter() - clock
        blur_cpu += time.process_time() - used
    n = args.repeat
    blur = blur_wall / n
    stages = ("segment", "recognise", "position", "actions")
    for title, fresh in (("a first state", True), ("a state after one like it", False)):
        # CPU time beside the wall time: on shared cores the wall time swings with the
        # other work, the process's CPU time much less
        wall: dict[str, float] = defaultdict(float)
        by_step: dict[str, float] = defaultdict(float)
        total_wall = total_cpu = 0.0
        memory = StateMemory(config.actions)
        analyse_state(frame, memory, tools, config)  # the state before, for the second
        counts, labels = set(), []
        for _ in range(n):
            if fresh:
                memory = StateMemory(config.actions)
            clock, used = time.perf_counter(), time.process_time()
            if profile is not None:
                profile.enable()
            result = analyse_state(frame, memory, tools, config)
            if profile is not None:
                profile.disable()
            total_wall += time.perf_counter() - clock
            total_cpu += time.process_time() - used
            for stage, seconds in result.seconds.items():
                wall[stage] += seconds
            for step, seconds in result.step_seconds.items():
                by_step[step] += seconds
            counts.add(len(result.pieces))
            labels = [piece.label for piece in result.pieces]
        print(f"{title}: regions per state {sorted(counts)}; labels: {labels}")
        print(f"  {'stage':<10} {'mean ms':>8}")
        for stage in stages:
            print(f"  {stage:<10} {1000 * wall[stage] / n:8.3f}")
        slowest = sorted(by_step.items(), key=lambda item: -item[1])[:6]
        print("  slowest steps: " + ", ".join(f"{name} {1000 * seconds / n:.2f}"
                                              for name, seconds in slowest))
        print(f"  {'state':<10} {1000 * total_wall / n:8.3f}   CPU {1000 * total_cpu / n:.3f} ms"
              f" = {total_wall / n / blur:.1f} blurs (CPU {total_cpu / blur_cpu:.1f})"
              "   (thesis: 252.9 ms)")
    print(f"one 5x5 GaussianBlur of the frame: {1000 * blur:.3f} ms "
          f"(CPU {1000 * blur_cpu / n:.3f})")
    if profile is not None:
        pstats.Stats(profile).sort_stats("tottime").print_stats(args.profile)


if __name__ == "__main__":
    main()
