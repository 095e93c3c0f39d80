"""The form of a setting: a dataclass field with its default, meaning and allowed range,
which the config's checks and ``kitchenact config show`` read."""

from __future__ import annotations

from dataclasses import field
from typing import Any


def _range(low: float | None = None, high: float | None = None, doc: str = "") -> Any:
    """Field metadata: allowed range and meaning, used for checks and ``config show``."""
    return {"low": low, "high": high, "doc": doc}


def setting(default: Any, doc: str, low: float | None = None, high: float | None = None) -> Any:
    """A config field with its meaning and allowed range."""
    return field(default=default, metadata=_range(low, high, doc))
