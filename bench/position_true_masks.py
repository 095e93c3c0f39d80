"""How far the height model places tall objects from where they stand, on their true masks.

Each recipe object is rendered alone (``kitchenact_cli.synth``) at random places of a
seed's kitchen; its true silhouette (the renderer's instance ids, no segmentation) goes
through ``position.at_height`` as ``run`` does, at half the object's height, and is compared
with where the object stands (through the same calibration, so only the model's error is
left). The height fraction whose ray meets the footprint best is printed beside it: when
that fraction is far from 0.5 for an object on every camera, the centroid at half height
is the wrong model for that shape, whatever the segmentation does.

    python bench/position_true_masks.py                      # seed 1, calib/camera.yaml
    python bench/position_true_masks.py --seed 12 --calib seed12/calib/camera.yaml
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from kitchenact_cli.calibration import load_calibration
from kitchenact_cli.vision.position import at_height
from kitchenact_cli.synth.objects import SPECS
from kitchenact_cli.synth.scene import Kitchen, Placement

ROOT = Path(__file__).resolve().parents[1]
LABELS = ("cereal", "milk", "sugar", "chocolate", "coffee", "juice", "cup", "glass", "bowl",
          "plate", "spoon")
FRACTIONS = np.linspace(0.0, 1.2, 121)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--calib", type=Path, default=ROOT / "calib" / "camera.yaml")
    parser.add_argument("--places", type=int, default=8)
    args = parser.parse_args()
    kitchen = Kitchen(args.seed)
    calibration = load_calibration(args.calib)
    rng = np.random.default_rng(0)
    print(f"seed {args.seed}, {args.places} places per object; errors in mm")
    print("| object | height mm | median error at 0.5 | worst | best fraction (median) "
          "| median error at it |")
    print("| --- | ---: | ---: | ---: | ---: | ---: |")
    for label in LABELS:
        height = SPECS[label].height
        errors, best, best_errors = [], [], []
        while len(errors) < args.places:
            u, v = rng.uniform(0.15, 0.85) * kitchen.camera.width, rng.uniform(
                0.15, 0.7) * kitchen.camera.height
            x, y = kitchen.camera.pixel_to_counter([[u, v]])[0]
            placement = Placement(f"{label}#1", label, float(x), float(y),
                                  float(rng.uniform(-np.pi, np.pi)))
            ids = kitchen.camera.distort(kitchen.render_static([placement]).ids, nearest=True)
            ys, xs = np.nonzero(ids == 0)
            if xs.size < 50:
                continue
            centroid = (float(xs.mean()), float(ys.mean()))
            # where it stands, through the same calibration
            stands = calibration.pixels_to_counter(
                kitchen.camera.project(np.array([[x, y, 0.0]])))[0]
            miss = [float(np.hypot(*(at_height(calibration, [centroid], height * f)[0]
                                     - stands))) for f in FRACTIONS]
            errors.append(miss[50])
            best.append(FRACTIONS[int(np.argmin(miss))])
            best_errors.append(min(miss))
        print(f"| {label} | {height:.0f} | {np.median(errors):.1f} | {max(errors):.1f} | "
              f"{np.median(best):.2f} | {np.median(best_errors):.1f} |")


if __name__ == "__main__":
    main()
