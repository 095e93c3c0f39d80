"""String kernels over interaction strings: Lodhi's subsequence kernel and a histogram baseline.

The subsequence string kernel (SSK, Lodhi et al., "Text classification using string
kernels", JMLR 2002) of length ``K`` and gap decay ``lam`` compares two strings by the
subsequences of length ``K`` they share, each occurrence weighted by ``lam ** span`` (span
= last index - first index + 1, so gaps cost)::

    phi_u(s) = sum over index tuples i with s[i] == u of lam ** (i_K - i_1 + 1)
    K(s, t)  = sum over u in alphabet^K of phi_u(s) * phi_u(t)
    Knorm(s, t) = K(s, t) / sqrt(K(s, s) * K(t, t))

With an alphabet of five states there are only ``5 ** K`` features, so this module computes
``phi`` *explicitly* by a dynamic programme over each string (``O(len * 5**K)``), and the
Gram matrix is a matrix product of unit-normalised feature rows. The programme keeps, for
every prefix ``v`` of length ``j < K``, ``A_j(v) = sum lam ** (gaps + trailing positions)``
over the occurrences of ``v`` seen so far; at each position with symbol ``c``::

    psi[v + c]   += A_{K-1}(v)                     (an occurrence of length K ends here)
    A_j(v)       *= lam                            (every open occurrence gets one more gap)
    A_j(v' + c)  += A_{j-1}(v')                    (an occurrence of length j ends here)

with ``A_0 = 1``. ``psi = phi / lam ** K``: the ``K`` chosen symbols carry no decay, so the
largest features are >= 1 and nothing underflows even for tiny ``lam``. Growth (``lam``
near 1, very long strings) is bounded by a per-string rescale: when a row's state exceeds
``1e100`` the whole row (``A_0`` included, so later occurrences get the same factor) is
multiplied by its inverse maximum and the factor is remembered in log form. Normalisation
cancels any per-string factor, so the normalised kernel is exact.

Strings shorter than ``K`` have no subsequence of length ``K`` (all features zero, 0/0 in
the normalisation). They are given one extra feature of their own, the indicator of their
exact content: ``Knorm(s, t) = 1`` when both are shorter than ``K`` and equal, else ``0``
(also 0 against every string of length >= K). This keeps the Gram matrix positive
semi-definite and ``Knorm(s, s) = 1`` for every string.

The baseline is the histogram intersection kernel on the normalised 5-bin histogram of
states, ``sum_c min(h_s[c], h_t[c])`` (1 for a string with itself); the empty string is
treated like a short string (1 against the empty string, 0 against every other).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

ALPHABET = "IALCU"
"""The interaction states, in feature order: idle, approaching, leaving, close, in use."""

N_SYMBOLS = len(ALPHABET)
_CODE = np.full(256, -1, dtype=np.int8)
for _i, _ch in enumerate(ALPHABET):
    _CODE[ord(_ch)] = _i

_RESCALE_ABOVE = 1e100  # far from overflow (1e308) even after 32 more positions of growth
_RESCALE_EVERY = 32  # positions between checks; the state at most doubles per position

KERNELS = ("ssk", "hist")


def encode(string: str) -> npt.NDArray[np.int8]:
    """Symbol codes of a state string.

    Args:
        string: characters from :data:`ALPHABET`.

    Returns:
        ``int8`` array of shape ``(len(string),)``, values 0..4 in :data:`ALPHABET` order.

    Raises:
        ValueError: a character outside the alphabet.

    """
    raw = np.frombuffer(string.encode("latin-1", errors="replace"), dtype=np.uint8)
    codes = _CODE[raw]
    if codes.size and codes.min() < 0:
        bad = string[int(np.argmin(codes))]
        raise ValueError(f"state {bad!r} is not one of {ALPHABET}")
    return codes


def _check(k: int, lam: float) -> None:
    if k < 1:
        raise ValueError(f"subsequence length K must be >= 1, got {k}")
    if not 0.0 < lam <= 1.0:
        raise ValueError(f"gap decay lambda must be in (0, 1], got {lam}")


def ssk_scaled_features(
    strings: Sequence[str], k: int, lam: float, batch_bytes: int = 64 * 2**20
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Scaled explicit SSK features of every string (the dynamic programme).

    Args:
        strings: ``n`` state strings.
        k: subsequence length ``K``.
        lam: gap decay in ``(0, 1]``.
        batch_bytes: memory of the programme's state per batch of strings (the same
            features whatever the batch).

    Returns:
        ``(psi, log_scale)``: ``psi`` float64 of shape ``(n, 5**K)``, feature index
        ``sum_i u_i * 5**(K-1-i)`` for ``u = u_0 ... u_{K-1}`` (codes in :data:`ALPHABET`
        order), and ``log_scale`` of shape ``(n,)`` such that the textbook features are
        ``phi = lam**K * psi * exp(-log_scale)`` (``log_scale`` is 0 unless a row was
        rescaled to stay finite).

    """
    _check(k, lam)
    n = len(strings)
    dim = N_SYMBOLS**k
    psi = np.zeros((n, dim))
    log_scale = np.zeros(n)
    if n == 0:
        return psi, log_scale
    codes = [encode(s) for s in strings]
    # Each batch of strings is processed position by position, vectorised over its strings;
    # sorting by length (longest first) makes the strings still running a prefix [:m].
    per_string = 8 * sum(N_SYMBOLS**j for j in range(k + 1))
    batch = max(1, batch_bytes // per_string)
    order = np.argsort([-len(c) for c in codes], kind="stable")
    for start in range(0, n, batch):
        idx = order[start : start + batch]
        feats, logs = _dp_batch([codes[i] for i in idx], k, lam)
        psi[idx] = feats
        log_scale[idx] = logs
    return psi, log_scale


def _dp_batch(
    codes: list[npt.NDArray[np.int8]], k: int, lam: float
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Run the programme of the module docstring on strings sorted longest first."""
    n = len(codes)
    lengths = np.array([len(c) for c in codes])
    longest = int(lengths[0]) if n else 0
    padded = np.zeros((n, longest), dtype=np.intp)
    for i, code in enumerate(codes):
        padded[i, : len(code)] = code
    # running[p] = how many strings are longer than p (a prefix, lengths sorted descending)
    running = np.searchsorted(-lengths, -np.arange(longest), side="left")
    # levels[j] holds A_j, shape (n, 5**j); levels[0] = A_0 = the row's current scale
    levels = [np.ones((n, 1))] + [np.zeros((n, N_SYMBOLS**j)) for j in range(1, k)]
    psi = np.zeros((n, N_SYMBOLS**k))
    log_scale = np.zeros(n)
    # views[j]: A_j split into (prefix of length j-1, last symbol), for the update by symbol
    views = [levels[0]] + [
        levels[j].reshape(n, N_SYMBOLS ** (j - 1), N_SYMBOLS) for j in range(1, k)
    ]
    psi3 = psi.reshape(n, N_SYMBOLS ** (k - 1), N_SYMBOLS)
    rows_all = np.arange(n)
    for p in range(longest):
        m = int(running[p])
        rows = rows_all[:m]
        c = padded[:m, p]
        psi3[rows, :, c] += levels[k - 1][:m]
        # downwards, so each level adds its lower level's value from position p-1
        for j in range(k - 1, 0, -1):
            levels[j][:m] *= lam
            views[j][rows, :, c] += levels[j - 1][:m]
        if (p + 1) % _RESCALE_EVERY == 0 or p + 1 == longest:
            _rescale(levels, psi, log_scale, m)
    return psi, log_scale


def _rescale(
    levels: list[npt.NDArray[np.float64]],
    psi: npt.NDArray[np.float64],
    log_scale: npt.NDArray[np.float64],
    m: int,
) -> None:
    """Divide the rows (of the first ``m``) whose state grew above the limit by their max."""
    peak = psi[:m].max(axis=1)
    for lv in levels[1:]:
        peak = np.maximum(peak, lv[:m].max(axis=1))
    big = np.flatnonzero(peak > _RESCALE_ABOVE)
    if big.size == 0:
        return
    factor = 1.0 / peak[big]
    for lv in levels:
        lv[big] *= factor[:, None]
    psi[big] *= factor[:, None]
    log_scale[big] += np.log(factor)


def ssk_raw_features(strings: Sequence[str], k: int, lam: float) -> npt.NDArray[np.float64]:
    """Textbook (unnormalised) SSK features ``phi``, shape ``(n, 5**K)``.

    Exact for strings whose features fit in a double; the normalised kernel does not need
    this (see :func:`ssk_scaled_features`).
    """
    psi, log_scale = ssk_scaled_features(strings, k, lam)
    return psi * (lam**k) * np.exp(-log_scale)[:, None]


@dataclass(frozen=True, slots=True)
class KernelFeatures:
    """What a kernel needs of a set of strings to compare it with another set.

    Attributes:
        rows: float64 ``(n, d)``: unit-norm SSK features (``d = 5**K``) or normalised
            histograms (``d = 5``); zero rows for strings shorter than ``K`` (SSK) or empty
            (histogram).
        short: the content of each string whose row is zero, ``None`` for the others;
            equal short strings have kernel 1 (see the module docstring).

    """

    rows: npt.NDArray[np.float64]
    short: tuple[str | None, ...]


@dataclass(frozen=True, slots=True)
class StringKernel:
    """A normalised kernel between state strings.

    Attributes:
        name: ``"ssk"`` (subsequence kernel) or ``"hist"`` (state-histogram intersection).
        k: subsequence length ``K`` (SSK only).
        lam: gap decay ``lambda`` in ``(0, 1]`` (SSK only).

    """

    name: str = "ssk"
    k: int = 3
    lam: float = 0.9

    def __post_init__(self) -> None:
        if self.name not in KERNELS:
            raise ValueError(f"kernel must be one of {KERNELS}, got {self.name!r}")
        if self.name == "ssk":
            _check(self.k, self.lam)

    @property
    def label(self) -> str:
        """Short display name, e.g. ``ssk K=3`` or ``hist``."""
        return f"ssk K={self.k}" if self.name == "ssk" else "hist"

    def features(self, strings: Sequence[str]) -> KernelFeatures:
        """Feature rows of ``strings`` (see :class:`KernelFeatures`)."""
        if self.name == "hist":
            rows = np.zeros((len(strings), N_SYMBOLS))
            for i, s in enumerate(strings):
                if s:
                    rows[i] = np.bincount(encode(s), minlength=N_SYMBOLS) / len(s)
            short: tuple[str | None, ...] = tuple(s if not s else None for s in strings)
            return KernelFeatures(rows, short)
        psi, _ = ssk_scaled_features(strings, self.k, self.lam)
        norms = np.sqrt(np.einsum("ij,ij->i", psi, psi))
        ok = norms > 0
        psi[ok] /= norms[ok, None]
        too_short = tuple(None if len(s) >= self.k else s for s in strings)
        return KernelFeatures(psi, too_short)

    def between(self, a: KernelFeatures, b: KernelFeatures) -> npt.NDArray[np.float64]:
        """Kernel matrix, shape ``(len(a), len(b))``, float64, values in ``[0, 1]``."""
        if self.name == "hist":
            gram = _intersection(a.rows, b.rows)
        else:
            gram = a.rows @ b.rows.T
        a_short = [(i, s) for i, s in enumerate(a.short) if s is not None]
        if a_short:
            where: dict[str, list[int]] = {}
            for j, s in enumerate(b.short):
                if s is not None:
                    where.setdefault(s, []).append(j)
            for i, s in a_short:
                gram[i, where.get(s, [])] = 1.0
        return gram

    def gram(self, strings: Sequence[str]) -> npt.NDArray[np.float64]:
        """Symmetric Gram matrix of ``strings``, shape ``(n, n)``."""
        feats = self.features(strings)
        gram = self.between(feats, feats)
        return (gram + gram.T) / 2.0  # exact symmetry despite rounding in the product

    def to_dict(self) -> dict[str, object]:
        """Plain data for a model file."""
        return {"name": self.name, "k": self.k, "lam": self.lam}


def _intersection(
    a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    """``sum_c min(a[i, c], b[j, c])`` for every pair, shape ``(len(a), len(b))``."""
    out = np.zeros((a.shape[0], b.shape[0]))
    for c in range(a.shape[1]):  # one bin at a time keeps memory at (n, m)
        out += np.minimum(a[:, c, None], b[None, :, c])
    return out
