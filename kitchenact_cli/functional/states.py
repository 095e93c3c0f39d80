"""Per-frame interaction states of an object, and the string clean-up options.

The states (DESIGN.md, "Functional object descriptors") from ``d_t``, the distance of the
closest hand to the closest point of the object, with ``D1 > D2``:

====  ==========  ==========================================================
I     idle        ``d_t >= D1``, or no hand known at ``t`` (``d_t`` is NaN)
A     approaching ``D2 <= d_t < D1`` and the hand's last change of distance was
                  towards the object (``d_{t-1} > d_t``)
L     leaving     ``D2 <= d_t < D1`` and the last change was away (``d_{t-1} < d_t``)
C     close       ``d_t < D2`` and the object does not move
U     in use      ``d_t < D2`` and the object moves
====  ==========  ==========================================================

"Last change" makes the A/L rule total: a frame with ``d_{t-1} == d_t`` (or after an
unknown distance) keeps the direction of the most recent frame whose distance changed,
and before any change the direction is "approaching". On discrete distances (CAD-120's
0 touch / 1 near / 2 far, used as an ordinal distance with ``D1 = 2``, ``D2 = 1``) this
makes near-after-far A and near-after-touch L, for every near frame.

Clean-up before comparing strings (:class:`StringOptions`): raw 20-30 Hz strings are
dominated by long single-symbol runs, and with ``lambda <= 0.9`` the subsequence kernel
then behaves like a duration histogram. A *flicker filter* first removes runs shorter than
``flicker`` frames (each is absorbed by the run before it; leading short runs by the first
long run; a string with no run that long is kept as it is), then *run-length compression*
keeps one symbol per run (or, with ``run_unit = N``, ``ceil(run length / N)`` symbols, so
coarse durations survive).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt


def states_from_distances(
    distance: npt.ArrayLike,
    d1: float,
    d2: float,
    moving: npt.ArrayLike | None = None,
) -> str:
    """Compute the state string of one object.

    Args:
        distance: ``d_t``, float, shape ``(T,)``: distance of the closest hand to the
            object (m, or any ordinal scale matching ``d1``/``d2``); NaN where no hand is
            known.
        d1: the approach distance ``D1`` (same unit).
        d2: the close distance ``D2 < D1``.
        moving: bool, shape ``(T,)``: the object moves at ``t`` (``None``: never).

    Returns:
        A string of ``T`` characters from ``IALCU``.

    Raises:
        ValueError: ``d2 >= d1`` or arrays of different lengths.

    """
    if not d2 < d1:
        raise ValueError(f"D2 ({d2}) must be smaller than D1 ({d1})")
    d = np.asarray(distance, dtype=np.float64).reshape(-1)
    move = np.zeros(d.shape, bool) if moving is None else np.asarray(moving, bool).reshape(-1)
    if move.shape != d.shape:
        raise ValueError(f"moving has {move.size} frames, distance {d.size}")
    out = np.full(d.shape, "I", dtype="<U1")
    close = d < d2  # NaN compares False: unknown distance is idle
    near = (d < d1) & ~close
    out[close & move] = "U"
    out[close & ~move] = "C"
    # direction of the last frame whose distance changed: +1 towards (A), -1 away (L)
    step = np.zeros(d.shape)
    step[1:] = d[:-1] - d[1:]
    step[~np.isfinite(step)] = 0.0
    sign = np.sign(step)
    changed = np.flatnonzero(sign != 0)
    last = np.searchsorted(changed, np.arange(d.size), side="right") - 1
    direction = np.ones(d.shape)
    if changed.size:
        direction = np.where(last >= 0, sign[changed[np.maximum(last, 0)]], 1.0)
    out[near & (direction > 0)] = "A"
    out[near & (direction < 0)] = "L"
    return "".join(out.tolist())


def runs(string: str) -> list[tuple[str, int]]:
    """``(symbol, length)`` of each maximal run of equal symbols."""
    result: list[tuple[str, int]] = []
    for ch in string:
        if result and result[-1][0] == ch:
            result[-1] = (ch, result[-1][1] + 1)
        else:
            result.append((ch, 1))
    return result


def remove_flicker(string: str, min_run: int) -> str:
    """Absorb runs shorter than ``min_run`` into the run before them (module docstring).

    Args:
        string: a state string.
        min_run: shortest run (frames) kept; 0 or 1 leaves the string unchanged.

    """
    if min_run <= 1:
        return string
    parts = runs(string)
    if not any(n >= min_run for _, n in parts):
        return string
    symbols: list[str] = []
    lengths: list[int] = []
    lead = 0  # frames of short runs before the first kept run
    for ch, n in parts:
        if n < min_run and symbols:
            lengths[-1] += n
        elif n < min_run:
            lead += n
        elif symbols and symbols[-1] == ch:
            lengths[-1] += n
        else:
            symbols.append(ch)
            lengths.append(n + lead)
            lead = 0
    return "".join(ch * n for ch, n in zip(symbols, lengths, strict=True))


def compress_runs(string: str, run_unit: int = 0) -> str:
    """One symbol per run, or ``ceil(length / run_unit)`` symbols with ``run_unit > 0``."""
    if run_unit <= 0:
        return "".join(ch for ch, _ in runs(string))
    return "".join(ch * -(-n // run_unit) for ch, n in runs(string))


@dataclass(frozen=True, slots=True)
class StringOptions:
    """How strings are cleaned before the kernel compares them (module docstring).

    Attributes:
        flicker: shortest run kept by the flicker filter (frames); 0 or 1 = off.
        compress: run-length compression after the filter.
        run_unit: with ``compress``, frames per kept symbol (0 = one symbol per run).

    """

    flicker: int = 0
    compress: bool = False
    run_unit: int = 0

    def __post_init__(self) -> None:
        if self.flicker < 0 or self.run_unit < 0:
            raise ValueError("flicker and run_unit must be >= 0")

    def apply(self, string: str) -> str:
        """Return the cleaned string."""
        string = remove_flicker(string, self.flicker)
        return compress_runs(string, self.run_unit) if self.compress else string

    def to_dict(self) -> dict[str, object]:
        """Plain data for a model file."""
        return {"flicker": self.flicker, "compress": self.compress, "run_unit": self.run_unit}
