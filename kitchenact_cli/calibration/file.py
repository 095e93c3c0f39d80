"""The calibration file: ROS camera_info YAML plus ``calibration:`` and ``table:``."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt
import yaml

from kitchenact_cli.calibration.camera import CameraCalibration
from kitchenact_cli.calibration.common import matrix_value, read_calibration_yaml
from kitchenact_cli.calibration.intrinsics import check_intrinsics
from kitchenact_cli.calibration.world import check_world_transform
from kitchenact_cli.errors import CalibrationError
from kitchenact_cli.outputs.results import write_bytes_atomic, write_text_atomic


def load_calibration(path: Path | str) -> CameraCalibration:
    """Read a calibration file (ROS camera_info YAML with an optional ``table:``).

    Raises:
        CalibrationError: the file is missing or not YAML, a required key is missing, a
            matrix has the wrong shape or non-finite values, the distortion model is not
            plumb_bob, or the homography is singular.

    """
    path = Path(path)
    data = read_calibration_yaml(path)
    if not isinstance(data, dict):
        raise CalibrationError(f"{path}: expected a camera_info mapping")
    for key in ("image_width", "image_height", "camera_matrix", "distortion_coefficients"):
        if key not in data:
            raise CalibrationError(f"{path}: missing key {key!r}; not a camera_info YAML")
    width, height = data["image_width"], data["image_height"]
    if not (isinstance(width, int) and isinstance(height, int) and width > 0 and height > 0):
        raise CalibrationError(f"{path}: image_width/image_height must be positive integers")
    model = data.get("distortion_model", "plumb_bob")
    if model != "plumb_bob":
        raise CalibrationError(f"{path}: distortion_model {model!r}; only plumb_bob is read")
    K = matrix_value(data["camera_matrix"], 3, 3, f"{path}: camera_matrix")
    check_intrinsics(K, np.zeros(5), f"{path}: camera_matrix")
    raw_dist = data["distortion_coefficients"]
    n = raw_dist.get("cols", 5) if isinstance(raw_dist, dict) else len(raw_dist or [])
    dist = matrix_value(raw_dist, 1, n, f"{path}: distortion_coefficients").reshape(-1)
    if len(dist) < 5:
        dist = np.concatenate([dist, np.zeros(5 - len(dist))])
    elif len(dist) > 5 and np.any(dist[5:] != 0):
        raise CalibrationError(f"{path}: distortion_coefficients: only 5 (plumb_bob) are read")
    table = data.get("table")
    H = rvec = tvec = None
    world = np.eye(4)
    if table is not None:
        if not isinstance(table, dict) or "homography" not in table:
            raise CalibrationError(f"{path}: table: needs a 'homography' (3x3)")
        where = f"{path}: table"
        H = matrix_value(table["homography"], 3, 3, f"{where}.homography")
        # scale-free check: a (near) singular matrix maps the plane to a line
        singular = np.linalg.svd(H / np.abs(H).max(), compute_uv=False)
        if singular[-1] < 1e-10 * singular[0]:
            raise CalibrationError(
                f"{where}.homography is singular (maps the counter to a line); "
                "re-run kitchenact calibrate --table IMG"
            )
        if "world_transform" in table:
            world = check_world_transform(
                matrix_value(table["world_transform"], 4, 4, f"{where}.world_transform"),
                f"{where}.world_transform",
            )
        if ("rvec" in table) != ("tvec" in table):
            raise CalibrationError(f"{where}: rvec and tvec go together")
        if "rvec" in table:
            rvec = matrix_value(table["rvec"], 3, 1, f"{where}.rvec").reshape(3)
            tvec = matrix_value(table["tvec"], 3, 1, f"{where}.tvec").reshape(3)
    return CameraCalibration(
        K=K,
        dist=dist,
        size=(width, height),
        homography=H,
        world_transform=world,
        rvec=rvec,
        tvec=tvec,
        camera_name=str(data.get("camera_name", "camera")),
    )


def calibration_section(path: Path | str) -> dict[str, Any]:
    """Read the ``calibration:`` section of a calibration file (``{}`` if none)."""
    data = read_calibration_yaml(Path(path))
    section = data.get("calibration") if isinstance(data, dict) else None
    return dict(section) if isinstance(section, dict) else {}


class _FlowList(list):  # type: ignore[type-arg]
    """A list written in flow style (``[1, 2, 3]``), as ROS writes matrix data."""


class _Dumper(yaml.SafeDumper):
    """YAML that cv2.FileStorage reads too: indented block lists, quoted number-like text."""

    def increase_indent(self, flow: bool = False, indentless: bool = False) -> None:
        # FileStorage's YAML parser wants "- item" indented below its key
        super().increase_indent(flow, False)


def _represent_str(dumper: yaml.SafeDumper, value: str) -> yaml.Node:
    # FileStorage fails on a plain scalar like 9x6 that starts as a number
    style = "'" if value[:1].isdigit() or value[:1] in "+-." else None
    return dumper.represent_scalar("tag:yaml.org,2002:str", value, style=style)


_Dumper.add_representer(
    _FlowList, lambda d, v: d.represent_sequence("tag:yaml.org,2002:seq", v, flow_style=True)
)
_Dumper.add_representer(str, _represent_str)


def _ros_matrix(array: npt.ArrayLike, rows: int, cols: int) -> dict[str, Any]:
    data = np.asarray(array, np.float64).reshape(rows, cols)
    return {"rows": rows, "cols": cols, "data": _FlowList(float(v) for v in data.reshape(-1))}


def _plain(value: Any) -> Any:
    """Numpy scalars and tuples -> plain YAML types."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple) and not isinstance(value, _FlowList):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def save_calibration(
    path: Path | str,
    camera: CameraCalibration,
    *,
    calibration: Mapping[str, Any] | None = None,
    table: Mapping[str, Any] | None = None,
) -> Path:
    """Write the calibration file atomically.

    The ROS camera_info keys come first (rectification identity, projection ``[K | 0]``:
    a monocular camera rectified to its own camera matrix, which is also what
    :meth:`CameraCalibration.undistort_pixels` maps to). Then ``calibration:`` (e.g.
    :meth:`IntrinsicsFit.summary`) and, when the camera has a homography, ``table:`` with
    rvec, tvec, homography, world_transform and the extra keys of ``table`` (e.g.
    :meth:`TableFit.summary`).
    """
    path = Path(path)
    document: dict[str, Any] = {
        "image_width": camera.size[0],
        "image_height": camera.size[1],
        "camera_name": camera.camera_name,
        "camera_matrix": _ros_matrix(camera.K, 3, 3),
        "distortion_model": "plumb_bob",
        "distortion_coefficients": _ros_matrix(camera.dist, 1, 5),
        "rectification_matrix": _ros_matrix(np.eye(3), 3, 3),
        "projection_matrix": _ros_matrix(np.column_stack([camera.K, np.zeros(3)]), 3, 4),
    }
    if calibration is not None:
        document["calibration"] = _plain(dict(calibration))
    if camera.homography is not None:
        section: dict[str, Any] = {}
        if camera.rvec is not None and camera.tvec is not None:
            section["rvec"] = _ros_matrix(camera.rvec, 3, 1)
            section["tvec"] = _ros_matrix(camera.tvec, 3, 1)
        section["homography"] = _ros_matrix(camera.homography, 3, 3)
        section["world_transform"] = _ros_matrix(camera.world_transform, 4, 4)
        section.update(_plain(dict(table or {})))
        document["table"] = section
    text = yaml.dump(document, Dumper=_Dumper, sort_keys=False, default_flow_style=False)
    write_text_atomic(path, text)
    return path


def write_png(path: Path | str, image: npt.NDArray[np.uint8]) -> Path:
    """Write an image as PNG, atomically."""
    ok, data = cv2.imencode(".png", image)
    if not ok:
        raise ValueError("cv2.imencode could not encode the image as PNG")
    return write_bytes_atomic(path, data.tobytes())
