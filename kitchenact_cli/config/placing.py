"""The settings of enrollment (the views' masks, perturbed copies and heights) and of
where ``run`` places an object on the counter. Part of the config: the defaults live
here and in the package's ``__init__``, nowhere else."""

from __future__ import annotations

from dataclasses import dataclass

from kitchenact_cli.config.settings import setting


@dataclass(frozen=True, slots=True)
class PositionConfig:
    """Where an object stands on the counter."""

    min_depth_points: int = setting(
        20, "fewer valid depth readings than this in a region: placed by its height instead", 1
    )
    # a Kinect records depth at the colour rate, the synth renders at 1-5 Hz: at 1 Hz and
    # the 0.1 s sync tolerance only one state in five had a depth image on its first frame
    depth_wait_s: float = setting(
        1.0, "a state whose first frame has no depth image (in a recording with depth) is "
        "analysed on the first depth image within this many seconds while the scene stays "
        "still (its colour frame kept), else without depth; 0: never waits", 0.0, 10.0,
    )
    min_top_mm: float = setting(
        15.0, "a region's top points lower than this (mm) are the counter seen through it "
        "(a glass), not its top: placed by its height instead", 0.0,
    )
    top_share: float = setting(
        0.25, "share of a region's highest depth points taken as its top face", 0.0, 1.0
    )
    whole_share: float = setting(
        0.6, "a region of at least this share of its object's area in the enrolled views shows "
        "the whole object: placed by its measured centre height, not by depth", 0.0,
    )
    # second look, dev MCAPs (no --positions): placed by the views' centre heights before
    # depth, 11.6 mm median; by depth first, 9.0 mm (depth's top points 5-12 mm off beat
    # heights measured some 20 mm off)
    views_centre_before_depth: bool = setting(
        False, "a whole region (whole_share) whose centre height enroll measured from the views' "
        "outlines (centre_height_from: views), not from --positions, is placed by it before "
        "depth; false: by depth first, by that height where depth gives no place",
    )


