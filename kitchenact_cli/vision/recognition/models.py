"""Enrolled object models and the model file ``kitchenact enroll`` writes.

Model file (YAML, readable, written atomically; see :func:`save_models`)::

    format: kitchenact-object-models
    version: 1
    descriptor: {kind: rg-chromaticity, version, bins, black_level, white_level,
                 lightness_bins, core_share, edge_px, max_pixels}
    unknown_distance: {colour: float, colour+: float}   # defaults from enrollment
    stats: {method: {own_max, own_median, other_min}}   # leave-one-view-out distances
    calibration: path or null                           # used for area_mm2
    counter: {size: [w, h], grid: [rows, cols], bgr: [[b, g, r], ...]}  # optional: the
                                  # empty counter's size (px) and cell means, row by row
                                  # (kitchenact_cli.vision.levels)
    objects:
      <label>:
        area_px: mean view mask area (px)
        area_mm2: mean area on the counter (mm^2) or null without calibration
        mean_lightness: mean (R+G+B)/3 of the views' pixels (0..255)
        perturbed: {method: float}   # largest distance from a view under another
                                     # exposure, noise and JPEG to the object's own views
        centre_height_mm: float      # optional: the height (mm) whose plane the region
                                     # centroid's ray meets above the footprint centre
                                     # (enroll --positions, else measured)
        centre_height_from: views    # optional: measured from the views' own outlines,
                                     # not --positions (placed after depth)
        height_mm: float             # optional: the height enroll measured from the views
        height_spread_mm: float      # ... and how far the agreeing views lie from it
        height_rough: true           # optional: the views disagreed (height_mm is the
                                     # fitted height, or the median of those read alone)
        shadow_apart: true           # optional: its heights were measured, and it is
                                     # placed, without its own shadow
        views:
          - {file, area_px, area_mm2, mean_lightness,
             busy: float,                       # optional: busy_share of the view
             elongation: float,                 # optional: long / short side of its
                                                # minAreaRect (the shape check)
             colour: [bins*bins+2 floats],      # the thesis' rg histogram
             soft: [bins*bins+2 floats],        # colour+ cues from here on
             lightness: [lightness_bins floats], core: [...], rim: [...]}

Beside it, :func:`save_models` writes ``<stem>.npz`` (numpy arrays, no pickle): the
SHA-256 of the YAML text (``yaml_sha256``), the YAML's data without the histograms as
JSON (``index``) and each cue's histograms of every view, objects and views in file order
(``cue_colour``, ``cue_soft``...: float32 ``(views, cells)``). :func:`load_models` reads
it instead of parsing the YAML's thousands of numbers when its digest matches the YAML
next to it, and goes through the same checks; a missing, stale (the YAML edited) or
unreadable ``.npz`` is passed over and the YAML read. ``write_sidecar`` makes one for a
model file written before.
"""

from __future__ import annotations

import copy
import hashlib
import io
import json
import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import yaml

from kitchenact_cli.user_files import display_name, parse_yaml, read_text
from kitchenact_cli.errors import ModelError
from kitchenact_cli.outputs.results import write_bytes_atomic, write_text_atomic
from kitchenact_cli.vision.histogram import (
    DESCRIPTOR_VERSION,
)
from kitchenact_cli.vision.levels import EmptyCounter
from kitchenact_cli.vision.recognition.descriptors import CUES, Descriptor, DescriptorParams

FORMAT = "kitchenact-object-models"
FORMAT_VERSION = 1

# libyaml's safe loader and dumper when present (same safety as yaml.safe_load, ~30x faster
# on a model file of a few thousand numbers)
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_YAML_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


@dataclass(frozen=True, slots=True)
class ViewModel:
    """One enrolled view of an object: where it came from and its descriptor."""

    file: str
    descriptor: Descriptor


