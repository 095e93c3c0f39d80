"""Analysis settings: one frozen dataclass per stage, nested in :class:`AnalysisConfig`.

This package is the only place defaults live (the state's sections in ``config.state``,
enrollment's and the placing's in ``config.placing``). ``load_config(path)`` reads a YAML
file that may set any subset of the fields (``kitchenact config show`` prints them all with
their meaning); unknown keys and values of the wrong type or out of range raise
:class:`~kitchenact_cli.errors.ConfigError` naming the key.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from kitchenact_cli.errors import ConfigError
from kitchenact_cli.user_files import quote, read_yaml, shorten
from kitchenact_cli.config.settings import _range, setting  # noqa: F401 (re-exported)
from kitchenact_cli.config.placing import (  # noqa: F401 (re-exported)
    EnrollConfig,
    PositionConfig,
)
from kitchenact_cli.config.state import (  # noqa: F401 (the state's sections, re-exported)
    ActionConfig,
    ArmConfig,
    ColourScoresConfig,
    ColourSplitConfig,
    HiddenBehindConfig,
    JoinFarConfig,
    JoinNearConfig,
    JoinNeckConfig,
    JoinThinNeckConfig,
    LiftConfig,
    PairSplitConfig,
    PartlyHiddenConfig,
    REQUIRED_STATE_STEPS,
    RecogniseStepConfig,
    RejoinOverStillConfig,
    STATE_STEPS,
    SettledConfig,
    SkinConfig,
    SplitByPreviousConfig,
    StateConfig,
    StillObjectsConfig,
)

T = TypeVar("T")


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
    # after the global brightness offset between the two frames is removed (exposure drift)
    pixel_threshold: int = setting(
        18, "grey-level difference past which a reduced-frame pixel counts as changed", 0, 255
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
    # second look, seed 121 (wood, three lamps): a third of what its cast shadows leave as
    # object has its colour moved by 0.035-0.07 (84% of it showing the counter's grain),
    # 4% of its objects' pixels (4% of those showing it)
    shade_chroma_threshold: float = setting(
        0.07, "rg-chromaticity distance up to which a dim pixel (below dim_ratio) that shows "
        "the counter's texture is counter in a coloured cast shadow; at or below "
        "chroma_threshold: off", 0.0, 2.0,
    )
    # second look, seeds 121-123: its shadows' colour moves 0.012-0.031 off the axis
    # (median), 0.031-0.058 at the 90th percentile; the default look's green glass 0.09-0.12
    shade_off_axis: float = setting(
        0.05, "... and whose colour moved along the warm-cool axis alone, within this of it "
        "(|ln G - (ln R + ln B) / 2| of its ratio to the counter)", 0.0, 1.0,
    )
    # second look, seed 121 (wood under a 170 kbit/s mp4): the counter in cast shadow
    # correlates 0.16 (median) with its fine grain, 0.77 at twice the scale; objects' own
    # pixels 0.05
    coarse_texture_scale: float = setting(
        2.0, "the texture test also at this multiple of its scale (blur and window): a dim "
        "pixel is counter where either scale correlates; 0: the fine scale alone", 0.0, 8.0,
    )
    coarse_texture_amplitude: float = setting(
        0.5, "... and where the coarse grain's amplitude at the pixel (over the fine window) "
        "is within this share of the counter's and its inverse (a smooth object has none of "
        "it, an object's edge far more)", 0.0, 1.0,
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
    # Of the counter's colour, a pixel this much dimmer or more may be shade; one this much
    # lighter, up to bright_ratio, a grey object a little lighter than the counter (a spoon's
    # steel bowl) or light on it: the texture test tells them apart.
    dim_ratio: float = setting(
        0.93, "intensity ratio below which a pixel of the counter's colour may be shade "
        "(the texture test decides down to shadow_ratio)", 0.0, 1.0,
    )
    # second look, seeds 101-104 (tiles, a low window): spurious regions on long shadows
    # (what the texture test leaves as object on a plain tile, reported as the spoon) are
    # dimmed to 0.84-0.92, 98% of their pixels within 3-6% of that (one 12%); the tumbler
    # (clear glass) dims the counter to 0.85-0.89, its rim puts 2% of it 13-30% off
    shade_spread: float = setting(
        0.09, "a region of the counter's colour, dimmer than dim_ratio, whose pixels are "
        "dimmed by one factor (all but 1 - shade_quantile of their intensity ratios within "
        "this share of their median) is the counter in a cast shadow, not an object; 0: off",
        0.0, 1.0,
    )
    shade_quantile: float = setting(
        0.98, "... the share of a region's pixels that must be dimmed alike (a rim, a "
        "highlight or a print on the rest make it an object)", 0.5, 1.0,
    )
    # second look, seeds 104 and 141 (tiles, wood): an object's soft shadow, changing its
    # colour by 0.05-0.1 under lamps of two colours, was kept in its region (a carton's
    # twice its own area); 0.02-0.05 tried on the dev seeds (docs/untuned.md)
    own_shadow_gradient: float = setting(
        0.03, "an object's own shadow: the mask's pixels reached from the counter around it "
        "through a ratio to the counter whose colour (each channel's ln ratio less their "
        "mean) changes by less than this per px are the counter in shadow; 0: off",
        0.0, 10.0,
    )
    own_shadow_level_gradient: float = setting(
        0.2, "... and a brightness (the channels' mean ln ratio) changing by less than this "
        "per px (a sharp shadow's edge)", 0.0, 10.0,
    )
    own_shadow_lighter: float = setting(
        0.03, "... no lighter than the counter by more than this share", 0.0, 1.0,
    )
    own_shadow_chroma: float = setting(
        0.12, "... of rg-chromaticity within this of the counter's", 0.0, 2.0,
    )
    own_shadow_texture: float = setting(
        0.25, "... not where the counter's fine texture (energy of its ln's high pass) is "
        "left below this share of it (an object of the counter's colour); 0: no such test",
        0.0, 1.0,
    )
    own_shadow_least: float = setting(
        0.3, "... an object of which less than this share would be left keeps it all (a "
        "clear glass, an object of the counter's colour)", 0.0, 1.0,
    )
    own_shadow_texture_floor: float = setting(
        0.015, "... where the counter has such texture: its high pass's RMS (ln) above this",
        0.0, 1.0,
    )
    light_ratio: float = setting(
        1.08, "intensity ratio above which a pixel of the counter's colour may be a light grey "
        "object (the texture test decides up to bright_ratio)", 1.0,
    )
    seed_kept_share: float = setting(
        0.5, "a part of a split keeps its seed when at least this share as thick as that seed "
        "was deep in the whole region (else its pixels go to the parts they hang on)", 0.0, 1.0,
    )
    # the texture window, the blurs and the morphology together reach about 20 px
    roi_margin_px: int = setting(
        16, "roi: margin (px) around a changed area in which the full test runs", 0, 1000
    )
    reference_keep_px: int = setting(
        15, "the reference is not updated this close (px, a square) to an object", 1, 1000
    )
    tile_px: int = setting(
        160, "side (px) of the tiles a large frame is tested in (the same mask; the "
        "temporaries stay in the cache)", 16, 100000,
    )
    reduce_band_px: int = setting(
        1 << 17, "pixels of a band of rows reduced to quarter size at a time (the same image; "
        "above 2^16 OpenCV's thread pool spins on the CPU)", 64,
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
    # OpenCV's mp4 writer leaves 1.5-3 levels per channel; 6 is twice that
    level_offset_max: float = setting(
        6.0, "largest per-channel offset (grey levels) between the session's empty counter and "
        "the enrollment's that is taken off before recognition; beyond it, none is", 0.0, 255.0,
    )
    level_grid_columns: int = setting(
        16, "enroll: columns of the grid of the empty counter's cell means the model file "
        "keeps for the levels (rows in the image's proportion)", 1, 256,
    )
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
    # on the default look's sessions enrolled objects sit up to 1.4x their perturbed-view
    # distance from their views, on the second look's 95% below 1.65x, an apple 1.6-1.85x
    # from the cup's and a cutting board 1.6-3.4x from the cereal box's; the lower half of
    # the committed models' cereal box alone 1.62x (docs/untuned.md)
    perturbed_factor: float = setting(
        1.65, "colour+: an object's unknown distance is at least this x its enrollment's "
        "perturbed-view distance (how far its cues move under another exposure, noise "
        "and compression)", 0.0, 10.0,
    )
    views_own: bool = setting(
        True, "each object's unknown distance from its own views alone (perturbed_factor, "
        "spread_factor, at most max_unknown); false: also at least the enrollment's "
        "default for all objects (unknown_factor, other_limit, min_unknown)",
    )
    spread_factor: float = setting(
        1.5, "views_own: an object's unknown distance is at least this x the largest "
        "distance from one of its views to its nearest other view (a spoon seen flat and "
        "edge-on)", 0.0, 10.0,
    )
    # enrolled objects in the sessions of both looks sit below 0.36 from their views
    max_unknown: float = setting(
        0.45, "views_own: a region farther than this from every view of an object is not "
        "that object, whatever its perturbed or own spread", 0.0, 2.0,
    )
    # the second look's knife beside its spoon: both steel, the knife 1.5-2x as elongated
    elongation_margin: float = setting(
        0.3, "colour+: a region more elongated (minAreaRect long/short side) than every "
        "view of an object by more than this share is not that object; 0: off", 0.0, 5.0,
    )
    elongation_whole: float = setting(
        0.6, "colour+: only a region at least this share of an object's mean view area is "
        "held to its elongation (a piece of a box is thinner than the box)", 0.0, 10.0,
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
    # the enrolled objects cover 3% of a view at most (seeds 7, 12); an all-black view
    # would be taken whole as one object
    max_view_share: float = setting(
        0.5, "enroll: largest share of a view's pixels an object mask may cover (more: the "
        "view is not of the counter in background.*, or the light changed)", 0.01, 1.0,
    )


@dataclass(frozen=True, slots=True)
class ActivityConfig:
    """Activity scores: the likelihood of what has been handled, or the thesis formulas."""

    method: str = setting(
        "likelihood", "likelihood (each recipe's likelihood of the objects handled in the "
        "episode, docs/activity.md) or formula (the thesis' Lv/Act scores)",
    )
    ingredient_weight: float = setting(
        1.0, "likelihood: how often one of a recipe's ingredients is handled, against its "
        "other objects (normalised over the recipe)", 0.0,
    )
    utensil_weight: float = setting(
        0.6, "likelihood: the same for one of its utensils", 0.0
    )
    # a substitute is the container taken instead of the utensil, about one time in four:
    # a third of the utensil's weight; at 0.3 a cup alone made the smallest recipe that
    # allows one (juice) likelier than coffee, whose utensil it is (frames of cup alone,
    # truth-fed rendered sessions: 769 coffee, 306 chocolate, 237 juice)
    substitute_weight: float = setting(
        0.2, "likelihood: the same for one of its substitutes", 0.0
    )
    smoothing: float = setting(
        0.05, "likelihood: share of a recipe's probability left to the objects it does not "
        "name (how much one wrong or extra object costs it)", 1e-6, 0.99,
    )
    present_weight: float = setting(
        0.5, "likelihood: evidence of an object only lying on the counter at an episode's "
        "start, against 1 for one added or moved in it", 0.0, 1.0,
    )
    repeat_weight: float = setting(
        0.0, "likelihood: evidence of each further state that adds or moves an object "
        "already handled in the episode (0: each object once; 1: every handling)", 0.0, 1.0,
    )
    time_weight: float = setting(
        0.0, "likelihood: evidence per second an object is handled (from the state that "
        "added or moved it to the next)", 0.0, 10.0,
    )
    action_weight: float = setting(
        1.0, "likelihood: evidence of each state by the set of objects it handled together, "
        "against the recipes' learned actions (none in hand-written recipes)", 0.0, 10.0,
    )
    temperature: float = setting(
        1.0, "likelihood: the log-likelihoods are divided by this before the confidences "
        "(above 1: less sure); kitchenact tune calibrates it", 0.01,
    )
    none_prior: float = setting(
        0.5, "likelihood: confidence of 'none yet' (no activity) before anything is handled",
        0.0, 0.999,
    )
    idle_prior: str = setting(
        "", "likelihood: how likely each recipe is while nothing has been handled yet "
        "('cereals: 0.2; tea: 0.3', normalised over the recipes scored, a recipe not named "
        "gets the mean of those named; empty: all alike); kitchenact tune learns it",
    )
    functional_roles: bool = setting(
        True, "likelihood: an object not enrolled whose interaction string gives a "
        "functional class stands for the recipe objects of that class (functional_stand_ins)",
    )
    functional_stand_ins: str = setting(
        "container: cup glass bowl plate pan; tool: spoon knife whisk spatula",
        "likelihood: per functional class, the recipe objects an unknown object of that "
        "class may be ('class: object object; class: ...')",
    )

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
        "one until the person handles them (false: the thesis' method, which counts them)",
    )
    episode_gap: float = setting(
        6.0, "seconds without movement that end an episode, counted from when the scene "
        "stopped changing (longer than the pauses inside an activity: up to 3 s in the "
        "synth sessions)", 0.0
    )
    # The thesis fixes alpha = beta = dec_time/2 and gamma = (1 - dec_time) + min_cont; these
    # scales (1 = the thesis) are what `kitchenact tune` learns on top of a, b, c and min_cont.
    moved_scale: float = setting(1.0, "factor on alpha (weight of moved objects)", 0.0)
    added_scale: float = setting(1.0, "factor on beta (weight of added objects)", 0.0)
    unchanged_scale: float = setting(1.0, "factor on gamma (weight of unchanged objects)", 0.0)
    time_scale: float = setting(
        1.0, "factor on every recipe's average time (how slowly dec_time grows)", 0.001
    )


@dataclass(frozen=True, slots=True)
class TuneConfig:
    """``kitchenact tune``: the shares observed and the candidates its searches try."""

    observed_shares: tuple[float, ...] = setting(
        (0.1, 0.25, 0.5, 0.75, 1.0), "shares of each session observed at which tune chooses "
        "by accuracy and reports it, and evaluate and rescore report early accuracy", 0.0, 1.0,
    )
    # method likelihood: every combination of the six grids is cross-validated by group
    smoothing_grid: tuple[float, ...] = setting(
        (0.005, 0.02, 0.1), "likelihood: the activity.smoothing values tune tries", 1e-6, 0.99
    )
    present_weight_grid: tuple[float, ...] = setting(
        (0.0, 0.5), "likelihood: the activity.present_weight values tune tries", 0.0
    )
    repeat_weight_grid: tuple[float, ...] = setting(
        (0.0, 1.0), "likelihood: the activity.repeat_weight values tune tries", 0.0
    )
    time_weight_grid: tuple[float, ...] = setting(
        (0.0, 0.01, 0.03, 0.1, 0.3), "likelihood: the activity.time_weight values tune tries "
        "(per second: a 30 s action weighs 0.3 to 9 objects)", 0.0
    )
    kappa_grid: tuple[float, ...] = setting(
        (0.0, 5.0, 50.0), "likelihood: the prior strengths kappa (pseudo-objects of the recipe "
        "file's shares) tune tries", 0.0,
    )
    action_weight_grid: tuple[float, ...] = setting(
        (0.0, 0.5, 1.0), "likelihood: the activity.action_weight values tune tries", 0.0
    )
    temperature_min: float = setting(
        0.25, "likelihood: the smallest temperature T tune tries (calibrating the confidences)",
        1e-6,
    )
    temperature_max: float = setting(
        16.0, "likelihood: the largest temperature T tune tries", 1e-6
    )
    temperature_steps: int = setting(
        25, "likelihood: temperatures tried, evenly spaced in log from the smallest to the "
        "largest (rounded to 4 decimals)", 1,
    )
    single_group_kappa: float = setting(
        5.0, "likelihood: kappa when the training sessions have one group only (nothing to "
        "cross-validate the choice by)", 0.0,
    )
    idle_pseudo_count: float = setting(
        1.0, "likelihood: states with nothing handled each recipe gets beside the training "
        "sessions' own when tune learns activity.idle_prior", 0.0,
    )
    log_loss_share: float = setting(
        0.01, "likelihood: weight of the truth's mean log-confidence beside accuracy when "
        "choosing (it breaks the ties of plain accuracy)", 0.0,
    )
    # method formula: a coordinate search, one setting at a time
    margin_share: float = setting(
        0.05, "formula: weight of the mean normalised margin beside accuracy in the search's "
        "objective", 0.0,
    )
    scale_grid: tuple[float, ...] = setting(
        (0.0, 0.1, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0), "formula: the activity.moved_scale, "
        "added_scale and unchanged_scale values tune tries", 0.0,
    )
    min_cont_grid: tuple[float, ...] = setting(
        (0.0, 0.02, 0.05, 0.1, 0.2, 0.35, 0.5, 0.75, 1.0), "formula: the activity.min_cont "
        "values tune tries", 0.0, 1.0,
    )
    time_scale_grid: tuple[float, ...] = setting(
        (0.25, 0.5, 1.0, 2.0, 4.0), "formula: the activity.time_scale values tune tries", 0.001
    )
    object_weight_grid: tuple[float, ...] = setting(
        (0.0, 0.25, 0.5, 1.0, 2.0, 4.0), "formula: the values of an object's relevance within "
        "its recipe tune tries (with --object-weights)", 0.0,
    )


@dataclass(frozen=True, slots=True)
class FunctionalConfig:
    """Hand-object interaction states."""

    d1: float = setting(0.30, "distance (m) below which a hand approaches or leaves", 0.0)
    d2: float = setting(0.08, "distance (m) below which a hand is close to an object", 0.0)
    axes_kept: int = setting(
        256, "object axes remembered at once (positions of the recent states; bounded memory)",
        1,
    )
    appearance_context_px: int = setting(
        16, "functional appearance: image kept around an object's bbox, so SIFT's gradient "
        "windows see its rim (px)", 0,
    )
    svm_c_grid: tuple[float, ...] = setting(
        (0.1, 1.0, 10.0, 100.0), "functional train/evaluate: the SVM regularisation values C "
        "the inner cross-validation tries", 1e-12,
    )
    kernel_weights: tuple[float, ...] = setting(
        (0.0, 0.25, 0.5, 0.75, 1.0), "functional evaluate: the weights w of the string kernel "
        "in the combined kernel (w SSK + (1 - w) appearance) the inner cross-validation tries",
        0.0, 1.0,
    )
    object_radius_m: float = setting(
        0.04, "objects are not points: a hand this far (m) from an object's axis touches it", 0.0
    )
    back_in_place_mm: float = setting(
        30.0, "an object back within this (mm) of where it stood, without having been seen "
        "lifted, was hidden, not carried", 0.0,
    )
    # one carrying an object in along the image's edge leaves the view for a frame or two
    hand_gap_frames: int = setting(
        6, "a hand out of view for at most this many frames between two frames in view is "
        "still on the same visit", 0,
    )


@dataclass(frozen=True, slots=True)
class CalibrationConfig:
    """``kitchenact calibrate``: finding the board, the intrinsics, the counter plane."""

    # as OpenCV's calibration sample ran cornerSubPix for its published result on the
    # opencv_left views; the share keeps a small or distant board's window (13 px squares)
    # out of the neighbouring corners (which costs several px there)
    subpix_window_max: int = setting(
        11, "largest cornerSubPix half-window (px)", 2, 100
    )
    subpix_window_share: float = setting(
        0.5, "cornerSubPix half-window at most this share of the median corner spacing",
        0.0, 1.0,
    )
    small_square_px: float = setting(
        12.0, "boards whose corners are closer than this (px) are re-located on an upsampled "
        "crop", 0.0,
    )
    small_upsample: int = setting(4, "upsampling (bicubic) of a small board's crop", 1, 16)
    outlier_factor: float = setting(
        3.0, "a view is an outlier when its reprojection error exceeds this x the median of "
        "all views and outlier_min_px", 1.0,
    )
    outlier_min_px: float = setting(
        0.5, "reprojection error (px) below which no view is an outlier", 0.0
    )
    table_plane_mm: float = setting(
        15.0, "a table view whose board lies farther (mm) from the first one's plane is "
        "refused: every table view must show the board on the same counter", 0.0,
    )
    table_plane_deg: float = setting(
        3.0, "a table view whose board is tilted more (degrees) against the first one's is "
        "left out of the counter plane", 0.0, 90.0,
    )
    coverage_warn: float = setting(
        0.5, "warn when the views' boards cover less of the image than this share", 0.0, 1.0
    )

    # calibrate --plane-from-depth: the support plane of Pieropan et al. 2013
    plane_inlier_mm: float = setting(
        5.0, "--plane-from-depth: a depth reading this close (mm) to the plane is on it", 0.1,
        100.0,
    )
    plane_iterations: int = setting(
        300, "--plane-from-depth: RANSAC draws of three readings", 1, 100000
    )
    plane_min_share: float = setting(
        0.3, "--plane-from-depth: the plane must hold this share of the readings", 0.0, 1.0
    )
    plane_step_px: int = setting(
        4, "--plane-from-depth: every n-th pixel of the depth image read", 1, 64
    )
    plane_frames: int = setting(
        5, "--plane-from-depth: depth images of the recording's first static frames whose "
        "per-pixel median is fitted", 1, 1000
    )

@dataclass(frozen=True, slots=True)
class EvaluationConfig:
    """Matching the results of ``run`` to the ground truth (``kitchenact evaluate``)."""

    max_state_delay_s: float = setting(
        3.0, "a true static state is matched to the first analysed state at most this long "
        "(s) after its first static frame", 0.0,
    )
    match_mm: float = setting(
        80.0, "a true object and a found one farther apart than this (mm) are not matched", 0.0
    )


@dataclass(frozen=True, slots=True)
class AnalysisConfig:
    """Every setting of the analysis."""

    motion: MotionConfig = field(default_factory=MotionConfig)
    segment: SegmentConfig = field(default_factory=SegmentConfig)
    histogram: HistogramConfig = field(default_factory=HistogramConfig)
    recognition: RecognitionConfig = field(default_factory=RecognitionConfig)
    actions: ActionConfig = field(default_factory=ActionConfig)
    activity: ActivityConfig = field(default_factory=ActivityConfig)
    tune: TuneConfig = field(default_factory=TuneConfig)
    functional: FunctionalConfig = field(default_factory=FunctionalConfig)
    position: PositionConfig = field(default_factory=PositionConfig)
    enroll: EnrollConfig = field(default_factory=EnrollConfig)
    calibration: CalibrationConfig = field(default_factory=CalibrationConfig)
    evaluation: EvaluationConfig = field(default_factory=EvaluationConfig)
    state: StateConfig = field(default_factory=StateConfig)


def _check_value(name: str, value: Any, kind: Any, meta: typing.Mapping[str, Any]) -> Any:
    origin = typing.get_origin(kind)
    if origin in (typing.Union, types.UnionType):
        options = typing.get_args(kind)
        if value is None and type(None) in options:
            return None
        kind = next(k for k in options if k is not type(None))
    if origin is tuple or typing.get_origin(kind) is tuple:
        if typing.get_args(kind)[:1] == (str,):  # a list of names (state.steps)
            if not isinstance(value, list | tuple) or not all(isinstance(v, str) for v in value):
                raise ConfigError(f"config {name}: expected a list of names, got {value!r}")
            return tuple(value)
        # a list of numbers, each in the setting's range (the candidates a search tries)
        if not isinstance(value, list | tuple) or not value:
            raise ConfigError(f"config {name}: expected a list of numbers, got {value!r}")
        return tuple(_check_value(f"{name}[{i}]", v, float, meta) for i, v in enumerate(value))
    if kind is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"config {name}: expected true or false, got {quote(value)}")
        return value
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"config {name}: expected an integer, got {quote(value)}")
    elif kind is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"config {name}: expected a number, got {quote(value)}")
        value = float(value)
        if not math.isfinite(value):  # NaN passes every comparison with the bounds
            raise ConfigError(f"config {name}: expected a finite number, got {value}")
    elif kind is str:
        if not isinstance(value, str):
            raise ConfigError(f"config {name}: expected text, got {quote(value)}")
        return value
    else:
        return value
    low, high = meta.get("low"), meta.get("high")
    if (low is not None and value < low) or (high is not None and value > high):
        bounds = f"[{low if low is not None else '-inf'}, {high if high is not None else 'inf'}]"
        raise ConfigError(f"config {name}: {quote(value)} is out of range, allowed {bounds}")
    return value


def from_mapping(cls: type[T], data: Any, prefix: str = "") -> T:
    """Build a config dataclass from plain YAML data, checking every key and value.

    Raises:
        ConfigError: an unknown key, a value of the wrong type, or one out of range.
    """
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"config {prefix or 'file'}: expected a mapping, got {quote(data)}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    # YAML keys may be numbers (or a megabyte of text)
    unknown = sorted(shorten(str(k)) for k in set(data) - set(fields))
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
                for item, meaning in f.metadata.get("items", {}).items():  # state.steps
                    place = f"step {value.index(item) + 1}" if item in value else "off"
                    rows.append((f"{prefix}{f.name}.{item}", place, meaning))

    walk(config, "")
    return rows


def to_mapping(config: Any) -> dict[str, Any]:
    """The config as plain data, ready for ``yaml.safe_dump``."""
    return dataclasses.asdict(
        config, dict_factory=lambda items: {k: list(v) if isinstance(v, tuple) else v
                                            for k, v in items})
