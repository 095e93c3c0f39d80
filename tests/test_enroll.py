"""Enrollment on generated views: coloured shapes with shadows on a textured counter."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from kitchenact_cli.cli import app
from kitchenact_cli.config import AnalysisConfig
from kitchenact_cli.vision.enroll import enroll, object_mask, preview_image, scan_folder
from kitchenact_cli.errors import ModelError
from kitchenact_cli.vision.recognise import HistogramRecogniser, load_models

SIZE = (240, 180)  # width, height (px)

# label -> (shape, body BGR, label-patch BGR or None, size (px))
OBJECTS = {
    "milk": ("box", (235, 235, 240), (200, 120, 40), (46, 30)),
    "sugar": ("box", (238, 240, 242), None, (36, 26)),
    "plate": ("disc", (245, 245, 245), None, (62, 62)),
    "coffee": ("box", (40, 60, 95), (30, 160, 220), (40, 28)),
    "chocolate": ("box", (45, 70, 110), (60, 40, 150), (40, 28)),
    "cup": ("disc", (60, 60, 200), None, (34, 34)),
    "juice": ("box", (20, 140, 240), (40, 190, 60), (40, 26)),
}


def counter(rng: np.random.Generator, size: tuple[int, int] = SIZE) -> np.ndarray:
    """A speckled stone-like counter, BGR uint8 (texture a cast shadow keeps)."""
    width, height = size
    coarse = cv2.resize(rng.normal(0, 1, (height // 12, width // 12)), (width, height))
    speckles = rng.normal(0, 1, (height, width)) * (rng.random((height, width)) < 0.25)
    light = 1 + 0.05 * coarse + 0.12 * speckles + rng.normal(0, 0.02, (height, width))
    base = np.array([110, 145, 175], np.float64)
    return np.clip(base[None, None, :] * light[..., None], 0, 255).astype(np.uint8)


def draw_object(
    image: np.ndarray, label: str, centre: tuple[float, float], angle: float, scale: float
) -> np.ndarray:
    """Draw an object with its shadow onto image (in place); returns its truth mask."""
    shape, body, patch, (w, h) = OBJECTS[label]
    w, h = w * scale, h * scale
    mask = np.zeros(image.shape[:2], np.uint8)
    if shape == "box":
        box = cv2.boxPoints(((centre[0], centre[1]), (w, h), angle)).astype(np.int32)
        shadow = box + np.array([6, 5])
        cv2.fillConvexPoly(mask, shadow, 2)
        cv2.fillConvexPoly(mask, box, 1)
    else:
        c = (round(centre[0]), round(centre[1]))
        cv2.circle(mask, (c[0] + 6, c[1] + 5), round(w / 2), 2, -1)
        cv2.circle(mask, c, round(w / 2), 1, -1)
    shaded = image.astype(np.float32)
    shaded[mask == 2] *= 0.72  # a soft cast shadow: darker, same chromaticity
    shaded[mask == 1] = body
    if patch is not None:
        inner = np.zeros_like(mask)
        box = cv2.boxPoints(((centre[0], centre[1]), (w * 0.5, h * 0.5), angle)).astype(np.int32)
        cv2.fillConvexPoly(inner, box, 1)
        shaded[inner == 1] = patch
    # shading across the object: lit from the left
    xs = np.arange(image.shape[1], dtype=np.float32)[None, :]
    gradient = 1.0 - 0.12 * (xs - centre[0]) / max(w, 1)
    shaded[mask == 1] *= np.clip(gradient, 0.8, 1.1)[..., None].repeat(image.shape[0], 0)[mask == 1]
    image[:] = np.clip(shaded, 0, 255).astype(np.uint8)
    return mask == 1


def render_view(background: np.ndarray, label: str, rng: np.random.Generator):
    """One view of an object on the counter, with exposure drift and noise."""
    height, width = background.shape[:2]
    image = background.copy()
    centre = (width * rng.uniform(0.35, 0.65), height * rng.uniform(0.35, 0.65))
    mask = draw_object(image, label, centre, rng.uniform(0, 180), rng.uniform(0.9, 1.1))
    gain = rng.uniform(0.95, 1.05)
    noisy = image.astype(np.float32) * gain + rng.normal(0, 2.0, image.shape)
    return np.clip(noisy, 0, 255).astype(np.uint8), mask


def write_enrollment(
    root: Path, labels=tuple(OBJECTS), views: int = 5, seed: int = 0
) -> dict[str, list[np.ndarray]]:
    """An enrollment folder: background.png and labels' views; returns the truth masks."""
    rng = np.random.default_rng(seed)
    root.mkdir(parents=True, exist_ok=True)
    background = counter(rng)
    cv2.imwrite(str(root / "background.png"), background)
    truth: dict[str, list[np.ndarray]] = {}
    for label in labels:
        (root / label).mkdir(exist_ok=True)
        for i in range(views):
            image, mask = render_view(background, label, rng)
            cv2.imwrite(str(root / label / f"view_{i + 1}.png"), image)
            truth.setdefault(label, []).append(mask)
    return truth


