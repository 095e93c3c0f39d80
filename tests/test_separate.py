"""Touching objects split by colour: two white boxes standing together, rendered by synth."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from kitchenact_cli.config import (
    HistogramConfig,
    PairSplitConfig,
    PartlyHiddenConfig,
    RejoinOverStillConfig,
    SegmentConfig,
    SettledConfig,
    SplitByPreviousConfig,
)
from kitchenact_cli.state import consistency
from kitchenact_cli.state.joins import Joiner, filled_hull, join_pieces
from kitchenact_cli.state.pieces import Pieces
from kitchenact_cli.state.splits import ColourSeparator, best_pair_split
from kitchenact_cli.synth.scenario import Counter
from kitchenact_cli.synth.scene import Kitchen, Placement
from kitchenact_cli.vision.geometry import region_from_mask, without_rim
from kitchenact_cli.vision.recognise import UNKNOWN, HistogramRecogniser, Recognition

ROOT = Path(__file__).resolve().parents[1]


def _joined(regions, found, recognise, to_counter, fits_one=None, size_gap=None,
            unknown_distance=None):
    """The join steps over pieces of ``regions`` (recognised as ``found``): their regions
    and recognitions after."""
    pieces = Pieces.of_regions(regions, to_counter, found=found)
    join_pieces(pieces, Joiner(recognise, fits_one, size_gap, unknown_distance))
    return pieces.regions, pieces.recognitions


def split_by_previous(still, previous, regions, to_counter, min_area_px):
    pieces = Pieces.of_regions(regions, to_counter)
    consistency.split_by_previous(still, previous, pieces, min_area_px,
                                  SplitByPreviousConfig())
    return pieces.regions


def rejoined_over_still(still, previous, regions, to_counter):
    pieces = Pieces.of_regions(regions, to_counter)
    consistency.rejoin_over_still(still, previous, pieces, RejoinOverStillConfig())
    return pieces.regions


def hidden_in_part(unchanged, previous, still, regions, min_area_px):
    return consistency.hidden_in_part(unchanged, previous, still, regions, min_area_px,
                                      PartlyHiddenConfig())


def settled_regions(still, previous, regions):
    pieces = Pieces.of_regions(regions, None)
    consistency.settle(still, previous, pieces, SettledConfig())
    return {k: p.object_id for k, p in enumerate(pieces) if p.object_id is not None}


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
    cuts = separator.pair_splits(region, separator.scores(bgr, region), Pieces(None),
                                 PairSplitConfig().min_share)
    parts = [part.region for pair in cuts for part in pair]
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
        assert np.mean(ids[part.region.mask] == instance) > 0.8
        assert part.made_by == "pair_split"



@pytest.mark.parametrize("label", ["milk", "sugar", "cereal"])
def test_an_object_alone_is_not_split(kitchen, recogniser, label) -> None:
    bgr, ids = _still(kitchen, [label], 1)
    whole, best = _explain(bgr, ids == 0, recogniser)
    assert whole.label == label
    assert best is None


def _bar_pieces(cuts: list[int]) -> list:
    """A 12 x 120 px bar cut across at the given columns (2 px gaps), as regions."""
    edges = [0, *cuts, 120]
    pieces = []
    for start, end in zip(edges[:-1], edges[1:], strict=True):
        mask = np.zeros((60, 200), bool)
        mask[20:32, 40 + start + (2 if start else 0) : 40 + end] = True
        pieces.append(region_from_mask(mask, None))
    return pieces


def _spoon_when_whole(parts) -> list[Recognition]:
    """A stand-in recogniser: a region is the spoon when it holds nearly all of the bar."""
    return [
        Recognition("spoon", 0.1, "spoon", "v") if p.area_px > 1300
        else Recognition(UNKNOWN, 0.9, "spoon", "v")
        for p in parts
    ]


@pytest.mark.parametrize("cuts", [[60], [40, 80], [30, 60, 90]])
def test_pieces_of_one_thin_object_are_joined(cuts: list[int]) -> None:
    pieces = _bar_pieces(cuts)
    far = np.zeros((60, 200), bool)
    far[45:58, 180:195] = True  # an unknown piece of something else, out of reach
    regions = [*pieces, region_from_mask(far, None)]
    found = _spoon_when_whole(regions)
    assert all(f.label == UNKNOWN for f in found)
    joined, labels = _joined(regions, found, _spoon_when_whole, None)
    assert [f.label for f in labels] == [UNKNOWN, "spoon"]
    assert joined[0].bbox == regions[-1].bbox
    assert joined[1].area_px == sum(p.area_px for p in pieces)


def test_a_piece_nearer_the_views_alone_still_joins_the_rest() -> None:
    """A spoon cut in two whose bowl alone is nearer the spoon's views than the whole:
    the whole is nearer them than the handle, and is one spoon."""
    regions = _bar_pieces([60])
    found = [Recognition("spoon", 0.2, "spoon", "v"), Recognition("spoon", 0.6, "spoon", "v")]
    whole = Recognition("spoon", 0.35, "spoon", "v")
    joined, labels = _joined(regions, found, lambda parts: [whole] * len(parts), None)
    assert labels == [whole]
    assert joined[0].area_px == sum(r.area_px for r in regions)


def test_pieces_as_near_the_views_as_their_union_are_joined() -> None:
    """Seed 142: a spoon's bowl and handle, each 0.135 from the spoon's views, and the two
    together 0.135: the union is no farther than the farther piece, and is one spoon (a
    strict comparison left them two spoons)."""
    regions = _bar_pieces([60])
    found = [Recognition("spoon", 0.135, "spoon", "v")] * 2
    joined, labels = _joined(regions, found, lambda parts: found[:1] * len(parts), None)
    assert labels == found[:1] and joined[0].area_px == sum(r.area_px for r in regions)
    # farther than both pieces, the union is not the one object
    farther = Recognition("spoon", 0.136, "spoon", "v")
    joined, _ = _joined(regions, found, lambda parts: [farther] * len(parts), None)
    assert [r.bbox for r in joined] == [r.bbox for r in regions]


def test_pieces_that_are_nothing_together_stay_apart() -> None:
    regions = _bar_pieces([40, 80])
    found = [Recognition(UNKNOWN, 0.9, "spoon", "v")] * 3
    joined, labels = _joined(regions, found, lambda parts: found[:1] * len(parts), None)
    assert [r.bbox for r in joined] == [r.bbox for r in regions] and labels == found



def _recognise_in(bgr, recogniser: HistogramRecogniser):
    return lambda regions: recogniser.recognise_in_frame(
        bgr, [without_rim(r.mask, r.bbox) for r in regions], [r.bbox for r in regions])


def _fits_one(recogniser: HistogramRecogniser):
    return lambda region, label: recogniser.holds_one(region.area_px, region.area_mm2, label)


def _size_gap(recogniser: HistogramRecogniser):
    return lambda region, label: recogniser.size_gap(region.area_px, region.area_mm2, label)


@pytest.mark.parametrize("label", ["cereal", "sugar"])
def test_an_object_cut_in_two_recognised_pieces_is_joined(kitchen, recogniser, label) -> None:
    bgr, ids = _still(kitchen, [label], 1)
    whole = ids == 0
    # a 2 px line across, as a highlight or a shadow cuts it, where each piece shows enough
    # of the object's colours to be it (cut at the middle, the cereal box's lower half was
    # at the unknown threshold: 0.341 against 0.343, with the models enrolled since 0.326)
    cut = int(np.quantile(np.nonzero(whole)[0], 0.45))
    top, bottom = whole.copy(), whole.copy()
    top[cut - 1 :] = False
    bottom[: cut + 1] = False
    regions = [region_from_mask(top, None), region_from_mask(bottom, None)]
    recognise = _recognise_in(bgr, recogniser)
    found = recognise(regions)
    assert [f.label for f in found] == [label, label]
    joined, labels = _joined(regions, found, recognise, None, _fits_one(recogniser))
    assert [f.label for f in labels] == [label]
    assert labels[0].distance < min(f.distance for f in found)
    assert joined[0].area_px == regions[0].area_px + regions[1].area_px


@pytest.mark.parametrize("label", ["cup", "cereal", "sugar"])
def test_two_like_objects_side_by_side_stay_two(kitchen, recogniser, label) -> None:
    bgr, ids = _still(kitchen, [label, label], 1)
    regions = [region_from_mask(ids == 0, None), region_from_mask(ids == 1, None)]
    recognise = _recognise_in(bgr, recogniser)
    found = recognise(regions)
    assert [f.label for f in found] == [label, label]
    joined, labels = _joined(regions, found, recognise, None, _fits_one(recogniser))
    assert [r.bbox for r in joined] == [r.bbox for r in regions]
    assert labels == found
    if label == "cup":  # their union looks more like the cup's views than either: only
        # its size says it is two
        assert not _fits_one(recogniser)(region_from_mask(ids >= 0, None), label)
        assert len(_joined(regions, found, recognise, None)[0]) == 1


def test_a_carton_top_cut_off_by_its_unseen_side_joins_the_carton(kitchen, recogniser) -> None:
    bgr, ids = _still(kitchen, ["milk"], 1)
    whole = ids == 0
    rows = np.nonzero(whole.any(axis=1))[0]
    cut = int(rows[0] + 0.3 * (rows[-1] - rows[0]))
    top, rest = whole.copy(), whole.copy()
    top[cut - 6 :] = False  # a 12 px band lost to the counter, as a grey side is
    rest[: cut + 6] = False
    regions = [region_from_mask(top, None), region_from_mask(rest, None)]
    recognise = _recognise_in(bgr, recogniser)
    found = recognise(regions)
    assert [f.label for f in found] == [UNKNOWN, "milk"]
    joined, labels = _joined(regions, found, recognise, None, _fits_one(recogniser),
                                  _size_gap(recogniser))
    assert [f.label for f in labels] == ["milk"]
    assert labels[0].distance < found[1].distance
    assert np.mean(whole[joined[0].mask]) > 0.9  # the band between, not the counter around
    assert joined[0].mask[top].all() and joined[0].mask[rest].all()


@pytest.mark.parametrize("box_is_whole", [False, True])
def test_a_far_piece_joins_an_object_only_when_it_is_short_of_one(box_is_whole: bool) -> None:
    box = np.zeros((80, 200), bool)
    box[20:60, 40:100] = True
    rest = np.zeros((80, 200), bool)
    rest[20:32, 112:130] = True  # 12 px on: a band lost between (its top's edge)
    regions = [region_from_mask(box, None), region_from_mask(rest, None)]
    found = [Recognition("sugar", 0.3, "sugar", "v"), Recognition(UNKNOWN, 0.9, "sugar", "v")]
    nearer = [Recognition("sugar", 0.1, "sugar", "v")]
    one_box_px = regions[0].area_px if box_is_whole else float(filled_hull(box | rest).sum())

    def size_gap(region, label: str) -> float:
        return abs(np.log(region.area_px / one_box_px))

    joined, labels = _joined(regions, found, lambda parts: nearer * len(parts), None,
                                 size_gap=size_gap)
    if box_is_whole:  # the union looks more like it, but one whole is there already
        assert [r.bbox for r in joined] == [r.bbox for r in regions] and labels == found
    else:
        assert labels == nearer and joined[0].mask[20:32, 40:130].all()  # band filled


def test_an_object_whole_with_its_far_piece_then_joins_its_other_piece() -> None:
    # a spoon's bowl (unknown alone), 12 px of lost neck, then its handle in two pieces
    # that look less like a spoon together than apart: only bowl and handle make one
    masks = []
    for start, end in ((0, 30), (42, 80), (82, 120)):
        mask = np.zeros((60, 200), bool)
        mask[20:32, 40 + start : 40 + end] = True
        masks.append(mask)
    regions = [region_from_mask(m, None) for m in masks]

    def spoon_like(parts) -> list[Recognition]:
        out = []
        for part in parts:
            holds = [bool(part.mask[m].all()) for m in masks]
            distance = {(True, True, True): 0.1, (True, True, False): 0.4,
                        (False, True, True): 0.6}.get(tuple(holds), 0.5)
            out.append(Recognition(UNKNOWN, 0.9, "spoon", "v") if holds == [True, False, False]
                       else Recognition("spoon", distance, "spoon", "v"))
        return out

    found = spoon_like(regions)
    assert [f.label for f in found] == [UNKNOWN, "spoon", "spoon"]
    joined, labels = _joined(
        regions, found, spoon_like, None,
        size_gap=lambda region, label: abs(np.log(region.area_px / (12 * 120))))
    assert [(f.label, f.distance) for f in labels] == [("spoon", 0.1)]
    assert all(joined[0].mask[m].all() for m in masks)
    assert joined[0].mask[20:32, 70:82].all()  # the lost neck filled


def test_a_thing_a_split_cut_off_an_object_stays_apart(kitchen, recogniser) -> None:
    bgr, ids = _still(kitchen, ["plate", "spoon"], 1)
    regions = [region_from_mask(ids == 0, None), region_from_mask(ids == 1, None)]
    recognise = _recognise_in(bgr, recogniser)
    found = [recognise(regions[:1])[0], Recognition(UNKNOWN, 0.9, "spoon", "v")]
    hull = recognise([region_from_mask(filled_hull(ids >= 0), None)])[0]
    # the plate with the spoon beside it looks more like the plate than the plate alone,
    # and the size test here takes any larger region: only that the two touch (a split
    # parted them) keeps them apart
    assert found[0].label == hull.label == "plate" and hull.distance < found[0].distance
    joined, labels = _joined(regions, found, recognise, None, _fits_one(recogniser),
                                  lambda region, label: -region.area_px)
    assert [r.bbox for r in joined] == [r.bbox for r in regions] and labels == found


def _box_region(shape: tuple[int, int], x0: int, y0: int, x1: int, y1: int):
    mask = np.zeros(shape, bool)
    mask[y0:y1, x0:x1] = True
    return region_from_mask(mask, None)


def test_a_new_object_against_a_still_one_is_cut_off() -> None:
    shape = (100, 200)
    cup = _box_region(shape, 20, 20, 60, 60)
    joined = region_from_mask(cup.mask | _box_region(shape, 60, 25, 110, 70).mask, None)
    parts = split_by_previous({"cup#1"}, {"cup#1": cup}, [joined], None, 150)
    assert sorted(p.area_px for p in parts) == [cup.area_px, 50 * 45]


def test_a_still_object_a_split_cut_through_is_whole_again_and_then_cut_off() -> None:
    # a jar put down against a cup that did not change; the waist split parted the two
    # along a line through the cup (a one-pixel line between the two regions)
    shape = (100, 200)
    cup = _box_region(shape, 20, 20, 60, 60)
    jar = _box_region(shape, 60, 25, 110, 70)
    both = cup.mask | jar.mask
    left, right = both.copy(), both.copy()
    left[:, 45:] = False
    right[:, :46] = False
    pieces = [region_from_mask(left, None), region_from_mask(right, None)]
    # neither piece holds the cup: cut by it, nothing happens
    assert split_by_previous({"cup#1"}, {"cup#1": cup}, pieces, None, 150) == pieces
    joined = rejoined_over_still({"cup#1"}, {"cup#1": cup}, pieces, None)
    assert len(joined) == 1
    assert np.array_equal(joined[0].mask, both)  # the line, inside the cup, filled again
    parts = split_by_previous({"cup#1"}, {"cup#1": cup}, joined, None, 150)
    assert np.array_equal(parts[0].mask, cup.mask) and np.array_equal(parts[1].mask, jar.mask)
    # an object the person handled is not joined again, nor are two regions apart
    assert rejoined_over_still(set(), {"cup#1": cup}, pieces, None) == pieces
    apart = [region_from_mask(cup.mask & (np.arange(200) < 38), None),
             region_from_mask(cup.mask & (np.arange(200) >= 42), None)]
    assert rejoined_over_still({"cup#1"}, {"cup#1": cup}, apart, None) == apart


def test_a_sliver_left_along_a_still_object_is_no_new_object() -> None:
    # the cup's region has grown a 6 px band along its side (its edge, a shadow): once the
    # cup is cut off, the band is no object, however many pixels it has
    shape = (100, 200)
    cup = _box_region(shape, 20, 20, 60, 60)
    band = _box_region(shape, 60, 20, 66, 60)
    grown = region_from_mask(cup.mask | band.mask, None)
    parts = split_by_previous({"cup#1"}, {"cup#1": cup}, [grown], None, 150)
    assert len(parts) == 1 and parts[0].area_px == grown.area_px  # left whole
    # a new object beside the band is still cut off
    box = _box_region(shape, 66, 25, 110, 70)
    joined = region_from_mask(grown.mask | box.mask, None)
    parts = split_by_previous({"cup#1"}, {"cup#1": cup}, [joined], None, 150)
    assert len(parts) == 2 and np.array_equal(parts[0].mask, cup.mask)
    assert parts[1].mask[box.mask].mean() > 0.95


def test_an_object_put_down_in_front_of_an_old_one_leaves_it_still_in_part() -> None:
    shape = (120, 200)
    cup = _box_region(shape, 20, 20, 60, 60)
    box = _box_region(shape, 44, 30, 100, 90)  # in front of the cup's right part
    region = region_from_mask(cup.mask | box.mask, None)
    unchanged = ~box.mask  # the cup's pixels the box does not cover look as they did
    seen = hidden_in_part(unchanged, {"cup#1": cup}, set(), [region], 150)
    assert list(seen) == ["cup#1"]
    assert seen["cup#1"].sum() == 40 * 40 - 16 * 30 and not (seen["cup#1"] & box.mask).any()
    # cut by what is seen of it, the rest is the box, the cup's hidden pixels with it
    seen_cup = region_from_mask(seen["cup#1"], None)
    parts = split_by_previous({"cup#1"}, {"cup#1": seen_cup}, [region], None, 150)
    assert len(parts) == 2 and np.array_equal(parts[0].mask, seen["cup#1"])
    assert np.array_equal(parts[1].mask, box.mask)
    # already still: not asked again
    assert hidden_in_part(unchanged, {"cup#1": cup}, {"cup#1"}, [region], 150) == {}
    # too little of it unchanged: taken away, and what stands there now is something else
    assert hidden_in_part(~cup.mask, {"cup#1": cup}, set(), [region], 150) == {}


def test_an_object_moved_or_put_back_a_little_off_is_not_hidden_in_part() -> None:
    shape = (120, 200)
    cup = _box_region(shape, 20, 20, 60, 60)
    # moved 12 px to the right: counter where its left part stood
    moved = _box_region(shape, 32, 20, 72, 60)
    unchanged = ~(cup.mask ^ moved.mask)  # its middle, of one colour, looks the same
    assert hidden_in_part(unchanged, {"cup#1": cup}, set(), [moved], 150) == {}
    # put back 3 px off beside a neighbour, one region: the band it shifted into is no
    # object in front of it
    milk = _box_region(shape, 63, 20, 110, 70)
    back = region_from_mask(_box_region(shape, 23, 20, 63, 60).mask | milk.mask, None)
    previous = {"cup#1": cup, "milk#1": milk}
    # its edges changed, the band it shifted into beside them
    edges = _box_region(shape, 20, 20, 26, 60).mask | _box_region(shape, 54, 20, 63, 60).mask
    unchanged = ~edges
    assert hidden_in_part(unchanged, previous, {"milk#1"}, [back], 150) == {}


def test_still_objects_that_now_make_one_region_stay_apart() -> None:
    # a shadow or a neighbour's edge joins two objects that did not change
    shape = (100, 200)
    cup = _box_region(shape, 20, 20, 60, 60)
    milk = _box_region(shape, 64, 20, 120, 80)
    bridge = _box_region(shape, 58, 30, 66, 40)  # fewer pixels than an object
    joined = region_from_mask(cup.mask | milk.mask | bridge.mask, None)
    parts = split_by_previous({"cup#1", "milk#1"}, {"cup#1": cup, "milk#1": milk}, [joined],
                              None, 150)
    assert sorted(p.bbox for p in parts) == sorted([cup.bbox, milk.bbox])
    # the milk was handled (not still): the cup is cut off and the rest is what changed
    parts = split_by_previous({"cup#1"}, {"cup#1": cup, "milk#1": milk}, [joined], None, 150)
    assert len(parts) == 2 and np.array_equal(parts[0].mask, cup.mask)
    assert parts[1].mask[milk.mask].all() and not (parts[1].mask & cup.mask).any()


def test_what_a_handled_object_hid_of_a_still_one_stays_with_it() -> None:
    shape = (120, 200)
    glass_seen = _box_region(shape, 20, 40, 60, 80)  # its top was behind the carton
    carton = _box_region(shape, 15, 5, 90, 45)
    glass_now = region_from_mask(_box_region(shape, 20, 20, 60, 80).mask, None)
    previous = {"glass#1": glass_seen, "juice#1": carton}
    # the carton taken away: the glass's top is seen again, not a new object
    parts = split_by_previous({"glass#1"}, previous, [glass_now], None, 150)
    assert len(parts) == 1 and parts[0].area_px == glass_now.area_px
    # the carton put back where it stood: a new region of its own beside the glass
    back = region_from_mask(glass_seen.mask | carton.mask, None)
    parts = split_by_previous({"glass#1"}, previous, [back], None, 150)
    assert len(parts) == 2 and np.array_equal(parts[0].mask, glass_seen.mask)


def test_a_still_object_where_it_stood_is_settled() -> None:
    shape = (100, 200)
    towel = _box_region(shape, 20, 20, 80, 80)
    cup = _box_region(shape, 120, 20, 160, 60)
    previous = {"towel#1": towel, "cup#1": cup}
    frayed = _box_region(shape, 21, 20, 80, 80)  # a pixel column less: the same place
    moved = _box_region(shape, 126, 20, 166, 60)  # 6 px on: IoU 0.74
    regions = [frayed, moved]
    assert settled_regions({"towel#1", "cup#1"}, previous, regions) == {0: "towel#1"}
    # an object handled in between is not settled, even where it stood
    assert settled_regions({"cup#1"}, previous, regions) == {}


def _handle_and_bowl(handle_end: tuple[int, int]):
    """A 6 px wide handle from (20, 100) to ``handle_end`` and a bowl (radius 9) 12 px on
    along it, its neck lost: the two masks (120 x 160 px)."""
    start = np.array([20.0, 100.0])
    end = np.array(handle_end, float)
    along = (end - start) / np.linalg.norm(end - start)
    handle = np.zeros((120, 160), np.uint8)
    cv2.line(handle, (20, 100), handle_end, 1, 6)
    bowl = np.zeros((120, 160), np.uint8)
    centre = end + along * (12 + 9)
    cv2.circle(bowl, (int(round(centre[0])), int(round(centre[1]))), 9, 1, -1)
    return handle.astype(bool), bowl.astype(bool)


def _known_when_holding(pieces, label: str, alone: float, together: float):
    """A stand-in recogniser: the first piece alone is ``label`` at ``alone``, any region
    holding all the pieces is it at ``together`` (a little farther), the rest unknown."""

    def recognise(parts) -> list[Recognition]:
        out = []
        for part in parts:
            holds = [bool(part.mask[p].all()) for p in pieces]
            if all(holds):
                out.append(Recognition(label, together, label, "v"))
            elif holds[0] and part.area_px <= pieces[0].sum() + 2:
                out.append(Recognition(label, alone, label, "v"))
            else:
                out.append(Recognition(UNKNOWN, 0.9, label, "v"))
        return out

    return recognise


def _joined_spoon(regions, found, recognise, handle, bowl) -> np.ndarray:
    """``join_pieces`` of a spoon's handle and bowl (any union no larger than one): the
    one region it makes of them, recognised as the spoon, its mask."""
    joined, labels = _joined(
        regions, found, recognise, None, fits_one=lambda union, label: True,
        size_gap=lambda region, label: abs(np.log(region.area_px / handle.sum())))
    assert [(f.label, f.distance) for f in labels] == [("spoon", 0.31)]
    mask = joined[0].mask
    assert mask[handle].all() and mask[bowl].all()
    return mask


@pytest.mark.parametrize("handle_end", [(110, 100), (90, 40)])
def test_a_thin_objects_piece_off_its_end_is_joined_by_a_neck(handle_end) -> None:
    # a spoon whose steel neck the cleaning lost: its region is as large as one spoon
    # already (its shadow), and the bowl adds little to its colours
    handle, bowl = _handle_and_bowl(handle_end)
    regions = [region_from_mask(handle, None), region_from_mask(bowl, None)]
    recognise = _known_when_holding([handle, bowl], "spoon", 0.30, 0.31)
    found = recognise(regions)
    assert [f.label for f in found] == ["spoon", UNKNOWN]
    mask = _joined_spoon(regions, found, recognise, handle, bowl)
    neck = mask & ~handle & ~bowl
    hull = filled_hull(handle | bowl) & ~handle & ~bowl
    assert 0 < neck.sum() < 0.5 * hull.sum()  # a narrow neck over the 12 px lost
    assert cv2.connectedComponents(mask.astype(np.uint8))[0] == 2  # one piece


def test_a_thin_objects_two_pieces_recognised_alike_are_joined_by_a_neck() -> None:
    # the handle and the bowl each recognised as the spoon, 12 px apart: beyond
    # join_same_object's gap, two spoons until the neck joins them. Each piece alone
    # matches the views far better than the whole (seed 101: 0.007 and 0.012, the
    # whole 0.09): the union need only be the spoon, and one
    handle, bowl = _handle_and_bowl((90, 100))
    regions = [region_from_mask(handle, None), region_from_mask(bowl, None)]

    def recognise(parts) -> list[Recognition]:
        out = []
        for part in parts:
            whole = bool(part.mask[handle].all() and part.mask[bowl].all())
            out.append(Recognition("spoon", 0.31 if whole else 0.02, "spoon", "v"))
        return out

    found = recognise(regions)
    assert [f.label for f in found] == ["spoon", "spoon"]
    mask = _joined_spoon(regions, found, recognise, handle, bowl)
    assert cv2.connectedComponents(mask.astype(np.uint8))[0] == 2  # one piece, by a neck
    # two spoons side by side (the union more than one): they stay two
    joined, _ = _joined(regions, found, recognise, None, fits_one=lambda union, label: False,
                        size_gap=lambda region, label: 0.0)
    assert [r.bbox for r in joined] == [r.bbox for r in regions]


def test_a_thin_objects_piece_unknown_only_by_its_shape_is_joined_by_a_neck() -> None:
    # seed 101: the handle's colours are the spoon's (0.004 from a view) but it is more
    # elongated than every view of the whole spoon, so it is unknown; the bowl alone is
    # the spoon at 0.045, the two joined at 0.054: farther than the bowl, and still the
    # spoon. By its colours the handle is a piece of the spoon, as when both are the spoon
    handle, bowl = _handle_and_bowl((90, 100))
    regions = [region_from_mask(handle, None), region_from_mask(bowl, None)]

    def recognise_as(handle_distance: float):
        def recognise(parts) -> list[Recognition]:
            out = []
            for part in parts:
                if part.mask[handle].all() and part.mask[bowl].all():
                    out.append(Recognition("spoon", 0.31, "spoon", "v"))
                elif part.mask[bowl].all():
                    out.append(Recognition("spoon", 0.045, "spoon", "v"))
                else:
                    out.append(Recognition(UNKNOWN, handle_distance, "spoon", "v",
                                           frozenset({"spoon"})))
            return out
        return recognise

    def join(handle_distance: float, unknown_distance):
        recognise = recognise_as(handle_distance)
        found = recognise(regions)
        assert [f.label for f in found] == [UNKNOWN, "spoon"]
        return _joined(regions, found, recognise, None, fits_one=lambda union, label: True,
                       size_gap=lambda region, label: abs(np.log(region.area_px / handle.sum())),
                       unknown_distance=unknown_distance)

    joined, labels = join(0.004, {"spoon": 0.3}.__getitem__)
    assert [(f.label, f.distance) for f in labels] == [("spoon", 0.31)]
    assert joined[0].mask[handle].all() and joined[0].mask[bowl].all()
    # without the objects' unknown distances, or a piece beyond the spoon's (something
    # else beside it), the union must be nearer the views than the bowl: they stay two
    for handle_distance, unknown_distance in ((0.004, None), (0.5, {"spoon": 0.3}.__getitem__)):
        joined, _ = join(handle_distance, unknown_distance)
        assert [r.bbox for r in joined] == [r.bbox for r in regions]


def test_a_thin_objects_two_unknown_pieces_are_joined_by_a_neck() -> None:
    # neither the handle nor the bowl is enough of the spoon to be recognised alone, and
    # they lie farther apart than the pieces of a region cut by a shadow (14 px)
    handle = np.zeros((120, 160), np.uint8)
    cv2.line(handle, (20, 100), (90, 100), 1, 6)
    bowl = np.zeros((120, 160), np.uint8)
    cv2.circle(bowl, (117, 100), 9, 1, -1)
    handle, bowl = handle.astype(bool), bowl.astype(bool)
    regions = [region_from_mask(handle, None), region_from_mask(bowl, None)]

    def recognise(parts) -> list[Recognition]:
        return [Recognition("spoon", 0.31, "spoon", "v") if part.mask[handle].all()
                and part.mask[bowl].all() else Recognition(UNKNOWN, 0.9, "spoon", "v")
                for part in parts]

    found = recognise(regions)
    assert [f.label for f in found] == [UNKNOWN, UNKNOWN]
    mask = _joined_spoon(regions, found, recognise, handle, bowl)
    assert cv2.connectedComponents(mask.astype(np.uint8))[0] == 2  # one piece, by a neck
    # more than one object of the label together: they stay apart
    joined, labels = _joined(
        regions, found, recognise, None, fits_one=lambda union, label: False,
        size_gap=lambda region, label: 0.0)
    assert [r.bbox for r in joined] == [r.bbox for r in regions]


def test_a_compact_objects_piece_beside_it_is_not_joined_by_a_neck() -> None:
    # a box and a piece of something else beside it (a glass's foot): however alike the
    # union looks, a neck joins only what a thin object is made of
    box = np.zeros((120, 160), bool)
    box[30:90, 40:100] = True
    piece = np.zeros((120, 160), bool)
    piece[95:108, 20:40] = True
    regions = [region_from_mask(box, None), region_from_mask(piece, None)]
    recognise = _known_when_holding([box, piece], "chocolate", 0.14, 0.14)
    found = recognise(regions)
    joined, labels = _joined(
        regions, found, recognise, None, fits_one=lambda union, label: True,
        size_gap=lambda region, label: abs(np.log(region.area_px / box.sum())))
    assert [r.bbox for r in joined] == [r.bbox for r in regions] and labels == found


def test_a_piece_stays_itself_until_a_step_replaces_it() -> None:
    shape = (100, 200)
    cup = _box_region(shape, 20, 20, 60, 60)
    jar = _box_region(shape, 60, 25, 110, 70)
    plate = _box_region(shape, 140, 20, 190, 70)
    pieces = Pieces.of_regions([region_from_mask(cup.mask | jar.mask, None), plate], None)
    plate_piece = pieces[1]
    plate_piece.object_id = "plate#1"  # what an earlier step learnt of it stays with it
    consistency.split_by_previous({"cup#1"}, {"cup#1": cup}, pieces, 150,
                                  SplitByPreviousConfig())
    # the region holding the cup is cut in place, into the cup and the jar; the plate's
    # piece is the same piece, after them
    assert [p.made_by for p in pieces] == ["split_by_previous", "split_by_previous", "segment"]
    assert pieces[2] is plate_piece and pieces[2].object_id == "plate#1"
    assert np.array_equal(pieces[0].region.mask, cup.mask)
    assert np.array_equal(pieces[1].region.mask, jar.mask)
    # a join replaces the two it joins by their union, at the end
    found = [Recognition(UNKNOWN, 0.9, "jar", "v")] * 2 + [Recognition("plate", 0.1, "plate", "v")]
    for piece, recognition in zip(pieces, found, strict=True):
        piece.recognition = recognition
    join_pieces(pieces, Joiner(lambda regions: [Recognition("jar", 0.2, "jar", "v")] * len(
        regions)))
    assert [p.made_by for p in pieces] == ["segment", "join_unknown_pairs"]
    assert pieces[0] is plate_piece and pieces[1].region.area_px == cup.area_px + jar.area_px
