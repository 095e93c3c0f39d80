from __future__ import annotations

import copy
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from kitchenact_cli.config import HistogramConfig, RecognitionConfig
from kitchenact_cli.errors import ConfigError, ModelError
from kitchenact_cli.vision.recognition import elongation
from kitchenact_cli.vision.recognise import (
    UNKNOWN,
    Descriptor,
    DescriptorParams,
    HistogramRecogniser,
    MethodStats,
    ModelSet,
    ObjectModel,
    ViewModel,
    area_penalty,
    bhattacharyya_matrix,
    busy_share,
    describe,
    load_models,
    models_to_yaml,
    save_models,
)
from kitchenact_cli.calibration import load_calibration
from kitchenact_cli.vision.geometry import fill_holes, region_from_mask, without_rim
from kitchenact_cli.synth.scene import Kitchen, Placement
from tests.test_enroll import OBJECTS, counter, render_view

ROOT = Path(__file__).resolve().parents[1]


def random_histograms(rng: np.random.Generator, n: int, d: int = 102) -> np.ndarray:
    h = rng.random((n, d)) ** 3  # sparse-ish, like real histograms
    h[rng.random((n, d)) < 0.4] = 0
    return (h / h.sum(axis=1, keepdims=True)).astype(np.float32)


def test_bhattacharyya_matrix_equals_cv2_compare_hist() -> None:
    rng = np.random.default_rng(0)
    queries, views = random_histograms(rng, 6), random_histograms(rng, 9)
    views[3] = queries[2]  # identical pair: distance 0
    unnormalised = queries * 3.5  # OpenCV normalises by the sums itself
    ours = bhattacharyya_matrix(queries, views)
    ours_scaled = bhattacharyya_matrix(unnormalised, views)
    for i in range(len(queries)):
        for j in range(len(views)):
            expected = cv2.compareHist(queries[i], views[j], cv2.HISTCMP_BHATTACHARYYA)
            assert ours[i, j] == pytest.approx(expected, abs=1e-6)
            scaled = cv2.compareHist(unnormalised[i], views[j], cv2.HISTCMP_BHATTACHARYYA)
            assert ours_scaled[i, j] == pytest.approx(scaled, abs=1e-6)
    assert ours[2, 3] == pytest.approx(0.0, abs=1e-6)


def _models(seed: int = 0, labels=tuple(OBJECTS), views: int = 5):
    """Models from rendered views with their truth masks (no segmentation involved)."""
    rng = np.random.default_rng(seed)
    background = counter(rng)
    objects = {}
    for label in labels:
        vs = []
        for i in range(views):
            image, mask = render_view(background, label, rng)
            vs.append(ViewModel(f"view_{i + 1}.png", describe(image, mask)))
        objects[label] = ObjectModel(label, tuple(vs))
    stats = {m: MethodStats(0.1, 0.05, 0.3) for m in ("colour", "colour+")}
    return ModelSet(DescriptorParams(), objects, {}, stats), background, rng


@pytest.fixture(scope="module")
def models():
    return _models()


def test_recognises_new_views_with_both_methods(models) -> None:
    model_set, background, _ = models
    rng = np.random.default_rng(42)
    for method in ("colour", "colour+"):
        recogniser = HistogramRecogniser(
            model_set, RecognitionConfig(method=method, unknown_distance=1.0)
        )
        right = 0
        for label in OBJECTS:
            for _ in range(3):
                image, mask = render_view(background, label, rng)
                right += recogniser.recognise(image, mask).label == label
        total = 3 * len(OBJECTS)
        if method == "colour+":
            assert right == total
        else:  # plain white sugar and plate have the same colour histogram
            assert right >= total - 6


def test_colour_plus_separates_same_colour_objects(models) -> None:
    model_set, background, _ = models
    rng = np.random.default_rng(8)
    colour = HistogramRecogniser(model_set, RecognitionConfig(method="colour"))
    plus = HistogramRecogniser(model_set, RecognitionConfig(method="colour+"))
    image, mask = render_view(background, "sugar", rng)
    d_colour = colour.object_distances([colour.describe(image, mask)])[0]
    d_plus = plus.object_distances([plus.describe(image, mask)])[0]
    sugar, plate = colour.labels.index("sugar"), colour.labels.index("plate")
    assert abs(d_colour[sugar] - d_colour[plate]) < 0.05  # colour cannot tell them apart
    assert d_plus[plate] - d_plus[sugar] > 0.04  # the area tells them apart


def test_unknown_threshold_from_stats_and_settable(models) -> None:
    model_set, background, rng = models
    # a green object nobody enrolled
    image = background.copy()
    mask = np.zeros(image.shape[:2], np.uint8)
    cv2.circle(mask, (100, 90), 20, 1, -1)
    image[mask == 1] = (40, 200, 40)
    default = HistogramRecogniser(model_set, RecognitionConfig(method="colour", unknown_factor=1.5))
    # stats own_max 0.1, other_min 0.3: max(1.5 x 0.1, halfway 0.2)
    assert default.threshold == pytest.approx(0.2)
    wide = HistogramRecogniser(model_set, RecognitionConfig(method="colour", unknown_factor=3))
    assert wide.threshold == pytest.approx(0.3)
    result = default.recognise(image, mask)
    assert result.label == UNKNOWN
    assert result.nearest in OBJECTS and result.distance > 0.2
    permissive = HistogramRecogniser(
        model_set, RecognitionConfig(method="colour", unknown_distance=result.distance + 0.01)
    )
    assert permissive.recognise(image, mask).label == result.nearest
    # a stored threshold in the model file wins over the stats
    stored = replace(model_set, unknown_distance={"colour": 0.5})
    assert HistogramRecogniser(stored, RecognitionConfig(method="colour")).threshold == 0.5


