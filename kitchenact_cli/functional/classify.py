"""Functional classes from interaction strings: an SVM on a precomputed string kernel.

Training (:func:`train`) fits scikit-learn's ``SVC(kernel="precomputed")``; its ``C`` is
chosen by an inner cross-validation on the training strings only (:func:`select_c`:
folds that keep every object instance on one side, mean accuracy, the smallest best C).

A model file is JSON, no pickle: kernel and clean-up parameters, the label key, the
training strings and classes, the support indices, the dual coefficients and intercepts
of the one-against-one machines. :class:`FunctionalModel` predicts by recomputing the
kernel between new strings and the stored support strings and voting as libsvm does
(pair ``(i, j)`` votes ``i`` when its decision value is positive; the most votes win, the
first class in sorted order on a tie; two classes: the sign decides), so a loaded model
gives the same classes as the scikit-learn estimator it came from.
"""

from __future__ import annotations

import itertools
import json
import math
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from sklearn.model_selection import GroupKFold
from sklearn.svm import SVC

try:  # the binding SVC.fit calls (see _fit_libsvm)
    from sklearn.svm import _libsvm
except ImportError:  # pragma: no cover - another scikit-learn layout
    _libsvm = None

from kitchenact_cli.config import FunctionalConfig
from kitchenact_cli.errors import ModelError
from kitchenact_cli.functional.kernel import ALPHABET, StringKernel
from kitchenact_cli.functional.states import StringOptions
from kitchenact_cli.outputs.results import write_text_atomic
from kitchenact_cli.user_files import display_name, quote, read_text, shorten

C_GRID = FunctionalConfig().svm_c_grid
"""SVM regularisation values tried by the inner cross-validation (``functional.svm_c_grid``)."""

MODEL_FORMAT = "kitchenact-functional-svm"
MODEL_VERSION = 1


