"""Repeated random half/half splits and leave-one-subject-out, the same splits for every kernel.

Splits keep every group (an object instance, the strings file's ``id``, or with
``by="subject"`` a subject) on one side. When every group holds one class (instances),
they are stratified: the groups of every class are shuffled and dealt to the training half
until it holds half of that class's strings (the first always trains; where a class has
several groups, the last always tests). Groups that mix classes (subjects) are shuffled
and dealt the same way all together. The Gram matrix of each kernel
is computed once over all strings and sliced per split; ``C`` is chosen inside each
training half (:func:`~kitchenact_cli.functional.classify.select_c`).

The combined kernel (:func:`evaluate_combined`) is ``w * K_string + (1 - w) * K_appearance``
of two normalised kernels (both with a unit diagonal); a sum of PSD kernels with
non-negative weights is PSD. ``w`` is chosen with ``C`` by the same inner cross-validation
inside each training half (:func:`select_weight_c`), never looking at the test half.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from sklearn.model_selection import GroupKFold

from kitchenact_cli.config import FunctionalConfig
from kitchenact_cli.functional.classify import C_GRID, fit_predict, select_c
from kitchenact_cli.functional.kernel import StringKernel
from kitchenact_cli.functional.states import StringOptions

Split = tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]


def strict_json(value: object) -> object:
    """``value`` with every NaN or infinite float as ``None``: JSON has no NaN.

    A split that could not be scored, or a mean over none, is NaN in the arrays; in
    ``--json`` it is ``null``, which every JSON reader takes.
    """
    if isinstance(value, float):
        return value if np.isfinite(value) else None
    if isinstance(value, dict):
        return {key: strict_json(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [strict_json(item) for item in value]
    return value


def random_splits(
    classes: Sequence[str], groups: Sequence[str], n_splits: int, seed: int = 0
) -> list[Split]:
    """``n_splits`` stratified half/half splits that never divide a group.

    Args:
        classes: class of each string, length ``n``.
        groups: group of each string (instance id or subject), length ``n``.
        n_splits: how many splits.
        seed: seed of ``np.random.default_rng``.

    Returns:
        ``(train, test)`` index arrays (sorted) per split.

    """
    y = np.asarray(classes, dtype=object)
    g = np.asarray(groups, dtype=object)
    names, inverse = np.unique(g.astype(str), return_inverse=True)
    sizes = np.bincount(inverse, minlength=len(names))
    group_class = []
    for k in range(len(names)):
        values, counts = np.unique(y[inverse == k].astype(str), return_counts=True)
        group_class.append(values[int(np.argmax(counts))])
    by_class: dict[str, list[int]] = {}
    for k, c in enumerate(group_class):
        by_class.setdefault(str(c), []).append(k)
    pure = all(len(set(y[inverse == k].astype(str).tolist())) == 1 for k in range(len(names)))
    if not pure:  # groups mix classes (subjects): stratifying by group makes no sense
        by_class = {"all": list(range(len(names)))}
    rng = np.random.default_rng(seed)
    splits: list[Split] = []
    for _ in range(n_splits):
        in_train = np.zeros(len(names), bool)
        for members in by_class.values():
            order = rng.permutation(members)
            half = sizes[order].sum() / 2.0
            taken = 0
            for i, k in enumerate(order):
                # the first group always trains; the last of several always tests
                if i > 0 and (taken >= half or i == len(order) - 1):
                    break
                in_train[k] = True
                taken += sizes[k]
        mask = in_train[inverse]
        splits.append((np.flatnonzero(mask), np.flatnonzero(~mask)))
    return splits


def leave_one_out_splits(groups: Sequence[str]) -> list[tuple[str, Split]]:
    """One split per group value (e.g. subject): that group tests, the others train."""
    g = np.asarray(groups, dtype=object).astype(str)
    return [(name, (np.flatnonzero(g != name), np.flatnonzero(g == name))) for name in np.unique(g)]


@dataclass(frozen=True, slots=True)
class KernelResult:
    """Accuracy of one kernel over a set of splits.

    Attributes:
        kernel: the kernel's display name.
        accuracies: per split, float64 ``(splits,)``; NaN for a split with no test string.
        confusion: summed over splits, int64 ``(classes, classes)``, rows true class,
            columns predicted.
        classes: row/column order of ``confusion``.
        chosen_c: the ``C`` chosen in each split, ``(splits,)``.
        chosen_weight: combined kernel only: the string kernel's weight ``w`` chosen in
            each split, ``(splits,)``; ``None`` for a single kernel.

    """

    kernel: str
    accuracies: npt.NDArray[np.float64]
    confusion: npt.NDArray[np.int64]
    classes: tuple[str, ...]
    chosen_c: npt.NDArray[np.float64]
    chosen_weight: npt.NDArray[np.float64] | None = None

    @property
    def mean(self) -> float:
        """Mean accuracy."""
        done = self.accuracies[np.isfinite(self.accuracies)]
        return float(done.mean()) if done.size else float("nan")

    @property
    def std(self) -> float:
        """Standard deviation of the accuracy over splits."""
        done = self.accuracies[np.isfinite(self.accuracies)]
        return float(done.std()) if done.size else float("nan")

    def to_dict(self) -> dict[str, object]:
        """Plain data for ``--json`` (strict JSON: ``None`` where NaN)."""
        return strict_json({
            "kernel": self.kernel,
            "mean": self.mean,
            "std": self.std,
            "splits": int(self.accuracies.size),
            "classes": list(self.classes),
            "confusion": self.confusion.tolist(),
            "accuracies": self.accuracies.tolist(),
            "C": self.chosen_c.tolist(),
            **({} if self.chosen_weight is None else {"weight": self.chosen_weight.tolist()}),
        })  # type: ignore[return-value]


def evaluate_kernel(
    gram: npt.NDArray[np.float64],
    classes: Sequence[str],
    inner_groups: Sequence[str],
    splits: Sequence[Split],
    name: str,
    grid: Sequence[float] = C_GRID,
    progress: Callable[[], None] | None = None,
) -> KernelResult:
    """Train and test on every split of a precomputed Gram matrix.

    Args:
        gram: float64 ``(n, n)`` over all strings.
        classes: class of each string.
        inner_groups: groups the inner choice of ``C`` keeps together.
        splits: ``(train, test)`` index arrays.
        name: display name of the kernel.
        grid: candidate ``C`` values.
        progress: called after each split.

    """

    def fit(
        train: npt.NDArray[np.intp], test: npt.NDArray[np.intp], codes: npt.NDArray[np.intp],
        g: npt.NDArray[np.str_],
    ) -> tuple[npt.NDArray[np.intp], float, float]:
        sub = gram[np.ix_(train, train)]
        c = select_c(sub, codes[train], g[train], grid)
        return fit_predict(sub, codes[train], gram[np.ix_(test, train)], c), c, np.nan

    return _over_splits(classes, inner_groups, splits, name, fit, progress, weighted=False)


MAJORITY = "majority (training side)"
"""Display name of the baseline that always answers the training side's largest class."""