@dataclass(frozen=True, slots=True)
class ObjectModel:
    """An object's enrolled views (the thesis enrolls five, from different sides)."""

    label: str
    views: tuple[ViewModel, ...]
    # method -> largest distance from a perturbed view to the object's own views
    perturbed: dict[str, float] = field(default_factory=dict)
    # the height (mm) at which the visible centroid's ray passes above the footprint's
    # centre (from views whose positions are known); None: not measured
    centre_height_mm: float | None = None
    # the centre height was measured from the views' outlines, not from --positions (run
    # then places a region by depth before it: position.views_centre_before_depth)
    centre_from_views: bool = False
    # the object's height (mm) measured from its views by enroll, and how far the views
    # that agree lie from it; None: not measured
    height_mm: float | None = None
    height_spread_mm: float | None = None
    # the views disagreed (enroll.height_rough): height_mm is rough
    height_rough: bool = False
    # its own shadow was told apart in its views (enroll.shadow_apart_share): its heights
    # were measured without it, and run places it so; False (model files before): with it
    shadow_apart: bool = False

    def __post_init__(self) -> None:
        if not self.views:
            raise ValueError(f"object {self.label!r} has no views")

    @property
    def area_px(self) -> float:
        """Mean mask area of the views (px)."""
        return float(np.mean([v.descriptor.area_px for v in self.views]))

    @property
    def area_mm2(self) -> float:
        """Mean area of the views on the counter (mm^2), 0 without calibration."""
        return float(np.mean([v.descriptor.area_mm2 for v in self.views]))

    def holds_one(self, area_px: float, area_mm2: float, tolerance: float) -> bool:
        """A region of these areas is no larger than one of this object: at most
        ``exp(tolerance)`` times its largest view (mm^2 when both are known, else px)."""
        largest_mm2 = max(v.descriptor.area_mm2 for v in self.views)
        if area_mm2 > 0 and largest_mm2 > 0:
            return area_mm2 <= largest_mm2 * math.exp(tolerance)
        return area_px <= max(v.descriptor.area_px for v in self.views) * math.exp(tolerance)

    def size_gap(self, area_px: float, area_mm2: float) -> float:
        """|log| of a region's area over the views' mean (mm^2 when both are known, else
        px): how far it is in size from one of this object."""
        if area_mm2 > 0 and self.area_mm2 > 0:
            return abs(math.log(area_mm2 / self.area_mm2))
        return abs(math.log(max(area_px, 1.0) / self.area_px))

    @property
    def mean_lightness(self) -> float:
        """Mean lightness (0..255) of the views."""
        return float(np.mean([v.descriptor.mean_lightness for v in self.views]))

    @property
    def elongation(self) -> float:
        """The most elongated view's :func:`elongation` (NaN: none measured)."""
        found = [v.descriptor.elongation for v in self.views
                 if math.isfinite(v.descriptor.elongation)]
        return max(found) if found else math.nan

    @property
    def busy(self) -> float:
        """The busiest view's :func:`busy_share` (NaN: none measured)."""
        shares = [v.descriptor.busy for v in self.views if math.isfinite(v.descriptor.busy)]
        return max(shares) if shares else math.nan


@dataclass(frozen=True, slots=True)
class MethodStats:
    """Leave-one-view-out distances of one method over an enrollment.

    Attributes:
        own_max: largest distance from a view to the nearest other view of its object.
        own_median: median of those distances.
        other_min: smallest distance between views of different objects (inf for one object).

    """

    own_max: float
    own_median: float
    other_min: float


@dataclass(frozen=True, slots=True)
class ModelSet:
    """Every enrolled object with the parameters the descriptors were computed with."""

    params: DescriptorParams
    objects: dict[str, ObjectModel]
    unknown_distance: dict[str, float] = field(default_factory=dict)
    stats: dict[str, MethodStats] = field(default_factory=dict)
    calibration: str | None = None
    #: the empty counter at enrollment (None: not kept)
    counter: EmptyCounter | None = None

    @property
    def labels(self) -> list[str]:
        """Object labels in file order."""
        return list(self.objects)

    def views(self) -> list[tuple[str, ViewModel]]:
        """``(label, view)`` of every view, objects in order."""
        return [(label, view) for label, obj in self.objects.items() for view in obj.views]



def check_params(found: DescriptorParams, expected: DescriptorParams, where: str) -> None:
    """Refuse a model built with other descriptor parameters.

    Raises:
        ModelError: naming the first parameter that differs.

    """
    names = (
        "bins",
        "black_level",
        "white_level",
        "lightness_bins",
        "core_share",
        "edge_px",
        "max_pixels",
    )
    for name in names:
        have, want = getattr(found, name), getattr(expected, name)
        if have != want:
            raise ModelError(
                f"{where}: built with {name} = {have}, but the config asks for {want}; "
                f"re-run kitchenact enroll with these settings (or set {name}: {have})"
            )