def test_recognise_many_equals_one_by_one_and_in_frame(models) -> None:
    model_set, background, _ = models
    rng = np.random.default_rng(4)
    recogniser = HistogramRecogniser(model_set)
    regions = [render_view(background, label, rng) for label in ("milk", "cup", "juice")]
    many = recogniser.recognise_many(regions)
    assert [r.label for r in many] == ["milk", "cup", "juice"]
    for batch, alone in zip(many, [recogniser.recognise(*r) for r in regions], strict=True):
        assert (batch.label, batch.view) == (alone.label, alone.view)
        assert batch.distance == pytest.approx(alone.distance, abs=1e-9)
    # full-frame masks with boxes give the same answers as crops
    image, mask = regions[1]
    x, y, w, h = cv2.boundingRect(mask.astype(np.uint8))
    [framed] = recogniser.recognise_in_frame(image, [mask], [(x, y, w, h)])
    assert framed.label == "cup"
    assert framed.distance == pytest.approx(many[1].distance, abs=1e-9)


def test_model_file_round_trip(models, tmp_path: Path) -> None:
    model_set, background, _ = models
    model_set = replace(model_set, unknown_distance={"colour": 0.2, "colour+": 0.3})
    path = tmp_path / "objects.yaml"
    save_models(path, model_set)
    loaded = load_models(path, DescriptorParams())
    assert loaded.labels == model_set.labels
    assert loaded.unknown_distance == {"colour": 0.2, "colour+": 0.3}
    assert loaded.stats["colour"].own_max == pytest.approx(0.1)
    for label in model_set.labels:
        for a, b in zip(model_set.objects[label].views, loaded.objects[label].views, strict=True):
            assert a.file == b.file
            for cue in ("colour", "lightness", "core", "rim"):
                np.testing.assert_allclose(
                    getattr(a.descriptor, cue), getattr(b.descriptor, cue), atol=1e-6
                )
            assert b.descriptor.area_px == pytest.approx(a.descriptor.area_px, abs=0.1)
    # same answers from the file as from memory
    rng = np.random.default_rng(12)
    image, mask = render_view(background, "coffee", rng)
    mem = HistogramRecogniser(model_set).recognise(image, mask)
    disk = HistogramRecogniser(path).recognise(image, mask)
    assert mem.label == disk.label == "coffee"
    assert disk.distance == pytest.approx(mem.distance, abs=1e-5)
    assert "!!python" not in path.read_text()  # plain YAML, nothing to unpickle


def test_centre_height_round_trips_and_a_bad_one_is_refused(models, tmp_path: Path) -> None:
    model_set, _, _ = models
    label = model_set.labels[0]
    objects = dict(model_set.objects)
    objects[label] = replace(objects[label], centre_height_mm=44.5)
    path = tmp_path / "objects.yaml"
    save_models(path, replace(model_set, objects=objects))
    loaded = load_models(path, DescriptorParams())
    assert loaded.objects[label].centre_height_mm == pytest.approx(44.5)
    assert all(loaded.objects[other].centre_height_mm is None
               for other in model_set.labels[1:])
    assert not loaded.objects[label].centre_from_views
    assert "centre_height_from" not in path.read_text()  # from --positions (or older files)
    # measured from the views' outlines: said so, and read back
    objects[label] = replace(objects[label], centre_from_views=True)
    save_models(path, replace(model_set, objects=objects))
    assert "centre_height_from: views" in path.read_text()
    assert load_models(path, DescriptorParams()).objects[label].centre_from_views
    path.write_text(path.read_text().replace("centre_height_from: views",
                                             "centre_height_from: guessed"))
    with pytest.raises(ModelError, match="centre_height_from"):
        load_models(path, DescriptorParams())
    path.write_text(path.read_text().replace("centre_height_from: guessed",
                                             "centre_height_from: views")
                    .replace("centre_height_mm: 44.5", "centre_height_mm: -3"))
    with pytest.raises(ModelError, match="centre_height_mm"):
        load_models(path, DescriptorParams())


def test_model_with_other_bins_is_refused(models, tmp_path: Path) -> None:
    model_set, _, _ = models
    path = tmp_path / "objects.yaml"
    save_models(path, model_set)
    with pytest.raises(ModelError, match="built with bins = 10, but the config asks for 8"):
        HistogramRecogniser(path, histogram=HistogramConfig(bins=8))
    with pytest.raises(ModelError, match="white_level"):
        HistogramRecogniser(path, histogram=HistogramConfig(white_level=200))


def _write(path: Path, data) -> Path:
    path.write_text(yaml.dump(data, Dumper=getattr(yaml, "CSafeDumper", yaml.SafeDumper)))
    return path