@pytest.fixture(scope="module")
def enrollment(tmp_path_factory) -> tuple[Path, dict[str, list[np.ndarray]]]:
    root = tmp_path_factory.mktemp("enroll")
    return root, write_enrollment(root)


def test_masks_cover_the_object_despite_shadow_noise_and_texture(enrollment) -> None:
    root, truth = enrollment
    background = cv2.imread(str(root / "background.png"))
    for label in ("milk", "coffee", "plate", "cup"):
        view = cv2.imread(str(root / label / "view_1.png"))
        mask = object_mask(view, background, AnalysisConfig())
        expected = truth[label][0]
        covered = (mask & expected).sum() / expected.sum()
        iou = (mask & expected).sum() / (mask | expected).sum()
        # the whole object, one region; part of its cast shadow may join it
        assert covered > 0.97, (label, covered)
        assert iou > 0.7, (label, iou)
        assert cv2.connectedComponents(mask.astype(np.uint8))[0] == 2


def test_enroll_leave_one_out_and_recogniser(enrollment, tmp_path: Path) -> None:
    root, _ = enrollment
    result = enroll(root)
    assert set(result.models.labels) == set(OBJECTS)
    assert len(result.views) == 5 * len(OBJECTS)
    plus = result.checks["colour+"]
    assert plus.rate >= 0.95, [(o.label, o.correct, o.confused) for o in plus.objects]
    for method in ("colour", "colour+"):
        assert result.models.unknown_distance[method] > 0
    # every object's distance under another exposure, noise and JPEG, for both methods,
    # the same on every run (seeded by the label)
    again = enroll(root, only=[root / "cup"], base=result.models)
    for obj in result.models.objects.values():
        assert set(obj.perturbed) == {"colour", "colour+"}
        assert 0 < obj.perturbed["colour+"] < 1
    assert again.models.objects["cup"].perturbed == result.models.objects["cup"].perturbed
    # a fresh view of each object, segmented as enrollment does, is recognised
    rng = np.random.default_rng(99)
    background = cv2.imread(str(root / "background.png"))
    recogniser = HistogramRecogniser(result.models)
    for label in OBJECTS:
        image, _ = render_view(background, label, rng)
        mask = object_mask(image, background, AnalysisConfig())
        assert recogniser.recognise(image, mask).label == label


def test_close_pair_warning_for_identical_objects(tmp_path: Path) -> None:
    # two names for the same object: every view is as near the other object as its own
    root = tmp_path / "twins"
    write_enrollment(root, labels=("sugar", "cup"), views=4, seed=3)
    (root / "sugar2").mkdir()
    for view in (root / "sugar").iterdir():
        (root / "sugar2" / view.name).write_bytes(view.read_bytes())
    result = enroll(root)
    for method in ("colour", "colour+"):
        pairs = {(p.a, p.b) for p in result.checks[method].close_pairs}
        assert ("sugar", "sugar2") in pairs
        assert ("cup", "sugar") not in pairs


def test_cli_enroll_writes_models_preview_and_table(enrollment, runner, tmp_path: Path) -> None:
    root, _ = enrollment
    out = tmp_path / "models" / "objects.yaml"
    preview = tmp_path / "preview.png"
    result = runner.invoke(app, ["enroll", str(root), "--out", str(out), "--preview", str(preview)])
    assert result.exit_code == 0, result.output
    assert "leave-one-view-out" in result.output
    assert "milk" in result.output
    models = load_models(out)
    assert set(models.labels) == set(OBJECTS)
    data = yaml.safe_load(out.read_text())
    assert data["descriptor"]["bins"] == 10
    assert len(data["objects"]["milk"]["views"]) == 5
    image = cv2.imread(str(preview))
    assert image.shape[0] > 100 and image.shape[1] > 5 * 100


