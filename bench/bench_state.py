"""Time the analysis of one static state with 5 objects, per stage (the seed's Table 5.2).

Builds a snapshot from the committed enrollment views (five objects pasted apart on the
empty counter), enrolls the models in memory, then times segment, recognise, position and
actions over many repetitions. The seed reports 252.9 ms for the whole state.

    python bench/bench_state.py [--repeat 50]
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import cv2
import numpy as np

from kitchenact_cli.state.actions import Detection, ObjectTracker
from kitchenact_cli.calibration import load_calibration
from kitchenact_cli.config import AnalysisConfig
from kitchenact_cli.vision.enroll import enroll, object_mask
from kitchenact_cli.vision.position import Placing, footprints
from kitchenact_cli.vision.recognise import HistogramRecogniser
from kitchenact_cli.vision.segment import Segmenter

ROOT = Path(__file__).resolve().parents[1]
ENROLL = ROOT / "sample_videos" / "enroll"
OBJECTS = ("cereal", "milk", "coffee", "bowl", "juice")
OFFSETS = ((-200, -120), (-60, 120), (120, -100), (220, 100), (0, 0))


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
    args = parser.parse_args()
    config = AnalysisConfig()
    calibration = load_calibration(ROOT / "calib" / "camera.yaml")
    models = enroll(ENROLL, config, to_counter=calibration.pixels_to_counter).models
    recogniser = HistogramRecogniser(models, config.recognition, config.histogram)
    background, image = snapshot(config)
    segmenter = Segmenter(config.segment, calibration.pixels_to_counter, background)
    wall: dict[str, float] = defaultdict(float)
    cpu: dict[str, float] = defaultdict(float)

    @contextmanager
    def timed(stage: str) -> Iterator[None]:
        # CPU time beside the wall time: on shared cores the wall time swings with the
        # other work, the process's CPU time much less
        clock, used = time.perf_counter(), time.process_time()
        yield
        wall[stage] += time.perf_counter() - clock
        cpu[stage] += time.process_time() - used

    counts = []
    for _ in range(args.repeat):
        with timed("blur"):
            cv2.GaussianBlur(image, (5, 5), 0)
        with timed("segment"):
            regions = segmenter.segment(image)
        with timed("recognise"):
            found = recogniser.recognise_in_frame(
                image, [r.mask for r in regions], [r.bbox for r in regions],
                [r.area_mm2 for r in regions],
            )
        with timed("position"):
            # the regions of a state in one go, as run places them
            places = footprints(calibration, [Placing(r.mask, r.centroid_px, 100.0)
                                              for r in regions])
        with timed("actions"):
            tracker = ObjectTracker(config.actions)
            tracker.update([Detection(f.label, f.distance, x, y, r.bbox)
                            for f, (x, y), r in zip(found, places, regions, strict=True)])
        counts.append(len(regions))
    n = args.repeat
    print(f"regions per state: {sorted(set(counts))}; labels: {[f.label for f in found]}")
    print(f"{'stage':<10} {'mean ms':>8} {'CPU ms':>8}")
    stages = ("segment", "recognise", "position", "actions")
    for stage in stages:
        print(f"{stage:<10} {1000 * wall[stage] / n:8.3f} {1000 * cpu[stage] / n:8.3f}")
    total = sum(wall[s] for s in stages) / n
    total_cpu = sum(cpu[s] for s in stages) / n
    print(f"{'total':<10} {1000 * total:8.3f} {1000 * total_cpu:8.3f}   (seed: 252.9 ms)")
    print(f"one 5x5 GaussianBlur of the frame: {1000 * wall['blur'] / n:.3f} ms "
          f"(CPU {1000 * cpu['blur'] / n:.3f}); state analysis = "
          f"{total / (wall['blur'] / n):.1f} blurs (CPU {total_cpu / (cpu['blur'] / n):.1f})")


if __name__ == "__main__":
    main()