def evaluate_majority(
    classes: Sequence[str], inner_groups: Sequence[str], splits: Sequence[Split]
) -> KernelResult:
    """Score the majority baseline on the same splits as the kernels.

    Every test string gets the training side's largest class (ties: the first in sorted
    order). It can be below the largest class's share of all strings: the test side's
    largest class need not be the training side's.

    Args:
        classes: class of each string.
        inner_groups: kept for the same signature as the kernels (not used).
        splits: ``(train, test)`` index arrays.

    """

    def fit(
        train: npt.NDArray[np.intp], test: npt.NDArray[np.intp], codes: npt.NDArray[np.intp],
        g: npt.NDArray[np.str_],
    ) -> tuple[npt.NDArray[np.intp], float, float]:
        most = int(np.argmax(np.bincount(codes[train])))
        return np.full(test.size, most, dtype=np.intp), np.nan, np.nan

    return _over_splits(classes, inner_groups, splits, MAJORITY, fit, None, weighted=False)


Fit = Callable[
    [npt.NDArray[np.intp], npt.NDArray[np.intp], npt.NDArray[np.intp], npt.NDArray[np.str_]],
    tuple[npt.NDArray[np.intp], float, float],
]
"""``(train, test, class codes, inner groups) -> (predicted test codes, C, weight)``."""


def _over_splits(
    classes: Sequence[str],
    inner_groups: Sequence[str],
    splits: Sequence[Split],
    name: str,
    fit: Fit,
    progress: Callable[[], None] | None,
    weighted: bool,
) -> KernelResult:
    """Accuracy, confusion and the choices of ``fit`` on every split."""
    y = np.asarray(classes, dtype=object).astype(str)
    g = np.asarray(inner_groups, dtype=object).astype(str)
    names, codes = np.unique(y, return_inverse=True)
    labels = tuple(names.tolist())
    confusion = np.zeros((len(labels), len(labels)), dtype=np.int64)
    accuracies = np.zeros(len(splits))
    chosen = np.zeros(len(splits))
    chosen_w = np.zeros(len(splits))
    for s, (train, test) in enumerate(splits):
        if test.size == 0:  # every class has a single group: nothing to test on
            accuracies[s] = chosen[s] = chosen_w[s] = np.nan
            continue
        predicted, chosen[s], chosen_w[s] = fit(train, test, codes, g)
        accuracies[s] = np.mean(predicted == codes[test])
        np.add.at(confusion, (codes[test], predicted), 1)
        if progress is not None:
            progress()
    return KernelResult(name, accuracies, confusion, labels, chosen,
                        chosen_w if weighted else None)  # fmt: skip