def _floats(values: npt.NDArray[np.floating], digits: int = 7) -> list[float]:
    return [round(float(x), digits) for x in values]


def _view_to_yaml(view: ViewModel) -> dict[str, Any]:
    d = view.descriptor
    return {
        "file": view.file,
        "area_px": round(d.area_px, 1),
        "area_mm2": round(d.area_mm2, 1) if d.area_mm2 > 0 else None,
        "mean_lightness": round(d.mean_lightness, 2),
        **({"busy": round(d.busy, 4)} if math.isfinite(d.busy) else {}),
        **({"elongation": round(d.elongation, 3)} if math.isfinite(d.elongation) else {}),
        **{cue: _floats(getattr(d, cue)) for cue in CUES},
    }


def models_to_yaml(models: ModelSet) -> dict[str, Any]:
    """The model set as plain data (what :func:`save_models` writes)."""
    p = models.params
    objects = {}
    for label, obj in models.objects.items():
        objects[label] = {
            "area_px": round(obj.area_px, 1),
            "area_mm2": round(obj.area_mm2, 1) if obj.area_mm2 > 0 else None,
            "mean_lightness": round(obj.mean_lightness, 2),
            **({"perturbed": {m: round(v, 5) for m, v in obj.perturbed.items()}}
               if obj.perturbed else {}),
            **({"centre_height_mm": round(obj.centre_height_mm, 1)}
               if obj.centre_height_mm is not None else {}),
            **({"centre_height_from": "views"}
               if obj.centre_height_mm is not None and obj.centre_from_views else {}),
            **({"height_mm": round(obj.height_mm, 1),
                "height_spread_mm": round(obj.height_spread_mm or 0.0, 1)}
               if obj.height_mm is not None else {}),
            **({"height_rough": True} if obj.height_mm is not None and obj.height_rough
               else {}),
            **({"shadow_apart": True} if obj.shadow_apart else {}),
            "views": [_view_to_yaml(v) for v in obj.views],
        }
    return {
        "format": FORMAT,
        "version": FORMAT_VERSION,
        "descriptor": {
            "kind": "rg-chromaticity",
            "version": DESCRIPTOR_VERSION,
            "bins": p.bins,
            "black_level": p.black_level,
            "white_level": p.white_level,
            "lightness_bins": p.lightness_bins,
            "core_share": p.core_share,
            "edge_px": p.edge_px,
            "max_pixels": p.max_pixels,
        },
        "unknown_distance": {m: round(v, 5) for m, v in models.unknown_distance.items()},
        "stats": {
            m: {
                "own_max": round(s.own_max, 5),
                "own_median": round(s.own_median, 5),
                "other_min": round(s.other_min, 5) if math.isfinite(s.other_min) else None,
            }
            for m, s in models.stats.items()
        },
        "calibration": models.calibration,
        **({"counter": _counter_to_yaml(models.counter)} if models.counter is not None else {}),
        "objects": objects,
    }


def save_models(path: Path | str, models: ModelSet) -> None:
    """Write the model file (YAML, atomically)."""
    header = (
        "# kitchenact object models: rg-chromaticity view histograms per object.\n"
        "# Written by `kitchenact enroll`; format in kitchenact_cli/vision/recognition/models.py.\n"
    )
    data = models_to_yaml(models)
    body = yaml.dump(data, Dumper=_YAML_DUMPER, sort_keys=False, default_flow_style=None,
                     width=100)
    write_text_atomic(path, header + body)
    write_sidecar(path, header + body, data)


def sidecar_path(path: Path | str) -> Path:
    """Where the arrays of the model file ``path`` go: ``<stem>.npz`` beside it."""
    return Path(path).with_suffix(".npz")


def _digest(text: str) -> npt.NDArray[np.uint8]:
    return np.frombuffer(hashlib.sha256(text.encode("utf-8")).digest(), np.uint8)


