"""Touching objects of different colours split by histogram back-projection.

Two objects that touch make one foreground region, and its histogram matches neither. Each
pixel's colour cell is scored by every enrolled object's mean histogram (Swain and
Ballard's back-projection), the scores smoothed over a small window, and each pixel given
to the best object; where two or more objects each hold a large connected part, the region
is split along those parts and each part is recognised on its own.
"""

from __future__ import annotations

from collections.abc import Callable

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.config import HistogramConfig
from kitchenact_cli.histogram import cell_indices
from kitchenact_cli.recognise import ModelSet
from kitchenact_cli.segment import Region, region_from_mask

# Smoothing window (px) of the per-object scores: colour labels on a box are small.
WINDOW = 11
# A part must hold this share of the region to count as an object of its own.
MIN_SHARE = 0.12


class ColourSeparator:
    """Splits regions of touching objects using the enrolled models' colours.

    Args:
        models: the enrolled objects (their views' rg histograms).
        histogram: the histogram parameters the models were built with.
        min_area_px: smallest part (px) kept as an object.
    """

    def __init__(self, models: ModelSet, histogram: HistogramConfig, min_area_px: int) -> None:
        self.histogram = histogram
        self.min_area_px = min_area_px
        self.labels = models.labels
        table = np.stack([
            np.mean([view.descriptor.colour for view in obj.views], axis=0)
            for obj in models.objects.values()
        ])
        # log-probability of each cell for each object, floored so no cell is impossible
        self._log_p = np.log(table + 1e-3).astype(np.float32)  # (objects, cells)

    def split(
        self,
        bgr: npt.NDArray[np.uint8],
        region: Region,
        to_counter: Callable[[npt.NDArray[np.float64]], npt.NDArray[np.float64]] | None,
    ) -> list[Region]:
        """The region's objects: itself, or its parts where different objects hold them."""
        x, y, w, h = region.bbox
        mask = region.mask[y : y + h, x : x + w]
        crop = bgr[y : y + h, x : x + w].reshape(-1, 3).astype(np.int32)
        cells = cell_indices(crop, self.histogram).reshape(h, w)
        scores = self._log_p[:, cells]  # (objects, h, w)
        weight = mask.astype(np.float32)
        norm = cv2.boxFilter(weight, -1, (WINDOW, WINDOW), normalize=False) + 1e-6
        smoothed = np.stack([
            cv2.boxFilter(score * weight, -1, (WINDOW, WINDOW), normalize=False) / norm
            for score in scores
        ])
        best = np.argmax(smoothed, axis=0)
        keep: list[npt.NDArray[np.bool_]] = []
        kept_labels: list[int] = []
        minimum = max(self.min_area_px, MIN_SHARE * region.area_px)
        for label in np.unique(best[mask]):
            part = ((best == label) & mask).astype(np.uint8)
            count, components, stats, _ = cv2.connectedComponentsWithStats(part, 8)
            for component in range(1, count):
                if stats[component, cv2.CC_STAT_AREA] >= minimum:
                    keep.append(components == component)
                    kept_labels.append(int(label))
        if len(set(kept_labels)) < 2:
            return [region]
        seeds = np.zeros((h, w), np.int32)
        for index, part in enumerate(keep):
            seeds[part] = index + 1
        # pixels in no kept part: the best-scoring kept object among its labels
        free = mask & (seeds == 0)
        choice = np.argmax(np.stack([smoothed[label] for label in kept_labels]), axis=0)
        seeds[free] = choice[free] + 1
        parts = []
        for index in range(len(keep)):
            full = np.zeros_like(region.mask)
            full[y : y + h, x : x + w] = seeds == index + 1
            if full.any():
                parts.append(region_from_mask(full, to_counter))
        return parts
