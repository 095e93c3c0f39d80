"""kitchenact: batch analysis of recorded kitchen-counter sessions.

Finds the objects on the counter, recognises them by colour, places them in mm through the
camera's homography, labels what the person did to each (ADD, REMOVE, MOVE, UNCHANGED) and
scores which breakfast activity is under way.

The names below are loaded on first use (PEP 562), so ``kitchenact --version`` and every
command start without numpy, OpenCV or the recording readers.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from kitchenact_cli.errors import (
        CalibrationError,
        ConfigError,
        KitchenactError,
        ModelError,
        SourceError,
    )
    from kitchenact_cli.records import Frame, HandPosition, SourceInfo, TopicInfo
    from kitchenact_cli.sources import SourceOptions, open_source

__version__ = "0.1.0"

_LAZY = {
    "CalibrationError": "kitchenact_cli.errors",
    "ConfigError": "kitchenact_cli.errors",
    "KitchenactError": "kitchenact_cli.errors",
    "ModelError": "kitchenact_cli.errors",
    "SourceError": "kitchenact_cli.errors",
    "Frame": "kitchenact_cli.records",
    "HandPosition": "kitchenact_cli.records",
    "SourceInfo": "kitchenact_cli.records",
    "TopicInfo": "kitchenact_cli.records",
    "SourceOptions": "kitchenact_cli.sources",
    "open_source": "kitchenact_cli.sources",
}

__all__ = sorted([*_LAZY, "__version__"])


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'kitchenact_cli' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