def test_cli_add_replaces_one_object(enrollment, runner, tmp_path: Path) -> None:
    root, _ = enrollment
    out = tmp_path / "objects.yaml"
    assert runner.invoke(app, ["enroll", str(root), "--out", str(out)]).exit_code == 0
    before = load_models(out)
    # a new object "bowl" (same drawing as cup, other colour is not needed for the test)
    extra = tmp_path / "extra"
    write_enrollment(extra, labels=("cup",), views=3, seed=7)
    (extra / "cup").rename(extra / "bowl")
    bowl_root = root / "bowl"
    bowl_root.mkdir()
    for view in (extra / "bowl").iterdir():
        (bowl_root / view.name).write_bytes(view.read_bytes())
    try:
        result = runner.invoke(app, ["enroll", str(root), "--out", str(out), "--add", "bowl"])
    finally:
        for view in bowl_root.iterdir():
            view.unlink()
        bowl_root.rmdir()
    assert result.exit_code == 0, result.output
    after = load_models(out)
    assert after.labels == before.labels + ["bowl"]
    assert len(after.objects["bowl"].views) == 3
    np.testing.assert_array_equal(
        after.objects["milk"].views[0].descriptor.colour,
        before.objects["milk"].views[0].descriptor.colour,
    )


def test_add_without_existing_model_file_is_exit_2(enrollment, runner, tmp_path: Path) -> None:
    root, _ = enrollment
    result = runner.invoke(
        app, ["enroll", str(root), "--out", str(tmp_path / "none.yaml"), "--add", "milk"]
    )
    assert result.exit_code == 2
    assert "Traceback" not in result.output


def test_folder_without_background_is_exit_2_one_line(runner, tmp_path: Path) -> None:
    (tmp_path / "milk").mkdir()
    cv2.imwrite(str(tmp_path / "milk" / "view_1.png"), np.zeros((10, 10, 3), np.uint8))
    result = runner.invoke(app, ["enroll", str(tmp_path), "--out", str(tmp_path / "m.yaml")])
    assert result.exit_code == 2
    assert "background" in result.output
    assert len(result.output.strip().splitlines()) == 1
    assert not (tmp_path / "m.yaml").exists()


def test_object_without_views_is_exit_2_one_line(runner, tmp_path: Path) -> None:
    write_enrollment(tmp_path, labels=("cup",), views=2)
    (tmp_path / "milk").mkdir()
    result = runner.invoke(app, ["enroll", str(tmp_path), "--out", str(tmp_path / "m.yaml")])
    assert result.exit_code == 2
    assert "milk" in result.output and "no view images" in result.output
    assert len(result.output.strip().splitlines()) == 1
    with pytest.raises(ModelError, match="no view images"):
        scan_folder(tmp_path)


def test_view_identical_to_background_is_a_clear_error(tmp_path: Path) -> None:
    write_enrollment(tmp_path, labels=("cup",), views=2)
    background = cv2.imread(str(tmp_path / "background.png"))
    rng = np.random.default_rng(5)
    noisy = np.clip(background + rng.normal(0, 2, background.shape), 0, 255).astype(np.uint8)
    cv2.imwrite(str(tmp_path / "cup" / "view_3.png"), noisy)
    with pytest.raises(ModelError, match=r"view_3\.png: nothing differs from the background"):
        enroll(tmp_path)


def test_a_view_without_the_object_is_left_out_while_enough_remain(tmp_path: Path,
                                                                    caplog) -> None:
    write_enrollment(tmp_path, labels=("cup",), views=4)
    background = cv2.imread(str(tmp_path / "background.png"))
    cv2.imwrite(str(tmp_path / "cup" / "view_5.png"), background)
    with caplog.at_level("WARNING", logger="kitchenact"):
        result = enroll(tmp_path)
    assert len(result.models.objects["cup"].views) == 4
    assert [v.path.name for v in result.views] == [f"view_{i}.png" for i in range(1, 5)]
    warned = [r.getMessage() for r in caplog.records if "view_5.png" in r.getMessage()]
    assert len(warned) == 1 and "cup keeps 4 of 5 views" in warned[0]
    # with more views required than remain, the first empty view stops the enrollment
    strict = AnalysisConfig(enroll=replace(AnalysisConfig().enroll, min_views=5))
    with pytest.raises(ModelError, match=r"view_5\.png: nothing differs.*keeps 4 of 5"):
        enroll(tmp_path, strict)


