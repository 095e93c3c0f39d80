"""Analysis settings: one frozen dataclass per stage, nested in :class:`AnalysisConfig`.

This module is the only place defaults live. ``load_config(path)`` reads a YAML file that
may set any subset of the fields (``kitchenact config show`` prints them all with their
meaning); unknown keys and values of the wrong type or out of range raise
:class:`~kitchenact_cli.errors.ConfigError` naming the key.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from kitchenact_cli.errors import ConfigError
from kitchenact_cli.outputs.results import read_yaml

T = TypeVar("T")


def _range(low: float | None = None, high: float | None = None, doc: str = "") -> Any:
    """Field metadata: allowed range and meaning, used for checks and ``config show``."""
    return {"low": low, "high": high, "doc": doc}


def setting(default: Any, doc: str, low: float | None = None, high: float | None = None) -> Any:
    """A config field with its meaning and allowed range."""
    return field(default=default, metadata=_range(low, high, doc))


@dataclass(frozen=True, slots=True)
class MotionConfig:
    """Moving/static detection on a reduced frame (MOG2)."""

    width: int = setting(160, "width (px) of the reduced frame the detector works on", 16, 4096)
    history: int = setting(300, "MOG2 history (frames)", 1, 100000)
    var_threshold: float = setting(25.0, "MOG2 variance threshold", 1.0, 1000.0)
    moving_fraction: float = setting(
        0.004, "share of the reduced frame that must change for a frame to be moving", 0.0, 1.0
    )
    static_window: int = setting(
        16, "frames t-2 ... t-N the scene must match to be static again", 2, 1000
    )


@dataclass(frozen=True, slots=True)
class SegmentConfig:
    """Objects of a static snapshot against the empty-counter reference."""

    chroma_threshold: float = setting(
        0.035, "rg-chromaticity distance above which a pixel differs from the counter", 0.0, 2.0
    )
    dark_ratio: float = setting(
        0.3, "intensity ratio (snapshot/reference) below which a pixel is no shadow", 0.0, 1.0
    )
    shadow_ratio: float = setting(
        0.8, "intensity ratio up to which a pixel of the counter's colour is shadow", 0.0, 1.0
    )
    bright_ratio: float = setting(
        1.25, "intensity ratio above which a pixel is brighter than the counter can get", 1.0
    )
    texture_ncc: float = setting(
        0.3, "local correlation with the counter's texture above which a dim pixel is counter",
        -1.0, 1.0,
    )
    min_area_mm2: float = setting(
        300.0, "smallest object footprint (mm^2) kept; px area used without calibration", 0.0
    )
    min_area_px: int = setting(150, "smallest region (px) kept when there is no calibration", 1)
    split_solidity: float = setting(
        0.95, "regions less convex than this are split at distance-transform ridges", 0.0, 1.0
    )
    scale: float = setting(
        1.0, "compute the foreground mask at this scale of the frame (faster below 1, coarser)",
        0.1, 1.0,
    )
    roi: bool = setting(
        True, "test at full resolution only around what a quarter-size pass finds changed "
        "(same mask, several times faster)",
    )
    reference_frames: int = setting(
        5, "first static frames averaged into the empty-counter reference", 1, 1000
    )
    reference_update: float = setting(
        0.1, "share of a static snapshot blended into the reference where no object is", 0.0, 1.0
    )


@dataclass(frozen=True, slots=True)
class HistogramConfig:
    """rg-chromaticity histogram of a region."""

    bins: int = setting(10, "bins per chromaticity axis (r and g)", 2, 64)
    black_level: int = setting(
        40, "pixels with R+G+B below 3x this are counted in the black cell", 0, 255
    )
    white_level: int = setting(
        215, "pixels with every channel above this are counted in the white cell", 0, 255
    )


@dataclass(frozen=True, slots=True)
class RecognitionConfig:
    """Nearest-enrolled-view recognition and the enrollment checks."""

    method: str = setting(
        "colour+", "colour (the thesis' colour-histogram method: the rg histogram alone) "
        "or colour+ (with extra cues)",
    )
    unknown_distance: float | None = setting(
        None, "distance beyond which a region is unknown; null: the model file's default", 0.0
    )
    unknown_factor: float = setting(
        2.4, "default unknown distance = this x the largest enrolled view-to-own-object gap",
        1.0, 100.0,
    )
    ambiguity_ratio: float = setting(
        0.85, "colour+: a region beyond half the unknown distance is unknown when its "
        "nearest object is not nearer than this x the second nearest; 1: off", 0.0, 1.0,
    )
    lightness_bins: int = setting(8, "bins of the relative lightness histogram (colour+)", 1, 64)
    core_share: float = setting(
        0.5, "share of a region's pixels, farthest from its border, forming its core", 0.05, 0.95
    )
    edge_px: int = setting(
        1, "pixels of a region's edge left out of its histograms (they mix in the counter)", 0, 10
    )
    # 1000 rather than 3000: as accurate on the enrollment views, a little more on the
    # sessions (a sparser grid weighs an object's large faces less against its rim), and
    # recognising 5 regions takes about a third less
    max_pixels: int = setting(
        1000, "regions larger than this (px) are sampled on a regular grid for speed; 0: all",
        0,
    )
    weight_colour: float = setting(0.5, "colour+: weight of the soft rg histogram distance", 0.0)
    weight_lightness: float = setting(0.2, "colour+: weight of the lightness distance", 0.0)
    weight_layout: float = setting(0.3, "colour+: weight of the core/rim colour distance", 0.0)
    weight_area: float = setting(0.3, "colour+: weight of the area disagreement", 0.0)
    # a tall object far from where the views were taken shows more of its side: its
    # outline on the counter grows (a cup in the counter's far corner 1.5x its views')
    area_tolerance_larger: float = setting(
        0.45, "colour+: |log area ratio| a region may exceed a view's area by, free", 0.0
    )
    area_tolerance_one: float = setting(
        0.25, "|log area ratio| pieces joined may exceed an object's largest view by and "
        "still be one of it (two cups side by side stay two)", 0.0,
    )
    area_tolerance_smaller: float = setting(
        0.7, "colour+: |log area ratio| a region may fall short of a view's (occlusion)", 0.0
    )
    area_tolerance_alone: float = setting(
        0.25, "colour+: |log area ratio| a region with no other region nor the image border "
        "beside it (nothing can hide part of it) may fall short of a view's", 0.0,
    )
    close_ratio: float = setting(
        1.25, "enroll warns when two objects' nearest views are closer than this x their "
        "own spread", 0.0,
    )
    min_view_area_px: int = setting(
        60, "enroll: smallest object mask (px) accepted in a view", 1
    )
    # a pixel is on a sharp change of grey level (a print's edge, a check pattern) when the
    # Laplacian of the lightly blurred grey exceeds this share of the region's mean grey
    busy_laplacian: float = setting(
        0.2, "colour+: |Laplacian| over the region's mean grey that makes a pixel busy", 0.0
    )
    busy_min_px: int = setting(
        30, "colour+: fewer inner pixels than this say nothing of a region's texture", 1
    )
    # on the synth seeds an enrolled object sits at most 0.15 above its busiest view, the
    # checked towel 0.25-0.47 above the milk carton's
    busy_margin: float = setting(
        0.2, "colour+: a region this much busier (share of pixels) than every view of an "
        "object is not that object", 0.0, 1.0,
    )
    busy_penalty: float = setting(
        1.0, "colour+: added to the distances to such an object's views (beyond any "
        "unknown distance)", 0.0,
    )
    # a part of an object (a carton's printed face alone, a third of it) is busier than
    # its views
    busy_whole: float = setting(
        0.5, "colour+: only a region at least this share of an object's mean view area is "
        "held to its busy share", 0.0,
    )
    # synth seeds 7-16: the dark cup
    perturbed_factor: float = setting(
        1.3, "colour+: an object's unknown distance is at least this x its enrollment's "
        "perturbed-view distance", 0.0,
    )
    # on the synth sessions enrolled objects sit up to about 1.6x the closest two objects'
    # distance from their views, distractors beyond (docs/run.md)
    other_limit: float = setting(
        1.7, "enroll: the default unknown distance is at most this x the distance between "
        "the two most alike objects", 0.0,
    )
    # enrolled objects in the synth sessions sit up to about 0.3 from their views
    min_unknown: float = setting(
        0.3, "enroll: the default unknown distance is never below this", 0.0
    )


@dataclass(frozen=True, slots=True)
class ActionConfig:
    """Object actions between consecutive static states."""

    move_mm: float = setting(5.0, "displacement (mm) above which a matched object MOVEd", 0.0)


@dataclass(frozen=True, slots=True)
class ActivityConfig:
    """The seed's activity scores."""

    # c = b/2: a recipe's one substitute weighs as much as one of its two utensils, so a
    # cup or glass alone cannot tell coffee from chocolate milk (each is the other's
    # substitute); the ingredients decide (with c > b/2 the recipe whose substitute is
    # present always led, whatever was made).
    a: float = setting(0.55, "weight of a recipe's ingredients in Lv", 0.0, 1.0)
    b: float = setting(0.3, "weight of a recipe's utensils in Lv", 0.0, 1.0)
    c: float = setting(0.15, "weight of a recipe's substitutes in Lv", 0.0, 1.0)
    min_cont: float = setting(0.1, "minimum contribution of unchanged objects (gamma)", 0.0, 1.0)
    average_time: float = setting(
        60.0, "average duration (s) of an activity, used where a recipe sets none", 0.001
    )
    forget_leftovers: bool = setting(
        True, "objects an earlier episode left on the counter are not unchanged (U) in a later "
        "one until the person handles them (false: the seed, which counts them)",
    )
    episode_gap: float = setting(
        6.0, "seconds without movement that end an episode, counted from when the scene "
        "stopped changing (longer than the pauses inside an activity: up to 3 s in the "
        "synth sessions)", 0.0
    )
    # The seed fixes alpha = beta = dec_time/2 and gamma = (1 - dec_time) + min_cont; these
    # scales (1 = the seed) are what `kitchenact tune` learns on top of a, b, c and min_cont.
    moved_scale: float = setting(1.0, "factor on alpha (weight of moved objects)", 0.0)
    added_scale: float = setting(1.0, "factor on beta (weight of added objects)", 0.0)
    unchanged_scale: float = setting(1.0, "factor on gamma (weight of unchanged objects)", 0.0)
    time_scale: float = setting(
        1.0, "factor on every recipe's average time (how slowly dec_time grows)", 0.001
    )


