"""Object regions of a static snapshot against the empty-counter reference.

A pixel belongs to an object when its colour differs from the counter's: either its
rg-chromaticity moved, or its intensity changed more than a shadow can explain. A darker
pixel of unchanged chromaticity whose local texture still correlates with the counter's is
a shadow. Before comparing, the reference is rescaled per channel to the snapshot (exposure
and white-balance drift), using the median ratio over the whole frame, which objects
covering a minority of the counter do not move.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.config import SegmentConfig
from kitchenact_cli.vision.geometry import (
    Box,
    Corners,
    PixelsToCounter,
    Region,
    border_sides,
    components_with_stats,
    filled_uint8,
    grown_box,
    median,
    outline_areas_mm2,
    pad_one,
    quantile,
    region_from_mask,
    region_outline,
)
from kitchenact_cli.vision.reduce import reduce_to_width
from kitchenact_cli.vision.split import split_with_outline


def exposure_gains(
    snapshot: npt.NDArray[np.uint8], reference: npt.NDArray[np.float32], stride: int = 2
) -> npt.NDArray[np.float32]:
    """Per-channel gains (3,) that bring the reference to the snapshot's exposure and white
    balance: the median ratio over the frame (every ``stride``-th pixel is plenty)."""
    # channels as contiguous rows: a partition per row is several times cheaper than
    # np.median down the columns of an (n, 3) array
    snap = snapshot[::stride, ::stride].reshape(-1, 3).T.astype(np.float32)
    ref = reference[::stride, ::stride].reshape(-1, 3).T.astype(np.float32)
    ratio = (snap + 1.0) / (ref + 1.0)
    middle = ratio.shape[1] // 2
    return np.partition(ratio, middle, axis=1)[:, middle]


def match_exposure(
    snapshot: npt.NDArray[np.uint8],
    reference: npt.NDArray[np.float32],
    gains: npt.NDArray[np.float32] | None = None,
) -> npt.NDArray[np.float32]:
    """The reference rescaled per channel to the snapshot (gains from the whole frame)."""
    if gains is None:
        gains = exposure_gains(snapshot, reference)
    return _rescaled(reference, gains)


def _rescaled(
    reference: npt.NDArray[np.float32], gains: npt.NDArray[np.float32]
) -> npt.NDArray[np.float32]:
    """Each channel of ``reference`` times its gain.

    cv2.transform by the gains' diagonal gives the products cv2.multiply by them gives, at
    half its cost on a crop (a strided view).
    """
    return cv2.transform(reference, np.diag(np.asarray(gains, np.float32)))


def _local_ncc(a: npt.NDArray[np.float32], b: npt.NDArray[np.float32], size: int):
    """Normalised cross-correlation of a and b over size x size windows."""
    box = (size, size)
    mean_a = cv2.boxFilter(a, -1, box)
    mean_b = cv2.boxFilter(b, -1, box)
    cov = cv2.boxFilter(cv2.multiply(a, b), -1, box) - cv2.multiply(mean_a, mean_b)
    var_a = cv2.boxFilter(cv2.multiply(a, a), -1, box) - cv2.multiply(mean_a, mean_a)
    var_b = cv2.boxFilter(cv2.multiply(b, b), -1, box) - cv2.multiply(mean_b, mean_b)
    return cv2.divide(cov, cv2.sqrt(cv2.max(cv2.multiply(var_a, var_b), 1e-3)))


_DISC_5 = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))
_SQUARE_5 = np.ones((5, 5), np.uint8)  # what the colour test's 5 x 5 blur mixes
_SQUARE_3 = np.ones((3, 3), np.uint8)
_DISC_9 = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (9, 9))


# sigma (px) of the blur the fine texture is taken from
TEXTURE_SIGMA = 2.0


def _high_pass(image: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
    """The image's fine texture: itself minus its blur (sigma 2 px)."""
    return cv2.subtract(image, cv2.GaussianBlur(image, (0, 0), TEXTURE_SIGMA))


_SUM_OF_CHANNELS = np.ones((1, 3), np.float32)


