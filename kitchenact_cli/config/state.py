"""The settings of the analysis of a static state (kitchenact_cli/state): its steps, in
order, and the settings of each (docs/steps.md lists them). Part of the config: the
defaults live here and in the package's ``__init__``, nowhere else."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from kitchenact_cli.config.settings import _range, setting
from kitchenact_cli.errors import ConfigError

# Every step of a state in the order it runs, with what it is for (``config show`` lists
# them; state/steps.py has each step); ``state.steps`` may leave out the rules (segment,
# recognise, position and track are the stage itself).
STATE_STEPS = {
    "segment": "the snapshot's objects against the empty counter",
    "still_objects": "the previous objects whose pixels did not change are there, as they were",
    "partly_hidden": "an object partly behind one put down in front of it stays, as seen",
    "rejoin_over_still": "regions a split cut a still object into are one again",
    "split_by_previous": "a region holding a still object is cut into it and what changed",
    "settled": "a still object where it stood is not split again (seen in part: its label)",
    "hand_in_view": "dismisses the state: a tf hand is seen in the image",
    "skin_from_border": "dismisses the state: a region from the border shows an arm's skin",
    "recognise": "each piece against the enrolled objects",
    "arm_before_splits": "an unknown region that is an arm stops the splits and joins",
    "colour_split": "a piece far from every model split where objects' colours hold parts",
    "pair_split": "a piece far from every model cut in two by its best pair of objects",
    "join_unknown_pairs": "two unknown pieces that nearly touch joined when they are an object",
    "join_same_object": "two pieces of one object (cut by a shadow, a highlight) joined",
    "join_chains": "a chain of three or more unknown pieces tried as one",
    "join_far_piece": "an unknown piece farther off joins a recognised one (their hull)",
    "join_thin_neck": "a thin object's piece joins the recognised rest by a neck",
    "join_unknown_neck": "a thin object's two unknown pieces joined by a neck",
    "join_same_object_again": "what took in a far piece joins its other pieces of the object",
    "keep_partial_labels": "an object seen in part keeps its label",
    "skin_of_joined": "dismisses the state: pieces the splits and joins made show skin",
    "arm_in_view": "dismisses the state: an unknown region is an arm",
    "position": "where each piece stands on the counter (mm)",
    "hidden_behind": "objects whose place recognised pieces now cover stay, behind them",
    "track": "each piece's object id and action; the memory moves on to the state",
}
REQUIRED_STATE_STEPS = ("segment", "recognise", "position", "track")


@dataclass(frozen=True, slots=True)
class StillObjectsConfig:
    """still_objects: the previous objects whose pixels did not change since."""

    unchanged_level: float = setting(
        12.0, "grey-level change (after exposure matching) below which a pixel is unchanged",
        0.0, 255.0,
    )
    still_share: float = setting(
        0.85, "share of an object's pixels unchanged for it to be still, as it was "
        "(also: a new region this unchanged was there before, not added)", 0.0, 1.0,
    )


@dataclass(frozen=True, slots=True)
class PartlyHiddenConfig:
    """partly_hidden: an object partly behind one put down in front of it stays, as seen."""

    part_seen_share: float = setting(
        0.15, "share of its pixels unchanged (the rest covered) for an object to be still "
        "there, in part behind a new one", 0.0, 1.0,
    )
    held_share: float = setting(
        0.9, "share of the old object one new region must hold", 0.0, 1.0
    )
    min_part_depth_px: float = setting(
        4.0, "a new piece narrower than twice this (px) everywhere is a sliver, no object", 0.0
    )


@dataclass(frozen=True, slots=True)
class RejoinOverStillConfig:
    """rejoin_over_still: regions a split cut a still object into are one again."""

    held_share: float = setting(
        0.9, "share of the still object the regions must hold together", 0.0, 1.0
    )
    cut_share: float = setting(
        0.1, "share of the still object each region cut through it holds at least", 0.0, 1.0
    )


@dataclass(frozen=True, slots=True)
class SplitByPreviousConfig:
    """split_by_previous: a region holding a still object is cut into it and the rest."""

    held_share: float = setting(
        0.9, "share of an old object a region must hold to be cut by it", 0.0, 1.0
    )
    revealed_share: float = setting(
        0.5, "a part inside a handled object's old place, at most this share of it, is what "
        "it hid of a still neighbour (one put back fills its old place)", 0.0, 1.0,
    )
    min_part_depth_px: float = setting(
        4.0, "a rest narrower than twice this (px) everywhere is a sliver, no object", 0.0
    )


@dataclass(frozen=True, slots=True)
class SettledConfig:
    """settled: a region that is a still object where it stood is not split again."""

    settled_iou: float = setting(
        0.9, "IoU with a still object's previous region for a region to be it where it "
        "stood (also: an object found where it stood is not hidden behind itself)", 0.0, 1.0,
    )


@dataclass(frozen=True, slots=True)
class SkinConfig:
    """skin_from_border, skin_of_joined: an arm's skin seen from the image border."""

    arm_skin_px: int = setting(
        200, "skin-coloured pixels (YCrCb box of Chai and Ngan) of a region from the border "
        "that make it an arm", 0,
    )