@dataclass(frozen=True, slots=True)
class EnrollConfig:
    """The perturbed copies of every enrolled view: what a session does to an object's look
    (another exposure and white balance, sensor noise, a video's smoothed chroma, JPEG)."""

    perturbed_copies: int = setting(3, "perturbed copies made of every view", 1, 100)
    perturbed_gain_low: float = setting(0.8, "lowest exposure gain of a copy", 0.0)
    perturbed_gain_high: float = setting(1.15, "highest exposure gain of a copy", 0.0)
    perturbed_balance: float = setting(
        0.05, "white balance: each channel's gain varies by up to this share", 0.0, 1.0
    )
    perturbed_noise: float = setting(3.0, "sensor noise of a copy (grey levels, sigma)", 0.0)
    # a low bit-rate video (H.264 at 170 kbit/s) smears a thin object's colour into the
    # counter beside it, which 4:2:0 JPEG alone does not
    perturbed_chroma_sigma: float = setting(
        2.0, "Gaussian sigma (px) of a copy's chroma blur", 0.0
    )
    perturbed_jpeg_quality: int = setting(40, "JPEG quality a copy is compressed at", 1, 100)
    # default look, seed 33: a clear glass keeps its shadow in its views (taking it out
    # would leave too little of it), not when juice fills it in a session
    shadow_apart_share: float = setting(
        0.5, "an object whose own shadow was taken out of at least this share of its views "
        "is measured and placed without it (shadow_apart in the model file); the others "
        "with it", 0.0, 1.0,
    )
    # second look, seeds 101-104: a plate's views (flat, round) read k 0.986-1.058; a
    # mug's with its handle across the line of sight 0.96-0.975, long boxes turned across
    # 0.82-0.97 (seed 103's cereal, coffee, milk and sugar read 0 mm before)
    flat_tolerance: float = setting(
        0.02, "heights, each view read alone: a view whose outline reads more than this "
        "share deeper along the "
        "line of sight than across it (k below 1 - this) is not measured (its footprint is "
        "not as deep as wide), rather than read as flat", 0.0, 1.0,
    )
    # second look, seeds 101-102: a juice carton's and a cocoa tin's views agree within
    # 4%, a cereal box's (a long footprint, against the assumption) not within 30%
    height_agreement: float = setting(
        0.1, "heights: views agree on an object's height within this share of their median "
        "(plus height_agreement_mm)", 0.0, 10.0,
    )
    height_agreement_mm: float = setting(
        5.0, "heights: ... and this many mm", 0.0, 1000.0,
    )
    height_min_views: int = setting(
        3, "heights: fewer views agreeing than this leave an object's height unmeasured "
        "(or rough, height_rough)", 1,
    )
    # second look, seeds 101-104, 121-123: a tall box left unmeasured is placed through
    # its centroid at counter height, 40-70 mm off and beyond evaluation's match_mm; the
    # median of its views, even 50% off, halves that
    height_rough: bool = setting(
        True, "heights: where fewer than height_min_views views agree but at least that "
        "many are measured, the object's height is rough: the fitted one (height_fit_together), "
        "else the median of those measured (placed by half of it, or by --positions' centre "
        "height; its spread in the model file); false leaves it unmeasured",
    )
    # second look, dev seeds (98 objects taller than 30 mm): each view read alone, 31 mm
    # median error; fitted together, 20 mm (a box turned along the line of sight no longer
    # reads as a tall, square one)
    height_fit_together: bool = setting(
        True, "heights: one upright object (a circle's or a rectangle's footprint, one height) "
        "is fitted to all of an object's views at once (vision/upright.py); false: each view "
        "is read alone, its footprint taken as deep as it is wide",
    )
    height_fit_directions: int = setting(
        120, "heights, fitted together: directions (evenly around) in which each outline's "
        "reach is compared with the fitted object's", 8, 3600,
    )
    height_fit_start_lift: float = setting(
        1.15, "heights, fitted together: the lift k = Hc / (Hc - h) (Hc the camera's height "
        "above the counter) the fit also starts from, besides the views read alone (1.15: "
        "a 150 mm object under a camera 1.15 m up)", 1.0,
    )
    height_fit_max_lift: float = setting(
        3.0, "heights, fitted together: the largest lift k sought (3: an object two thirds "
        "of the camera's height)", 1.0,
    )
    # second look, seed 101: a spoon's fit (flat and long) crept along the flat bound for
    # 1,800 evaluations, 2.7 s of the 3.7 its 11 objects took; the others end within 51
    height_fit_max_evaluations: int = setting(
        200, "heights, fitted together: the most evaluations of the residuals one fit may "
        "take", 10,
    )
    height_fit_scale_mm: float = setting(
        2.0, "heights, fitted together: an outline's residual beyond this many mm counts "
        "linearly, not squared (a mug's handle, what is left of a shadow)", 0.01,
    )
    # both looks, enrollment views: a spoon's outline is 1.6-5.8 times wider across the
    # line of sight than deep along it in one view at least; above 2 its rough heights
    # were 44-121 mm, below (1.6-1.9) 7-12 mm. An upright object's at most 1.4, but where
    # a dark side went as shade (second look 104's sugar box, 3.3; its views read 0-9 mm)
    height_rough_across: float = setting(
        2.0, "heights, each view read alone (height_fit_together off): no rough height for "
        "an object one of whose views' outline is more than this many times wider across "
        "the line of sight than deep along it (a long, low footprint, whose views along its "
        "length read tall)", 0.0,
    )
    # second look, seed 111: a dark grey bowl on grey marble (0.54 of its brightness, its
    # chromaticity) read as the counter's shade, 3% of its changed pixels kept, a glass 6%;
    # other objects on both looks keep 12% (a spoon and its long shadow) or more
    min_mask_share: float = setting(
        0.1, "an object whose masks hold less than this share of the pixels its views change "
        "(median over the views; changed: beyond changed_level) is warned about", 0.0, 1.0,
    )
    changed_level: int = setting(
        25, "grey levels (in some channel) a view's pixel must differ from the background "
        "(at the view's exposure) by to count as changed, for min_mask_share", 0, 255,
    )
    # one photograph where a small, counter-coloured object (a steel spoon on grey stone)
    # does not stand out should cost that view, not the whole enrollment
    min_views: int = setting(
        3, "views where nothing differs from the background are skipped (with a warning) "
        "while an object keeps at least this many; with fewer, enroll stops with an error",
        1,
    )
    # both looks: an object's views lie at 0.37-3 of their median area on the counter,
    # but where the shade tests found only a sliver of a clear glass (second look 122:
    # 0.10 and 0.11, 900 and 1,031 mm^2), and every sliver of the counter's colour then
    # matched it
    partial_view_share: float = setting(
        0.25, "a view whose mask covers less than this share of the object's median view "
        "area (on the counter) is a part found, not the object: left out with a warning "
        "while the object keeps min_views; 0: every view kept", 0.0, 1.0,
    )
