"""Enrollment: object models from views of each object on the empty counter.

An enrollment folder holds ``background.*`` (the empty counter) and one folder per
object, named after it, with its views (the thesis prescribes five, from different sides)::

    DIR/background.png
    DIR/milk/view_1.png ... view_5.png
    DIR/cup/...

Each view is compared with the background by :func:`kitchenact_cli.vision.segment.foreground_mask`
(chromaticity change, or an intensity change a shadow cannot explain, exposure drift
compensated, texture-checked shadows, opened and closed); the object's mask is the largest
connected region with its holes filled, and its descriptor (rg histogram and the
``colour+`` cues) is computed on it.

Then a leave-one-view-out check: every view is recognised against all other views; per
object, how often it is right and what it is confused with. Pairs of objects whose views
are closer to each other than to their own object's other views are reported as too close.
"""

from __future__ import annotations

import logging
import math
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.calibration import CameraCalibration
from kitchenact_cli.config import AnalysisConfig, EnrollConfig
from kitchenact_cli.errors import EmptyViewError, ModelError
from kitchenact_cli.outputs.results import read_yaml, write_bytes_atomic
from kitchenact_cli.vision.geometry import (
    PixelsToCounter,
    fill_holes,
    mask_area_mm2,
    region_from_mask,
    without_rim,
)
from kitchenact_cli.user_files import quote
from kitchenact_cli.outputs.annotate import draw_label
from kitchenact_cli.vision.position import (
    ViewHeight,
    centre_height,
    height_from_outline,
    outline_on_counter,
)
from kitchenact_cli.vision.recognise import (
    METHODS,
    DescriptorParams,
    MethodStats,
    ModelSet,
    ObjectModel,
    ViewModel,
    ViewTable,
    default_unknown_distance,
    describe,
    distance_matrix,
)
from kitchenact_cli.vision.levels import EmptyCounter
from kitchenact_cli.vision.segment import (
    exposure_gains,
    foreground_mask,
    match_exposure,
    without_own_shadow,
)
from kitchenact_cli.vision.upright import fit_upright

log = logging.getLogger("kitchenact")

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


@dataclass(frozen=True, slots=True)
class EnrollmentFolder:
    """What an enrollment folder holds.

    Attributes:
        root: the folder.
        background: the empty-counter image.
        objects: object label -> its view images, in name order.

    """

    root: Path
    background: Path
    objects: dict[str, tuple[Path, ...]]


@dataclass(frozen=True, slots=True)
class EnrolledView:
    """One view after segmentation.

    Attributes:
        label: the object.
        path: the view image.
        bgr: the view, ``uint8`` ``(h, w, 3)``.
        mask: the object's mask, ``bool`` ``(h, w)``, image px.
        model: the view's model (descriptor).
        body: the mask without the object's own shadow
            (:func:`~kitchenact_cli.vision.segment.without_own_shadow`): its height and
            where it stands are read on it; ``None``: the mask.

    """

    label: str
    path: Path
    bgr: npt.NDArray[np.uint8]
    mask: npt.NDArray[np.bool_]
    model: ViewModel
    body: npt.NDArray[np.bool_] | None = None

    @property
    def standing(self) -> npt.NDArray[np.bool_]:
        """The mask its height and place are read on: :attr:`body`, else :attr:`mask`."""
        return self.mask if self.body is None else self.body


@dataclass(frozen=True, slots=True)
class ObjectCheck:
    """Leave-one-view-out result of one object under one method."""

    label: str
    correct: int
    total: int
    confused: dict[str, int]

    @property
    def rate(self) -> float:
        """Share of the object's views recognised (0..1)."""
        return self.correct / self.total if self.total else 0.0


@dataclass(frozen=True, slots=True)
class ClosePair:
    """Two objects whose models are hard to tell apart.

    Attributes:
        a, b: the objects.
        between: smallest distance between a view of ``a`` and a view of ``b``.
        spread: largest distance from a view of ``a`` or ``b`` to its own object's nearest
            other view.

    """

    a: str
    b: str
    between: float
    spread: float

    @property
    def ratio(self) -> float:
        """``between / spread``: below 1 some view is nearer the other object."""
        return self.between / self.spread if self.spread > 0 else float("inf")


