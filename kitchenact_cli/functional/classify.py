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

import json
import os
import tempfile
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from sklearn.model_selection import GroupKFold
from sklearn.svm import SVC

from kitchenact_cli.errors import ModelError
from kitchenact_cli.functional.kernel import StringKernel
from kitchenact_cli.functional.states import StringOptions

C_GRID = (0.1, 1.0, 10.0, 100.0)
"""SVM regularisation values tried by the inner cross-validation."""

MODEL_FORMAT = "kitchenact-functional-svm"
MODEL_VERSION = 1


def select_c(
    gram: npt.NDArray[np.float64],
    y: npt.NDArray[Any],
    groups: npt.NDArray[Any],
    grid: Sequence[float] = C_GRID,
    folds: int = 3,
) -> float:
    """Choose the ``C`` of ``grid`` with the best inner cross-validated accuracy.

    Args:
        gram: training Gram matrix, float64 ``(n, n)``.
        y: training classes, shape ``(n,)``.
        groups: object instance (or subject) of each string, shape ``(n,)``; an inner fold
            never splits a group.
        grid: the candidate values.
        folds: inner folds (fewer when there are fewer groups).

    Returns:
        The smallest ``C`` among the best (the first of ``grid`` when no fold is possible).

    """
    n_groups = len(np.unique(groups))
    if n_groups < 2 or len(np.unique(y)) < 2 or len(grid) == 1:
        return float(grid[0])
    splitter = GroupKFold(n_splits=min(folds, n_groups))
    scores = np.zeros(len(grid))
    for fit_idx, val_idx in splitter.split(gram, y, groups):
        sub = gram[np.ix_(fit_idx, fit_idx)]
        cross = gram[np.ix_(val_idx, fit_idx)]
        for i, c in enumerate(grid):
            scores[i] += np.mean(_fit_predict(sub, y[fit_idx], cross, c) == y[val_idx])
    return float(grid[int(np.argmax(scores))])  # argmax: first (smallest) of the best


def _fit_predict(
    gram: npt.NDArray[np.float64],
    y: npt.NDArray[Any],
    cross: npt.NDArray[np.float64],
    c: float,
) -> npt.NDArray[Any]:
    """Fit on ``gram``/``y`` and predict the rows of ``cross`` (n_test, n_train)."""
    classes = np.unique(y)
    if classes.size < 2:
        return np.full(cross.shape[0], classes[0], dtype=y.dtype)
    return fit_svc(gram, y, c).predict(cross)