WEIGHTS = FunctionalConfig().kernel_weights
"""Weights of the string kernel in the combined kernel tried by the inner cross-validation
(``functional.kernel_weights``)."""


def combine(
    string_gram: npt.NDArray[np.float64], appearance_gram: npt.NDArray[np.float64], weight: float
) -> npt.NDArray[np.float64]:
    """``weight * string + (1 - weight) * appearance`` (both normalised, same shape)."""
    return weight * string_gram + (1.0 - weight) * appearance_gram


def select_weight_c(
    string_gram: npt.NDArray[np.float64],
    appearance_gram: npt.NDArray[np.float64],
    codes: npt.NDArray[np.intp],
    groups: npt.NDArray[np.str_],
    weights: Sequence[float] = WEIGHTS,
    grid: Sequence[float] = C_GRID,
    folds: int = 3,
) -> tuple[float, float]:
    """Choose the combined kernel's weight and ``C`` by inner cross-validation.

    Args:
        string_gram: the *training* strings' string kernel, float64 ``(n, n)``.
        appearance_gram: their appearance kernel, float64 ``(n, n)``.
        codes: training class indices ``(n,)``.
        groups: instance of each training string ``(n,)``; a fold never splits one.
        weights: candidate string-kernel weights.
        grid: candidate ``C`` values.
        folds: inner folds (fewer when there are fewer groups).

    Returns:
        ``(weight, C)`` with the best mean accuracy; ties go to the weight closest to 0.5
        (then the smaller), then the smallest ``C``. With no possible fold: 0.5 (or the
        candidate closest to it) and the first ``C``.
    """
    order = sorted(weights, key=lambda w: (abs(w - 0.5), w))
    n_groups = len(np.unique(groups))
    if n_groups < 2 or len(np.unique(codes)) < 2:
        return float(order[0]), float(grid[0])
    splitter = GroupKFold(n_splits=min(folds, n_groups))
    scores = np.zeros((len(order), len(grid)))
    for fit_idx, val_idx in splitter.split(string_gram, codes, groups):
        fit_fit, val_fit = np.ix_(fit_idx, fit_idx), np.ix_(val_idx, fit_idx)
        for i, w in enumerate(order):
            sub = combine(string_gram[fit_fit], appearance_gram[fit_fit], w)
            cross = combine(string_gram[val_fit], appearance_gram[val_fit], w)
            for j, c in enumerate(grid):
                predicted = fit_predict(sub, codes[fit_idx], cross, c)
                scores[i, j] += np.mean(predicted == codes[val_idx])
    best = int(np.argmax(scores))  # row-major: the preferred weight, then the smallest C
    return float(order[best // len(grid)]), float(grid[best % len(grid)])


def evaluate_combined(
    string_gram: npt.NDArray[np.float64],
    appearance_gram: npt.NDArray[np.float64],
    classes: Sequence[str],
    inner_groups: Sequence[str],
    splits: Sequence[Split],
    name: str,
    weights: Sequence[float] = WEIGHTS,
    grid: Sequence[float] = C_GRID,
    progress: Callable[[], None] | None = None,
) -> KernelResult:
    """:func:`evaluate_kernel` for the combined kernel, weight and ``C`` chosen per split.

    Args:
        string_gram: normalised string kernel over all strings, float64 ``(n, n)``.
        appearance_gram: normalised appearance kernel over the same objects ``(n, n)``.
        classes: class of each string.
        inner_groups: groups the inner choice keeps together.
        splits: ``(train, test)`` index arrays.
        name: display name.
        weights: candidate string-kernel weights.
        grid: candidate ``C`` values.
        progress: called after each split.

    """

    def fit(
        train: npt.NDArray[np.intp], test: npt.NDArray[np.intp], codes: npt.NDArray[np.intp],
        g: npt.NDArray[np.str_],
    ) -> tuple[npt.NDArray[np.intp], float, float]:
        tt, xt = np.ix_(train, train), np.ix_(test, train)
        # looked up at call time, so tests can watch the choice
        w, c = select_weight_c(string_gram[tt], appearance_gram[tt], codes[train], g[train],
                               weights, grid)  # fmt: skip
        predicted = fit_predict(combine(string_gram[tt], appearance_gram[tt], w), codes[train],
                                combine(string_gram[xt], appearance_gram[xt], w), c)  # fmt: skip
        return predicted, c, w

    return _over_splits(classes, inner_groups, splits, name, fit, progress, weighted=True)


def default_kernels(lam: float = 0.9, ks: Sequence[int] = (2, 3, 5, 7)) -> list[StringKernel]:
    """List the kernels of Pieropan et al. 2013's table: SSK for every ``K`` and the histogram."""
    return [StringKernel("ssk", k, lam) for k in ks] + [StringKernel("hist")]


def cleaned(strings: Sequence[str], options: StringOptions) -> list[str]:
    """``options.apply`` on every string."""
    return [options.apply(s) for s in strings]