@dataclass(frozen=True, slots=True)
class ArmConfig:
    """arm_before_splits, arm_in_view: an unknown region that is an arm."""

    arm_area_px: int = setting(
        6000, "an unknown region this large (px) from the border is an arm in a long sleeve", 0
    )
    hand_skin_px: int = setting(
        200, "skin-coloured pixels an unknown hand (off its sleeve) has at least", 0
    )
    # of the synth seeds' hands 0.43-0.79 of their regions, of the unknown regions of
    # skin-coloured objects 0.19-0.41 (those above 0.35 reach another side of the border)
    hand_skin_share: float = setting(
        0.35, "share of skin of an unknown region, reaching the arms' side, that is a hand",
        0.0, 1.0,
    )


@dataclass(frozen=True, slots=True)
class RecogniseStepConfig:
    """recognise: each piece against the enrolled objects."""

    alone_gap_px: int = setting(
        6, "a region whose box is farther than this (px) from every other's stands alone "
        "(nothing can hide part of it)", 0,
    )


@dataclass(frozen=True, slots=True)
class ColourScoresConfig:
    """The per-pixel colour scores both colour splits cut by (Swain and Ballard's
    back-projection of each enrolled object's mean histogram).
    """

    window_px: int = setting(
        11, "smoothing window (px) of the per-object scores (colour labels on a box are "
        "small)", 1, 255,
    )
    candidates: int = setting(
        4, "objects scored per pixel: those whose colours best explain the region", 2, 64
    )


@dataclass(frozen=True, slots=True)
class ColourSplitConfig:
    """colour_split: a region far from every model, split where objects hold parts of it."""

    above: float = setting(
        0.4, "regions farther than this share of the unknown distance from every model are "
        "tried for a split", 0.0,
    )
    min_share: float = setting(
        0.12, "share of the region a part must hold to count as an object", 0.0, 1.0
    )


@dataclass(frozen=True, slots=True)
class PairSplitConfig:
    """pair_split: a region far from every model, cut in two by its best pair of objects."""

    above: float = setting(
        0.4, "regions farther than this share of the unknown distance from every model are "
        "tried for a split", 0.0,
    )
    min_share: float = setting(
        0.12, "share of the region each of the two parts must hold", 0.0, 1.0
    )


@dataclass(frozen=True, slots=True)
class JoinNearConfig:
    """A join of pieces that nearly touch."""

    gap_px: int = setting(
        8, "box gap (px) up to which two pieces may be one object (as segment's "
        "PIECE_GAP_PX)", 0,
    )


@dataclass(frozen=True, slots=True)
class JoinFarConfig:
    """join_far_piece: an unknown piece farther off a recognised one, as their filled hull."""

    gap_px: int = setting(
        20, "box gap (px) up to which an unknown piece may be the rest of a recognised "
        "object", 0,
    )
    apart_px: int = setting(
        3, "pieces nearer than this (px) were cut from one region by a split: not joined", 0
    )


@dataclass(frozen=True, slots=True)
class JoinNeckConfig:
    """join_unknown_neck: a thin object's two unknown pieces joined by a straight neck
    between their nearest points.
    """

    gap_px: int = setting(
        20, "box gap (px) up to which the pieces may be one thin object", 0
    )
    apart_px: int = setting(
        3, "pieces nearer than this (px) were cut from one region by a split: not joined", 0
    )
    neck_px: int = setting(3, "width (px) of the neck (a spoon's is 2-3 px)", 1)
    thin_aspect: float = setting(
        3.0, "the two together must be this many times longer than wide", 1.0
    )


