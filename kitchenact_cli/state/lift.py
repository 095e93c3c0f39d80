"""The lifted test: on moving frames, whether an object of the last static state was lifted
off the counter (its place shows the counter again).

Two cheap tests on a sparse grid of every object's place come before the full one, all
objects in one go (:class:`LiftGrid`); the full test segments the object's box against the
empty counter, at the object's whole place and at its base, leaves out what the tf hands
may cover, and asks for the counter's grain where it has one. A lift counts after
``state.lift.frames`` tested frames in a row.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.calibration import CameraCalibration
from kitchenact_cli.config import AnalysisConfig
from kitchenact_cli.functional.interaction import points_in_image
from kitchenact_cli.records import HandPosition
from kitchenact_cli.vision.geometry import Region, grown_box, quantile
from kitchenact_cli.vision.segment import (
    TILE_HALO_PX,
    changes_as_shadow,
    counter_texture,
    exposure_gains,
    foreground_mask,
    match_exposure,
    shade_of,
)

if TYPE_CHECKING:
    from kitchenact_cli.state.memory import StateMemory


@dataclass(frozen=True, slots=True)
class LiftGrid:
    """Every ``step``-th pixel of each object's last region (``step``: a 24th of its box's
    shorter side), the points the lifted test's cheap pre-tests read, all objects in one
    array: one gather from each frame tests them all.

    Attributes:
        ids: the objects, in the order of :attr:`StateMemory.regions`.
        owner: each point's object (index into ``ids``).
        rows, cols: the points in the image.
        flat: the points as indices of the frame's pixels in row order (``np.take`` on them
            gathers several times faster than indexing by rows and columns).
        seen: the points the test looks at (of a see-through object, not its inside).
        base: the points nearest where the object stands (``_base_pixels``).
        whole: the points of each object.
        snapshot: the state's frame at the points, ``uint8`` (n, 3).
        reference: the empty counter at the points, ``float32`` (n, 3).
        box_seen: per object, the pixels of its box the full test looks at
            (``_seen_pixels``; None: its whole region).
        box_base: per object, the pixels of its box nearest where it stands.
    """

    ids: tuple[str, ...]
    owner: npt.NDArray[np.intp]
    rows: npt.NDArray[np.intp]
    cols: npt.NDArray[np.intp]
    flat: npt.NDArray[np.intp]
    seen: npt.NDArray[np.bool_]
    base: npt.NDArray[np.bool_]
    whole: npt.NDArray[np.intp]
    snapshot: npt.NDArray[np.uint8]
    reference: npt.NDArray[np.float32]
    box_seen: tuple[npt.NDArray[np.bool_] | None, ...]
    box_base: tuple[npt.NDArray[np.bool_], ...]


@dataclass(slots=True)
class LiftMemory:
    """What the lifted test keeps through one movement (reset at each static state).

    Attributes:
        lifted: ids of the objects found lifted.
        streak: per object, the tested frames in a row that showed the counter at its place.
        gains: the exposure gains of the movement's frames (found once).
        grid: the sparse grid of the last state's objects (built once).
        shaded_look: the grid's points where the object's own look was already the
            counter's in some shade (``in_shade``; found once, with the gains).
    """

    lifted: set[str] = field(default_factory=set)
    streak: dict[str, int] = field(default_factory=dict)
    gains: npt.NDArray[np.float32] | None = None
    grid: LiftGrid | None = None
    shaded_look: npt.NDArray[np.bool_] | None = None

    def reset(self) -> None:
        """A new static state: nothing lifted, nothing tested."""
        self.lifted = set()
        self.streak = {}
        self.gains = None
        self.grid = None
        self.shaded_look = None


class LiftDetector:
    """The lifted test of the objects of the last static state.

    Args:
        config: the settings (``state.lift``; ``segment`` for the full test).
        calibration: the camera (where the tf hands and an object's base are seen).
    """

    def __init__(self, config: AnalysisConfig, calibration: CameraCalibration) -> None:
        self.config = config.state.lift
        self.segment = config.segment
        self.calibration = calibration

    def check(
        self, bgr: npt.NDArray[np.uint8], hands: Sequence[HandPosition],
        memory: StateMemory, reference: npt.NDArray[np.float32],
    ) -> None:
        """Test one moving frame (``hands``: its tf hands; ``reference``: the empty
        counter): the objects found lifted go into ``memory.lift.lifted``.
        """
        lift = memory.lift
        grid = self._grid(memory, reference)
        palms = self._palms_px(hands)
        # Two cheap tests on a sparse grid of every object's place before the full one, all
        # objects in one go: most of a lifted object's pixels have changed since its
        # snapshot (not so for an object the arm is nowhere near), and many look like the
        # counter again (not so while the arm only covers it). The hands' cover is tested
        # on the grid too.
        count = len(grid.ids)

        def per_object(points: npt.NDArray[np.bool_]) -> npt.NDArray[np.intp]:
            return np.bincount(grid.owner[points], minlength=count)

        uncovered, inside = grid.whole, grid.seen
        if len(palms):
            covered = np.zeros(len(grid.owner), bool)
            for u, v, radius in palms:
                columns, rows = grid.cols - u, grid.rows - v
                covered |= columns * columns + rows * rows <= radius * radius
            uncovered, inside = per_object(~covered), grid.seen & ~covered
        sample = np.take(bgr.reshape(-1, 3), grid.flat, axis=0)
        changed = _channel_max(cv2.absdiff(sample, grid.snapshot)) > self.config.change_level
        inside_count, changed_count = per_object(inside), per_object(inside & changed)
        # of the inside points near the counter's colour, at the base, at the base and near;
        # once some object passed the change test
        counts: tuple[npt.NDArray[np.intp], ...] | None = None
        for index, object_id in enumerate(grid.ids):
            if object_id in lift.lifted:
                continue
            streak = lift.streak.pop(object_id, 0)
            if uncovered[index] < self.config.uncovered_share * grid.whole[index]:
                lift.streak[object_id] = streak  # not seen: no evidence either way
                continue
            if not inside_count[index] or (
                    changed_count[index] / inside_count[index] < self.config.change_share):
                continue
            if lift.gains is None:
                # exposure hardly drifts within one movement: the gains are found once
                lift.gains = exposure_gains(bgr, reference, stride=8)
            if counts is None:
                counter = grid.reference * lift.gains
                near = _channel_max(np.abs(sample - counter)) <= self.config.counter_level
                if self.config.in_shade:
                    # the counter in the arm's shadow is the counter too, where the
                    # object's own look there was not already the counter's in some shade
                    if lift.shaded_look is None:
                        lift.shaded_look = shade_of(grid.snapshot, counter, self.segment)
                    near |= shade_of(sample, counter, self.segment) & ~lift.shaded_look
                base_inside = inside & grid.base
                counts = (per_object(inside & near), per_object(base_inside),
                          per_object(base_inside & near))
            near_count, base_count, base_near_count = counts
            if near_count[index] / inside_count[index] < self.config.counter_share and (
                    not base_count[index]
                    or base_near_count[index] / base_count[index] < self.config.counter_share):
                continue
            region = memory.regions[object_id]
            x, y, w, h = region.bbox
            crop = foreground_mask(
                bgr[y : y + h, x : x + w], reference[y : y + h, x : x + w],
                self.segment, lift.gains,
            )
            mask = region.mask[y : y + h, x : x + w]
            in_hand = _covered(palms, region.bbox)
            if in_hand is not None:
                mask = mask & ~in_hand
            seen = grid.box_seen[index]
            if seen is not None:
                mask = mask & seen
            if self.config.in_shade:
                assert memory.snapshot is not None
                crop = self._object_in_shade(bgr, memory.snapshot, reference, lift.gains,
                                             region.bbox, mask, crop)
            counter_share = 1.0 - crop[mask].mean() if mask.any() else 0.0
            # lifted a hand's breadth, an object still covers most of its old image, but
            # not where it stood: the counter shows at its base
            base = grid.box_base[index] & mask
            base_share = 1.0 - crop[base].mean() if base.any() else 0.0
            if (counter_share >= self.config.lifted_share
                    or base_share >= self.config.lifted_base_share):
                if not self._counter_texture_shows(bgr, region.bbox, mask & ~crop, reference,
                                                   lift.gains):
                    continue
                # a hand passing over can look like the counter for a frame (skin on
                # wood); a lifted object leaves its place bare for longer
                if streak + 1 >= self.config.frames:
                    lift.lifted.add(object_id)
                else:
                    lift.streak[object_id] = streak + 1

    def _object_in_shade(
        self, bgr: npt.NDArray[np.uint8], snapshot: npt.NDArray[np.uint8],
        reference: npt.NDArray[np.float32], gains: npt.NDArray[np.float32] | None,
        bbox: tuple[int, int, int, int], mask: npt.NDArray[np.bool_],
        crop: npt.NDArray[np.bool_],
    ) -> npt.NDArray[np.bool_]:
        """The full test's object pixels in the box (``crop``), with those of ``mask`` it
        takes for the counter that are also the object as it stood, in some shade or light,
        given to the object where a shadow explains it at more of them than the counter
        (their ratio to it changes slowly): the object in the arm's shadow, not the counter
        under a lifted object's.
        """
        x, y, w, h = bbox
        now, then = bgr[y : y + h, x : x + w], snapshot[y : y + h, x : x + w]
        either = mask & ~crop & shade_of(now, then, self.segment)
        if not either.any():
            return crop
        assert gains is not None
        counter = reference[y : y + h, x : x + w] * gains
        by_counter = np.count_nonzero(
            (changes_as_shadow(now, counter, self.segment)
             & shade_of(now, counter, self.segment))[either])
        by_object = np.count_nonzero(changes_as_shadow(now, then, self.segment)[either])
        return crop | either if by_object > by_counter else crop  # on a tie, the counter

    def _grid(self, memory: StateMemory, reference: npt.NDArray[np.float32]) -> LiftGrid:
        """The lifted test's sparse grid (:class:`LiftGrid`) of the last state's objects
        (one at least); built once per static state.
        """
        if memory.lift.grid is not None:
            return memory.lift.grid
        snapshot = memory.snapshot
        assert snapshot is not None
        gains = exposure_gains(snapshot, reference, stride=8)
        box_seen = [self._seen_pixels(region, gains, snapshot, reference)
                    for region in memory.regions.values()]
        positions = memory.tracker.positions()
        box_base = [self._base_pixels(positions.get(object_id), region)
                    for object_id, region in memory.regions.items()]
        parts: list[tuple[np.ndarray, ...]] = []  # rows, cols, seen, base
        for region, seen, base in zip(memory.regions.values(), box_seen, box_base,
                                      strict=True):
            x, y, w, h = region.bbox
            step = max(1, min(w, h) // 24)
            on_grid = (slice(None, None, step), slice(None, None, step))
            rows, cols = np.nonzero(region.mask[y : y + h : step, x : x + w : step])
            parts.append((
                rows * step + y, cols * step + x,
                np.ones(len(rows), bool) if seen is None else seen[on_grid][rows, cols],
                base[on_grid][rows, cols],
            ))
        rows, cols, seen, base = (np.concatenate(column) for column in zip(*parts, strict=True))
        owner = np.repeat(np.arange(len(parts)), [len(part[0]) for part in parts])
        memory.lift.grid = LiftGrid(
            ids=tuple(memory.regions), owner=owner, rows=rows, cols=cols,
            flat=rows * snapshot.shape[1] + cols, seen=seen, base=base,
            whole=np.bincount(owner, minlength=len(parts)),
            snapshot=snapshot[rows, cols], reference=reference[rows, cols],
            box_seen=tuple(box_seen), box_base=tuple(box_base),
        )
        return memory.lift.grid

    def _counter_texture_shows(
        self, bgr: npt.NDArray[np.uint8], bbox: tuple[int, int, int, int],
        counter_like: npt.NDArray[np.bool_], reference: npt.NDArray[np.float32],
        gains: npt.NDArray[np.float32] | None,
    ) -> bool:
        """Whether what looks like the counter in the box shows its grain, where it has one.

        ``counter_like``: the box's pixels that pass the colour tests; skin or a carton on
        a wooden counter can, not the grain. When too few of them lie where the empty
        counter has a strong texture (a plain counter, a small object): True, but with
        ``in_shade`` not where they are the counter in a deep shade (their median
        brightness below segment's ``shadow_ratio`` of it).
        """
        x, y, w, h = bbox
        rows, cols = crop = grown_box(bbox, TILE_HALO_PX, bgr.shape)
        assert gains is not None
        ncc, strength = counter_texture(bgr[crop], reference[crop], gains)
        y0, x0 = rows.start, cols.start
        inner = (slice(y - y0, y - y0 + h), slice(x - x0, x - x0 + w))
        telling = counter_like & (strength[inner] >= self.config.texture_level)
        if np.count_nonzero(telling) < self.config.texture_min_px:
            if not self.config.in_shade or not counter_like.any():
                return True
            # no grain to tell by: the colour decides, but a deep shade there is as likely
            # a dark sleeve over the object as the arm's shadow
            now = bgr[y : y + h, x : x + w].astype(np.float32).sum(axis=2)
            was = (reference[y : y + h, x : x + w] * gains).sum(axis=2)
            return bool(np.median((now[counter_like] + 1.0) / (was[counter_like] + 1.0))
                        >= self.segment.shadow_ratio)
        agree = ncc[inner][telling] >= self.segment.texture_ncc
        return bool(np.mean(agree) >= self.config.texture_share)

    def _base_pixels(self, where: tuple[float, float, tuple[int, int, int, int]] | None,
                     region: Region
                     ) -> npt.NDArray[np.bool_]:
        """The pixels of the region's box (its mask) nearest where the object stands on the
        counter (``where``: its tracked position): the ``base_share`` of them farthest
        along the image direction from its top down to its base (the camera sees a standing
        object from above and aside).
        """
        x, y, w, h = region.bbox
        mask = region.mask[y : y + h, x : x + w]
        calibration = self.calibration
        base = np.zeros_like(mask)
        if where is not None and mask.any():
            ends = calibration.counter_to_camera([where[:2], where[:2]], np.array([0.0, 100.0]))
            ends_px, _ = points_in_image(calibration, ends)
            if len(ends_px) == 2:
                down = ends_px[0] - ends_px[1]
                rows, cols = np.nonzero(mask)
                along = cols * down[0] + rows * down[1]
                base[rows, cols] = along >= quantile(along, 1.0 - self.config.base_share)
        return base

    def _seen_pixels(
        self, region: Region, gains: npt.NDArray[np.float32], snapshot: npt.NDArray[np.uint8],
        reference: npt.NDArray[np.float32],
    ) -> npt.NDArray[np.bool_] | None:
        """The pixels of the region's box the lifted test looks at: of a see-through object
        those unlike the counter in the snapshot (``see_through_share``; ``gains``:
        the snapshot's exposure gains), else None (the whole region).
        """
        x, y, w, h = region.bbox
        mask = region.mask[y : y + h, x : x + w]
        crop = snapshot[y : y + h, x : x + w]
        counter = match_exposure(crop, reference[y : y + h, x : x + w], gains)
        seen = mask & (_channel_max(np.abs(crop - counter)) > self.config.counter_level)
        share = np.count_nonzero(seen) / max(region.area_px, 1)
        cfg = self.config
        return seen if cfg.see_through_min_share <= share < cfg.see_through_share else None

    def _palms_px(self, hands: Sequence[HandPosition]) -> npt.NDArray[np.float64]:
        """The hands in the image: ``(n, 3)`` rows of column, row and the radius (px) they
        cover (``hand_cover_m``); the hands in front of the camera only
        (:func:`~kitchenact_cli.functional.interaction.points_in_image`).
        """
        if not hands:
            return np.zeros((0, 3))  # most recordings carry no hands
        xyz = np.array([hand.xyz for hand in hands], np.float64).reshape(-1, 3)
        calibration = self.calibration
        pixels, depth = points_in_image(calibration, xyz)
        return np.column_stack([pixels, calibration.K[0, 0] * self.config.hand_cover_m / depth])



def _covered(palms: npt.NDArray[np.float64], bbox: tuple[int, int, int, int]
             ) -> npt.NDArray[np.bool_] | None:
    """The pixels of the box ``(x, y, w, h)`` that the hands (:meth:`_palms_px`) cover;
    None when no hand reaches into it.
    """
    x, y, w, h = bbox
    covered = None
    for u, v, radius in palms:
        if u + radius < x or u - radius >= x + w or v + radius < y or v - radius >= y + h:
            continue
        columns = np.arange(x, x + w, dtype=np.float64)[None, :] - u
        rows = np.arange(y, y + h, dtype=np.float64)[:, None] - v
        disc = columns * columns + rows * rows <= radius * radius
        covered = disc if covered is None else covered | disc
    return covered


def _channel_max(image: npt.NDArray[np.generic]) -> npt.NDArray[np.generic]:
    # numpy's max over a short last axis is slow; three slices are not
    return np.maximum(np.maximum(image[..., 0], image[..., 1]), image[..., 2])

