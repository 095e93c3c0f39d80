"""Shared by the calibration modules: the array type, the log and reading the file's values."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from kitchenact_cli.errors import CalibrationError
from kitchenact_cli.outputs.results import read_yaml

FloatArray = npt.NDArray[np.float64]

log = logging.getLogger("kitchenact")


def read_calibration_yaml(path: Path) -> Any:
    """The calibration file's YAML; a missing or broken file raises CalibrationError."""
    return read_yaml(path, "calibration", CalibrationError)


def matrix_value(value: Any, rows: int, cols: int, where: str) -> FloatArray:
    """Read a matrix from ``{rows, cols, data}`` (ROS layout) or a nested list."""
    if isinstance(value, dict):
        missing = [k for k in ("rows", "cols", "data") if k not in value]
        if missing:
            raise CalibrationError(f"{where}: missing key {missing[0]!r} (rows, cols, data)")
        if (value["rows"], value["cols"]) != (rows, cols):
            raise CalibrationError(
                f"{where}: expected {rows}x{cols}, the file says {value['rows']}x{value['cols']}"
            )
        value = value["data"]
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise CalibrationError(f"{where}: values must be numbers") from exc
    if array.size != rows * cols:
        raise CalibrationError(f"{where}: expected {rows * cols} numbers, got {array.size}")
    array = array.reshape(rows, cols)
    if not np.all(np.isfinite(array)):
        raise CalibrationError(
            f"{where}: contains NaN or infinite values; re-run kitchenact calibrate"
        )
    return array
