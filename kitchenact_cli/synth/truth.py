"""Ground truth written next to every rendering, and its typed loader.

The YAML layouts are documented in docs/truth.md; keep them stable. ``load_truth`` reads
a session's ``NAME.truth.yaml`` (or a ``camera_truth.yaml``) with ``yaml.safe_load`` and
returns frozen records.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import yaml

from kitchenact_cli.errors import SourceError
from kitchenact_cli.results import write_text_atomic
from kitchenact_cli.synth.camera import CameraModel

TRUTH_VERSION = 1


def _r(x: float, nd: int = 3) -> float:
    return float(round(float(x), nd))


def camera_record(camera: CameraModel) -> dict[str, Any]:
    """The camera's true parameters as plain YAML data."""
    return {
        "image_width": camera.width,
        "image_height": camera.height,
        "camera_matrix": [[_r(v, 6) for v in row] for row in camera.K],
        "distortion_model": "plumb_bob",
        "distortion_coefficients": [_r(v, 8) for v in camera.dist],
        "counter_to_camera": {
            "R": [[_r(v, 9) for v in row] for row in camera.R],
            "t_mm": [_r(v, 6) for v in camera.t],
            "rvec": [_r(v, 9) for v in camera.rvec],
        },
        "camera_position_mm": [_r(v, 3) for v in camera.position],
        "homography_px_to_mm": [[float(f"{v:.10g}") for v in row] for row in camera.homography],
    }


def write_yaml(path: Path, data: Any) -> None:
    """Write YAML atomically (temp file in the same folder, then ``os.replace``)."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(path, yaml.safe_dump(data, sort_keys=False, default_flow_style=None,
                                           width=100))


@dataclass(frozen=True, slots=True)
class CameraTruth:
    """The true camera of a rendering.

    Attributes:
        K: intrinsics (px), 3x3 float64.
        dist: ``(k1, k2, p1, p2, k3)``, shape ``(5,)``.
        width, height: image size (px).
        R: rotation counter -> optical frame, 3x3.
        t_mm: translation counter -> optical frame (mm), ``(3,)``.
        homography: undistorted px -> counter mm, 3x3.
    """

    K: npt.NDArray[np.float64]
    dist: npt.NDArray[np.float64]
    width: int
    height: int
    R: npt.NDArray[np.float64]
    t_mm: npt.NDArray[np.float64]
    homography: npt.NDArray[np.float64]

    def model(self) -> CameraModel:
        """The same camera as a :class:`CameraModel` (projection helpers)."""
        return CameraModel(self.K, self.dist, self.R, self.t_mm, self.width, self.height)


def parse_camera(data: dict[str, Any]) -> CameraTruth:
    """A :class:`CameraTruth` from the ``camera`` mapping of a truth file."""
    pose = data["counter_to_camera"]
    return CameraTruth(
        K=np.array(data["camera_matrix"], np.float64),
        dist=np.array(data["distortion_coefficients"], np.float64),
        width=int(data["image_width"]),
        height=int(data["image_height"]),
        R=np.array(pose["R"], np.float64),
        t_mm=np.array(pose["t_mm"], np.float64),
        homography=np.array(data["homography_px_to_mm"], np.float64),
    )


def read_yaml(path: Path) -> Any:
    """``yaml.safe_load`` of a file, with input errors as :class:`SourceError`."""
    path = Path(path)
    try:
        return yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise SourceError(f"{path}: cannot read truth file ({exc.strerror})") from exc
    except yaml.YAMLError as exc:
        raise SourceError(f"{path}: not valid YAML; re-render it with kitchenact synth") from exc


def load_camera_truth(path: Path | str) -> CameraTruth:
    """Read ``camera_truth.yaml`` (or the ``camera`` section of a session truth)."""
    data = read_yaml(Path(path))
    if not isinstance(data, dict):
        raise SourceError(f"{path}: not a truth file (expected a mapping)")
    try:
        return parse_camera(data.get("camera", data))
    except (KeyError, TypeError, ValueError) as exc:
        raise SourceError(f"{path}: camera truth is incomplete ({exc})") from exc