def test_corrupt_model_files_raise_model_error(models, tmp_path: Path) -> None:
    model_set, _, _ = models
    good = models_to_yaml(model_set)
    (tmp_path / "bad.yaml").write_text("objects: [unclosed\n")
    with pytest.raises(ModelError, match="not valid YAML"):
        load_models(tmp_path / "bad.yaml")
    with pytest.raises(ModelError, match="no such model file"):
        load_models(tmp_path / "absent.yaml")
    with pytest.raises(ModelError, match="not a kitchenact object-model file"):
        load_models(_write(tmp_path / "other.yaml", {"camera_matrix": [1, 2]}))
    short = copy.deepcopy(good)
    short["objects"]["milk"]["views"][0]["colour"] = [0.5, 0.5]
    with pytest.raises(ModelError, match="has 2 cells, expected 102"):
        load_models(_write(tmp_path / "short.yaml", short))
    negative = copy.deepcopy(good)
    negative["objects"]["cup"]["views"][1]["lightness"][0] = -1.0
    with pytest.raises(ModelError, match="not a histogram"):
        load_models(_write(tmp_path / "neg.yaml", negative))
    words = copy.deepcopy(good)
    words["objects"]["cup"]["views"][1]["rim"][3] = "lots"
    with pytest.raises(ModelError, match="other than numbers"):
        load_models(_write(tmp_path / "words.yaml", words))
    missing = copy.deepcopy(good)
    del missing["descriptor"]["bins"]
    with pytest.raises(ModelError, match="missing 'bins'"):
        load_models(_write(tmp_path / "nobins.yaml", missing))
    newer = dict(good, version=99)
    with pytest.raises(ModelError, match="version 99"):
        load_models(_write(tmp_path / "newer.yaml", newer))
    (tmp_path / "binary.yaml").write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(ModelError):
        load_models(tmp_path / "binary.yaml")


def test_unknown_method_is_a_config_error(models) -> None:
    with pytest.raises(ConfigError, match="colour, colour\\+"):
        HistogramRecogniser(models[0], RecognitionConfig(method="shape"))


def test_area_penalty_tolerates_occlusion_more_than_growth() -> None:
    cfg = RecognitionConfig(area_tolerance_larger=0.2, area_tolerance_smaller=0.7)
    views = np.array([1000.0])
    p = area_penalty(np.array([1000.0, 600.0, 1300.0, 3000.0, 0.0]), views, cfg)[:, 0]
    assert p[0] == 0 and p[1] == 0  # same size, 40% occluded: free
    assert p[2] == pytest.approx(np.log(1.3) - 0.2)
    assert p[3] > 0.8
    assert p[4] == 0  # unknown area: no penalty


def test_a_tall_object_seen_from_its_side_may_be_larger_than_its_views() -> None:
    # the views are taken near the counter's middle; at its far corner a cup shows its
    # side and its outline on the counter is 1.5x theirs (seed 41's cup): free; 2.5x costs
    # what lies beyond the tolerance
    cfg = RecognitionConfig()
    p = area_penalty(np.array([15000.0, 25000.0]), np.array([10000.0]), cfg)[:, 0]
    assert p[0] == 0
    assert p[1] == pytest.approx(np.log(2.5) - cfg.area_tolerance_larger)


def test_a_region_nothing_can_hide_may_not_be_much_smaller_than_the_views() -> None:
    cfg = RecognitionConfig(area_tolerance_smaller=0.7, area_tolerance_alone=0.25)
    views = np.array([1000.0])
    query = np.array([500.0, 500.0, 900.0])
    p = area_penalty(query, views, cfg, np.array([False, True, True]))[:, 0]
    assert p[0] == 0  # half of it may be hidden by a neighbour
    assert p[1] == pytest.approx(np.log(2) - 0.25)  # alone: half of it is another object
    assert p[2] == 0  # alone and 10% smaller: perspective, not another object