@dataclass(frozen=True, slots=True)
class Machines:
    """The one-against-one SVMs of a fit, in libsvm's sign convention.

    Attributes:
        support: indices of the support strings in the training set, grouped by class.
        n_support: support strings per class, int64 ``(classes,)``.
        dual_coef: float64 ``(classes - 1, len(support))`` (scikit-learn's layout).
        intercept: float64 ``(pairs,)``, pairs ``(0, 1), (0, 2), ..., (1, 2), ...``;
            a positive decision value votes for the first class of the pair.

    """

    support: npt.NDArray[np.int64]
    n_support: npt.NDArray[np.int64]
    dual_coef: npt.NDArray[np.float64]
    intercept: npt.NDArray[np.float64]

    def decision(self, kernel_rows: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Decision values, ``(n, pairs)``, from the kernel ``(n, len(support))``."""
        return kernel_rows @ self._pair_weights() + self.intercept

    def _pair_weights(self) -> npt.NDArray[np.float64]:
        """Weights of every support string in every pair's decision, ``(len(support), pairs)``.

        Pair ``(i, j)`` weighs class ``i``'s support strings by their coefficients against
        ``j`` (row ``j - 1``) and ``j``'s by theirs against ``i`` (row ``i``), so all
        decision values are one matrix product.
        """
        starts = np.concatenate(([0], np.cumsum(self.n_support)))
        weights = np.zeros((self.support.size, self.intercept.size))
        for p, (i, j) in enumerate(self._pairs()):
            si, sj = slice(starts[i], starts[i + 1]), slice(starts[j], starts[j + 1])
            weights[si, p] = self.dual_coef[j - 1, si]
            weights[sj, p] = self.dual_coef[i, sj]
        return weights

    def _pairs(self) -> Iterator[tuple[int, int]]:
        """The class pairs ``(i, j)``, ``i < j``, in the order of :attr:`intercept`."""
        return itertools.combinations(range(self.n_support.size), 2)

    def predict(self, kernel_rows: npt.NDArray[np.float64]) -> npt.NDArray[np.intp]:
        """Class index per row by libsvm's vote (ties: the lower index)."""
        n_classes = self.n_support.size
        to_first = np.zeros((self.intercept.size, n_classes))  # pair -> its first class
        to_second = np.zeros((self.intercept.size, n_classes))
        for p, (i, j) in enumerate(self._pairs()):
            to_first[p, i] = to_second[p, j] = 1.0
        wins = self.decision(kernel_rows) > 0
        votes = wins @ to_first + ~wins @ to_second  # whole numbers, exact in float64
        return np.argmax(votes, axis=1)


def fit_svc(gram: npt.NDArray[np.float64], y: npt.NDArray[Any], c: float) -> SVC:
    """``SVC(kernel="precomputed", C=c)`` fitted on a Gram matrix ``(n, n)``."""
    svc = SVC(kernel="precomputed", C=c)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        svc.fit(gram, y)
    return svc


def machines_of(svc: SVC) -> Machines:
    """Take the machines of a fitted :class:`SVC` (public attributes, binary sign undone)."""
    sign = -1.0 if len(svc.classes_) == 2 else 1.0  # scikit-learn negates binary models
    return Machines(
        support=svc.support_.astype(np.int64),
        n_support=svc.n_support_.astype(np.int64),
        dual_coef=sign * np.array(svc.dual_coef_, dtype=np.float64),
        intercept=sign * np.array(svc.intercept_, dtype=np.float64),
    )


def _fit_libsvm(gram: npt.NDArray[np.float64], codes: npt.NDArray[np.intp], c: float) -> Machines:
    """Fit like :func:`fit_svc`, straight through scikit-learn's libsvm binding.

    ``SVC.fit`` spends ~80% of a fit on 80 strings checking its inputs; the repeated
    splits fit thousands of small machines on slices of one checked Gram matrix, so they
    call the binding ``SVC.fit`` calls, with ``SVC``'s defaults. It is a private module:
    :func:`fit_machines` falls back on ``SVC`` when it is missing or changed, and
    tests/test_classify.py checks both give the same predictions.
    """
    _libsvm.set_verbosity_wrap(0)  # type: ignore[union-attr]  # as SVC(verbose=False)
    support, _, n_support, dual_coef, intercept, *_ = _libsvm.fit(  # type: ignore[union-attr]
        np.ascontiguousarray(gram),
        codes.astype(np.float64),
        svm_type=0,
        kernel="precomputed",
        C=float(c),
        sample_weight=np.empty(0),
        class_weight=np.empty(0),
        tol=1e-3,
        cache_size=200.0,
        max_iter=-1,
        random_seed=0,
        shrinking=1,
        probability=0,
        degree=3,
        gamma=0.0,
        coef0=0.0,
        epsilon=0.1,
        nu=0.5,
    )
    return Machines(
        support=np.asarray(support, dtype=np.int64),
        n_support=np.asarray(n_support, dtype=np.int64),
        dual_coef=np.asarray(dual_coef, dtype=np.float64),
        intercept=np.asarray(intercept, dtype=np.float64),
    )


_FAST = {"libsvm": _libsvm is not None}


def fit_machines(gram: npt.NDArray[np.float64], codes: npt.NDArray[np.intp], c: float) -> Machines:
    """Fit an SVM on a Gram matrix ``(n, n)`` and class indices ``codes`` (0..k-1, all used).

    Uses the libsvm binding directly where it works (:func:`_fit_libsvm`), else ``SVC``.
    """
    if _FAST["libsvm"]:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                return _fit_libsvm(gram, codes, c)
        except (TypeError, ValueError, AttributeError):
            _FAST["libsvm"] = False  # another scikit-learn: use the public estimator
    return machines_of(fit_svc(gram, codes, c))


def fit_predict(
    gram: npt.NDArray[np.float64],
    codes: npt.NDArray[np.intp],
    cross: npt.NDArray[np.float64],
    c: float,
) -> npt.NDArray[np.intp]:
    """Fit on ``gram``/``codes`` (any class indices) and predict the rows of ``cross``.

    Args:
        gram: float64 ``(n, n)`` training Gram matrix.
        codes: class index of each training string, ``(n,)``.
        cross: float64 ``(m, n)`` kernel between the strings to predict and the training.
        c: the SVM's ``C``.

    Returns:
        Predicted class indices (values of ``codes``), ``(m,)``.

    """
    present, local = np.unique(codes, return_inverse=True)
    if present.size < 2:
        return np.full(cross.shape[0], present[0] if present.size else 0, dtype=np.intp)
    machines = fit_machines(gram, local, c)
    return present[machines.predict(cross[:, machines.support])]


def select_c(
    gram: npt.NDArray[np.float64],
    codes: npt.NDArray[np.intp],
    groups: npt.NDArray[Any],
    grid: Sequence[float] = C_GRID,
    folds: int = 3,
) -> float:
    """Choose the ``C`` of ``grid`` with the best inner cross-validated accuracy.

    Args:
        gram: training Gram matrix, float64 ``(n, n)``.
        codes: training class indices, shape ``(n,)``.
        groups: object instance (or subject) of each string, shape ``(n,)``; an inner fold
            never splits a group.
        grid: the candidate values.
        folds: inner folds (fewer when there are fewer groups).

    Returns:
        The smallest ``C`` among the best (the first of ``grid`` when no fold is possible).

    """
    n_groups = len(np.unique(groups))
    if n_groups < 2 or len(np.unique(codes)) < 2 or len(grid) == 1:
        return float(grid[0])
    splitter = GroupKFold(n_splits=min(folds, n_groups))
    scores = np.zeros(len(grid))
    for fit_idx, val_idx in splitter.split(gram, codes, groups):
        sub = gram[np.ix_(fit_idx, fit_idx)]
        cross = gram[np.ix_(val_idx, fit_idx)]
        for i, c in enumerate(grid):
            scores[i] += np.mean(fit_predict(sub, codes[fit_idx], cross, c) == codes[val_idx])
    return float(grid[int(np.argmax(scores))])  # argmax: first (smallest) of the best


@dataclass(frozen=True)
class FunctionalModel:
    """A trained string-kernel SVM that predicts without scikit-learn's estimator.

    Attributes:
        kernel: the string kernel.
        options: the clean-up applied to strings before the kernel.
        label: the record key holding the class (``class`` or e.g. ``affordance``).
        classes: the classes, sorted (scikit-learn's ``classes_``).
        c: the SVM's ``C``.
        train_strings: the raw training strings.
        train_classes: their classes.
        machines: the one-against-one SVMs (libsvm's sign convention); their support
            indices point into ``train_strings``.

    """

    kernel: StringKernel
    options: StringOptions
    label: str
    classes: tuple[str, ...]
    c: float
    train_strings: tuple[str, ...]
    train_classes: tuple[str, ...]
    machines: Machines | None = field(repr=False)

    def decision(self, strings: Sequence[str]) -> npt.NDArray[np.float64]:
        """One-against-one decision values, shape ``(len(strings), pairs)``.

        Positive votes for the first class of the pair: scikit-learn's
        ``decision_function`` (``ovo``) for more than two classes, its negation for two.
        """
        if self.machines is None:
            return np.zeros((len(strings), 0))
        sv_strings = [self.options.apply(self.train_strings[i]) for i in self.machines.support]
        feats = self.kernel.features([self.options.apply(s) for s in strings])
        rows = self.kernel.between(feats, self.kernel.features(sv_strings))
        return self.machines.decision(rows)

    def predict(self, strings: Sequence[str]) -> list[str]:
        """Predict the class of each string."""
        if self.machines is None:
            return [self.classes[0]] * len(strings)
        sv_strings = [self.options.apply(self.train_strings[i]) for i in self.machines.support]
        feats = self.kernel.features([self.options.apply(s) for s in strings])
        rows = self.kernel.between(feats, self.kernel.features(sv_strings))
        return [self.classes[int(i)] for i in self.machines.predict(rows)]

    def to_dict(self) -> dict[str, Any]:
        """Plain data for the JSON model file."""
        m = self.machines
        return {
            "format": MODEL_FORMAT,
            "version": MODEL_VERSION,
            "kernel": self.kernel.to_dict(),
            "options": self.options.to_dict(),
            "label": self.label,
            "classes": list(self.classes),
            "C": self.c,
            "train_strings": list(self.train_strings),
            "train_classes": list(self.train_classes),
            "sign_convention": "libsvm: a positive decision votes the pair's first class",
            "support": [] if m is None else m.support.tolist(),
            "n_support": [] if m is None else m.n_support.tolist(),
            "dual_coef": [] if m is None else m.dual_coef.tolist(),
            "intercept": [] if m is None else m.intercept.tolist(),
        }

    @classmethod
    def from_dict(cls, data: Any, source: str = "model") -> FunctionalModel:
        """Rebuild a model from :meth:`to_dict` data.

        Raises:
            ModelError: not a functional model, another version, or fields missing.

        """
        if not isinstance(data, dict) or data.get("format") != MODEL_FORMAT:
            raise ModelError(f"{source}: not a kitchenact functional model file")
        if data.get("version") != MODEL_VERSION:
            raise ModelError(
                f"{source}: model version {data.get('version')}, this kitchenact reads "
                f"{MODEL_VERSION}; train it again with `kitchenact functional train`"
            )
        try:
            kern = data["kernel"]
            n_classes = len(data["classes"])
            machines = None
            if n_classes >= 2:
                support = np.asarray(data["support"], dtype=np.int64)
                machines = Machines(
                    support=support,
                    n_support=np.asarray(data["n_support"], dtype=np.int64),
                    dual_coef=np.asarray(data["dual_coef"], dtype=np.float64).reshape(
                        n_classes - 1, support.size
                    ),
                    intercept=np.asarray(data["intercept"], dtype=np.float64),
                )
            model = cls(
                kernel=StringKernel(str(kern["name"]), int(kern["k"]), float(kern["lam"])),
                options=StringOptions(**data["options"]),
                label=str(data["label"]),
                classes=tuple(map(str, data["classes"])),
                c=float(data["C"]),
                train_strings=tuple(map(str, data["train_strings"])),
                train_classes=tuple(map(str, data["train_classes"])),
                machines=machines,
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelError(f"{source}: damaged functional model ({exc})") from exc
        m = model.machines
        if m is not None and (
            m.n_support.sum() != m.support.size
            or m.n_support.size != n_classes
            or m.intercept.size != n_classes * (n_classes - 1) // 2
        ):
            raise ModelError(f"{source}: damaged functional model (support sizes differ)")
        _check_model(model, source)
        return model

    def save(self, path: Path) -> None:
        """Write the model as JSON, atomically."""
        write_text_atomic(path, json.dumps(self.to_dict()) + "\n")

    @classmethod
    def load(cls, path: Path) -> FunctionalModel:
        """Read a model file.

        Raises:
            ModelError: missing, not JSON, or not a functional model.

        """
        text = read_text(path, "model", ModelError)
        try:
            data = json.loads(text)
        except (json.JSONDecodeError, RecursionError) as exc:
            raise ModelError(f"{display_name(path)}: not a JSON model file "
                             f"({shorten(str(exc))})") from None
        return cls.from_dict(data, display_name(path))


def _check_model(model: FunctionalModel, source: str) -> None:
    """What a model file must hold to predict what it was trained to.

    A file edited by hand can load and still be wrong: a support index outside the
    training strings (a negative one picks from the end and changes predictions without
    a word), a training string of other symbols than the five states, a class no
    training string has, numbers that are not finite.

    Raises:
        ModelError: naming what is wrong.
    """
    damaged = f"{source}: damaged functional model"
    retrain = "; train it again with `kitchenact functional train`"
    bad = next((s for s in model.train_strings if set(s) - set(ALPHABET)), None)
    if bad is not None:
        raise ModelError(f"{damaged}: the training string {quote(bad, 30)} holds other "
                         f"symbols than the states {', '.join(ALPHABET)}{retrain}")
    if len(model.train_classes) != len(model.train_strings):
        raise ModelError(f"{damaged}: {len(model.train_strings)} training strings but "
                         f"{len(model.train_classes)} classes{retrain}")
    unknown = sorted(set(model.train_classes) - set(model.classes))
    if unknown:
        raise ModelError(f"{damaged}: training class {quote(unknown[0], 30)} is not among "
                         f"its classes{retrain}")
    if not (math.isfinite(model.c) and model.c > 0):
        raise ModelError(f"{damaged}: C = {model.c} is not a positive number{retrain}")
    if not (math.isfinite(model.kernel.lam) and 0 < model.kernel.lam <= 1):
        raise ModelError(f"{damaged}: lam = {model.kernel.lam} is not in (0, 1]{retrain}")
    m = model.machines
    if m is None:
        return
    if m.support.size and (m.support.min() < 0 or m.support.max() >= len(model.train_strings)):
        raise ModelError(
            f"{damaged}: support indices run from {m.support.min()} to {m.support.max()}, "
            f"but there are {len(model.train_strings)} training strings (0 to "
            f"{len(model.train_strings) - 1}){retrain}"
        )
    if (m.n_support < 0).any():
        raise ModelError(f"{damaged}: a negative support count{retrain}")
    if not (np.isfinite(m.dual_coef).all() and np.isfinite(m.intercept).all()):
        raise ModelError(f"{damaged}: its coefficients hold NaN or infinite values{retrain}")


def train(
    strings: Sequence[str],
    classes: Sequence[str],
    groups: Sequence[str],
    kernel: StringKernel,
    options: StringOptions | None = None,
    label: str = "class",
    grid: Sequence[float] = C_GRID,
) -> tuple[FunctionalModel, SVC | None]:
    """Fit the SVM, ``C`` chosen by inner cross-validation over ``groups``.

    Returns:
        The model and the fitted scikit-learn estimator (``None`` with a single class).

    Raises:
        ValueError: no strings, or lengths differ.

    """
    if not strings or not len(strings) == len(classes) == len(groups):
        raise ValueError("train needs as many classes and groups as strings, at least one")
    options = options or StringOptions()
    gram = kernel.gram([options.apply(s) for s in strings])
    y = np.asarray(classes, dtype=object).astype(str)
    labels, codes = np.unique(y, return_inverse=True)
    c = select_c(gram, codes, np.asarray(groups, dtype=object).astype(str), grid)
    svc = fit_svc(gram, y, c) if labels.size >= 2 else None
    model = FunctionalModel(
        kernel=kernel,
        options=options,
        label=label,
        classes=tuple(labels.tolist()),
        c=c,
        train_strings=tuple(strings),
        train_classes=tuple(y.tolist()),
        machines=None if svc is None else machines_of(svc),
    )
    return model, svc
