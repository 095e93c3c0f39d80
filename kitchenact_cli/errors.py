"""Errors the command line reports as one line and exit code 2.

Everything a user can cause by what they pass in (a missing file, a damaged recording,
a bad config value) raises a subclass of :class:`KitchenactError`. Programmer misuse stays
``ValueError``/``TypeError`` and keeps its traceback.
"""

from __future__ import annotations


class KitchenactError(Exception):
    """Base class of every error caused by the user's input."""


class SourceError(KitchenactError):
    """A recording cannot be opened or read (missing, not a recording, no image topic)."""


class ConfigError(KitchenactError):
    """A config, recipe or option value is missing, mistyped or out of range."""


class CalibrationError(KitchenactError):
    """A calibration cannot be computed or the calibration file is unusable."""


class ModelError(KitchenactError):
    """An object model file is missing, corrupt or built with other parameters."""


class EmptyViewError(ModelError):
    """An enrollment view in which nothing (or too little) differs from the background."""


class OutputError(KitchenactError, OSError):
    """A result file cannot be written (a full disk, a file where a folder should be).

    Also an ``OSError``, so code that guarded a write with ``except OSError`` still does.
    """