def test_an_object_the_shade_tests_take_for_the_counter_is_enrolled_by_the_narrowest(
        tmp_path: Path, caplog) -> None:
    # on a grained wood counter, a tinted filter (a glass's body seen from above: the
    # counter's grain through it, dimmed as a shadow under a cool lamp would dim it): the
    # tinted-shade test takes it for the counter, the colour test alone finds it
    rng = np.random.default_rng(9)
    size = (200, 160)
    grain = cv2.GaussianBlur(rng.normal(0.0, 60.0, size[::-1]).astype(np.float32), (0, 0), 3.0)
    background = np.array([90.0, 140.0, 190.0], np.float32) * (1 + grain[..., None] / 150.0)
    cv2.imwrite(str(tmp_path / "background.png"), np.clip(background, 0, 255).astype(np.uint8))
    (tmp_path / "glass").mkdir()
    for i in range(3):
        x, y = 50 + 20 * i, 50 + 10 * i
        body = np.zeros(size[::-1], np.float32)
        body[y : y + 50, x : x + 50] = 1.0
        body = cv2.GaussianBlur(body, (0, 0), 2.0)[..., None]  # its soft outline
        view = background * (1 - body + body * np.array([0.70, 0.76, 0.83], np.float32))
        cv2.imwrite(str(tmp_path / "glass" / f"view_{i + 1}.png"),
                    np.clip(view, 0, 255).astype(np.uint8))
    config = AnalysisConfig()
    view = cv2.imread(str(tmp_path / "glass" / "view_1.png"))
    assert not object_mask(view, cv2.imread(str(tmp_path / "background.png")), config).any()
    with caplog.at_level("WARNING", logger="kitchenact"):
        result = enroll(tmp_path, config)
    assert len(result.models.objects["glass"].views) == 3
    assert all(1700 < int(v.mask.sum()) < 2600 for v in result.views)
    warned = [r.getMessage() for r in caplog.records if "shade tests take it" in r.getMessage()]
    assert len(warned) == 1 and warned[0].startswith("glass: in 3 of its 3 views")


def test_view_of_other_size_is_refused(tmp_path: Path) -> None:
    write_enrollment(tmp_path, labels=("cup",), views=1)
    cv2.imwrite(str(tmp_path / "cup" / "view_2.png"), np.zeros((20, 30, 3), np.uint8))
    with pytest.raises(ModelError, match="30x20 px"):
        enroll(tmp_path)


def test_preview_grid_shape(enrollment) -> None:
    root, _ = enrollment
    result = enroll(root)
    grid = preview_image(result.views, tile=100)
    assert grid.shape == (100 * len(OBJECTS), 100 * 5, 3)
    # the outline is drawn in pure green on every tile
    green = (grid[..., 1] == 255) & (grid[..., 0] == 0) & (grid[..., 2] == 0)
    for r in range(len(OBJECTS)):
        for c in range(5):
            assert green[100 * r : 100 * (r + 1), 100 * c : 100 * (c + 1)].sum() > 50


SAMPLES = Path(__file__).resolve().parents[1] / "sample_videos" / "enroll"
CALIB = Path(__file__).resolve().parents[1] / "calib" / "camera.yaml"


def test_positions_give_each_object_the_height_of_its_visible_centre() -> None:
    from kitchenact_cli.calibration import load_calibration
    from kitchenact_cli.vision.enroll import load_positions

    camera = load_calibration(CALIB)
    result = enroll(
        SAMPLES, only=[SAMPLES / "bowl", SAMPLES / "juice"],
        to_counter=camera.pixels_to_counter, camera=camera,
        positions=load_positions(SAMPLES / "enroll_truth.yaml"),
    )
    bowl = result.models.objects["bowl"].centre_height_mm
    juice = result.models.objects["juice"].centre_height_mm
    # a bowl is seen mostly by its rim (62 mm high), a bottle narrows towards its top (238)
    assert bowl is not None and 0.65 * 62 < bowl < 62
    assert juice is not None and 0.35 * 238 < juice < 0.5 * 238