@dataclass(frozen=True, slots=True)
class FunctionalConfig:
    """Hand-object interaction states."""

    d1: float = setting(0.30, "distance (m) below which a hand approaches or leaves", 0.0)
    d2: float = setting(0.08, "distance (m) below which a hand is close to an object", 0.0)


@dataclass(frozen=True, slots=True)
class AnalysisConfig:
    """Every setting of the analysis."""

    motion: MotionConfig = field(default_factory=MotionConfig)
    segment: SegmentConfig = field(default_factory=SegmentConfig)
    histogram: HistogramConfig = field(default_factory=HistogramConfig)
    recognition: RecognitionConfig = field(default_factory=RecognitionConfig)
    actions: ActionConfig = field(default_factory=ActionConfig)
    activity: ActivityConfig = field(default_factory=ActivityConfig)
    functional: FunctionalConfig = field(default_factory=FunctionalConfig)


def _check_value(name: str, value: Any, kind: Any, meta: typing.Mapping[str, Any]) -> Any:
    origin = typing.get_origin(kind)
    if origin in (typing.Union, types.UnionType):
        options = typing.get_args(kind)
        if value is None and type(None) in options:
            return None
        kind = next(k for k in options if k is not type(None))
    if kind is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"config {name}: expected true or false, got {value!r}")
        return value
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"config {name}: expected an integer, got {value!r}")
    elif kind is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"config {name}: expected a number, got {value!r}")
        value = float(value)
    elif kind is str:
        if not isinstance(value, str):
            raise ConfigError(f"config {name}: expected text, got {value!r}")
        return value
    else:
        return value
    low, high = meta.get("low"), meta.get("high")
    if (low is not None and value < low) or (high is not None and value > high):
        bounds = f"[{low if low is not None else '-inf'}, {high if high is not None else 'inf'}]"
        raise ConfigError(f"config {name}: {value!r} is out of range, allowed {bounds}")
    return value