@dataclass(frozen=True, slots=True)
class LeaveOneOut:
    """Leave-one-view-out check of a model set under one method."""

    method: str
    objects: tuple[ObjectCheck, ...]
    stats: MethodStats
    close_pairs: tuple[ClosePair, ...]

    @property
    def correct(self) -> int:
        """Views recognised."""
        return sum(o.correct for o in self.objects)

    @property
    def total(self) -> int:
        """Views checked."""
        return sum(o.total for o in self.objects)

    @property
    def rate(self) -> float:
        """Share of views recognised (0..1)."""
        return self.correct / self.total if self.total else 0.0


@dataclass(frozen=True, slots=True)
class EnrollResult:
    """What :func:`enroll` produced: the models, each view's mask, and the checks."""

    models: ModelSet
    views: tuple[EnrolledView, ...]
    checks: dict[str, LeaveOneOut] = field(default_factory=dict)


# --------------------------------------------------------------------------- folders


def _images(folder: Path) -> list[Path]:
    return sorted(p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES)


def find_background(root: Path) -> Path:
    """The ``background.*`` image of an enrollment folder.

    Raises:
        ModelError: the folder is missing or has no background image.

    """
    if not root.is_dir():
        raise ModelError(f"{root}: no such enrollment folder")
    found = [p for p in _images(root) if p.stem.lower() == "background"]
    if not found:
        raise ModelError(
            f"{root}: no background.png (or .jpg) of the empty counter; add one next to the "
            "object folders"
        )
    return found[0]


def object_views(folder: Path) -> tuple[Path, ...]:
    """The view images of one object folder.

    Raises:
        ModelError: the folder is missing or holds no image.

    """
    if not folder.is_dir():
        raise ModelError(f"{folder}: no such object folder")
    views = tuple(_images(folder))
    if not views:
        raise ModelError(
            f"{folder}: no view images (png, jpg, ...) of object {folder.name!r}; add its "
            "views (five, from different sides) or remove the folder"
        )
    return views


def scan_folder(root: Path | str) -> EnrollmentFolder:
    """Find the background and every object's views in an enrollment folder.

    Raises:
        ModelError: no background, no object folder, or an object folder without views.

    """
    root = Path(root)
    background = find_background(root)
    objects = {
        p.name: object_views(p)
        for p in sorted(root.iterdir())
        if p.is_dir() and not p.name.startswith(".")
    }
    if not objects:
        raise ModelError(f"{root}: no object folders (one folder of views per object)")
    return EnrollmentFolder(root, background, objects)


def read_image(path: Path) -> npt.NDArray[np.uint8]:
    """A colour image as BGR ``uint8`` ``(h, w, 3)``.

    Raises:
        ModelError: the file cannot be read as an image.

    """
    data = np.fromfile(path, np.uint8) if path.is_file() else np.zeros(0, np.uint8)
    image = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
    if image is None:
        raise ModelError(f"{path}: cannot read this image")
    return image  # type: ignore[return-value]


# --------------------------------------------------------------------------- masks


def object_mask(
    view: npt.NDArray[np.uint8],
    background: npt.NDArray[np.uint8],
    config: AnalysisConfig,
) -> npt.NDArray[np.bool_]:
    """The object's mask in a view: the largest changed region, holes filled.

    Args:
        view: the view, BGR ``uint8`` ``(h, w, 3)``.
        background: the empty counter, same shape.
        config: the segmentation thresholds.

    Returns:
        ``bool`` ``(h, w)``; all False when nothing differs from the background.

    """
    reference = background.astype(np.float32)
    changed = foreground_mask(view, reference, config.segment)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(
        changed.astype(np.uint8), connectivity=8
    )
    if count <= 1:
        return np.zeros(view.shape[:2], bool)
    largest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    return fill_holes(labels == largest)