def test_an_objects_own_shadow_is_told_apart_only_without_positions() -> None:
    """Without positions an object whose shadow came out of most of its views is measured
    and placed without it (``shadow_apart``); with them its region's centroid, shadow and
    all, is fitted to where it stood, and it stays placed so."""
    from kitchenact_cli.calibration import load_calibration
    from kitchenact_cli.vision.enroll import load_positions

    camera = load_calibration(CALIB)
    only = [SAMPLES / "milk", SAMPLES / "sugar"]
    measured = enroll(SAMPLES, only=only, to_counter=camera.pixels_to_counter, camera=camera)
    assert any(v.body is not None and not np.array_equal(v.body, v.mask)
               for v in measured.views)
    assert any(o.shadow_apart for o in measured.models.objects.values())
    fitted = enroll(SAMPLES, only=only, to_counter=camera.pixels_to_counter, camera=camera,
                    positions=load_positions(SAMPLES / "enroll_truth.yaml"))
    assert not any(o.shadow_apart for o in fitted.models.objects.values())


def test_positions_need_a_calibration_and_a_well_formed_file(runner, tmp_path: Path) -> None:
    out = tmp_path / "m.yaml"
    result = runner.invoke(app, ["enroll", str(SAMPLES), "--out", str(out), "--positions",
                                 str(SAMPLES / "enroll_truth.yaml")])
    assert result.exit_code == 2
    assert "--calib" in result.output and len(result.output.strip().splitlines()) == 1
    bad = tmp_path / "positions.yaml"
    bad.write_text("views:\n- {image: bowl/view_1.jpg}\n")
    result = runner.invoke(app, ["enroll", str(SAMPLES), "--out", str(out), "--calib",
                                 str(CALIB), "--positions", str(bad)])
    assert result.exit_code == 2
    assert "x_mm" in result.output and len(result.output.strip().splitlines()) == 1
    assert not out.exists()