def _channel_sum(image: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
    # cv2.transform sums the channels in one pass; numpy's sum over the last axis is slow
    return cv2.transform(image, _SUM_OF_CHANNELS)


def _chroma_and_ratio(
    snapshot: npt.NDArray[np.float32], reference: npt.NDArray[np.float32]
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
    """Per pixel, the rg-chromaticity distance and the intensity ratio snapshot/reference
    of two BGR ``float32`` images (h, w, 3)."""
    # cv2.split of a float image costs three times the channel copies; cv2.transform sums
    # b + g + r in that order, as two adds would
    sum_snap = _channel_sum(snapshot) + 1.0
    sum_ref = _channel_sum(reference) + 1.0
    red = cv2.absdiff(cv2.divide(_channel(snapshot, 2), sum_snap),
                      cv2.divide(_channel(reference, 2), sum_ref))
    green = cv2.absdiff(cv2.divide(_channel(snapshot, 1), sum_snap),
                        cv2.divide(_channel(reference, 1), sum_ref))
    return cv2.add(red, green), cv2.divide(sum_snap, sum_ref)


def _channel(image: npt.NDArray[np.float32], index: int) -> npt.NDArray[np.float32]:
    return np.ascontiguousarray(image[..., index])


# NCC window (px) of the texture test
TEXTURE_WINDOW = 15


def _band_pass(
    image: npt.NDArray[np.float32], scale: float, size: float = 1.0
) -> npt.NDArray[np.float32]:
    """The image's coarse texture: its blur at the fine scale (sigma 2 px) minus its blur
    at ``scale`` times that (what a codec leaves of the grain where it wipes the fine), of
    an image at ``size`` of the frame's."""
    return cv2.subtract(cv2.GaussianBlur(image, (0, 0), TEXTURE_SIGMA * size),
                        cv2.GaussianBlur(image, (0, 0), TEXTURE_SIGMA * scale * size))


def _texture_ncc(
    texture: npt.NDArray[np.float32], reference_texture: npt.NDArray[np.float32]
) -> npt.NDArray[np.float32]:
    """Per pixel, how alike two fine textures (:func:`_high_pass`) are around it."""
    return _local_ncc(texture, reference_texture, TEXTURE_WINDOW)


def _texture_window(scale: float) -> int:
    """The texture test's window at ``scale`` times its own (px, odd)."""
    return int(TEXTURE_WINDOW * scale) // 2 * 2 + 1


def texture_halo_px(scale: float = 1.0) -> int:
    """What the texture test at ``scale`` reaches around a pixel: its widest blur (OpenCV's
    kernel for a float image: 4 sigma either side), its window, and 1 to spare."""
    return int(round(4 * TEXTURE_SIGMA * scale)) + _texture_window(scale) // 2 + 1


# The halo around a tile (segment.tile_px) or around the pixels the texture test decides at
# its fine scale: what the per-pixel tests reach (the colour test's 5 x 5 blur is inside);
# the coarse scale runs after the tiles, with its own.
TILE_HALO_PX = texture_halo_px()


def _object_pixels(
    snapshot: npt.NDArray[np.uint8],
    reference: npt.NDArray[np.float32],
    config: SegmentConfig,
    gains: npt.NDArray[np.float32],
) -> npt.NDArray[np.uint8]:
    """The per-pixel tests of :func:`foreground_mask`, before cleaning: 1 = object."""
    mask, open_ = _pixel_tests(snapshot, reference, config, gains)
    _coarse_scale(mask, open_, snapshot, reference, config, gains)
    return mask


def _coarse_scale(
    mask: npt.NDArray[np.uint8], open_: npt.NDArray[np.bool_] | None,
    snapshot: npt.NDArray[np.uint8], reference: npt.NDArray[np.float32],
    config: SegmentConfig, gains: npt.NDArray[np.float32],
) -> None:
    """The texture test's coarse scale for the pixels its fine scale leaves object
    (``open_``), in their box: those showing the counter's grain there become counter in
    ``mask`` (in place)."""
    if config.coarse_texture_scale <= 0 or open_ is None or not open_.any():
        return
    box = _around(open_, texture_halo_px(config.coarse_texture_scale), even=True)
    ref = _rescaled(reference[box], gains)
    grain = _coarse_grain(_channel_sum(snapshot[box].astype(np.float32)), _channel_sum(ref),
                          config)
    mask[box] &= ~(open_[box] & grain)


def _pixel_tests(
    snapshot: npt.NDArray[np.uint8],
    reference: npt.NDArray[np.float32],
    config: SegmentConfig,
    gains: npt.NDArray[np.float32],
) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.bool_] | None]:
    """The per-pixel tests but the coarse texture scale: the mask (1 = object) and the
    pixels the fine texture test left object (None: it ran nowhere)."""
    raw = snapshot.astype(np.float32)
    ref = _rescaled(reference, gains)
    # smoothing first: chromaticity of dark pixels is noisy
    smooth, smooth_ref = cv2.GaussianBlur(raw, (5, 5), 0), cv2.GaussianBlur(ref, (5, 5), 0)
    chroma, ratio = _chroma_and_ratio(smooth, smooth_ref)
    colour_changed = chroma > config.chroma_threshold
    # Of the counter's colour and dimmer: deep enough it is cast shadow; only slightly dimmer
    # (penumbra, or the shaded side of a grey object) or lighter (a grey object a little
    # lighter than the counter, or light on it) it is counter only where the counter's fine
    # texture is still there.
    faint = (cv2.inRange(ratio, config.shadow_ratio, config.dim_ratio) > 0) | (
        cv2.inRange(ratio, config.light_ratio, config.bright_ratio) > 0)
    outside = ~(cv2.inRange(ratio, config.dark_ratio, config.bright_ratio) > 0)
    mask = colour_changed | outside
    # The texture decides only the faint pixels the other tests leave open (a few percent),
    # and the dim ones whose colour moved a little (under lamps of several colours a cast
    # shadow takes away one lamp's colour): it runs in their box and the pixels its
    # filters reach around it (the same values there as over the whole image), or not at
    # all.
    undecided = faint & ~mask
    if config.shade_chroma_threshold > config.chroma_threshold:
        # not where the colour blur mixes a coloured object's edge with the counter: such a
        # pixel's colour lies between theirs, and the texture window there half on the
        # counter
        vivid = chroma > config.shade_chroma_threshold
        tinted = colour_changed & ~outside & ~vivid & (ratio <= config.dim_ratio)
        if tinted.any():
            tinted &= cv2.dilate(vivid.view(np.uint8), _SQUARE_5) == 0
            tinted[tinted] = _on_warm_cool_axis(smooth[tinted], smooth_ref[tinted],
                                                config.shade_off_axis)
            undecided |= tinted
    if not undecided.any():
        return mask.astype(np.uint8), None
    box = _around(undecided, TILE_HALO_PX)
    counter = _texture_ncc(_high_pass(_channel_sum(raw[box])),
                           _high_pass(_channel_sum(ref[box]))) >= config.texture_ncc
    open_ = np.zeros_like(undecided)
    open_[box] = undecided[box] & ~counter
    mask[box] = (mask[box] & ~undecided[box]) | open_[box]
    return mask.astype(np.uint8), open_