def write_sidecar(path: Path | str, text: str | None = None, data: Any = None) -> Path:
    """Write the ``.npz`` beside the model file ``path`` (module docstring).

    Args:
        path: the YAML model file.
        text: its text (None: read from ``path``, and checked).
        data: what it holds (None: read from ``path``, and checked).

    Raises:
        ModelError: ``path`` is no readable model file. OutputError: cannot write.
    """
    if text is None or data is None:
        text = Path(path).read_text(encoding="utf-8")
        data = yaml.load(text, Loader=_YAML_LOADER)  # noqa: S506 (a safe loader)
        models_from_yaml(data, str(path))
    index = copy.deepcopy(data)
    views = [view for obj in index["objects"].values() for view in obj["views"]]
    arrays = {f"cue_{cue}": np.array([view.pop(cue) for view in views], np.float32)
              for cue in CUES}
    buffer = io.BytesIO()
    np.savez(buffer, yaml_sha256=_digest(text),
             index=np.frombuffer(json.dumps(index).encode("utf-8"), np.uint8), **arrays)
    return write_bytes_atomic(sidecar_path(path), buffer.getvalue())


def _read_sidecar(path: Path, text: str) -> Any | None:
    """The model data from the ``.npz`` beside ``path``; None: none, stale or unreadable."""
    sidecar = sidecar_path(path)
    if not sidecar.is_file():
        return None
    try:
        with np.load(sidecar, allow_pickle=False) as arrays:
            if not np.array_equal(arrays["yaml_sha256"], _digest(text)):
                return None  # the YAML changed since: it is what counts
            data = json.loads(arrays["index"].tobytes().decode("utf-8"))
            cues = {cue: arrays[f"cue_{cue}"] for cue in CUES}
        views = [view for obj in data["objects"].values() for view in obj["views"]]
        if any(len(rows) != len(views) for rows in cues.values()):
            return None
        for row, view in enumerate(views):
            for cue, rows in cues.items():
                view[cue] = rows[row]
    # whatever is wrong with the .npz, the YAML beside it is read instead
    except (OSError, EOFError, KeyError, TypeError, AttributeError, ValueError,
            zipfile.BadZipFile):
        return None
    return data


def _need(mapping: Any, key: str, kind: type | tuple[type, ...], where: str) -> Any:
    if not isinstance(mapping, dict) or key not in mapping:
        raise ModelError(f"{where}: missing {key!r}; re-run kitchenact enroll")
    value = mapping[key]
    if not isinstance(value, kind) or isinstance(value, bool) and kind is not bool:
        raise ModelError(f"{where}: {key!r} has the wrong type ({type(value).__name__})")
    return value


def _vector(data: Any, key: str, length: int, where: str) -> npt.NDArray[np.float32]:
    values = _need(data, key, (list, np.ndarray), where)
    try:
        array = np.asarray(values, np.float32)
    except (TypeError, ValueError) as exc:
        raise ModelError(f"{where}: {key} holds something other than numbers") from exc
    if array.shape != (length,):
        raise ModelError(
            f"{where}: {key} has {array.size} cells, expected {length}; the file is damaged "
            "or from another version, re-run kitchenact enroll"
        )
    if not np.all(np.isfinite(array)) or np.any(array < 0) or array.sum() <= 0:
        raise ModelError(f"{where}: {key} is not a histogram (negative, NaN or all zero)")
    return array


def _area(value: Any, where: str) -> float:
    if value is None:
        return 0.0
    if isinstance(value, bool) or not isinstance(value, int | float) or value < 0:
        raise ModelError(f"{where}: an area must be a non-negative number, got {value!r}")
    return float(value)


def _share(value: Any, where: str) -> float:
    if value is None:
        return math.nan  # enrolled before busy_share was measured
    if isinstance(value, bool) or not isinstance(value, int | float) or not 0 <= value <= 1:
        raise ModelError(f"{where}: busy must be a share from 0 to 1, got {value!r}")
    return float(value)


def _height(value: Any, where: str, key: str) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or value < 0:
        raise ModelError(f"{where}: {key} must be a height in mm; re-run enroll")
    return float(value)


def _elongation(value: Any, where: str) -> float:
    if value is None:
        return math.nan  # enrolled before the elongation was measured
    if isinstance(value, bool) or not isinstance(value, int | float) or value < 1:
        raise ModelError(f"{where}: elongation must be a ratio >= 1, got {value!r}")
    return float(value)