def _dark_counter_coloured_bowl(background: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A flat disc of the counter's own colour at 0.55 of its brightness (a dark grey bowl on
    grey stone) with a small red mark: the per-pixel tests read the disc as the counter's
    shade and keep the mark."""
    image = background.copy()
    height, width = image.shape[:2]
    centre = (round(width * rng.uniform(0.4, 0.6)), round(height * rng.uniform(0.4, 0.6)))
    disc = np.zeros((height, width), np.uint8)
    cv2.circle(disc, centre, 30, 1, -1)
    colour = background.reshape(-1, 3).mean(axis=0) * 0.55
    image[disc > 0] = colour.astype(np.uint8)
    cv2.rectangle(image, (centre[0] - 4, centre[1] - 4), (centre[0] + 4, centre[1] + 4),
                  (40, 40, 200), -1)
    return image


def test_an_object_whose_masks_miss_most_of_it_is_warned_about(tmp_path: Path,
                                                               caplog) -> None:
    write_enrollment(tmp_path, labels=("cup",), views=3)
    background = cv2.imread(str(tmp_path / "background.png"))
    rng = np.random.default_rng(7)
    (tmp_path / "bowl").mkdir()
    for i in range(3):
        cv2.imwrite(str(tmp_path / "bowl" / f"view_{i + 1}.png"),
                    _dark_counter_coloured_bowl(background, rng))
    with caplog.at_level("WARNING", logger="kitchenact"):
        result = enroll(tmp_path)
    # the disc reads as shade: the mask is the mark alone, a few % of what changed
    assert all(np.count_nonzero(v.mask) < 150 for v in result.views if v.label == "bowl")
    warned = [r.getMessage() for r in caplog.records if "masks hold" in r.getMessage()]
    assert len(warned) == 1 and warned[0].startswith("bowl: its masks hold")
    # a threshold of 0 lets it pass
    quiet = AnalysisConfig(enroll=replace(AnalysisConfig().enroll, min_mask_share=0.0))
    caplog.clear()
    with caplog.at_level("WARNING", logger="kitchenact"):
        enroll(tmp_path, quiet)
    assert not [r for r in caplog.records if "masks hold" in r.getMessage()]


def test_a_heights_file_beside_the_models_written_is_warned_about(enrollment, runner,
                                                                   tmp_path: Path,
                                                                   caplog) -> None:
    root, _ = enrollment
    out = tmp_path / "models" / "objects.yaml"
    out.parent.mkdir()
    heights = out.parent / "heights.yaml"

    def warned(text: str) -> list[str]:
        caplog.clear()
        heights.write_text(text)
        with caplog.at_level("WARNING", logger="kitchenact"):
            result = runner.invoke(app, ["enroll", str(root), "--out", str(out)])
        assert result.exit_code == 0, result.output
        return [r.getMessage() for r in caplog.records if "beside the models" in r.getMessage()]

    assert warned("kettle: 200\n") == []  # names none of these objects: nothing to say
    said = warned("milk: 120\nkettle: 200\n")
    assert len(said) == 1 and said[0].startswith(str(heights))
    assert "the heights run will use for milk, over those measured here" in said[0]


def test_enroll_says_which_heights_are_rough_and_which_are_not_measured() -> None:
    from types import SimpleNamespace

    from kitchenact_cli.cli.enroll import _heights_line

    def obj(height: float | None, spread: float | None, rough: bool = False) -> SimpleNamespace:
        return SimpleNamespace(height_mm=height, height_spread_mm=spread, height_rough=rough,
                               shadow_apart=False)

    models = SimpleNamespace(objects={"juice": obj(222.4, 6.0),
                                      "cereal": obj(268.9, 111.2, rough=True),
                                      "spoon": obj(None, None)})
    line = _heights_line(models)
    assert line.startswith("heights measured from the views (mm, in the model file): juice 222 +- 6;")
    assert "rough (its views disagree): cereal 269 +- 111;" in line
    assert "not measured (too few views measured, or their outlines reach the point " in line
    assert line.endswith(
        "spoon - give them in heights.yaml beside the models")
    # not named rough: listed with the measured ones
    models.objects["cereal"].height_rough = False
    assert _heights_line(models).startswith(
        "heights measured from the views (mm, in the model file): juice 222 +- 6, cereal "
        "269 +- 111; not measured")
    assert "own shadows" not in _heights_line(models)
    # those measured without their shadows, and placed so, are named
    models.objects["juice"].shadow_apart = True
    assert _heights_line(models).endswith(
        "; measured, and placed by run, without their own shadows: juice")


def test_a_view_that_holds_a_sliver_of_the_object_is_left_out(caplog) -> None:
    from types import SimpleNamespace

    from kitchenact_cli.config import EnrollConfig
    from kitchenact_cli.vision.enroll import EnrolledView, _without_partial_views

    def views(*areas_mm2: float) -> list[EnrolledView]:
        return [EnrolledView("glass", Path(f"view_{i}.jpg"), None, None,
                             SimpleNamespace(descriptor=SimpleNamespace(area_mm2=a, area_px=0.0)))
                for i, a in enumerate(areas_mm2, 1)]

    config = EnrollConfig()
    # a clear glass: in two views the shade tests found only a sliver of it
    glass = views(9000.0, 1000.0, 12000.0, 900.0, 11900.0)
    kept = _without_partial_views("glass", glass, 5, config)
    assert [v.path.name for v in kept] == ["view_1.jpg", "view_3.jpg", "view_5.jpg"]
    assert sum("taken for a part found" in r.message for r in caplog.records) == 2
    # it keeps min_views, the largest of the small ones first
    kept = _without_partial_views("glass", glass, 5, replace(config, min_views=4))
    assert [v.path.name for v in kept] == ["view_1.jpg", "view_2.jpg", "view_3.jpg",
                                           "view_5.jpg"]
    # views of one size give or take a tall object's perspective stay, and 0 keeps all
    spoon = views(4000.0, 1500.0, 4200.0, 3900.0, 5000.0)
    assert _without_partial_views("spoon", spoon, 5, config) == spoon
    assert _without_partial_views("glass", glass, 5,
                                  replace(config, partial_view_share=0.0)) == glass
    # a view's area on the counter not known (above the horizon): all are taken in px
    odd = [EnrolledView("cup", Path(f"view_{i}.jpg"), None, None, SimpleNamespace(
        descriptor=SimpleNamespace(area_mm2=mm2, area_px=px))) for i, (mm2, px) in
        enumerate([(9000.0, 2000.0), (float("nan"), 2100.0), (9500.0, 2050.0),
                   (9200.0, 1950.0), (8800.0, 2020.0)], 1)]
    assert _without_partial_views("cup", odd, 5, config) == odd