def enroll_view(
    label: str,
    path: Path,
    background: npt.NDArray[np.uint8],
    config: AnalysisConfig,
    to_counter: PixelsToCounter | None = None,
) -> EnrolledView:
    """Segment and describe one view.

    Raises:
        ModelError: unreadable image, size differs from the background's, or nothing (or
            too little) differs from the background.

    """
    view = read_image(path)
    if view.shape != background.shape:
        raise ModelError(
            f"{path}: {view.shape[1]}x{view.shape[0]} px, the background is "
            f"{background.shape[1]}x{background.shape[0]}; views must come from the same "
            "camera set-up as background.*"
        )
    mask = object_mask(view, background, config)
    area = int(mask.sum())
    minimum = config.recognition.min_view_area_px
    if area < minimum:
        raise EmptyViewError(
            f"{path}: nothing differs from the background (largest changed region {area} px, "
            f"need {minimum}); is the object in this view, and background.* the same counter?"
        )
    share = area / mask.size
    if share > config.recognition.max_view_share:
        raise ModelError(
            f"{path}: {share:.0%} of the view differs from the background (at most "
            f"{config.recognition.max_view_share:.0%} may: recognition.max_view_share); is "
            "it a view of the counter in background.*, taken in the same light?"
        )
    params = DescriptorParams.from_config(config.histogram, config.recognition)
    descriptor = describe(view, mask, params, area_mm2=mask_area_mm2(mask, to_counter))
    reference = background.astype(np.float32)
    body = without_own_shadow(mask, view, reference, exposure_gains(view, reference),
                              config.segment)
    return EnrolledView(label, path, view, mask, ViewModel(path.name, descriptor), body)


# --------------------------------------------------------------------------- checks


def leave_one_view_out(models: ModelSet, config: AnalysisConfig, method: str) -> LeaveOneOut:
    """Recognise every view against all the other views.

    Args:
        models: the model set.
        config: weights of ``colour+`` and the close-pair ratio.
        method: ``colour`` or ``colour+``.

    """
    table = ViewTable(models, extended=method != "colour")
    pairs = models.views()
    dist = distance_matrix([v.descriptor for _, v in pairs], table, method, config.recognition)
    np.fill_diagonal(dist, np.inf)
    labels = np.array([label for label, _ in pairs], dtype=object)
    predicted = labels[dist.argmin(axis=1)]
    same = labels[:, None] == labels[None, :]
    own = np.where(same, dist, np.inf).min(axis=1)
    other = np.where(~same, dist, np.inf).min(axis=1)

    checks = []
    for label in models.labels:
        rows = labels == label
        confused = Counter(str(p) for p in predicted[rows] if p != label)
        checks.append(
            ObjectCheck(
                label,
                int(np.sum(predicted[rows] == label)),
                int(rows.sum()),
                dict(confused.most_common()),
            )
        )
    finite_own = own[np.isfinite(own)]
    stats = MethodStats(
        own_max=float(finite_own.max()) if finite_own.size else 0.0,
        own_median=float(np.median(finite_own)) if finite_own.size else 0.0,
        other_min=float(other.min()) if other.size else float("inf"),
    )
    spread = {
        label: float(np.max(np.where(np.isfinite(own[labels == label]), own[labels == label], 0.0)))
        for label in models.labels
    }
    close = []
    names = models.labels
    ratio_limit = config.recognition.close_ratio
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            between = float(dist[np.ix_(labels == a, labels == b)].min())
            pair = ClosePair(a, b, between, max(spread[a], spread[b]))
            if pair.ratio < ratio_limit:
                close.append(pair)
    close.sort(key=lambda p: p.ratio)
    return LeaveOneOut(method, tuple(checks), stats, tuple(close))


def perturbed_view(
    bgr: npt.NDArray[np.uint8], rng: np.random.Generator, config: EnrollConfig
) -> npt.NDArray[np.uint8]:
    """The view under another exposure and white balance, with noise, its chroma blurred,
    JPEG-compressed (``enroll.perturbed_*``): what a session does to an object's look."""
    gain = rng.uniform(config.perturbed_gain_low, config.perturbed_gain_high) * rng.uniform(
        1 - config.perturbed_balance, 1 + config.perturbed_balance, 3)
    noisy = bgr * gain + rng.normal(0.0, config.perturbed_noise, bgr.shape)
    ycrcb = cv2.cvtColor(np.clip(noisy, 0, 255).astype(np.uint8), cv2.COLOR_BGR2YCrCb)
    ycrcb[..., 1:] = cv2.GaussianBlur(ycrcb[..., 1:], (0, 0), config.perturbed_chroma_sigma)
    image = cv2.cvtColor(ycrcb, cv2.COLOR_YCrCb2BGR)
    quality = config.perturbed_jpeg_quality
    ok, data = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, quality])
    return cv2.imdecode(data, cv2.IMREAD_COLOR) if ok else image


