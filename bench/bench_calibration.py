"""Calibration accuracy against rendered truth (``kitchenact synth calibration``).

For each folder of views with a ``camera_truth.yaml``: calibrate from the held-board
views, find the counter from ``table.png`` alone and from all table views (``table.png``
then ``table_2 ...``, the board lying at other places on the counter), and compare with
the truth: intrinsics (relative error of fx, fy; px of cx, cy) and counter positions of
a dense pixel grid over the whole image (the synth counter fills the image) and over the
image inset by 40 px, in mm.

    python bench/bench_calibration.py sample_videos/calibration [MORE_FOLDERS...]
    kitchenact synth calibration /tmp/seed2 --seed 2 && python bench/bench_calibration.py /tmp/seed2
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import cv2
import numpy as np
import yaml

from kitchenact_cli import calibration as cal


def truth_mm(truth: dict, pixels: np.ndarray) -> np.ndarray:
    """Counter mm ``(n, 2)`` of raw pixels ``(n, 2)`` through the true lens and homography."""
    K = np.array(truth["camera_matrix"], float)
    dist = np.array(truth["distortion_coefficients"], float)
    H = np.array(truth["homography_px_to_mm"], float)
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)
    und = cv2.undistortPoints(pixels.reshape(-1, 1, 2), K, dist, P=K, criteria=criteria)
    return cv2.perspectiveTransform(und.reshape(-1, 1, 2), H).reshape(-1, 2)


def table_images(folder: Path) -> list[Path]:
    """``table.png`` first, then the extra table views ``table_2 ...`` in order."""
    extra = [p for p in folder.glob("table_*.*") if p.suffix.lower() in (".png", ".jpg")]
    return [folder / "table.png", *sorted(extra, key=lambda p: int(p.stem.split("_")[1]))]


def evaluate(folder: Path) -> None:
    truth = yaml.safe_load((folder / "camera_truth.yaml").read_text())
    camera_truth = truth["camera"]
    board = cal.BoardSpec(*truth["board"]["inner_corners"], truth["board"]["square_mm"])
    tables = table_images(folder)
    start = time.perf_counter()
    views = cal.collect_views([folder], board, exclude=tables)
    fit = cal.calibrate_intrinsics(views, board)
    found = []
    for path in tables:
        corners, _ = cal.find_board(cv2.imread(str(path)), board)
        if corners is None:
            print(f"{folder}: no board in {path.name}")
            return
        found.append(corners)
    planes = {"table.png": cal.fit_table(found[0], board, fit.K, fit.dist)}
    if len(found) > 1:
        planes[f"{len(found)} tables"] = cal.fit_table(found, board, fit.K, fit.dist)
    seconds = time.perf_counter() - start
    K = np.array(camera_truth["camera_matrix"], float)
    w, h = fit.size
    print(
        f"{folder}: {len(fit.used)} views, RMS {fit.rms:.3f} px, coverage "
        f"{100 * fit.coverage:.0f}%, {len(found)} table views, {seconds:.1f} s"
    )
    print(
        f"  fx {100 * (fit.K[0, 0] / K[0, 0] - 1):+.3f}%"
        f"  fy {100 * (fit.K[1, 1] / K[1, 1] - 1):+.3f}%"
        f"  cx {fit.K[0, 2] - K[0, 2]:+.2f} px  cy {fit.K[1, 2] - K[1, 2]:+.2f} px"
    )
    for label, plane in planes.items():
        camera = cal.CameraCalibration(
            fit.K, fit.dist, fit.size, homography=plane.homography, rvec=plane.rvec, tvec=plane.tvec
        )
        for inset in (2, 40):
            u, v = np.meshgrid(
                np.linspace(inset, w - 1 - inset, 128), np.linspace(inset, h - 1 - inset, 96)
            )
            pixels = np.column_stack([u.ravel(), v.ravel()])
            error = np.linalg.norm(
                camera.pixels_to_counter(pixels) - truth_mm(camera_truth, pixels), axis=1
            )
            print(
                f"  plane from {label:9s} (pose RMS {plane.rms_px:.3f} px), image inset "
                f"{inset:2d} px: median {np.median(error):.2f} mm, "
                f"p95 {np.percentile(error, 95):.2f} mm, worst {error.max():.2f} mm"
            )


if __name__ == "__main__":
    for arg in sys.argv[1:] or ["sample_videos/calibration"]:
        evaluate(Path(arg))
