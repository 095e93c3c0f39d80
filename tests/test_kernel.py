import sys
from functools import cache

import numpy as np
import pytest

from kitchenact_cli.functional import kernel as kmod
from kitchenact_cli.functional.kernel import ALPHABET, StringKernel, encode, ssk_raw_features


def lodhi_kernel(s: str, t: str, n: int, lam: float) -> float:
    """Lodhi et al. (2002), section 3.1, the recursion written as in the paper.

    K'_0(s, t) = 1;  K'_i(s, t) = 0 and K_i(s, t) = 0 if min(|s|, |t|) < i;
    K'_i(sx, t) = lam K'_i(s, t) + sum_{j: t_j = x} K'_{i-1}(s, t[1:j-1]) lam^(|t|-j+2);
    K_n(sx, t)  = K_n(s, t) + sum_{j: t_j = x} K'_{n-1}(s, t[1:j-1]) lam^2.
    Prefixes are given by their lengths (ls, lt).
    """

    @cache
    def kprime(i: int, ls: int, lt: int) -> float:
        if i == 0:
            return 1.0
        if min(ls, lt) < i:
            return 0.0
        x = s[ls - 1]
        total = lam * kprime(i, ls - 1, lt)
        for j in range(1, lt + 1):
            if t[j - 1] == x:
                total += kprime(i - 1, ls - 1, j - 1) * lam ** (lt - j + 2)
        return total

    @cache
    def k(ls: int, lt: int) -> float:
        if min(ls, lt) < n:
            return 0.0
        x = s[ls - 1]
        total = k(ls - 1, lt)
        for j in range(1, lt + 1):
            if t[j - 1] == x:
                total += kprime(n - 1, ls - 1, j - 1) * lam**2
        return total

    return k(len(s), len(t))


def random_strings(rng, count, low, high, alphabet=ALPHABET):
    return [
        "".join(rng.choice(list(alphabet), int(rng.integers(low, high + 1)))) for _ in range(count)
    ]


@pytest.mark.parametrize("k", [2, 3, 5, 7])
def test_equals_lodhi_recursion(k: int) -> None:
    sys.setrecursionlimit(10000)
    rng = np.random.default_rng(100 + k)
    # few symbols in some strings make long shared subsequences (and big values) likely
    strings = random_strings(rng, 6, k, 16) + random_strings(rng, 3, k, 14, alphabet="IC")
    for lam in (0.5, 0.9, 1.0, float(rng.uniform(0.2, 1.0))):
        phi = ssk_raw_features(strings, k, lam)
        raw = phi @ phi.T
        ref = np.array([[lodhi_kernel(s, t, k, lam) for t in strings] for s in strings])
        assert np.all(np.diag(ref) > 0)
        np.testing.assert_allclose(raw, ref, rtol=1e-9, atol=0)
        norm = ref / np.sqrt(np.outer(np.diag(ref), np.diag(ref)))
        np.testing.assert_allclose(StringKernel("ssk", k, lam).gram(strings), norm, rtol=1e-9)


def test_cross_kernel_matches_gram() -> None:
    rng = np.random.default_rng(3)
    a = random_strings(rng, 7, 0, 12)
    b = random_strings(rng, 5, 0, 12)
    kern = StringKernel("ssk", 3, 0.8)
    full = kern.gram(a + b)
    cross = kern.between(kern.features(a), kern.features(b))
    np.testing.assert_allclose(cross, full[:7, 7:], rtol=1e-12, atol=1e-15)


def test_rescaling_keeps_normalised_kernel(monkeypatch) -> None:
    rng = np.random.default_rng(4)
    strings = random_strings(rng, 8, 50, 300)
    plain = StringKernel("ssk", 5, 1.0).gram(strings)
    monkeypatch.setattr(kmod, "_RESCALE_ABOVE", 10.0)  # force many rescales per row
    psi, log_scale = kmod.ssk_scaled_features(strings, 5, 1.0)
    assert np.all(log_scale < -3)  # every row was rescaled
    assert np.all(np.isfinite(psi)) and psi.max() <= 10.0 * (1 + 300) ** 5
    np.testing.assert_allclose(StringKernel("ssk", 5, 1.0).gram(strings), plain, rtol=1e-10)