def perturbed_distances(
    model: ObjectModel, views: Sequence[EnrolledView], config: AnalysisConfig
) -> dict[str, float]:
    """Per method, the largest distance from a perturbed copy of a view to the object's
    own views (:func:`perturbed_view`, seeded by the label: the same file every time).

    Some objects' cues move far under such changes (a dark cup's chromaticity, a thin
    spoon's few pixels), others hardly (a bright printed box); the recogniser lets an
    object be that much farther from its views before calling a region unknown.
    """
    rng = np.random.default_rng([ord(c) for c in model.label])
    params = DescriptorParams.from_config(config.histogram, config.recognition)
    single = ModelSet(params=params, objects={model.label: model})
    copies = [(perturbed_view(v.bgr, rng, config.enroll), v)
              for v in views for _ in range(config.enroll.perturbed_copies)]
    out = {}
    for method in METHODS:
        extended = method != "colour"
        # described as a session's region is: without its rim
        descriptors = [
            describe(image, without_rim(view.mask), params, extended=extended,
                     area_mm2=view.model.descriptor.area_mm2)
            for image, view in copies
        ]
        table = ViewTable(single, extended)
        dist = distance_matrix(descriptors, table, method, config.recognition)
        out[method] = float(dist.min(axis=1).max())
    return out


def with_checks(
    models: ModelSet, config: AnalysisConfig
) -> tuple[ModelSet, dict[str, LeaveOneOut]]:
    """Run the leave-one-view-out check for every method; store its stats and thresholds."""
    checks = {m: leave_one_view_out(models, config, m) for m in METHODS}
    stats = {m: c.stats for m, c in checks.items()}
    unknown = {m: default_unknown_distance(s, config.recognition) for m, s in stats.items()}
    return replace(models, stats=stats, unknown_distance=unknown), checks


# --------------------------------------------------------------------------- enroll


def load_positions(path: Path | str) -> dict[str, tuple[float, float]]:
    """Where the object stood in each view: ``views: [{image: LABEL/FILE, x_mm, y_mm}]``
    in counter mm; ``counter_x_mm``, ``counter_y_mm`` take precedence when present (what
    ``kitchenact synth enroll`` writes in ``enroll_truth.yaml``).

    Raises:
        ModelError: the file is missing or not in that form.
    """
    path = Path(path)
    data = read_yaml(path, "positions", ModelError)
    views = data.get("views") if isinstance(data, dict) else None
    if not isinstance(views, list):
        raise ModelError(
            f"--positions {path}: expected 'views:' with one {{image, x_mm, y_mm}} per view"
        )
    out: dict[str, tuple[float, float]] = {}
    for entry in views:
        try:
            x = entry["counter_x_mm"] if "counter_x_mm" in entry else entry["x_mm"]
            y = entry["counter_y_mm"] if "counter_y_mm" in entry else entry["y_mm"]
            point = (float(x), float(y))
            if not all(math.isfinite(v) for v in point):
                raise ValueError("not finite")
            out[Path(str(entry["image"])).as_posix()] = point
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelError(
                f"--positions {path}: every view needs image, x_mm and y_mm ({quote(entry)})"
            ) from exc
    return out


def _centre_height(
    views: Sequence[EnrolledView],
    root: Path,
    positions: dict[str, tuple[float, float]],
    camera: CameraCalibration,
) -> float | None:
    """The object's visible-centre height from the views whose positions are known."""
    centroids, footprints = [], []
    for view in views:
        key = view.path.relative_to(root).as_posix() if view.path.is_relative_to(root) else None
        if key not in positions:
            continue
        centroids.append(region_from_mask(view.standing, None).centroid_px)
        footprints.append(positions[key])
    if not centroids:
        return None
    return centre_height(camera, centroids, footprints)


