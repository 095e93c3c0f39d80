"""Touching objects split by colour: two white boxes standing together, rendered by synth."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from kitchenact_cli.config import HistogramConfig, SegmentConfig
from kitchenact_cli.recognise import HistogramRecogniser
from kitchenact_cli.segment import region_from_mask, without_rim
from kitchenact_cli.separate import ColourSeparator, best_pair_split
from kitchenact_cli.synth.scenario import Counter
from kitchenact_cli.synth.scene import Kitchen, Placement

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def kitchen() -> Kitchen:
    return Kitchen(1)  # the samples' kitchen: the committed models were enrolled in it


@pytest.fixture(scope="module")
def recogniser() -> HistogramRecogniser:
    return HistogramRecogniser(ROOT / "models" / "objects.yaml")


def _still(kitchen: Kitchen, labels: list[str], rng_seed: int):
    """A frame of objects placed touching the first one, and its id map (-1 counter)."""
    centre = kitchen.camera.pixel_to_counter([[320, 200]])[0]
    first = Placement(f"{labels[0]}#1", labels[0], float(centre[0]), float(centre[1]), 0.3)
    counter = Counter(kitchen, np.random.default_rng(rng_seed))
    placed = [first]
    for label in labels[1:]:
        placed.append(counter.place(f"{label}#1", label, placed, near=first, touching=True))
    layer = kitchen.render_static(placed)
    return kitchen.finish(layer.color, 0.0, 0), kitchen.camera.distort(layer.ids, nearest=True)


def _explain(bgr, mask, recogniser: HistogramRecogniser):
    region = region_from_mask(mask, None)
    whole = recogniser.recognise(bgr, without_rim(mask))
    separator = ColourSeparator(recogniser.models, HistogramConfig(), SegmentConfig().min_area_px)
    cuts = separator.pair_splits(region, separator.scores(bgr, region), None)
    parts = [part for pair in cuts for part in pair]
    found = recogniser.recognise_in_frame(
        bgr, [without_rim(p.mask, p.bbox) for p in parts], [p.bbox for p in parts]
    )
    thresholds = dict(zip(recogniser.labels, recogniser.thresholds.tolist(), strict=True))
    return whole, best_pair_split(cuts, found, whole, thresholds)


@pytest.mark.parametrize("rng_seed", [1, 4])
def test_two_white_boxes_together_are_split_into_both(kitchen, recogniser, rng_seed) -> None:
    bgr, ids = _still(kitchen, ["milk", "sugar"], rng_seed)
    together = ids >= 0
    whole, best = _explain(bgr, together, recogniser)
    assert whole.distance > 0.25  # the two as one region look like neither
    assert best is not None
    parts, found = best
    assert sorted(f.label for f in found) == ["milk", "sugar"]
    for part, recognition in zip(parts, found, strict=True):
        # each part is mostly the object it is recognised as
        instance = 0 if recognition.label == "milk" else 1
        assert np.mean(ids[part.mask] == instance) > 0.8


@pytest.mark.parametrize("label", ["milk", "sugar", "cereal"])
def test_an_object_alone_is_not_split(kitchen, recogniser, label) -> None:
    bgr, ids = _still(kitchen, [label], 1)
    whole, best = _explain(bgr, ids == 0, recogniser)
    assert whole.label == label
    assert best is None
