"""Touching objects found as one region, split at the waist between them (watershed on
the distance transform)."""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.config import SegmentConfig
from kitchenact_cli.vision.geometry import labels_dtype


def split_touching(
    component: npt.NDArray[np.uint8], config: SegmentConfig
) -> list[npt.NDArray[np.bool_]]:
    """Split one connected component at its distance-transform ridges (watershed).

    Only components less convex than ``config.split_solidity`` are split; two round objects
    touching make a waist, one box does not. A part less than ``config.seed_kept_share`` as
    thick as its seed was deep (a seed on a spur of another part) is no object: its pixels
    go to the parts they hang on.
    """
    return split_with_outline(component, config)[0]


def split_with_outline(
    component: npt.NDArray[np.uint8], config: SegmentConfig
) -> tuple[list[npt.NDArray[np.bool_]], npt.NDArray[np.int32] | None]:
    """:func:`split_touching`, and the component's outline (its largest outer contour)
    when it comes back whole."""
    contours, _ = cv2.findContours(component, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    if not contours:
        return [], None
    contour = max(contours, key=cv2.contourArea)
    hull_area = cv2.contourArea(cv2.convexHull(contour))
    if hull_area <= 0 or cv2.contourArea(contour) / hull_area >= config.split_solidity:
        return [component > 0], contour
    distance = cv2.distanceTransform(component, cv2.DIST_L2, 5)
    peak = float(distance.max())
    seeds = (distance > 0.6 * peak).astype(np.uint8)
    count, markers = cv2.connectedComponents(seeds, connectivity=8, ltype=labels_dtype(seeds))
    if count <= 2:  # one seed: nothing to split
        return [component > 0], contour
    markers = markers.astype(np.int32)  # seeds 1..count-1, 0 = to flood
    # each seed's deepest pixel (a loop: np.maximum.at costs 0.1 ms a call)
    depth = [0.0] + [float(distance[markers == label].max()) for label in range(1, count)]
    outside = component == 0
    markers[outside] = count  # the outside is a label of its own
    image = cv2.cvtColor((distance / peak * 255).astype(np.uint8), cv2.COLOR_GRAY2BGR)
    markers = cv2.watershed(255 - image, markers)
    # The outside's label also takes the component's thin parts (an arm's sleeve, a cup's
    # handle), which the distance map gives no seed a way into: a second flood gives them
    # to the part they hang on. On a flat image with a step at the component's edge, the
    # parts take the whole component (nearest through it) before any flood crosses the edge.
    markers[outside | (markers == count)] = 0
    edge = cv2.cvtColor(outside.astype(np.uint8) * 255, cv2.COLOR_GRAY2BGR)
    flooded = cv2.watershed(edge, markers.copy())
    inside = ~outside
    parts = [(flooded == label) & inside for label in range(1, count)]
    # A seed on a spur of a thick part (a carton's top beside its face) floods the thin
    # fringe around the others: its part is much thinner than its seed was deep. Such a
    # part is no object: its pixels go to the parts they hang on. Each part's own depth:
    # the watershed's lines (-1) between the parts cut them apart.
    own = cv2.distanceTransform(((flooded > 0) & inside).view(np.uint8), cv2.DIST_L2, 5)
    thin = [label for label, part in enumerate(parts, start=1)
            if part.any() and own[part].max() < config.seed_kept_share * depth[label]]
    if thin:
        if count - 1 - len(thin) < 2:
            return [component > 0], contour
        markers[np.isin(markers, thin)] = 0
        flooded = cv2.watershed(edge, markers)
        parts = [(flooded == label) & inside for label in range(1, count)]
    return [part for part in parts if part.any()], None