def shadow_apart(views: Sequence[EnrolledView], share: float) -> bool:
    """Whether an object's own shadow was taken out of at least ``share`` of its views (a
    clear glass's is not: taking it out would leave too little of the glass). Such an object
    is measured and placed without it, the others with it, both alike at enrollment and in
    ``run``."""
    taken = sum(v.body is not None and not np.array_equal(v.body, v.mask) for v in views)
    return bool(views) and taken >= share * len(views)


@dataclass(frozen=True, slots=True)
class MeasuredHeight:
    """An object's height measured from its views (:func:`measure_height`).

    Attributes:
        height_mm: fitted to all the views (``height_fit_together``), else the median
            height of the views that agree (of those measured, when rough).
        spread_mm: largest distance of those views' heights from it: how sure it is.
        centre_height_mm: the height of the visible centre (:func:`position.centre_height`)
            over the footprints those views give; ``None`` when rough (their footprints
            are as far off as their heights).
        views: how many views agree, of ``measured`` measured.
    """

    height_mm: float
    spread_mm: float
    centre_height_mm: float | None
    views: int
    measured: int
    rough: bool = False  # fewer views agree than height_min_views (height_rough)


def measure_height(
    views: Sequence[EnrolledView],
    camera: CameraCalibration,
    config: EnrollConfig,
) -> MeasuredHeight | None:
    """An object's height and visible-centre height from its views, no ruler needed.

    Read on each view's outline without the object's own shadow
    (:attr:`EnrolledView.standing`). With ``height_fit_together`` one upright object is
    fitted to all the views' outlines at once (:func:`upright.fit_upright`), each view's
    height then read with the footprint held as fitted; else each view is read alone
    (:func:`position.measure_view_height`, which states its assumption on the footprint's
    shape; a view against it counts as not measured). The views within
    ``height_agreement`` (share of their median, plus ``height_agreement_mm``) of the
    height are kept. Where fewer than ``height_min_views`` agree (the assumption does not
    hold for this object, or its dark side was read as shade), the height is rough
    (``height_rough``): the fitted one, or the median of the views read alone; a tall box
    placed by half of even a 50% wrong height lies nearer than at counter height. Read
    alone, not for a long, low object: a view whose outline is more than
    ``height_rough_across`` times wider across the line of sight than deep along it shows
    one (height stretches an outline along the line of sight alone), and its views along
    its length read tens of mm tall. ``None`` then, when fewer than ``height_min_views``
    views are measured, or when they disagree and ``height_rough`` is off: ``run`` places
    it as without a height.
    """
    outlines, centroids = [], []
    for view in views:
        outline = outline_on_counter(camera, view.standing)
        if outline is None:
            continue
        outlines.append(outline)
        centroids.append(region_from_mask(view.standing, None).centroid_px)
    if config.height_fit_together:
        clear = [i for i, o in enumerate(outlines) if float(o.radial.min()) > 0.0]
        fitted = fit_upright([outlines[i] for i in clear], config)
        if fitted is None:
            return None
        height = fitted.height_mm
        found = [(ViewHeight(h, foot), centroids[i]) for i, h, foot in zip(
            clear, fitted.view_heights_mm, fitted.footprints_mm, strict=True)]
        heights = np.array(fitted.view_heights_mm)
        long_and_low = False
    else:
        found = []
        for outline, centroid in zip(outlines, centroids, strict=True):
            measured = height_from_outline(outline, config.flat_tolerance)
            if measured is not None:
                found.append((measured, centroid))
        if not found:
            return None
        heights = np.array([m.height_mm for m, _ in found])
        height = float(np.median(heights))
        long_and_low = max(o.across_over_along for o in outlines) > config.height_rough_across
    tolerance = config.height_agreement * height + config.height_agreement_mm
    agree = np.abs(heights - height) <= tolerance
    if int(agree.sum()) < config.height_min_views:
        if not config.height_rough or len(found) < config.height_min_views or long_and_low:
            return None
        return MeasuredHeight(height, float(np.abs(heights - height).max()), None,
                              int(agree.sum()), len(found), rough=True)
    kept = [pair for pair, ok in zip(found, agree, strict=True) if ok]
    centre = centre_height(camera, [c for _, c in kept], [m.footprint_mm for m, _ in kept])
    if not config.height_fit_together:
        height = float(np.median(heights[agree]))
    return MeasuredHeight(height, float(np.abs(heights[agree] - height).max()),
                          min(centre, height), int(agree.sum()), len(found))


