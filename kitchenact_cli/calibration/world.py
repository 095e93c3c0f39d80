"""The counter frame: a rigid transform from the board frame, and its origin option."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from kitchenact_cli.calibration.common import FloatArray, matrix_value, read_calibration_yaml
from kitchenact_cli.errors import CalibrationError


def world_transform_from_origin(x_mm: float, y_mm: float, yaw_deg: float) -> FloatArray:
    """Build the 4x4 transform board frame -> counter frame for a moved and turned origin.

    The counter origin is put at ``(x_mm, y_mm)`` of the board frame and its x axis is
    turned by ``yaw_deg`` degrees from the board's x towards its y (about the plane
    normal), so ``p_counter = T @ p_board`` with ``T = [[R^T, -R^T o], [0, 1]]``.
    """
    yaw = math.radians(yaw_deg)
    c, s = math.cos(yaw), math.sin(yaw)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    T = np.eye(4)
    T[:3, :3] = R.T
    T[:3, 3] = -R.T @ np.array([x_mm, y_mm, 0.0])
    return T


def check_world_transform(T: FloatArray, where: str) -> FloatArray:
    """``T`` as a 4x4 rigid transform; CalibrationError when it is not one."""
    T = np.asarray(T, np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise CalibrationError(f"{where}: world_transform must be a finite 4x4 matrix")
    R = T[:3, :3]
    if (
        np.abs(T[3] - [0, 0, 0, 1]).max() > 1e-9
        or np.abs(R @ R.T - np.eye(3)).max() > 1e-6
        or np.linalg.det(R) < 0
    ):
        raise CalibrationError(
            f"{where}: world_transform must be a rigid transform (rotation and translation, "
            "last row 0 0 0 1)"
        )
    if np.abs(R[2, :2]).max() > 1e-6 or np.abs(R[:2, 2]).max() > 1e-6:
        raise CalibrationError(
            f"{where}: world_transform may only turn about the counter's normal (the "
            "counter must stay the plane z = const)"
        )
    return T


def parse_world_origin(text: str) -> FloatArray:
    """``--world-origin``: ``X,Y,YAW`` (mm, mm, degrees) or a YAML file with a 4x4.

    The file holds ``world_transform:`` as a list of 4 rows or as ``{rows, cols, data}``.

    Raises:
        CalibrationError: neither three numbers nor a readable file with a valid 4x4.

    """
    parts = text.split(",")
    if len(parts) == 3:
        try:
            x, y, yaw = (float(p) for p in parts)
        except ValueError:
            pass
        else:
            if all(math.isfinite(v) for v in (x, y, yaw)):
                return world_transform_from_origin(x, y, yaw)
    path = Path(text)
    if not path.is_file():
        raise CalibrationError(
            f"--world-origin {text!r}: expected X,Y,YAW (mm, mm, degrees) or a YAML file "
            "with a 4x4 world_transform"
        )
    data = read_calibration_yaml(path)
    value = data.get("world_transform") if isinstance(data, dict) else None
    if value is None:
        raise CalibrationError(f"{path}: no 'world_transform:' key")
    return check_world_transform(matrix_value(value, 4, 4, f"{path}: world_transform"), str(path))
