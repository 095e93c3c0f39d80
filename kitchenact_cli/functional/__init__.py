"""Functional object descriptors: interaction strings, string kernels, SVM classes.

An object is described by how hands treat it: a string of per-frame states (I idle,
A approaching, L leaving, C close, U in use, :mod:`.states`), compared with Lodhi's
subsequence string kernel or a state-histogram baseline (:mod:`.kernel`) and classified by
an SVM on the precomputed kernel (:mod:`.classify`, :mod:`.evaluate`). Strings come from
``run`` results or the CAD-120 relations (:mod:`.strings`, :mod:`.cad120`). The appearance
baseline, SIFT visual words with the intersection kernel, is :mod:`.appearance`.
"""

from __future__ import annotations

import importlib
from typing import Any

# loaded on first use (PEP 562): `run` reads interaction states without scikit-learn
_LAZY = {
    "SessionFeatures": "appearance",
    "Vocabulary": "appearance",
    "FunctionalModel": "classify",
    "train": "classify",
    "ALPHABET": "kernel",
    "StringKernel": "kernel",
    "StringOptions": "states",
    "states_from_distances": "states",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'kitchenact_cli.functional' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"kitchenact_cli.functional.{module}"), name)
    globals()[name] = value
    return value