def enroll(
    root: Path | str,
    config: AnalysisConfig | None = None,
    *,
    to_counter: PixelsToCounter | None = None,
    calibration: str | None = None,
    only: Sequence[Path] | None = None,
    base: ModelSet | None = None,
    progress: Callable[[str], None] | None = None,
    positions: dict[str, tuple[float, float]] | None = None,
    camera: CameraCalibration | None = None,
) -> EnrollResult:
    """Build object models from an enrollment folder.

    Args:
        root: the folder with ``background.*`` and one folder of views per object.
        config: thresholds and histogram parameters (defaults when None).
        to_counter: pixel -> counter mm mapping, for areas in mm^2 (optional).
        calibration: the calibration file's path, recorded in the model file.
        only: enroll just these object folders (``--add``) and merge them into ``base``.
        base: existing models to add to or replace objects in (with ``only``).
        progress: called with each view's name after it is done.
        positions: where the object stood in views (``LABEL/FILE`` -> counter mm,
            :func:`load_positions`); with ``camera`` (the counter's pose), each object's
            ``centre_height_mm`` is measured from them (:func:`position.centre_height`).
        camera: the calibration, for ``positions``; with the counter's pose, each object's
            height is measured from its views (:func:`measure_height`), and without
            ``positions`` its centre height too.

    Raises:
        ModelError: a missing background or views, unreadable images, a view where nothing
            differs from the background, or ``base`` built with other parameters.

    """
    config = config or AnalysisConfig()
    root = Path(root)
    if only is None:
        folder = scan_folder(root)
        background_path, todo = folder.background, folder.objects
    else:
        background_path = find_background(root)
        todo = {p.name: object_views(p) for p in only}
    background = read_image(background_path)
    params = DescriptorParams.from_config(config.histogram, config.recognition)

    enrolled: list[EnrolledView] = []
    objects: dict[str, ObjectModel] = {}
    if base is not None:
        from kitchenact_cli.vision.recognise import check_params

        check_params(base.params, params, "existing model file")
        objects.update(base.objects)
    for label, paths in todo.items():
        views = _object_views(label, paths, background, config, to_counter, progress)
        enrolled.extend(views)
        _warn_thin_masks(label, views, background, config.enroll)
        own = ObjectModel(label, tuple(v.model for v in views))
        # with --positions the region's centroid, shadow and all, is fitted to where the
        # object stood: placing it so is surer than without its shadow
        apart = not positions and shadow_apart(views, config.enroll.shadow_apart_share)
        # its heights read as run will place it: with its own shadow or without
        placed = views if apart else [replace(v, body=None) for v in views]
        centre = (
            _centre_height(placed, root, positions, camera)
            if positions and camera is not None else None
        )
        measured = (measure_height(placed, camera, config.enroll)
                    if camera is not None and camera.rvec is not None else None)
        from_views = measured is not None and centre is None
        if from_views:
            centre = measured.centre_height_mm
        objects[label] = replace(
            own, perturbed=perturbed_distances(own, views, config), centre_height_mm=centre,
            centre_from_views=from_views and centre is not None,
            height_mm=None if measured is None else measured.height_mm,
            height_spread_mm=None if measured is None else measured.spread_mm,
            height_rough=measured is not None and measured.rough, shadow_apart=apart,
        )
    counter = EmptyCounter.of(background, config.recognition.level_grid_columns)
    models = ModelSet(params=params, objects=objects, calibration=calibration, counter=counter)
    models, checks = with_checks(models, config)
    return EnrollResult(models, tuple(enrolled), checks)


