"""Pictures of ``functional evaluate --plots``: similarity matrices and confusion matrices.

Fig. 7 of Pieropan et al. (2013) shows the pairwise kernel values of all objects ordered by class
(a good kernel gives bright blocks on the diagonal), its Fig. 8 the confusion matrices.
"""

from __future__ import annotations

import io
import re
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, no display

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import numpy.typing as npt  # noqa: E402

from kitchenact_cli.outputs.results import write_bytes_atomic  # noqa: E402


def _save_atomic(figure: plt.Figure, path: Path) -> None:
    buffer = io.BytesIO()
    try:
        figure.savefig(buffer, dpi=110, format="png")
    finally:
        plt.close(figure)
    write_bytes_atomic(path, buffer.getvalue())


def slug(name: str) -> str:
    """A file-name part from a kernel's display name (``ssk K=3`` -> ``ssk_K3``)."""
    return re.sub(r"[^A-Za-z0-9]+", "_", name.replace("=", "")).strip("_") or "kernel"


def class_order(classes: Sequence[str], ids: Sequence[str]) -> npt.NDArray[np.intp]:
    """Indices sorting the objects by class, then instance id."""
    return np.array(sorted(range(len(classes)), key=lambda i: (classes[i], ids[i])), np.intp)


def plot_similarity(
    gram: npt.NDArray[np.float64],
    classes: Sequence[str],
    ids: Sequence[str],
    title: str,
    path: Path,
) -> Path:
    """The kernel between every pair of objects, ordered by class (Fig. 7 of Pieropan et al. 2013).

    Args:
        gram: float64 ``(n, n)`` normalised kernel (values in [0, 1]).
        classes: class of each object.
        ids: instance id of each object (order within a class).
        title: the figure's title.
        path: PNG to write.
    """
    order = class_order(classes, ids)
    ordered = gram[np.ix_(order, order)]
    names = [classes[i] for i in order]
    figure, axes = plt.subplots(figsize=(6.4, 5.6))
    image = axes.imshow(ordered, cmap="viridis", vmin=0.0, vmax=1.0, interpolation="nearest")
    bounds = [k for k in range(1, len(names)) if names[k] != names[k - 1]]
    for b in bounds:
        axes.axhline(b - 0.5, color="white", linewidth=0.8)
        axes.axvline(b - 0.5, color="white", linewidth=0.8)
    starts = [0, *bounds]
    ends = [*bounds, len(names)]
    centres = [(a + b - 1) / 2 for a, b in zip(starts, ends, strict=True)]
    labels = [f"{names[a]} ({b - a})" for a, b in zip(starts, ends, strict=True)]
    axes.set_xticks(centres, labels, rotation=30, ha="right", fontsize=8)
    axes.set_yticks(centres, labels, fontsize=8)
    axes.set_title(title, fontsize=10)
    figure.colorbar(image, ax=axes, fraction=0.046, pad=0.04, label="kernel value")
    figure.tight_layout()
    _save_atomic(figure, path)
    return path


def plot_confusion(
    confusion: npt.NDArray[np.int64], classes: Sequence[str], title: str, path: Path
) -> Path:
    """A confusion matrix, rows normalised to the true class's share (Pieropan et al.'s Fig. 8).

    Args:
        confusion: int ``(k, k)`` counts, rows true class, columns predicted.
        classes: the row/column names.
        title: the figure's title.
        path: PNG to write.
    """
    totals = confusion.sum(axis=1, keepdims=True)
    shares = confusion / np.maximum(totals, 1)
    figure, axes = plt.subplots(figsize=(5.2, 4.6))
    axes.imshow(shares, cmap="Blues", vmin=0.0, vmax=1.0)
    for i in range(shares.shape[0]):
        for j in range(shares.shape[1]):
            axes.text(j, i, f"{shares[i, j]:.0%}", ha="center", va="center", fontsize=9,
                      color="white" if shares[i, j] > 0.6 else "black")  # fmt: skip
    axes.set_xticks(range(len(classes)), classes, rotation=30, ha="right", fontsize=8)
    axes.set_yticks(range(len(classes)), classes, fontsize=8)
    axes.set_xlabel("predicted")
    axes.set_ylabel("true")
    axes.set_title(title, fontsize=10)
    figure.tight_layout()
    _save_atomic(figure, path)
    return path