@dataclass(frozen=True, slots=True)
class JoinThinNeckConfig(JoinNeckConfig):
    """join_thin_neck: a thin object's piece off the recognised rest (unknown, or
    recognised as the same object), joined by a neck."""

    distance_slack: float = setting(
        0.05, "how much farther (relative) from its views than the recognised piece the "
        "union with an unknown piece may be (the small piece adds little to the colours)",
        0.0,
    )


@dataclass(frozen=True, slots=True)
class HiddenBehindConfig:
    """hidden_behind: an object whose place recognised objects now cover may stand behind."""

    cover_share: float = setting(
        0.9, "share of an object's last seen region the new recognised regions must cover",
        0.0, 1.0,
    )


@dataclass(frozen=True, slots=True)
class LiftConfig:
    """The lifted test on moving frames: an object whose place shows the counter again."""

    lifted_share: float = setting(
        0.6, "share of its last region showing the counter for an object to be lifted",
        0.0, 1.0,
    )
    change_level: int = setting(
        12, "pre-test: grey levels by which a pixel must have changed since the snapshot",
        0, 255,
    )
    change_share: float = setting(
        0.3, "pre-test: share of the object's pixels that must have changed", 0.0, 1.0
    )
    counter_level: int = setting(
        30, "levels within which a pixel has the counter's colour (and beyond which a "
        "see-through object's pixel is unlike it)", 0, 255,
    )
    counter_share: float = setting(
        0.45, "pre-test: share of the object's pixels that must have the counter's colour",
        0.0, 1.0,
    )
    base_share: float = setting(
        0.35, "share of the object's last region nearest its base on the counter also "
        "looked at alone", 0.0, 1.0,
    )
    # 0.85 before the texture test kept a hand of the counter's colour from passing for it
    lifted_base_share: float = setting(
        0.7, "share of the base showing the counter for an object to be lifted", 0.0, 1.01
    )
    frames: int = setting(
        2, "tested frames in a row (every other moving frame) that must show it lifted", 1
    )
    texture_level: float = setting(
        5.0, "texture strength where the empty counter's grain tells (segment's "
        "counter_texture)", 0.0,
    )
    texture_min_px: int = setting(
        150, "counter-like pixels where the grain tells, fewer: the colour alone decides", 0
    )
    texture_share: float = setting(
        0.05, "share of those that must match the grain (fewer: a hand of the counter's "
        "colour, no lift)", 0.0, 1.0,
    )
    # second look (lamps, a window): an object in the arm's shadow passes for the counter
    # in a cast shadow, and a carton lifted to pour leaves its place in that shadow
    in_shade: bool = setting(
        True, "the arm's shadow: the pre-test takes the counter in some shade or light "
        "(segment's chroma_threshold, dark_ratio, bright_ratio) for the counter; what looks "
        "like both the counter and the object as it stood is the one a shadow explains at "
        "more of those pixels (their ratio to it changing as slowly as segment's "
        "own_shadow_gradient, own_shadow_level_gradient); where the counter has no grain to "
        "tell by, a deep shade (below segment's shadow_ratio) is no sign of it",
    )
    hand_cover_m: float = setting(
        0.06, "distance (m) around a tf palm centre where what shows may be the hand", 0.0
    )
    uncovered_share: float = setting(
        0.5, "share of the object's place out of the hands' cover needed to decide", 0.0, 1.0
    )
    see_through_share: float = setting(
        0.5, "an object less than this share unlike the counter in its snapshot is "
        "see-through: only those pixels are looked at", 0.0, 1.0,
    )
    see_through_min_share: float = setting(
        0.1, "... unless fewer than this share are (the whole place is)", 0.0, 1.0
    )


def _state_steps(default: tuple[str, ...], doc: str) -> Any:
    # the steps' meanings too: ``config show`` lists each, on (its place) or off
    return field(default=default, metadata={**_range(doc=doc), "items": STATE_STEPS})