def _object_views(
    label: str, paths: Sequence[Path], background: npt.NDArray[np.uint8],
    config: AnalysisConfig, to_counter: PixelsToCounter | None,
    progress: Callable[[str], None] | None,
) -> list[EnrolledView]:
    """One object's views; a view where it is not found is skipped with a warning while
    ``enroll.min_views`` remain (the error of the first such view when fewer do).

    An object the shade tests take for the counter in too many views (a clear glass shows
    the counter's grain through it; a dark object of the counter's colour is as dim as its
    shade) is enrolled with the narrowest shade tests, with a warning, where those find
    it.
    """
    views, empty = _views_found(label, paths, background, config, to_counter, progress)
    strict = narrowest_shade_tests(config)
    if empty and len(views) < config.enroll.min_views and strict != config:
        strict_views, strict_empty = _views_found(label, paths, background, strict,
                                                  to_counter, None)
        if len(strict_views) >= config.enroll.min_views:
            log.warning(
                "%s: in %d of its %d views the shade tests take it for the counter (the "
                "counter's texture shows through it, or it is as dim as the counter's "
                "shade): it is enrolled without segment.coarse_texture_scale and "
                "segment.shade_chroma_threshold, and run will find it in part; check the "
                "masks with --preview", label, len(empty), len(paths))
            views, empty = strict_views, strict_empty
    if empty and len(views) < config.enroll.min_views:
        raise EmptyViewError(f"{empty[0]} ({label} keeps {len(views)} of {len(paths)} "
                             f"views, enroll.min_views is {config.enroll.min_views})")
    for exc in empty:
        log.warning("%s; that view is left out (%s keeps %d of %d views)", exc, label,
                    len(views), len(paths))
    return _without_partial_views(label, views, len(paths), config.enroll)


def _without_partial_views(label: str, views: list[EnrolledView], taken: int,
                           config: EnrollConfig) -> list[EnrolledView]:
    """The views but those whose mask is a part of the object (``partial_view_share`` of
    the median view's area on the counter, px where some area on it is not known),
    smallest first, while ``min_views`` remain: every part of the counter's colour would
    match such a view."""
    if config.partial_view_share <= 0 or len(views) <= config.min_views:
        return views
    areas = np.array([v.model.descriptor.area_mm2 for v in views], np.float64)
    if not np.all(np.isfinite(areas) & (areas > 0)):
        areas = np.array([v.model.descriptor.area_px for v in views], np.float64)
    median = float(np.median(areas))
    left_out: set[int] = set()
    for index in np.argsort(areas):
        if areas[index] >= config.partial_view_share * median \
                or len(views) - len(left_out) <= config.min_views:
            break
        left_out.add(int(index))
        log.warning("%s: %s covers %.0f%% of the object's median view; it is taken for a "
                    "part found and left out (%s keeps %d of %d views; retake it)", label,
                    views[index].path.name, 100.0 * areas[index] / median, label,
                    len(views) - len(left_out), taken)
    return [view for index, view in enumerate(views) if index not in left_out]


def _views_found(
    label: str, paths: Sequence[Path], background: npt.NDArray[np.uint8],
    config: AnalysisConfig, to_counter: PixelsToCounter | None,
    progress: Callable[[str], None] | None,
) -> tuple[list[EnrolledView], list[EmptyViewError]]:
    """The views in which the object is found, and the errors of those it is not."""
    views: list[EnrolledView] = []
    empty: list[EmptyViewError] = []
    for path in paths:
        try:
            views.append(enroll_view(label, path, background, config, to_counter))
        except EmptyViewError as exc:
            empty.append(exc)
        if progress is not None:
            progress(f"{label}/{path.name}")
    return views, empty


def narrowest_shade_tests(config: AnalysisConfig) -> AnalysisConfig:
    """``config`` with the segmentation's shade tests at their narrowest: no coarse texture
    scale, no tinted shade (the faint band's fine texture test stays)."""
    segment = replace(config.segment, coarse_texture_scale=0.0, shade_chroma_threshold=0.0)
    return replace(config, segment=segment)