def _around(
    pixels: npt.NDArray[np.bool_], halo: int, even: bool = False
) -> tuple[slice, slice]:
    """The box of ``pixels`` grown by ``halo`` and clipped to the image (rows, columns); with
    ``even``, from even coordinates (the coarse test's 2 x 2 blocks are the whole image's)."""
    rows, cols = grown_box(cv2.boundingRect(pixels.view(np.uint8)), halo, pixels.shape)
    if even:
        rows, cols = slice(rows.start // 2 * 2, rows.stop), slice(cols.start // 2 * 2, cols.stop)
    return rows, cols


def _on_warm_cool_axis(
    pixels: npt.NDArray[np.float32], counter: npt.NDArray[np.float32], off_axis: float
) -> npt.NDArray[np.bool_]:
    """Whether each pixel's colour differs from the counter's under it along the warm-cool
    axis alone, as one lamp's light taken away makes it: lamps and windows give light near
    white, warm to cool, and a tinted glass shows the counter greener or pinker.

    Args:
        pixels, counter: BGR ``float32`` (n, 3), the snapshot's and the counter's.
        off_axis: the largest ``|ln G - (ln R + ln B) / 2|`` of their ratio.
    """
    ratio = (pixels + 1.0) / (counter + 1.0)
    # ln of G^2 / (R B), twice the move off the axis
    twice = np.log(ratio[:, 1] * ratio[:, 1] / (ratio[:, 0] * ratio[:, 2]))
    return np.abs(twice) <= 2.0 * off_axis


def _coarse_grain(
    grey: npt.NDArray[np.float32], grey_ref: npt.NDArray[np.float32], config: SegmentConfig
) -> npt.NDArray[np.bool_]:
    """Pixels that show the counter's grain at the texture test's coarse scale.

    A lossy codec wipes the fine grain where the counter is dim (fewer bits for dark
    blocks); its coarser grain survives there, an object shows neither. The coarse window
    reaches twice as far over an object's edge into the grain beside it, so the grain must
    also be there at the pixel: its amplitude over the fine window within a factor
    ``1 / coarse_texture_amplitude`` of the counter's (an edge's step is far stronger).

    Computed at half size (2 x 2 averages from the crop's origin, which callers keep at
    even image coordinates): the coarse band holds nothing finer, at a quarter of the cost.
    """
    height, width = grey.shape
    half = (width // 2, height // 2)
    if min(half) < 1:
        return np.zeros((height, width), bool)
    even = (slice(0, 2 * half[1]), slice(0, 2 * half[0]))
    small = cv2.resize(grey[even], half, interpolation=cv2.INTER_AREA)
    small_ref = cv2.resize(grey_ref[even], half, interpolation=cv2.INTER_AREA)
    scale = config.coarse_texture_scale
    texture, texture_ref = _band_pass(small, scale, 0.5), _band_pass(small_ref, scale, 0.5)
    alike = _local_ncc(texture, texture_ref, _texture_window(scale / 2)) >= config.texture_ncc
    window = (_texture_window(0.5), _texture_window(0.5))
    energy = cv2.boxFilter(cv2.multiply(texture, texture), -1, window)
    energy_ref = cv2.boxFilter(cv2.multiply(texture_ref, texture_ref), -1, window)
    # amplitude ratio within [a, 1/a]  <=>  energy ratio within [a^2, 1/a^2]
    share = config.coarse_texture_amplitude ** 2
    energy_ref = cv2.max(energy_ref, 1e-3)
    shows = (alike & (energy >= share * energy_ref) & (share * energy <= energy_ref))
    full = cv2.resize(shows.view(np.uint8), (2 * half[0], 2 * half[1]),
                      interpolation=cv2.INTER_NEAREST)
    # an odd last row or column takes its neighbour's answer
    return cv2.copyMakeBorder(full, 0, height - full.shape[0], 0, width - full.shape[1],
                              cv2.BORDER_REPLICATE) > 0


def counter_texture(
    snapshot: npt.NDArray[np.uint8],
    reference: npt.NDArray[np.float32],
    gains: npt.NDArray[np.float32],
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
    """How far a snapshot shows the empty counter's fine texture, per pixel.

    Args:
        snapshot: BGR ``uint8`` (h, w, 3), a crop with :data:`TILE_HALO_PX` around what is
            looked at (the filters reach that far).
        reference: the empty counter there, BGR ``float32``.
        gains: the frame's exposure gains.

    Returns:
        The local correlation of the two textures (:data:`TEXTURE_WINDOW`) and the
        reference's texture strength (its high pass's magnitude, smoothed; sum of the
        channels' grey levels), ``float32`` (h, w) each.
    """
    ref = _rescaled(reference, gains)
    texture_ref = _high_pass(_channel_sum(ref))
    ncc = _texture_ncc(_high_pass(_channel_sum(snapshot.astype(np.float32))), texture_ref)
    return ncc, cv2.GaussianBlur(cv2.absdiff(texture_ref, 0.0), (0, 0), 4)


def foreground_mask(
    snapshot: npt.NDArray[np.uint8],
    reference: npt.NDArray[np.float32],
    config: SegmentConfig,
    gains: npt.NDArray[np.float32] | None = None,
) -> npt.NDArray[np.bool_]:
    """Pixels of the snapshot that are not counter (nor shadow on it).

    Args:
        snapshot: BGR ``uint8`` (h, w, 3).
        reference: the empty counter, BGR ``float32`` (h, w, 3).
        config: thresholds.
        gains: exposure gains of the whole frame; give them when the snapshot is a crop
            (a crop full of object would otherwise be rescaled to look like counter).

    Returns:
        ``bool`` (h, w), cleaned by a small opening and closing.
    """
    if gains is None:
        gains = exposure_gains(snapshot, reference)
    height, width = snapshot.shape[:2]
    tile = config.tile_px
    if height * width <= 2 * tile * tile:
        mask = _object_pixels(snapshot, reference, config, gains)
    else:
        # Large images in tiles, each with the pixels around it the tests reach: the same
        # pixels (every value comes from the same neighbours) with the temporaries in the
        # cache, about a third less time than in one piece.
        # The coarse texture scale runs once after them, over the box of the pixels left
        # to it.
        mask = np.empty((height, width), np.uint8)
        open_ = np.zeros((height, width), bool)
        halo = TILE_HALO_PX
        for y in range(0, height, tile):
            for x in range(0, width, tile):
                y0, x0 = max(0, y - halo), max(0, x - halo)
                y1 = min(height, y + tile + halo)
                x1 = min(width, x + tile + halo)
                part, part_open = _pixel_tests(snapshot[y0:y1, x0:x1],
                                               reference[y0:y1, x0:x1], config, gains)
                y_end, x_end = min(height, y + tile), min(width, x + tile)
                inner = (slice(y - y0, y_end - y0), slice(x - x0, x_end - x0))
                mask[y:y_end, x:x_end] = part[inner]
                if part_open is not None:
                    open_[y:y_end, x:x_end] = part_open[inner]
        _coarse_scale(mask, open_, snapshot, reference, config, gains)
    mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, _DISC_5)
    mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, _DISC_5, iterations=2)
    return filled_uint8(mask)


def without_own_shadow(
    mask: npt.NDArray[np.bool_],
    snapshot: npt.NDArray[np.uint8],
    reference: npt.NDArray[np.float32],
    gains: npt.NDArray[np.float32],
    config: SegmentConfig,
) -> npt.NDArray[np.bool_]:
    """A region's mask without the object's own shadow on the counter: where it stands and
    how tall it is are read on this (its colour is read on the whole region).

    A shadow takes light away, smoothly: over it the ratio of the snapshot to the counter
    is no lighter, its colour changes slowly from pixel to pixel (its brightness may step at
    a sharp shadow's edge), and the counter's own pattern stays, whatever the counter's
    colour there; an object's outline changes that colour at once. So the mask's pixels
    reached from the counter around it without crossing such a change
    (``own_shadow_gradient``, ``own_shadow_level_gradient``), a lighter pixel, a
    colour far from the counter's (``own_shadow_chroma``) or the counter's texture
    gone (``own_shadow_texture``) are the counter in shadow, where they lie outside
    the convex hull of what is left (:func:`_outside_hulls`).

    Args:
        mask: ``bool`` (h, w), the region's, of the snapshot's size.
        snapshot: BGR ``uint8`` (h, w, 3).
        reference: the empty counter, BGR ``float32`` (h, w, 3).
        gains: the frame's exposure gains (:func:`exposure_gains`).
        config: the ``own_shadow_*`` settings.

    Returns:
        ``bool`` (h, w): ``mask`` itself where nothing is taken away (or the test is off).
    """
    if config.own_shadow_gradient <= 0 or not mask.any():
        return mask
    rows, cols = _around(mask, 2)
    inside = mask[rows, cols]
    if inside.all():
        return mask  # no counter around to reach the shadow from
    snap = cv2.GaussianBlur(snapshot[rows, cols].astype(np.float32), (0, 0), 1.0)
    ref = cv2.GaussianBlur(_rescaled(reference[rows, cols], gains), (0, 0), 1.0)
    log_snap, log_ref = cv2.log(snap + 1.0), cv2.log(ref + 1.0)
    ratio, slow = _slow_ratio(log_snap, log_ref, config)
    chroma, _ = _chroma_and_ratio(snap, ref)
    passable = (slow
                & (ratio.max(axis=2) < np.log1p(config.own_shadow_lighter))
                & (chroma < config.own_shadow_chroma))
    if config.own_shadow_texture > 0:
        window = (_texture_window(0.5), _texture_window(0.5))
        energies = []
        for image in (log_snap, log_ref):
            grey = _channel_sum(image) / 3.0
            fine = cv2.subtract(grey, cv2.GaussianBlur(grey, (0, 0), TEXTURE_SIGMA))
            energies.append(cv2.boxFilter(cv2.multiply(fine, fine), -1, window))
        energy, energy_ref = energies
        passable &= ~((energy_ref > config.own_shadow_texture_floor ** 2)
                      & (energy < config.own_shadow_texture * energy_ref))
    barrier = cv2.dilate((~passable).view(np.uint8), _SQUARE_3) > 0
    open_ = ~inside | ~barrier
    count, labels = cv2.connectedComponents(open_.view(np.uint8), connectivity=4)
    reached = np.zeros(count, bool)
    reached[labels[~inside]] = True
    reached[0] = False
    shadow = inside & reached[labels]
    if not shadow.any():
        return mask
    left = cv2.morphologyEx((inside & ~shadow).view(np.uint8), cv2.MORPH_OPEN, _DISC_5)
    kept = _largest(_outside_hulls(inside, left > 0, config.own_shadow_least))
    if not kept.any():
        return mask  # nothing left to place (own_shadow_least 0)
    out = mask.copy()
    out[rows, cols] = kept
    return out


def _slow_ratio(
    log_image: npt.NDArray[np.float32], log_base: npt.NDArray[np.float32],
    config: SegmentConfig,
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.bool_]]:
    """The ln ratio of an image to a base (their ``ln(BGR + 1)``, blurred by the caller),
    and where it changes as a shadow changes it: its colour by less than
    ``own_shadow_gradient`` per px and its brightness by less than
    ``own_shadow_level_gradient`` (a shadow's edge may be sharp, a small lamp's, but dims
    every channel alike, near enough; an object's outline changes the colour at once)."""
    ratio = cv2.subtract(log_image, log_base)
    level = _channel_sum(ratio) / 3.0
    steepest = _steepness(level) / config.own_shadow_level_gradient
    for channel in cv2.split(ratio):
        steepest = cv2.max(steepest, _steepness(cv2.subtract(channel, level))
                           / config.own_shadow_gradient)
    return ratio, steepest < 1.0