def _params_from_yaml(data: Any, where: str) -> DescriptorParams:
    """The file's format, version and descriptor parameters, checked."""
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ModelError(f"{where}: not a kitchenact object-model file (no 'format: {FORMAT}')")
    version = data.get("version")
    if version != FORMAT_VERSION:
        raise ModelError(
            f"{where}: model file version {version!r}, this kitchenact reads {FORMAT_VERSION}; "
            "re-run kitchenact enroll"
        )
    desc = _need(data, "descriptor", dict, where)
    if desc.get("kind") != "rg-chromaticity" or desc.get("version") != DESCRIPTOR_VERSION:
        raise ModelError(
            f"{where}: descriptor {desc.get('kind')!r} version {desc.get('version')!r}, "
            f"expected rg-chromaticity version {DESCRIPTOR_VERSION}; re-run kitchenact enroll"
        )
    params = DescriptorParams(
        bins=_need(desc, "bins", int, where),
        black_level=_need(desc, "black_level", int, where),
        white_level=_need(desc, "white_level", int, where),
        lightness_bins=_need(desc, "lightness_bins", int, where),
        core_share=float(_need(desc, "core_share", (int, float), where)),
        edge_px=_need(desc, "edge_px", int, where),
        max_pixels=_need(desc, "max_pixels", int, where),
    )
    if params.bins < 1 or params.lightness_bins < 1:
        raise ModelError(f"{where}: bins must be positive")
    return params


def _object_from_yaml(label: Any, obj: Any, where: str, lengths: dict[str, int]) -> ObjectModel:
    """One object's views, perturbed distances and centre height, checked."""
    at = f"{where}: object {label}"
    views_data = _need(obj, "views", list, at)
    if not views_data:
        raise ModelError(f"{at}: no views; re-run kitchenact enroll")
    views = []
    for i, view in enumerate(views_data):
        vat = f"{at} view {i + 1}"
        if not isinstance(view, dict):
            raise ModelError(f"{vat}: expected a mapping")
        descriptor = Descriptor(
            **{cue: _vector(view, cue, lengths[cue], vat) for cue in CUES},
            area_px=_area(view.get("area_px", 0), vat),
            area_mm2=_area(view.get("area_mm2"), vat),
            mean_lightness=_area(view.get("mean_lightness", 0), vat),
            busy=_share(view.get("busy"), vat),
            elongation=_elongation(view.get("elongation"), vat),
        )
        views.append(ViewModel(str(view.get("file", f"view_{i + 1}")), descriptor))
    perturbed = obj.get("perturbed") or {}
    if not isinstance(perturbed, dict) or not all(
        isinstance(v, int | float) and not isinstance(v, bool) and v >= 0
        for v in perturbed.values()
    ):
        raise ModelError(f"{at}: perturbed must map methods to distances; re-run enroll")
    centre = obj.get("centre_height_mm")
    if centre is not None and (
        not isinstance(centre, int | float) or isinstance(centre, bool) or centre < 0
    ):
        raise ModelError(f"{at}: centre_height_mm must be a height in mm; re-run enroll")
    source = obj.get("centre_height_from", "positions")
    if source not in ("positions", "views"):
        raise ModelError(f"{at}: centre_height_from must be views or positions; re-run enroll")
    height, spread = (_height(obj.get(key), at, key) for key in ("height_mm", "height_spread_mm"))
    rough = obj.get("height_rough", False)
    if not isinstance(rough, bool):
        raise ModelError(f"{at}: height_rough must be true or false; re-run enroll")
    apart = obj.get("shadow_apart", False)
    if not isinstance(apart, bool):
        raise ModelError(f"{at}: shadow_apart must be true or false; re-run enroll")
    return ObjectModel(
        str(label), tuple(views), {str(m): float(v) for m, v in perturbed.items()},
        None if centre is None else float(centre), source == "views", height, spread, rough,
        apart,
    )


def _stats_from_yaml(data: dict[str, Any], where: str) -> dict[str, MethodStats]:
    """Each method's own and other-object distances, checked."""
    stats: dict[str, MethodStats] = {}
    all_stats = data.get("stats") or {}
    if not isinstance(all_stats, dict):
        raise ModelError(f"{where}: stats must map methods to their distances; re-run enroll")
    for method, s in all_stats.items():
        if not isinstance(s, dict):
            raise ModelError(f"{where}: stats of {method} must be a mapping")
        stats[str(method)] = MethodStats(
            own_max=float(_need(s, "own_max", (int, float), where)),
            own_median=float(_need(s, "own_median", (int, float), where)),
            other_min=math.inf
            if s.get("other_min") is None
            else float(_need(s, "other_min", (int, float), where)),
        )
    return stats