def fit_svc(gram: npt.NDArray[np.float64], y: npt.NDArray[Any], c: float) -> SVC:
    """``SVC(kernel="precomputed", C=c)`` fitted on a Gram matrix ``(n, n)``."""
    svc = SVC(kernel="precomputed", C=c)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        svc.fit(gram, y)
    return svc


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
        support: indices of the support strings in ``train_strings``, grouped by class.
        n_support: support strings per class, shape ``(len(classes),)``.
        dual_coef: ``(len(classes) - 1, len(support))`` scikit-learn's ``dual_coef_``.
        intercept: ``(pairs,)`` scikit-learn's ``intercept_``, pairs ``(0,1), (0,2), ...``.

    """

    kernel: StringKernel
    options: StringOptions
    label: str
    classes: tuple[str, ...]
    c: float
    train_strings: tuple[str, ...]
    train_classes: tuple[str, ...]
    support: npt.NDArray[np.int64] = field(repr=False)
    n_support: npt.NDArray[np.int64] = field(repr=False)
    dual_coef: npt.NDArray[np.float64] = field(repr=False)
    intercept: npt.NDArray[np.float64] = field(repr=False)

    def decision(self, strings: Sequence[str]) -> npt.NDArray[np.float64]:
        """One-against-one decision values, shape ``(len(strings), pairs)``.

        The values of scikit-learn's ``decision_function`` (``ovo``): for more than two
        classes, positive means the first class of the pair; for two classes (whose
        public coefficients scikit-learn negates) positive means the second.
        """
        if len(self.classes) < 2:
            return np.zeros((len(strings), 0))
        sv_strings = [self.options.apply(self.train_strings[i]) for i in self.support]
        feats_sv = self.kernel.features(sv_strings)
        feats = self.kernel.features([self.options.apply(s) for s in strings])
        k = self.kernel.between(feats, feats_sv)  # (n, n_sv)
        starts = np.concatenate(([0], np.cumsum(self.n_support)))
        out = []
        p = 0
        for i in range(len(self.classes)):
            for j in range(i + 1, len(self.classes)):
                si = slice(starts[i], starts[i + 1])
                sj = slice(starts[j], starts[j + 1])
                value = (
                    k[:, si] @ self.dual_coef[j - 1, si]
                    + k[:, sj] @ self.dual_coef[i, sj]
                    + self.intercept[p]
                )
                out.append(value)
                p += 1
        return np.stack(out, axis=1)

    def predict(self, strings: Sequence[str]) -> list[str]:
        """Predict the class of each string."""
        if len(self.classes) < 2:
            return [self.classes[0]] * len(strings)
        dec = self.decision(strings)
        n = len(self.classes)
        if n == 2:
            return [self.classes[int(v > 0)] for v in dec[:, 0]]
        votes = np.zeros((len(strings), n), dtype=np.int64)
        p = 0
        for i in range(n):
            for j in range(i + 1, n):
                votes[:, i] += dec[:, p] > 0
                votes[:, j] += dec[:, p] <= 0
                p += 1
        return [self.classes[int(v)] for v in np.argmax(votes, axis=1)]

    def to_dict(self) -> dict[str, Any]:
        """Plain data for the JSON model file."""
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
            "support": self.support.tolist(),
            "n_support": self.n_support.tolist(),
            "dual_coef": self.dual_coef.tolist(),
            "intercept": self.intercept.tolist(),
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
            model = cls(
                kernel=StringKernel(str(kern["name"]), int(kern["k"]), float(kern["lam"])),
                options=StringOptions(**data["options"]),
                label=str(data["label"]),
                classes=tuple(map(str, data["classes"])),
                c=float(data["C"]),
                train_strings=tuple(map(str, data["train_strings"])),
                train_classes=tuple(map(str, data["train_classes"])),
                support=np.asarray(data["support"], dtype=np.int64),
                n_support=np.asarray(data["n_support"], dtype=np.int64),
                dual_coef=np.asarray(data["dual_coef"], dtype=np.float64).reshape(
                    max(len(data["classes"]) - 1, 0), len(data["support"])
                ),
                intercept=np.asarray(data["intercept"], dtype=np.float64),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelError(f"{source}: damaged functional model ({exc})") from exc
        if len(model.classes) >= 2 and (
            model.n_support.sum() != model.support.size
            or model.dual_coef.shape[1] != model.support.size
            or model.support.max(initial=0) >= len(model.train_strings)
        ):
            raise ModelError(f"{source}: damaged functional model (support sizes differ)")
        return model

    def save(self, path: Path) -> None:
        """Write the model as JSON, atomically."""
        write_atomic(path, json.dumps(self.to_dict()) + "\n")

    @classmethod
    def load(cls, path: Path) -> FunctionalModel:
        """Read a model file.

        Raises:
            ModelError: missing, not JSON, or not a functional model.

        """
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except OSError as exc:
            raise ModelError(f"{path}: cannot read model ({exc.strerror})") from exc
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise ModelError(f"{path}: not a JSON model file ({exc})") from exc
        return cls.from_dict(data, str(path))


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
    c = select_c(gram, y, np.asarray(groups, dtype=object).astype(str), grid)
    labels = tuple(sorted(set(y.tolist())))
    common: dict[str, Any] = {
        "kernel": kernel,
        "options": options,
        "label": label,
        "classes": labels,
        "c": c,
        "train_strings": tuple(strings),
        "train_classes": tuple(y.tolist()),
    }
    if len(labels) < 2:
        empty = np.zeros(0, dtype=np.int64)
        return FunctionalModel(
            **common,
            support=empty,
            n_support=empty,
            dual_coef=np.zeros((0, 0)),
            intercept=np.zeros(0),
        ), None
    svc = fit_svc(gram, y, c)
    model = FunctionalModel(
        **common,
        support=svc.support_.astype(np.int64),
        n_support=svc.n_support_.astype(np.int64),
        dual_coef=np.array(svc.dual_coef_, dtype=np.float64),
        intercept=np.array(svc.intercept_, dtype=np.float64),
    )
    return model, svc


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to a temporary file next to ``path``, then rename it over ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