def mask_share(view: EnrolledView, background: npt.NDArray[np.uint8], level: int) -> float:
    """The share of a view's changed pixels (differing from the background, brought to the
    view's exposure, by more than ``level`` grey levels in some channel) that its mask
    holds; shadows lower it."""
    reference = match_exposure(view.bgr, background.astype(np.float32))
    difference = cv2.absdiff(view.bgr.astype(np.float32), reference).max(axis=2)
    changed = int(np.count_nonzero(difference > level))
    return int(np.count_nonzero(view.mask)) / changed if changed else 1.0


def _warn_thin_masks(label: str, views: Sequence[EnrolledView],
                     background: npt.NDArray[np.uint8], config: EnrollConfig) -> None:
    """Warn when an object's masks miss most of what its views change."""
    if not views:
        return
    share = float(np.median([mask_share(v, background, config.changed_level) for v in views]))
    if share < config.min_mask_share:
        log.warning(
            "%s: its masks hold %.0f%% of the pixels its views change (median; "
            "enroll.min_mask_share is %.0f%%): most of it reads as the counter or its shade "
            "(an object of the counter's colour and darker, a clear glass), and run will find "
            "it in part too; check the masks with --preview", label, 100 * share,
            100 * config.min_mask_share)


# --------------------------------------------------------------------------- preview


def _square_around(mask: npt.NDArray[np.bool_], scale: float = 1.6, least: int = 48):
    """A square ``(x0, y0, x1, y1)`` around the mask, ``scale`` x its larger side."""
    height, width = mask.shape
    x, y, w, h = cv2.boundingRect(mask.astype(np.uint8))
    side = min(max(round(scale * max(w, h)), least), height, width)
    x0 = int(np.clip(x + w // 2 - side // 2, 0, width - side))
    y0 = int(np.clip(y + h // 2 - side // 2, 0, height - side))
    return x0, y0, x0 + side, y0 + side


def preview_image(views: Iterable[EnrolledView], tile: int = 160) -> npt.NDArray[np.uint8]:
    """A grid of every view with its mask: one row per object, one column per view.

    Each tile is a square crop around the object, enlarged to ``tile`` px, the outside of
    the mask darkened and its outline drawn in green, with the object, file and mask area
    written on it. Returns BGR ``uint8`` ``(rows * tile, columns * tile, 3)``.
    """
    rows: dict[str, list[EnrolledView]] = {}
    for view in views:
        rows.setdefault(view.label, []).append(view)
    if not rows:
        raise ValueError("no views to preview")
    columns = max(len(r) for r in rows.values())
    canvas = np.full((tile * len(rows), tile * columns, 3), 32, np.uint8)
    for r, row in enumerate(rows.values()):
        for c, view in enumerate(row):
            x0, y0, x1, y1 = _square_around(view.mask)
            crop = cv2.resize(view.bgr[y0:y1, x0:x1], (tile, tile), interpolation=cv2.INTER_LINEAR)
            inside = cv2.resize(
                view.mask[y0:y1, x0:x1].astype(np.uint8),
                (tile, tile),
                interpolation=cv2.INTER_NEAREST,
            )
            crop[inside == 0] = (crop[inside == 0] * 0.45).astype(np.uint8)
            contours, _ = cv2.findContours(inside, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
            cv2.drawContours(crop, contours, -1, (0, 255, 0), 1)
            text = f"{view.label} {view.path.stem} {int(view.mask.sum())}px"
            draw_label(crop, text, (3, 12), 0.35, (255, 255, 255))
            canvas[r * tile : (r + 1) * tile, c * tile : (c + 1) * tile] = crop
    return canvas


def write_png(path: Path | str, image: npt.NDArray[np.uint8]) -> None:
    """Write a PNG atomically."""
    ok, data = cv2.imencode(".png", image)
    if not ok:
        raise ModelError(f"{path}: cannot encode the preview")
    write_bytes_atomic(path, data.tobytes())


__all__ = [
    "ClosePair",
    "EnrollResult",
    "EnrolledView",
    "LeaveOneOut",
    "ObjectCheck",
    "enroll",
    "leave_one_view_out",
    "object_mask",
    "preview_image",
    "scan_folder",
    "write_png",
]
