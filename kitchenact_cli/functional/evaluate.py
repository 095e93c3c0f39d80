"""Repeated random half/half splits and leave-one-subject-out, the same splits for every kernel.

Splits keep every group (an object instance, the strings file's ``id``, or with
``by="subject"`` a subject) on one side. When every group holds one class (instances),
they are stratified: the groups of every class are shuffled and dealt to the training half
until it holds half of that class's strings (the first always trains; where a class has
several groups, the last always tests). Groups that mix classes (subjects) are shuffled
and dealt the same way all together. The Gram matrix of each kernel
is computed once over all strings and sliced per split; ``C`` is chosen inside each
training half (:func:`~kitchenact_cli.functional.classify.select_c`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from kitchenact_cli.functional.classify import C_GRID, fit_predict, select_c
from kitchenact_cli.functional.kernel import StringKernel
from kitchenact_cli.functional.states import StringOptions

Split = tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]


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

    """

    kernel: str
    accuracies: npt.NDArray[np.float64]
    confusion: npt.NDArray[np.int64]
    classes: tuple[str, ...]
    chosen_c: npt.NDArray[np.float64]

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
        """Plain data for ``--json``."""
        return {
            "kernel": self.kernel,
            "mean": self.mean,
            "std": self.std,
            "splits": int(self.accuracies.size),
            "classes": list(self.classes),
            "confusion": self.confusion.tolist(),
            "accuracies": self.accuracies.tolist(),
            "C": self.chosen_c.tolist(),
        }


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
    y = np.asarray(classes, dtype=object).astype(str)
    g = np.asarray(inner_groups, dtype=object).astype(str)
    names, codes = np.unique(y, return_inverse=True)
    labels = tuple(names.tolist())
    confusion = np.zeros((len(labels), len(labels)), dtype=np.int64)
    accuracies = np.zeros(len(splits))
    chosen = np.zeros(len(splits))
    for s, (train, test) in enumerate(splits):
        if test.size == 0:  # every class has a single group: nothing to test on
            accuracies[s] = chosen[s] = np.nan
            continue
        sub = gram[np.ix_(train, train)]
        c = select_c(sub, codes[train], g[train], grid)
        predicted = fit_predict(sub, codes[train], gram[np.ix_(test, train)], c)
        accuracies[s] = np.mean(predicted == codes[test])
        np.add.at(confusion, (codes[test], predicted), 1)
        chosen[s] = c
        if progress is not None:
            progress()
    return KernelResult(name, accuracies, confusion, labels, chosen)


def default_kernels(lam: float = 0.9, ks: Sequence[int] = (2, 3, 5, 7)) -> list[StringKernel]:
    """List the kernels of the seed's table: SSK for every ``K`` and the histogram baseline."""
    return [StringKernel("ssk", k, lam) for k in ks] + [StringKernel("hist")]


def cleaned(strings: Sequence[str], options: StringOptions) -> list[str]:
    """``options.apply`` on every string."""
    return [options.apply(s) for s in strings]