def from_mapping(cls: type[T], data: Any, prefix: str = "") -> T:
    """Build a config dataclass from plain YAML data, checking every key and value.

    Raises:
        ConfigError: an unknown key, a value of the wrong type, or one out of range.
    """
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"config {prefix or 'file'}: expected a mapping, got {data!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(str(k) for k in set(data) - set(fields))  # YAML keys may be numbers
    if unknown:
        where = f" in {prefix.rstrip('.')}" if prefix else ""
        raise ConfigError(
            f"config: unknown key {prefix}{unknown[0]}{where}; known keys: {', '.join(fields)}"
        )
    values: dict[str, Any] = {}
    for name, value in data.items():
        kind = hints[name]
        if dataclasses.is_dataclass(kind):
            values[name] = from_mapping(kind, value, f"{prefix}{name}.")  # type: ignore[arg-type]
        else:
            values[name] = _check_value(f"{prefix}{name}", value, kind, fields[name].metadata)
    return cls(**values)


def load_config(path: Path | str | None) -> AnalysisConfig:
    """Read a YAML config; ``None`` gives the defaults.

    Raises:
        ConfigError: the file is missing, not YAML, or has a bad key or value.
    """
    if path is None:
        return AnalysisConfig()
    path = Path(path)
    data = read_yaml(path, "config")
    try:
        return from_mapping(AnalysisConfig, data)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from exc


def describe(config: AnalysisConfig) -> list[tuple[str, Any, str]]:
    """Every setting as ``(dotted name, value, meaning)``, for ``config show``."""
    rows: list[tuple[str, Any, str]] = []

    def walk(obj: Any, prefix: str) -> None:
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            if dataclasses.is_dataclass(value):
                walk(value, f"{prefix}{f.name}.")
            else:
                rows.append((f"{prefix}{f.name}", value, f.metadata.get("doc", "")))

    walk(config, "")
    return rows


def to_mapping(config: Any) -> dict[str, Any]:
    """The config as plain data, ready for ``yaml.safe_dump``."""
    return dataclasses.asdict(config)