@dataclass(frozen=True, slots=True)
class StateConfig:
    """The analysis of a static state: its steps in order, and each step's settings."""

    steps: tuple[str, ...] = _state_steps(
        tuple(STATE_STEPS), "the steps of a state in the order they run; leave one out to switch "
        "it off (segment, recognise, position and track must stay; docs/steps.md)",
    )
    still_objects: StillObjectsConfig = field(default_factory=StillObjectsConfig)
    partly_hidden: PartlyHiddenConfig = field(default_factory=PartlyHiddenConfig)
    rejoin_over_still: RejoinOverStillConfig = field(default_factory=RejoinOverStillConfig)
    split_by_previous: SplitByPreviousConfig = field(default_factory=SplitByPreviousConfig)
    settled: SettledConfig = field(default_factory=SettledConfig)
    skin: SkinConfig = field(default_factory=SkinConfig)
    arms: ArmConfig = field(default_factory=ArmConfig)
    recognise: RecogniseStepConfig = field(default_factory=RecogniseStepConfig)
    colour_scores: ColourScoresConfig = field(default_factory=ColourScoresConfig)
    colour_split: ColourSplitConfig = field(default_factory=ColourSplitConfig)
    pair_split: PairSplitConfig = field(default_factory=PairSplitConfig)
    join_unknown_pairs: JoinNearConfig = field(default_factory=JoinNearConfig)
    join_same_object: JoinNearConfig = field(default_factory=JoinNearConfig)
    join_chains: JoinNearConfig = field(default_factory=JoinNearConfig)
    join_far_piece: JoinFarConfig = field(default_factory=JoinFarConfig)
    join_thin_neck: JoinThinNeckConfig = field(default_factory=JoinThinNeckConfig)
    join_unknown_neck: JoinNeckConfig = field(default_factory=JoinNeckConfig)
    hidden_behind: HiddenBehindConfig = field(default_factory=HiddenBehindConfig)
    lift: LiftConfig = field(default_factory=LiftConfig)

    def __post_init__(self) -> None:
        unknown = [name for name in self.steps if name not in STATE_STEPS]
        if unknown:
            raise ConfigError(f"config state.steps: unknown step {unknown[0]!r}; known steps: "
                              f"{', '.join(STATE_STEPS)}")
        if len(set(self.steps)) < len(self.steps):
            raise ConfigError("config state.steps: a step is named twice; name each once")
        missing = [name for name in REQUIRED_STATE_STEPS if name not in self.steps]
        if missing:
            raise ConfigError(f"config state.steps: {missing[0]!r} cannot be left out (the "
                              f"stage itself: {', '.join(REQUIRED_STATE_STEPS)})")
        # a rule stays between the same two of the stage's own steps as in STATE_STEPS
        # (before recognition, after it, after positions): what it reads is made there
        order = list(STATE_STEPS)
        stage = [sum(required in order[: order.index(name) + 1]
                     for required in REQUIRED_STATE_STEPS) for name in self.steps]
        for k in range(1, len(stage)):
            if stage[k] < stage[k - 1]:
                raise ConfigError(
                    f"config state.steps: {self.steps[k]!r} cannot run after "
                    f"{self.steps[k - 1]!r}; keep the order `kitchenact config show` gives")


@dataclass(frozen=True, slots=True)
class ActionConfig:
    """Object actions between consecutive static states."""

    move_mm: float = setting(5.0, "displacement (mm) above which a matched object MOVEd", 0.0)
    same_place_mm: float = setting(
        25.0, "an unmatched old object and an unmatched new one this close (mm) are one "
        "object whose label flickered, not a REMOVE and an ADD", 0.0,
    )
    # the mm estimate of a region placed at another label's height lies far from the object's
    same_place_px: float = setting(
        8.0, "a recognised object and a region of another label (or unknown) whose centroids "
        "are this close (px) are the object seen otherwise in place", 0.0,
    )
    max_match_mm: float = setting(
        600.0, "farther than this (mm), an unknown region is not the one seen before (a "
        "recognised one matches at any distance); an object whose pixels did not change is "
        "only a region over its old box within this", 0.0,
    )
    removed_kept: int = setting(
        64, "removed objects remembered for their id when one of their label comes back", 0
    )
    grown_margin_px: int = setting(
        2, "a region whose box holds its previous box to this margin (px) grew in place", 0
    )
    # depth noise and segmentation jitter move the mm estimate by more than a MOVE's 5 mm
    still_px: float = setting(
        1.5, "a region whose centroid moved less than this (px) shows an object that stayed "
        "put", 0.0,
    )
    # one recognition just inside an object's radius must not name a look-alike for good
    known_share: float = setting(
        0.5, "an object is reported by its label while at least this share of its last "
        "known_window recognitions gave one (the rest unknown); 0: its nearest recognition "
        "names it whatever the others", 0.0, 1.0,
    )
    # an object filled, or uncovered, since is judged by how it looks now
    known_window: int = setting(
        5, "... of its last this many recognitions", 1, 1000,
    )
    sure_share: float = setting(
        0.5, "... but one recognition within this share of its object's unknown distance "
        "names it for good (a bowl filled with cereal, unknown since, is still the bowl)",
        0.0, 1.0,
    )