def models_from_yaml(data: Any, where: str, expected: DescriptorParams | None = None) -> ModelSet:
    """Check and convert plain model-file data.

    Args:
        data: what ``yaml.safe_load`` returned.
        where: the file, for messages.
        expected: refuse a model with other descriptor parameters (None: accept any).

    Raises:
        ModelError: anything missing, mistyped, damaged or built with other parameters.

    """
    params = _params_from_yaml(data, where)
    if expected is not None:
        check_params(params, expected, where)
    lengths = params.lengths()
    objects_data = _need(data, "objects", dict, where)
    objects = {str(label): _object_from_yaml(label, obj, where, lengths)
               for label, obj in objects_data.items()}
    unknown = data.get("unknown_distance") or {}
    if not isinstance(unknown, dict) or not all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in unknown.values()
    ):
        raise ModelError(f"{where}: unknown_distance must map methods to numbers")
    stats = _stats_from_yaml(data, where)
    calibration = data.get("calibration")
    return ModelSet(
        params=params,
        objects=objects,
        unknown_distance={str(m): float(v) for m, v in unknown.items()},
        stats=stats,
        calibration=str(calibration) if calibration is not None else None,
        counter=_counter_from_yaml(data.get("counter"), where),
    )


def _counter_to_yaml(counter: EmptyCounter) -> dict[str, Any]:
    return {"size": list(counter.size), "grid": list(counter.means.shape[:2]),
            "bgr": [_floats(cell, 1) for cell in counter.means.reshape(-1, 3)]}


def _counter_from_yaml(counter: Any, where: str) -> EmptyCounter | None:
    """The ``counter:`` section, checked (None: absent)."""
    if counter is None:
        return None
    fields = counter if isinstance(counter, dict) else {}
    try:
        width, height = (int(n) for n in fields.get("size"))  # type: ignore[union-attr]
        rows, cols = (int(n) for n in fields.get("grid"))  # type: ignore[union-attr]
        if rows < 1 or cols < 1:
            raise ValueError("an empty grid")
        means = np.array(fields.get("bgr"), np.float32).reshape(rows, cols, 3)
    except (TypeError, ValueError):
        raise ModelError(f"{where}: counter must hold size: [w, h], grid: [rows, cols] and rows "
                         "x cols [b, g, r] cell means; re-run enroll") from None
    if not np.all(np.isfinite(means)) or means.min() < 0 or means.max() > 255:
        raise ModelError(f"{where}: counter holds levels outside 0-255; re-run enroll")
    if width < 1 or height < 1:
        raise ModelError(f"{where}: counter size must be positive; re-run enroll")
    return EmptyCounter((width, height), means)


def load_models(path: Path | str, expected: DescriptorParams | None = None) -> ModelSet:
    """Read and check a model file.

    Args:
        path: the YAML model file.
        expected: the descriptor parameters the caller uses; a model built with others is
            refused (None: accept what the file says).

    Raises:
        ModelError: the file is missing, not YAML, damaged, or built with other parameters.

    """
    path = Path(path)
    if not path.exists():
        raise ModelError(
            f"{path}: no such model file; build one with kitchenact enroll DIR --out {path}"
        )
    text = read_text(path, "model file", ModelError)
    data = _read_sidecar(path, text)
    if data is not None:
        return models_from_yaml(data, str(path), expected)
    data = parse_yaml(text, display_name(path), "model file", ModelError,
                      fix="the file is damaged: re-run kitchenact enroll to rebuild it")
    return models_from_yaml(data, str(path), expected)
    try:
        data = yaml.load(text, Loader=_YAML_LOADER)  # noqa: S506 (a safe loader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = f" line {mark.line + 1}" if mark is not None else ""
        raise ModelError(
            f"{path}{line}: the model file is not valid YAML (damaged?); "
            "re-run kitchenact enroll to rebuild it"
        ) from exc
    return models_from_yaml(data, str(path), expected)