def test_long_strings_finite_and_normalised() -> None:
    rng = np.random.default_rng(5)
    strings = random_strings(rng, 3, 15000, 20000, alphabet="ICA")
    for lam in (1.0, 0.999, 1e-3):
        gram = StringKernel("ssk", 3, lam).gram(strings)
        assert np.all(np.isfinite(gram))
        np.testing.assert_allclose(np.diag(gram), 1.0, rtol=1e-12)
        assert np.all(gram > 0) and np.all(gram <= 1 + 1e-12)


def spectrum_kernel(s: str, t: str, k: int) -> float:
    """The lam -> 0 limit: only contiguous k-grams count (normalised k-spectrum)."""

    def grams(x):
        out = {}
        for i in range(len(x) - k + 1):
            out[x[i : i + k]] = out.get(x[i : i + k], 0) + 1
        return out

    gs, gt = grams(s), grams(t)
    dot = sum(v * gt.get(g, 0) for g, v in gs.items())
    return dot / np.sqrt(sum(v * v for v in gs.values()) * sum(v * v for v in gt.values()))


def test_tiny_lambda_no_underflow() -> None:
    # lam**7 = 1e-210: the textbook values underflow (K(s, s) ~ 1e-420), the scaled ones don't
    rng = np.random.default_rng(6)
    strings = random_strings(rng, 6, 20, 40, alphabet="IAC")
    gram = StringKernel("ssk", 7, 1e-30).gram(strings)
    ref = np.array([[spectrum_kernel(s, t, 7) for t in strings] for s in strings])
    np.testing.assert_allclose(gram, ref, rtol=1e-9, atol=1e-12)


def test_short_strings() -> None:
    kern = StringKernel("ssk", 3, 0.9)
    strings = ["IA", "IA", "", "", "C", "IACUL", "ICUL"]
    gram = kern.gram(strings)
    np.testing.assert_allclose(np.diag(gram), 1.0)
    assert gram[0, 1] == 1.0 and gram[2, 3] == 1.0  # equal short strings
    assert gram[0, 2] == 0.0 and gram[0, 4] == 0.0  # different short strings
    assert np.all(gram[:5, 5:] == 0.0)  # short against long
    assert 0.0 < gram[5, 6] < 1.0


def test_symmetric_psd() -> None:
    rng = np.random.default_rng(7)
    strings = random_strings(rng, 40, 0, 60) + ["IA", "IA"]
    for kern in (StringKernel("ssk", 2, 0.7), StringKernel("ssk", 5, 0.9), StringKernel("hist")):
        gram = kern.gram(strings)
        assert np.array_equal(gram, gram.T)
        assert np.linalg.eigvalsh(gram).min() > -1e-10


def test_histogram_intersection() -> None:
    rng = np.random.default_rng(8)
    strings = random_strings(rng, 10, 1, 30) + [""]
    gram = StringKernel("hist").gram(strings)
    for i, s in enumerate(strings[:-1]):
        for j, t in enumerate(strings[:-1]):
            hs = [s.count(c) / len(s) for c in ALPHABET]
            ht = [t.count(c) / len(t) for c in ALPHABET]
            assert gram[i, j] == pytest.approx(sum(map(min, hs, ht)), rel=1e-12)
    assert gram[-1, -1] == 1.0 and np.all(gram[-1, :-1] == 0)


def test_bad_symbol_and_parameters() -> None:
    with pytest.raises(ValueError, match="not one of"):
        encode("IAX")
    with pytest.raises(ValueError, match="lambda"):
        StringKernel("ssk", 3, 0.0)
    with pytest.raises(ValueError, match="kernel"):
        StringKernel("nope")