def test_alone_a_half_region_is_penalised_for_its_area(models) -> None:
    model_set, background, rng = models
    recogniser = HistogramRecogniser(model_set, RecognitionConfig(method="colour+"))
    image, mask = render_view(background, "cup", rng)
    rows = np.nonzero(mask.any(axis=1))[0]
    half = mask.copy()
    half[rows[len(rows) // 2] :] = False  # the upper half of the disc
    beside, alone = recogniser.recognise_many([(image, half)] * 2, alone=[False, True])
    assert beside.label == "cup"  # a neighbour may hide the other half
    # alone, a region half the size of every view costs the area beyond the tolerance
    cfg = recogniser.config
    assert alone.distance - beside.distance > 0.7 * cfg.weight_area * (
        np.log(mask.sum() / half.sum()) - cfg.area_tolerance_alone)


def test_descriptor_of_thin_region_keeps_its_pixels() -> None:
    image = np.full((20, 20, 3), (30, 30, 200), np.uint8)
    mask = np.zeros((20, 20), bool)
    mask[10, 2:18] = True  # one pixel thick: eroding would remove it all
    d: Descriptor = describe(image, mask)
    assert d.area_px == 16
    assert d.colour.sum() == pytest.approx(1.0)


def test_colour_plus_calls_an_ambiguous_region_unknown(models) -> None:
    model_set, _, _ = models
    coffee = model_set.objects["coffee"].views[0].descriptor
    chocolate = model_set.objects["chocolate"].views[0].descriptor
    probe = HistogramRecogniser(model_set, RecognitionConfig(unknown_distance=10.0))
    coffee_i, chocolate_i = probe.labels.index("coffee"), probe.labels.index("chocolate")

    def mix(alpha: float) -> Descriptor:
        cues = ("soft", "lightness", "core", "rim")
        return replace(
            coffee,
            **{c: (1 - alpha) * getattr(coffee, c) + alpha * getattr(chocolate, c) for c in cues},
        )

    # the mix between two objects that is as near one as the other
    def gap(alpha: float) -> float:
        d = probe.object_distances([mix(alpha)])[0]
        return abs(d[coffee_i] - d[chocolate_i])

    middle = mix(min(np.linspace(0.3, 0.8, 51), key=gap))
    d = np.sort(probe.object_distances([middle])[0])
    assert d[0] > 0.95 * d[1]
    threshold = 1.5 * d[0]  # near enough to count, were it not ambiguous
    cfg = RecognitionConfig(method="colour+", unknown_distance=threshold)
    [ambiguous] = HistogramRecogniser(model_set, cfg).classify([middle])
    assert ambiguous.label == UNKNOWN
    assert ambiguous.nearest in ("coffee", "chocolate")
    [plain] = HistogramRecogniser(model_set, replace(cfg, ambiguity_ratio=1.0)).classify([middle])
    assert plain.label == ambiguous.nearest
    # an enrolled view itself is unambiguous
    [clear] = HistogramRecogniser(model_set, cfg).classify([coffee])
    assert clear.label == "coffee"


def test_batched_descriptors_equal_region_by_region_histograms(models) -> None:
    from kitchenact_cli.vision.histogram import (
        cell_images,
        lightness_of_totals,
        rg_histogram,
        soft_histograms,
    )
    from kitchenact_cli.vision.recognise import border_distance, describe_many, inner_mask

    _, background, _ = models
    rng = np.random.default_rng(31)
    regions = [render_view(background, label, rng) for label in ("milk", "cup", "juice")]
    thin = np.zeros(background.shape[:2], bool)
    thin[50, 20:80] = True  # no core: core and rim fall back to the whole
    regions.append((background, thin))
    params = DescriptorParams(max_pixels=0)
    batch = describe_many([(b, m, 12.5) for b, m in regions], params)
    cfg = params.histogram
    for (bgr, mask), d in zip(regions, batch, strict=True):
        inner = inner_mask(mask, 1)
        np.testing.assert_allclose(d.colour, rg_histogram(bgr, inner, cfg), atol=1e-6)
        _, totals, fine = cell_images(bgr, cfg)
        dist = border_distance(mask)
        core = inner & (dist > np.median(dist[inner]))  # the inner half farthest from the border
        rim = inner & ~core
        parts = [core, rim] if core.any() and rim.any() else [inner, inner]
        expected = soft_histograms(fine, [inner, *parts], 10)
        np.testing.assert_allclose(np.stack([d.soft, d.core, d.rim]), expected, atol=1e-6)
        np.testing.assert_allclose(d.lightness, lightness_of_totals(totals[inner], 8), atol=1e-6)
        assert d.area_px == mask.sum() and d.area_mm2 == 12.5
        assert d.mean_lightness == pytest.approx(totals[inner].mean() / 3)


def test_inner_mask_and_core_of_a_disc() -> None:
    from kitchenact_cli.vision.recognition.descriptors import (
        _inner_pixels,
        _rim_pixels,
        border_distance,
        inner_mask,
    )

    mask = np.zeros((41, 41), np.uint8)
    cv2.circle(mask, (20, 20), 15, 1, -1)
    inner = inner_mask(mask, 1)
    # the edge ring is gone, nothing else
    assert not np.any(inner & (mask == 0))
    assert 0.85 < inner.sum() / mask.sum() < 0.95
    assert border_distance(mask)[20, 20] > 14
    image = np.zeros((41, 41, 3), np.uint8)
    params = DescriptorParams(max_pixels=0, core_share=0.5)
    pixels = _inner_pixels([(image, mask, 0.0)], params)
    assert pixels.areas == [mask.sum()] and pixels.sizes.tolist() == [inner.sum()]
    np.testing.assert_array_equal(pixels.dist, border_distance(mask)[inner])
    core = ~_rim_pixels(pixels, 0.5)
    assert 0.4 < core.mean() < 0.6
    ys, xs = np.nonzero(inner)  # the pixels come in row-major order
    radius = np.hypot(xs - 20, ys - 20)
    assert radius[core].max() < radius[~core].min() + 1.5


def _odd_regions(seed: int) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """Regions of every kind a batch mixes: sizes over and under the pixel budget (other
    sampling steps), a thin line, a single pixel, a uint8 mask, a region at the image edge."""
    rng = np.random.default_rng(seed)
    regions = []
    for i, (h, w) in enumerate([(120, 150), (40, 33), (70, 9), (1, 1), (90, 60), (25, 80)]):
        image = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
        mask = np.zeros((h, w), np.uint8)
        cv2.ellipse(mask, (w // 2, h // 2), (w // 2, h // 2), 0, 0, 360, 1, -1)
        if i == 2:
            mask[:] = 0
            mask[5:60, 4] = 1  # a line: no inner pixels, used whole
        if i == 3:
            mask[:] = 1
        if i == 4:
            mask[:, :20] = 1  # touches the image edge
        regions.append((image, mask * 255 if i == 1 else mask.astype(bool), float(i)))
    return regions


@pytest.mark.parametrize("max_pixels", [3000, 700, 0])
def test_a_batch_describes_each_region_as_it_would_alone(max_pixels: int) -> None:
    from kitchenact_cli.vision.recognise import describe_many

    regions = _odd_regions(max_pixels)
    params = DescriptorParams(max_pixels=max_pixels)
    for extended in (True, False):
        batch = describe_many(regions, params, extended=extended)
        for region, together in zip(regions, batch, strict=True):
            [alone] = describe_many([region], params, extended=extended)
            for name in ("colour", "soft", "lightness", "core", "rim"):
                np.testing.assert_array_equal(getattr(together, name), getattr(alone, name))
            assert together.area_px == alone.area_px == np.count_nonzero(region[1])
            assert (together.area_mm2, together.mean_lightness) == (
                alone.area_mm2,
                alone.mean_lightness,
            )


def test_descriptors_do_not_depend_on_the_memory_layout() -> None:
    from kitchenact_cli.vision.recognise import describe_many

    rng = np.random.default_rng(21)
    frame = rng.integers(0, 256, (200, 260, 3), dtype=np.uint8)
    mask = np.zeros((200, 260), bool)
    cv2.ellipse(mask.view(np.uint8), (130, 100), (70, 50), 0, 0, 360, 1, -1)
    y, x, h, w = 45, 55, 110, 150
    crop, crop_mask = frame[y : y + h, x : x + w], mask[y : y + h, x : x + w]
    layouts = [
        (np.ascontiguousarray(crop), np.ascontiguousarray(crop_mask)),  # a copied crop
        (crop, crop_mask),  # a view into the frame, rows apart
        (crop[:, :, ::-1][:, :, ::-1], crop_mask),  # negative channel strides
        (np.asfortranarray(crop), crop_mask.astype(np.uint8)),
    ]
    for max_pixels in (0, 2000):  # whole, and sampled on a grid
        params = DescriptorParams(max_pixels=max_pixels)
        reference = describe_many([(*layouts[0], 0.0)], params)[0]
        for bgr, m in layouts[1:]:
            d = describe_many([(bgr, m, 0.0)], params)[0]
            for name in ("colour", "soft", "lightness", "core", "rim"):
                np.testing.assert_array_equal(getattr(d, name), getattr(reference, name))
    with pytest.raises(ValueError, match="uint8"):
        describe_many([(crop.astype(np.float32), crop_mask, 0.0)], params)


@pytest.mark.parametrize("method", ["colour", "colour+"])
def test_recognise_many_equals_classify_of_the_descriptors(models, method: str) -> None:
    from kitchenact_cli.vision.recognise import describe_many

    model_set, background, _ = models
    rng = np.random.default_rng(8)
    regions = [render_view(background, label, rng) for label in ("milk", "sugar", "cup")]
    regions = [(image, mask, 0.0) for image, mask in regions]
    regions += _odd_regions(3)[:2]
    recogniser = HistogramRecogniser(model_set, RecognitionConfig(method=method))
    fast = recogniser.recognise_many(regions)
    slow = recogniser.classify(
        describe_many(regions, model_set.params, extended=method == "colour+")
    )
    assert [(r.label, r.nearest, r.view) for r in fast] == [
        (r.label, r.nearest, r.view) for r in slow
    ]
    np.testing.assert_allclose([r.distance for r in fast], [r.distance for r in slow], atol=1e-12)
    assert [r.label for r in fast[:3]] == ["milk", "sugar", "cup"]
    assert recogniser.recognise_many([]) == []


def test_an_object_with_spread_views_gets_its_own_wider_threshold(models) -> None:
    model_set, _, _ = models
    # "odd": one view like the cup, one like the juice: its views are far apart
    odd = ObjectModel(
        "odd", (model_set.objects["cup"].views[0], model_set.objects["juice"].views[0])
    )
    wide = replace(model_set, objects={**model_set.objects, "odd": odd})
    recogniser = HistogramRecogniser(wide, RecognitionConfig(method="colour"))
    thresholds = dict(zip(recogniser.labels, recogniser.thresholds, strict=True))
    views = bhattacharyya_matrix(
        odd.views[0].descriptor.colour[None], odd.views[1].descriptor.colour[None]
    )[0, 0]
    assert thresholds["odd"] == pytest.approx(recogniser.config.unknown_factor * views)
    assert thresholds["odd"] > recogniser.threshold
    assert thresholds["milk"] == pytest.approx(recogniser.threshold)
    # a set unknown_distance holds for every object
    fixed = HistogramRecogniser(wide, RecognitionConfig(method="colour", unknown_distance=0.3))
    assert np.all(fixed.thresholds == 0.3)


def test_an_object_fragile_under_perturbation_gets_a_wider_colour_plus_threshold(
    models, tmp_path: Path
) -> None:
    model_set, _, _ = models
    cup = model_set.objects["cup"]
    fragile = replace(model_set, objects={
        **model_set.objects, "cup": ObjectModel("cup", cup.views, {"colour": 0.9, "colour+": 0.4}),
    })
    plus = HistogramRecogniser(fragile, RecognitionConfig(method="colour+"))
    thresholds = dict(zip(plus.labels, plus.thresholds, strict=True))
    assert thresholds["cup"] == pytest.approx(max(plus.threshold, RecognitionConfig().perturbed_factor * 0.4))
    assert thresholds["cup"] > plus.threshold
    assert thresholds["milk"] == pytest.approx(plus.threshold)
    # the seed's colour method keeps its thresholds
    colour = HistogramRecogniser(fragile, RecognitionConfig(method="colour"))
    plain = HistogramRecogniser(model_set, RecognitionConfig(method="colour"))
    np.testing.assert_allclose(colour.thresholds, plain.thresholds)
    # the distances travel in the model file; a bad one is refused
    path = tmp_path / "objects.yaml"
    save_models(path, fragile)
    assert load_models(path).objects["cup"].perturbed == {"colour": 0.9, "colour+": 0.4}
    data = yaml.safe_load(path.read_text())
    data["objects"]["cup"]["perturbed"] = {"colour+": "far"}
    with pytest.raises(ModelError, match="perturbed"):
        load_models(_write(tmp_path / "bad.yaml", data))


def _check_pattern(size: int = 60, square: int = 6) -> np.ndarray:
    yy, xx = np.mgrid[:size, :size]
    white = ((yy // square + xx // square) % 2 == 0)[..., None]
    return np.where(white, np.uint8(235), np.array([180, 60, 40], np.uint8)).astype(np.uint8)


def test_busy_share_tells_a_checked_cloth_from_a_plain_face() -> None:
    mask = np.ones((60, 60), bool)
    checked = _check_pattern()
    plain = np.full((60, 60, 3), (230, 230, 235), np.uint8)
    noisy = np.clip(plain + np.random.default_rng(0).normal(0, 2, plain.shape), 0, 255)
    assert busy_share(checked, mask) > 0.4
    assert busy_share(noisy.astype(np.uint8), mask) < 0.05
    # the white squares alone (a colour split's part): holes filled, still busy
    white_only = np.all(checked == 235, axis=2)
    white_only[0, :] = white_only[-1, :] = white_only[:, 0] = white_only[:, -1] = True
    assert busy_share(checked, white_only) > 0.3
    assert np.isnan(busy_share(checked, np.eye(60, dtype=bool)))  # a line: no inside


def test_a_region_much_busier_than_an_object_is_not_it(tmp_path: Path) -> None:
    kitchen = Kitchen(1)
    calibration = load_calibration(ROOT / "calib" / "camera.yaml")
    data = yaml.safe_load((ROOT / "models" / "objects.yaml").read_text())
    assert all("busy" in view for obj in data["objects"].values() for view in obj["views"])
    for obj in data["objects"].values():
        for view in obj["views"]:
            del view["busy"]
    plain_path = tmp_path / "objects.yaml"
    plain_path.write_text(yaml.safe_dump(data))
    # a threshold wide enough (and no ambiguity test) that the checked towel passes for
    # the milk carton by colour
    wide = RecognitionConfig(unknown_distance=0.6, ambiguity_ratio=1.0)
    with_texture = HistogramRecogniser(ROOT / "models" / "objects.yaml", wide)
    colour_only = HistogramRecogniser(plain_path, wide)
    for label in ("towel", "milk"):
        centre = kitchen.camera.pixel_to_counter([[320, 240]])[0]
        layer = kitchen.render_static([Placement(f"{label}#1", label, *map(float, centre), 0.3)])
        bgr = kitchen.finish(layer.color, 0.0, 0)
        region = region_from_mask(kitchen.camera.distort(layer.ids, nearest=True) >= 0,
                                  calibration.pixels_to_counter)
        args = (bgr, [without_rim(region.mask, region.bbox)], [region.bbox],
                [region.area_mm2])
        found = with_texture.recognise_in_frame(*args)[0]
        before = colour_only.recognise_in_frame(*args)[0]
        assert before.label == "milk"
        if label == "towel":
            assert found.label == UNKNOWN
            # reported by its colours, as before the texture test
            assert (found.nearest, found.distance) == (before.nearest, before.distance)
        else:
            assert found == before


def test_busy_is_optional_in_a_model_file_and_checked(models, tmp_path: Path) -> None:
    model_set, _, _ = models
    path = tmp_path / "objects.yaml"
    save_models(path, model_set)
    loaded = load_models(path, DescriptorParams())
    for label in model_set.labels:
        assert loaded.objects[label].busy == pytest.approx(model_set.objects[label].busy,
                                                           abs=1e-4)
        assert 0.0 <= loaded.objects[label].busy <= 1.0
    text = path.read_text()
    path.write_text(text.replace("busy: ", "busy: 7", 1))
    with pytest.raises(ModelError, match="busy must be a share"):
        load_models(path, DescriptorParams())


def test_a_part_of_a_region_refused_for_texture_is_held_to_it_whatever_its_size() -> None:
    kitchen = Kitchen(1)
    calibration = load_calibration(ROOT / "calib" / "camera.yaml")
    wide = RecognitionConfig(unknown_distance=0.6, ambiguity_ratio=1.0)
    recogniser = HistogramRecogniser(ROOT / "models" / "objects.yaml", wide)
    centre = kitchen.camera.pixel_to_counter([[320, 240]])[0]
    layer = kitchen.render_static([Placement("towel#1", "towel", *map(float, centre), 0.3)])
    bgr = kitchen.finish(layer.color, 0.0, 0)
    mask = kitchen.camera.distort(layer.ids, nearest=True) >= 0
    whole = region_from_mask(mask, calibration.pixels_to_counter)

    def recognise(region, held_to=None):
        return recogniser.recognise_in_frame(
            bgr, [without_rim(region.mask, region.bbox)], [region.bbox], [region.area_mm2],
            held_to=held_to,
        )[0]

    assert "milk" in recognise(whole).refused
    # a third of the towel: too small a part of the carton's size to be held to its texture
    x, _, w, _ = whole.bbox
    third = mask.copy()
    third[:, x + int(0.3 * w):] = False
    part = region_from_mask(third, calibration.pixels_to_counter)
    assert recognise(part).label == "milk"
    held = recognise(part, held_to=[recognise(whole).refused])
    assert held.label != "milk" and "milk" in held.refused


def test_busy_share_follows_its_settings() -> None:
    mask = np.ones((60, 60), bool)
    checked = _check_pattern()
    defaults = RecognitionConfig()
    assert busy_share(checked, mask, defaults) == busy_share(checked, mask)
    assert busy_share(checked, mask, replace(defaults, busy_laplacian=1e6)) == 0.0
    too_few = replace(defaults, busy_min_px=60 * 60 + 1)  # more than the region holds
    assert np.isnan(busy_share(checked, mask, too_few))


def test_default_unknown_distance_follows_its_settings() -> None:
    from kitchenact_cli.vision.recognition import default_unknown_distance

    stats = MethodStats(own_max=0.2, own_median=0.1, other_min=0.1)
    defaults = RecognitionConfig()
    # 2.4 x 0.2 is held to max(1.7 x 0.1, 0.3): the floor
    assert default_unknown_distance(stats, defaults) == pytest.approx(0.3)
    assert default_unknown_distance(
        stats, replace(defaults, min_unknown=0.4)) == pytest.approx(0.4)
    assert default_unknown_distance(
        stats, replace(defaults, other_limit=4.5)) == pytest.approx(0.45)


def _same_models(a: ModelSet, b: ModelSet) -> bool:
    """Every field alike, the histograms to the bit."""
    pairs = [(va.descriptor, vb.descriptor) for oa, ob in zip(
        a.objects.values(), b.objects.values(), strict=True) for va, vb in zip(
        oa.views, ob.views, strict=True)]
    return models_to_yaml(a) == models_to_yaml(b) and all(
        np.array_equal(getattr(da, cue), getattr(db, cue))
        and getattr(da, cue).dtype == getattr(db, cue).dtype
        for da, db in pairs for cue in ("colour", "soft", "lightness", "core", "rim"))


def test_the_npz_beside_a_model_file_is_read_in_its_place(tmp_path) -> None:
    from kitchenact_cli.vision.recognition import sidecar_path, write_sidecar

    committed = ROOT / "models" / "objects.yaml"
    path = tmp_path / "objects.yaml"
    path.write_text(committed.read_text())
    from_yaml = load_models(path)  # no .npz yet: the YAML
    write_sidecar(path)
    assert sidecar_path(path).is_file()
    assert _same_models(load_models(path), from_yaml)
    save_models(path, from_yaml)  # enroll writes both
    assert _same_models(load_models(path), from_yaml)
    # a damaged histogram in the .npz is refused by the same checks as in the YAML
    arrays = dict(np.load(sidecar_path(path)))
    arrays["cue_colour"][0] = -1.0
    np.savez(sidecar_path(path), **arrays)
    with pytest.raises(ModelError, match="colour is not a histogram"):
        load_models(path)
    # the YAML edited after the .npz was written: the YAML counts
    data = yaml.safe_load(path.read_text())
    data["unknown_distance"]["colour+"] = 0.123
    _write(path, data)
    assert load_models(path).unknown_distance["colour+"] == 0.123
    sidecar_path(path).write_bytes(b"not a zip")  # unreadable: the YAML again
    assert load_models(path).unknown_distance["colour+"] == 0.123


def test_elongation_is_the_rotated_rectangles_long_over_short_side() -> None:
    square = np.zeros((50, 50), bool)
    square[10:30, 10:30] = True
    assert elongation(square) == pytest.approx(1.0)
    bar = np.zeros((120, 120), bool)
    cv2.line(bar.view(np.uint8), (10, 10), (100, 100), 1, 5)  # turned 45 degrees
    assert 15.0 < elongation(bar) < 30.0
    assert np.isnan(elongation(np.zeros((5, 5), bool)))


def _steel(length: int, width: int, angle: float) -> tuple[np.ndarray, np.ndarray]:
    """A grey bar on a dark counter and its mask: a spoon's handle or a knife."""
    image = np.full((160, 160, 3), (40, 50, 60), np.uint8)
    mask = np.zeros((160, 160), np.uint8)
    box = cv2.boxPoints(((80.0, 80.0), (float(length), float(width)), angle))
    cv2.fillPoly(mask, [np.round(box).astype(np.int32)], 1)
    rng = np.random.default_rng(length + width)
    steel = np.clip(rng.normal(190.0, 6.0, image.shape), 0, 255).astype(np.uint8)
    image[mask > 0] = steel[mask > 0]
    return image, mask.astype(bool)


def test_a_region_much_more_elongated_than_every_view_is_not_that_object() -> None:
    views = tuple(ViewModel(f"view_{i}.png", describe(*_steel(60, 12, a)))
                  for i, a in enumerate((0.0, 30.0, 75.0, 120.0, 160.0)))
    spoon = ObjectModel("spoon", views, {"colour": 0.3, "colour+": 0.2})
    models = ModelSet(DescriptorParams(), {"spoon": spoon})
    recogniser = HistogramRecogniser(models, RecognitionConfig(unknown_distance=0.5))
    assert 4.0 < spoon.elongation < 6.0
    another_spoon = _steel(62, 12, 50.0)
    knife = _steel(110, 7, 50.0)  # the same steel, longer and thinner
    assert recogniser.recognise(*another_spoon).label == "spoon"
    found = recogniser.recognise(*knife)
    assert found.label == UNKNOWN
    assert found.nearest == "spoon" and found.refused == frozenset({"spoon"})
    # the batch path says the same; off, the knife passes for the spoon by its colours
    assert [r.label for r in recogniser.recognise_many([another_spoon, knife])] == [
        "spoon", UNKNOWN]
    off = HistogramRecogniser(models, RecognitionConfig(unknown_distance=0.5,
                                                        elongation_margin=0.0))
    assert off.recognise(*knife).label == "spoon"
    # a piece much smaller than the spoon (its handle alone) is not held to its shape
    small = HistogramRecogniser(models, RecognitionConfig(unknown_distance=0.5,
                                                          elongation_whole=2.0))
    assert small.recognise(*knife).label == "spoon"


def test_each_objects_unknown_distance_comes_from_its_own_views(models) -> None:
    model_set, _, _ = models
    perturbed = {"cup": 0.15, "milk": 0.05, "juice": 2.0}
    objects = {label: replace(obj, perturbed={"colour": 0.5, "colour+": perturbed.get(label, 0.1)})
               for label, obj in model_set.objects.items()}
    own = replace(model_set, objects=objects)
    cfg = RecognitionConfig()
    recogniser = HistogramRecogniser(own, cfg)
    thresholds = dict(zip(recogniser.labels, recogniser.thresholds, strict=True))
    spread = dict(zip(recogniser.labels, recogniser._view_spread(), strict=True))
    for label in ("cup", "milk"):
        assert thresholds[label] == pytest.approx(min(cfg.max_unknown, max(
            cfg.perturbed_factor * perturbed[label], cfg.spread_factor * spread[label])))
    # however far an object's cues moved under perturbation, a region farther than
    # max_unknown from its views is not it
    assert thresholds["juice"] == pytest.approx(cfg.max_unknown)
    assert thresholds["milk"] < thresholds["cup"]
    # off: the enrollment's default for all objects is a floor again
    shared = HistogramRecogniser(own, RecognitionConfig(views_own=False))
    assert np.all(shared.thresholds >= shared.threshold - 1e-12)
    assert shared.thresholds[recogniser.labels.index("juice")] == pytest.approx(
        cfg.perturbed_factor * 2.0)


def test_elongation_travels_in_the_model_file_and_is_checked(models, tmp_path: Path) -> None:
    model_set, _, _ = models
    path = tmp_path / "objects.yaml"
    save_models(path, model_set)
    loaded = load_models(path, DescriptorParams())
    for label in model_set.labels:
        assert loaded.objects[label].elongation == pytest.approx(
            model_set.objects[label].elongation, abs=1e-3)
        assert loaded.objects[label].elongation >= 1.0
    path.write_text(path.read_text().replace("elongation: ", "elongation: -", 1))
    with pytest.raises(ModelError, match="elongation must be a ratio"):
        load_models(path, DescriptorParams())


def test_measured_heights_travel_in_the_model_file_and_are_checked(models, tmp_path: Path) -> None:
    model_set, _, _ = models
    cup = replace(model_set.objects["cup"], height_mm=91.5, height_spread_mm=2.5)
    milk = replace(model_set.objects["milk"], height_mm=180.0, height_spread_mm=60.0,
                   height_rough=True)
    path = tmp_path / "objects.yaml"
    save_models(path, replace(model_set, objects={**model_set.objects, "cup": cup,
                                                  "milk": milk}))
    loaded = load_models(path)
    assert (loaded.objects["cup"].height_mm, loaded.objects["cup"].height_spread_mm) == (91.5, 2.5)
    assert not loaded.objects["cup"].height_rough
    assert loaded.objects["milk"].height_rough and loaded.objects["milk"].height_mm == 180.0
    assert next(o for k, o in loaded.objects.items() if k not in ("cup", "milk")).height_mm is None
    text = path.read_text()
    path.write_text(text.replace("height_rough: true", "height_rough: maybe"))
    with pytest.raises(ModelError, match="height_rough must be true or false"):
        load_models(path)
    path.write_text(text)
    path.write_text(path.read_text().replace("height_mm: 91.5", "height_mm: tall"))
    with pytest.raises(ModelError, match="height_mm must be a height"):
        load_models(path)


def test_shadow_apart_travels_in_the_model_file_and_is_checked(models, tmp_path: Path) -> None:
    model_set, _, _ = models
    cup = replace(model_set.objects["cup"], shadow_apart=True)
    path = tmp_path / "objects.yaml"
    save_models(path, replace(model_set, objects={**model_set.objects, "cup": cup}))
    loaded = load_models(path)
    assert loaded.objects["cup"].shadow_apart
    # written only where true: a model file without it places with the shadow, as before
    assert not any(o.shadow_apart for k, o in loaded.objects.items() if k != "cup")
    assert path.read_text().count("shadow_apart") == 1
    path.write_text(path.read_text().replace("shadow_apart: true", "shadow_apart: 1"))
    with pytest.raises(ModelError, match="shadow_apart must be true or false"):
        load_models(path)


def test_busy_share_is_the_share_of_the_inner_pixels_picked_first() -> None:
    # the share as first written: the inner pixels picked, their mean grey from numpy
    rng = np.random.default_rng(11)
    for size in (40, 130, 300):  # 300 x 300 bright: a grey sum over 2^24
        bgr = rng.integers(0, 256, (size, size, 3)).astype(np.uint8)
        if size == 300:
            bgr[...] = 250 - rng.integers(0, 3, bgr.shape).astype(np.uint8)
        mask = np.zeros((size, size), bool)
        mask[3:-3, 5:-4] = True
        mask[size // 3 : size // 2, size // 3 : size // 2] = False  # a hole: filled
        filled = fill_holes(mask)
        inner = cv2.erode(filled.view(np.uint8), np.ones((5, 5), np.uint8)) > 0
        grey = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY).astype(np.float32)
        laplacian = cv2.Laplacian(cv2.GaussianBlur(grey, (3, 3), 0), cv2.CV_32F)
        limit = RecognitionConfig().busy_laplacian * (float(grey[inner].mean()) + 1.0)
        expected = np.count_nonzero(np.abs(laplacian[inner]) > limit) / np.count_nonzero(inner)
        assert busy_share(bgr, mask) == expected
