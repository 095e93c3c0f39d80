"""Functional object descriptors: interaction strings, string kernels, SVM classes.

An object is described by how hands treat it: a string of per-frame states (I idle,
A approaching, L leaving, C close, U in use, :mod:`.states`), compared with Lodhi's
subsequence string kernel or a state-histogram baseline (:mod:`.kernel`) and classified by
an SVM on the precomputed kernel (:mod:`.classify`, :mod:`.evaluate`). Strings come from
``run`` results or the CAD-120 relations (:mod:`.strings`, :mod:`.cad120`). The appearance
baseline, SIFT visual words with the intersection kernel, is :mod:`.appearance`.
"""

from kitchenact_cli.functional.appearance import SessionFeatures, Vocabulary
from kitchenact_cli.functional.classify import FunctionalModel, train
from kitchenact_cli.functional.kernel import ALPHABET, StringKernel
from kitchenact_cli.functional.states import StringOptions, states_from_distances

__all__ = [
    "ALPHABET",
    "FunctionalModel",
    "SessionFeatures",
    "StringKernel",
    "StringOptions",
    "Vocabulary",
    "states_from_distances",
    "train",
]