def changes_as_shadow(
    image: npt.NDArray[np.uint8], base: npt.NDArray[np.generic], config: SegmentConfig
) -> npt.NDArray[np.bool_]:
    """Per pixel, whether ``image``'s ratio to ``base`` changes there as a shadow's does
    (:func:`_slow_ratio`, after the own-shadow test's blur). BGR ``(h, w, 3)`` each."""
    log_image, log_base = (cv2.log(cv2.GaussianBlur(np.asarray(a, np.float32), (0, 0), 1.0) + 1.0)
                           for a in (image, base))
    return _slow_ratio(log_image, log_base, config)[1]


def _largest(mask: npt.NDArray[np.bool_]) -> npt.NDArray[np.bool_]:
    """The largest 8-connected part of ``mask`` (what a shadow taken out leaves around its
    object are specks of counter)."""
    count, labels, stats = components_with_stats(mask.view(np.uint8))
    if count <= 2:
        return mask
    return labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))


def _steepness(image: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
    """Per pixel, how fast ``image`` changes (per px; Sobel's 3 x 3 kernel gives 8 times
    it)."""
    return cv2.magnitude(cv2.Sobel(image, cv2.CV_32F, 1, 0, ksize=3),
                         cv2.Sobel(image, cv2.CV_32F, 0, 1, ksize=3)) / 8.0


def _outside_hulls(
    before: npt.NDArray[np.bool_], after: npt.NDArray[np.bool_], least: float
) -> npt.NDArray[np.bool_]:
    """``after``, with what each part of ``before`` lost inside the convex hull of what is
    left of it given back: a shadow falls on the counter beside its object, outside its
    outline, so what the object's outline encloses (a box's side of the counter's colour,
    the counter seen through a glass) is the object's. A part of which less than
    ``least`` is left stays whole: a clear glass, or an object of the counter's colour."""
    count, labels, stats = components_with_stats(before.view(np.uint8))
    out = after.copy()
    for label in range(1, count):
        component = labels == label
        left = (after & component).view(np.uint8)
        if np.count_nonzero(left) < least * stats[label, cv2.CC_STAT_AREA]:
            out |= component
            continue
        # the hull of what is left without the specks of shadow along it
        points = cv2.findNonZero(cv2.morphologyEx(left, cv2.MORPH_OPEN, _DISC_9))
        if points is None:
            points = cv2.findNonZero(left)
        if points is None:
            continue  # nothing left of it (own_shadow_least 0)
        hull = np.zeros(before.shape, np.uint8)
        cv2.fillConvexPoly(hull, cv2.convexHull(points), 1)
        out |= component & (hull > 0)
    return out


def shade_of(
    pixels: npt.NDArray[np.generic], base: npt.NDArray[np.generic], config: SegmentConfig
) -> npt.NDArray[np.bool_]:
    """Whether each pixel is ``base`` in some shade or light, as the per-pixel tests judge
    the counter in a cast shadow: its rg-chromaticity within ``chroma_threshold`` of
    ``base``'s and its intensity ``dark_ratio`` to ``bright_ratio`` times (BGR, ``(..., 3)``
    each; no blur)."""
    shape = pixels.shape[:-1]
    chroma, ratio = _chroma_and_ratio(
        np.asarray(pixels, np.float32).reshape(-1, 1, 3),
        np.asarray(base, np.float32).reshape(-1, 1, 3))
    alike = (chroma <= config.chroma_threshold) & (ratio >= config.dark_ratio)
    return (alike & (ratio <= config.bright_ratio)).reshape(shape)  # type: ignore[no-any-return]


def is_shade(
    snapshot: npt.NDArray[np.uint8],
    reference: npt.NDArray[np.float32],
    gains: npt.NDArray[np.float32],
    region: Region,
    config: SegmentConfig,
) -> bool:
    """Whether a region is the counter in a cast shadow: of the counter's colour, dimmer,
    and every pixel dimmed by about one factor (all but ``1 - shade_quantile`` of its
    pixels' intensity ratios within ``shade_spread`` of their median). A lamp's or a low
    window's shadow on a plain tile or stone has no texture left for the per-pixel texture
    test to find; an object, even one of the counter's colour, shades and reflects unevenly
    (a clear glass dims the counter seen through it as a shadow does, but not its rim)."""
    x, y, w, h = region.bbox
    inside = region.mask[y : y + h, x : x + w]
    # Over the region's box, then its pixels: OpenCV's channel sums and products over the
    # box cost less than numpy's over the region's pixels picked first, and give the same
    # float32 values (b + g then + r; each channel times its gain).
    snap = snapshot[y : y + h, x : x + w].astype(np.float32)
    ref = _rescaled(reference[y : y + h, x : x + w], gains)
    sum_snap, sum_ref = _channel_sum(snap) + 1.0, _channel_sum(ref) + 1.0
    ratio = (sum_snap / sum_ref)[inside]
    middle = median(ratio)
    # the cheap tests first: most regions are no dimmer counter, and the spread's quantile
    # costs most
    if not middle < config.dim_ratio:
        return False
    chroma = (np.abs(snap[..., 2] / sum_snap - ref[..., 2] / sum_ref)
              + np.abs(snap[..., 1] / sum_snap - ref[..., 1] / sum_ref))[inside]
    if not median(chroma) < config.chroma_threshold:
        return False
    spread = quantile(np.abs(ratio - middle), config.shade_quantile)
    return spread < config.shade_spread * middle


def regions_of(
    mask: npt.NDArray[np.bool_],
    config: SegmentConfig,
    to_counter: PixelsToCounter | None = None,
    boxes: Sequence[Corners] | None = None,
) -> list[Region]:
    """Connected regions of a foreground mask above the minimum area, touching ones split.

    Args:
        mask: ``bool`` (h, w) foreground.
        config: minimum areas and the split threshold.
        to_counter: px -> counter mm, to measure areas in mm^2 (px areas are used without).
        boxes: only the regions inside these boxes ``(x0, y0, x1, y1)`` (the mask is
            empty around them), each found on its box alone; None: the whole mask.
    """
    height, width = mask.shape
    parts: list[tuple[npt.NDArray[np.bool_], Box,
                      npt.NDArray[np.int32] | None]] = []
    for x_off, y_off, x_end, y_end in [Corners(0, 0, width, height)] if boxes is None else boxes:
        box_mask = mask[y_off:y_end, x_off:x_end]
        count, labels, stats = components_with_stats(box_mask.astype(np.uint8))
        for label in range(1, count):
            if stats[label, cv2.CC_STAT_AREA] < config.min_area_px:
                continue
            x, y, w, h = (int(v) for v in stats[label, :4])
            crop = (labels[y : y + h, x : x + w] == label).astype(np.uint8)
            x, y = x + x_off, y + y_off
            split, outline = split_with_outline(pad_one(crop), config)
            for part in split:
                part_mask = np.zeros((height, width), bool)
                part_mask[y : y + h, x : x + w] = part[1:-1, 1:-1]
                # a whole part's outline, traced on the padded crop, is not traced again
                parts.append((part_mask, Box(x, y, w, h), None if outline is None else outline - 1))
    regions = [region_from_mask(part_mask, None, box, outline)
               for part_mask, box, outline in parts]
    if to_counter is None:
        return [region for region in regions if region.area_px >= config.min_area_px]
    # every outline placed on the counter in one call: the mapping's cost is mostly per call
    outlines = [region_outline(region) if outline is None else outline + region.bbox[:2]
                for region, (_, _, outline) in zip(regions, parts, strict=True)]
    areas = outline_areas_mm2(outlines, to_counter)
    return [replace(region, area_mm2=area) for region, area in zip(regions, areas, strict=True)
            if not area < config.min_area_mm2]


def _quarter(image: npt.NDArray[np.generic]) -> npt.NDArray[np.float32]:
    """The image at a quarter of its width (area average), ``float32``."""
    return reduce_to_width(image, max(1, image.shape[1] // 4)).astype(np.float32)


def _quarter_in_bands(
    image: npt.NDArray[np.float32], band_px: int
) -> npt.NDArray[np.float32]:
    """:func:`_quarter` of a float image, band by band of rows of about ``band_px`` pixels
    (a multiple of 4 rows): the same image when both sides divide by 4 (two halvings, each
    output row from two input rows). A float resize to more than 2^16 pixels runs on
    OpenCV's thread pool, whose workers then spin on the CPU after it (on a shared machine,
    CPU taken from the other work), and a band that stays in the cache is reduced faster."""
    height, width = image.shape[:2]
    rows = max(4, band_px // max(1, width) // 4 * 4)
    if height % 4 or width % 4 or height <= rows:
        return _quarter(image)
    small = np.empty((height // 4, width // 4, *image.shape[2:]), np.float32)
    for y in range(0, height, rows):
        small[y // 4 : (y + rows) // 4] = _quarter(image[y : y + rows])
    return small


def changed_anywhere(
    small: npt.NDArray[np.float32],
    reference_small: npt.NDArray[np.float32],
    gains: npt.NDArray[np.float32],
    config: SegmentConfig,
) -> npt.NDArray[np.bool_]:
    """Pixels of a reduced snapshot that may be object: the tests of
    :func:`foreground_mask` with half its thresholds, on area averages (little noise).

    Args:
        small: the reduced snapshot, BGR ``float32`` (h, w, 3).
        reference_small: the empty counter at the same size, BGR ``float32``.
        gains: exposure gains (3,) of the reference to the snapshot.
        config: the thresholds of the full test.

    Returns:
        ``bool`` (h, w).
    """
    chroma, ratio = _chroma_and_ratio(small, match_exposure(small, reference_small, gains))
    # an object is anything of another colour, dimmer than dim_ratio (shadows included:
    # the full test tells them apart) or brighter than the bright limit
    dimmer = 1.0 - 0.5 * (1.0 - config.dim_ratio)
    brighter = 1.0 + 0.5 * (config.bright_ratio - 1.0)
    return (chroma > 0.5 * config.chroma_threshold) | (ratio < dimmer) | (ratio > brighter)


def change_boxes(
    changed: npt.NDArray[np.bool_], size: tuple[int, int], margin: int
) -> list[Corners]:
    """Boxes ``(x0, y0, x1, y1)`` in full-size px around the changed areas of a
    quarter-size mask, grown by ``margin`` and clipped to ``size`` = (w, h); overlapping or
    touching boxes are merged, so no pixel is tested twice and no region straddles two."""
    width, height = size
    count, _, stats = components_with_stats(changed.astype(np.uint8))
    boxes = []
    for x, y, w, h in stats[1:count, :4]:
        boxes.append([max(0, 4 * int(x) - margin), max(0, 4 * int(y) - margin),
                      min(width, 4 * int(x + w) + margin), min(height, 4 * int(y + h) + margin)])
    merged = True
    while merged:
        merged = False
        for i in range(len(boxes)):
            for j in range(i + 1, len(boxes)):
                a, b = boxes[i], boxes[j]
                if a[0] <= b[2] and b[0] <= a[2] and a[1] <= b[3] and b[1] <= a[3]:
                    boxes[i] = [min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3])]
                    del boxes[j]
                    merged = True
                    break
            if merged:
                break
    return [Corners(*b) for b in boxes]


class Segmenter:
    """Regions of static snapshots against an empty-counter reference kept up to date.

    Args:
        config: thresholds.
        to_counter: px -> counter mm, for areas in mm^2.
        background: the empty counter (BGR ``uint8``); without it the first
            ``config.reference_frames`` snapshots given to :meth:`learn` make it.
    """

    def __init__(
        self,
        config: SegmentConfig | None = None,
        to_counter: PixelsToCounter | None = None,
        background: npt.NDArray[np.uint8] | None = None,
    ) -> None:
        self.config = config or SegmentConfig()
        self.to_counter = to_counter
        self._reference = None if background is None else background.astype(np.float32)
        self._learned = 0 if background is None else self.config.reference_frames
        self._reference_small: npt.NDArray[np.float32] | None = None
        # the last snapshot's quarter-size changed pixels (shadows included), labelled in
        # connected parts when first asked
        self._changed_small: npt.NDArray[np.bool_] | None = None
        self._snapshot_small: npt.NDArray[np.float32] | None = None  # its quarter size
        self._changed_parts: npt.NDArray[np.int32] | None = None

    @property
    def ready(self) -> bool:
        """Whether the reference of the empty counter exists."""
        return self._reference is not None and self._learned >= self.config.reference_frames

    @property
    def reference(self) -> npt.NDArray[np.float32] | None:
        """The empty-counter reference, BGR ``float32`` (h, w, 3)."""
        return self._reference

    def learn(self, frame: npt.NDArray[np.uint8]) -> None:
        """Average one more frame into the reference (session start)."""
        image = frame.astype(np.float32)
        self._reference_small = None
        if self._reference is None:
            self._reference = image
            self._learned = 1
            return
        self._learned += 1
        self._reference += (image - self._reference) / self._learned

    def segment(self, snapshot: npt.NDArray[np.uint8]) -> list[Region]:
        """Object regions of a static snapshot; the reference follows the counter elsewhere."""
        if self._reference is None:
            raise ValueError("Segmenter.segment before any reference frame")
        if snapshot.shape != self._reference.shape:
            raise ValueError(
                f"snapshot {snapshot.shape} and reference {self._reference.shape} differ"
            )
        self._snapshot_small = None  # made by the change pass, for this snapshot only
        mask, boxes = self._foreground(snapshot)
        regions = regions_of(mask, self.config, self.to_counter, boxes)
        self._update_reference(snapshot, mask, boxes)
        if self.config.shade_spread > 0 and regions:
            # the gains of the updated reference, from the quarter-size frames as the
            # change pass finds them (the same medians at a sixteenth of the cost); the
            # quarter-size reference made now serves the next state's change pass too
            small = self._snapshot_small if self._snapshot_small is not None else \
                _quarter(snapshot)
            gains = exposure_gains(small, self._small_reference(), stride=2)
            regions = [r for r in regions
                       if not is_shade(snapshot, self._reference, gains, r, self.config)]
        return regions

    def without_own_shadows(
        self, snapshot: npt.NDArray[np.uint8], masks: Sequence[npt.NDArray[np.bool_]]
    ) -> list[npt.NDArray[np.bool_]]:
        """:func:`without_own_shadow` of each of a snapshot's region masks against the
        reference (the gains from the quarter-size frames, as :meth:`segment` finds them)."""
        if self._reference is None:
            raise ValueError("Segmenter.without_own_shadows before any reference frame")
        if self.config.own_shadow_gradient <= 0 or not masks:
            return list(masks)
        gains = exposure_gains(_quarter(snapshot), self._small_reference(), stride=2)
        return [without_own_shadow(mask, snapshot, self._reference, gains, self.config)
                for mask in masks]

    def _foreground(
        self, snapshot: npt.NDArray[np.uint8]
    ) -> tuple[npt.NDArray[np.bool_], list[Corners]]:
        """The foreground mask and the boxes ``(x0, y0, x1, y1)`` outside which it is
        empty: at full size around the changes (``config.roi``), over the whole frame, or at
        ``config.scale`` enlarged to the frame."""
        assert self._reference is not None
        height, width = snapshot.shape[:2]
        whole = [Corners(0, 0, width, height)]
        if self._around_changes:
            return self._foreground_around_changes(snapshot)
        scale = self.config.scale
        if scale >= 1.0:
            return foreground_mask(snapshot, self._reference, self.config), whole
        size = (max(1, round(width * scale)), max(1, round(height * scale)))
        small = foreground_mask(
            cv2.resize(snapshot, size, interpolation=cv2.INTER_AREA),
            cv2.resize(self._reference, size, interpolation=cv2.INTER_AREA),
            self.config,
        )
        big = cv2.resize(small.astype(np.float32), (width, height),
                         interpolation=cv2.INTER_LINEAR)
        return big >= 0.5, whole

    @property
    def _around_changes(self) -> bool:
        # the full-size test only in boxes around the changes (config.roi at full scale)
        return self.config.roi and self.config.scale >= 1.0

    def _small_reference(self) -> npt.NDArray[np.float32]:
        assert self._reference is not None
        if self._reference_small is None:
            self._reference_small = _quarter_in_bands(self._reference,
                                                      self.config.reduce_band_px)
        return self._reference_small

    def _foreground_around_changes(
        self, snapshot: npt.NDArray[np.uint8]
    ) -> tuple[npt.NDArray[np.bool_], list[Corners]]:
        """:func:`foreground_mask` computed only in the boxes where a quarter-size pass
        finds anything changed; the rest of the frame is counter."""
        assert self._reference is not None
        small = self._snapshot_small = _quarter(snapshot)
        reference_small = self._small_reference()
        # the gains from the quarter-size frames: the same medians at 1/64 of the cost
        gains = exposure_gains(small, reference_small, stride=2)
        changed = changed_anywhere(small, reference_small, gains, self.config)
        self._changed_small, self._changed_parts = changed, None
        height, width = snapshot.shape[:2]
        mask = np.zeros((height, width), bool)
        boxes = change_boxes(changed, (width, height), self.config.roi_margin_px)
        for x0, y0, x1, y1 in boxes:
            mask[y0:y1, x0:x1] = foreground_mask(
                snapshot[y0:y1, x0:x1], self._reference[y0:y1, x0:x1], self.config, gains
            )
        return mask, boxes

    def sides_reached(self, region: Region) -> frozenset[str]:
        """The sides of the image (:data:`~kitchenact_cli.vision.geometry.SIDES`) that the
        changed area around a region reaches.

        The changed area is the last snapshot's quarter-size pass, shadows included: an
        arm whose sleeve has the counter's colour is found only as its hand, joined to the
        border by the sleeve's dimmer pixels. Empty without the quarter-size pass.
        """
        if self._changed_small is None:
            return frozenset()
        if self._changed_parts is None:
            changed = self._changed_small.view(np.uint8)
            self._changed_parts = cv2.connectedComponents(
                changed, connectivity=8, ltype=cv2.CV_32S)[1]
        parts = self._changed_parts
        x, y, w, h = region.bbox
        ys, xs = np.nonzero(region.mask[y : y + h, x : x + w])
        # a pixel lies in the 4 x 4 block the quarter-size frame averages it into
        rows = np.minimum((ys + y) // 4, parts.shape[0] - 1)
        cols = np.minimum((xs + x) // 4, parts.shape[1] - 1)
        # the labels met, in order (np.unique's; a count per label costs less)
        labels = np.flatnonzero(np.bincount(parts[rows, cols]))
        labels = labels[labels > 0]
        if not labels.size:
            return frozenset()
        return border_sides(np.isin(parts, labels))

    def _update_reference(
        self,
        snapshot: npt.NDArray[np.uint8],
        foreground: npt.NDArray[np.bool_],
        boxes: list[Corners],
    ) -> None:
        reference = self._reference
        assert reference is not None
        rate = self.config.reference_update
        # uint8 in, float32 accumulator: no float copy of the snapshot
        if self._around_changes:
            # Nothing but the counter is outside the change boxes; inside them are objects
            # and their shadows, which must not darken the reference (once the object is
            # gone its lit counter would look like a new object). The boxes are put back
            # after an update of the whole frame: a third of the masked update's cost.
            kept = [reference[y0:y1, x0:x1].copy() for x0, y0, x1, y1 in boxes]
            cv2.accumulateWeighted(snapshot, reference, rate)
            for (x0, y0, x1, y1), box in zip(boxes, kept, strict=True):
                reference[y0:y1, x0:x1] = box
        else:
            # grow the object mask so no object edge leaks into the counter's reference
            keep = self.config.reference_keep_px
            grown = cv2.dilate(foreground.astype(np.uint8), np.ones((keep, keep), np.uint8))
            cv2.accumulateWeighted(snapshot, reference, rate, mask=1 - grown)
        self._reference_small = None
