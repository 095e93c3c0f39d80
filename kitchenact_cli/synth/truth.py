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
from kitchenact_cli.outputs.results import read_yaml as results_read_yaml
from kitchenact_cli.outputs.results import write_text_atomic
from kitchenact_cli.synth.camera import CameraModel
from kitchenact_cli.vision.geometry import Box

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
    """``yaml.safe_load`` of a truth file, with input errors as :class:`SourceError`."""
    return results_read_yaml(path, "truth file", SourceError)


def load_camera_truth(path: Path | str) -> CameraTruth:
    """Read ``camera_truth.yaml`` (or the ``camera`` section of a session truth)."""
    data = read_yaml(Path(path))
    if not isinstance(data, dict):
        raise SourceError(f"{path}: not a truth file (expected a mapping)")
    try:
        return parse_camera(data.get("camera", data))
    except (KeyError, TypeError, ValueError) as exc:
        raise SourceError(f"{path}: camera truth is incomplete ({exc})") from exc


# ---------------------------------------------------------------- session truth


@dataclass(frozen=True, slots=True)
class TruthObject:
    """An object on the counter in a static state.

    Attributes:
        id: instance id (``cup#1``), kept for the physical object across the session.
        label: object type.
        functional_class: tool, container, support, ingredient, or ``None`` (distractor).
        x_mm, y_mm: centre of the footprint on the counter (mm, truth counter frame).
        yaw_rad: the object's turn about the counter normal in that frame.
        height_mm: height above the counter.
        bbox: ``(x, y, w, h)`` of its visible pixels in the image, ``None`` if hidden.
        outline: visible outline (distorted image px), ``(n, 2)`` int.
        footprint_px: its base outline projected into the image (px), ``(m, 2)`` float.
        visible_px: number of its visible pixels.
        action: ADD, MOVE, UNCHANGED or UNDETERMINED since the previous static state.
    """

    id: str
    label: str
    functional_class: str | None
    x_mm: float
    y_mm: float
    yaw_rad: float
    height_mm: float
    bbox: Box | None
    outline: npt.NDArray[np.int32]
    footprint_px: npt.NDArray[np.float64]
    visible_px: int
    action: str


@dataclass(frozen=True, slots=True)
class TruthRemoved:
    """An object that was on the counter in the previous state and is gone (REMOVE)."""

    id: str
    label: str
    x_mm: float
    y_mm: float


@dataclass(frozen=True, slots=True)
class TruthState:
    """A static scene: frames ``first_frame..last_frame`` (inclusive) show no arm."""

    index: int
    first_frame: int
    last_frame: int
    start_t: float
    end_t: float
    objects: tuple[TruthObject, ...]
    removed: tuple[TruthRemoved, ...]

    def by_id(self) -> dict[str, TruthObject]:
        """Objects keyed by instance id."""
        return {o.id: o for o in self.objects}


@dataclass(frozen=True, slots=True)
class TruthSegment:
    """An activity from ``start_t`` to ``end_t`` (s)."""

    start_t: float
    end_t: float
    label: str


@dataclass(frozen=True, slots=True)
class TruthManipulation:
    """One hand's visit to the scene: kind bring/use/take/hover, object, times (s)."""

    start_t: float
    end_t: float
    kind: str
    id: str | None
    hand: str
    pour_into: str | None
    stir_in: str | None
    activity: str | None


@dataclass(frozen=True, slots=True)
class SessionTruth:
    """Everything ``NAME.truth.yaml`` holds.

    Attributes:
        hand_names: tf child frames, in the column order of ``hands_xyz``.
        hands_xyz: per frame, every hand's palm centre (m, colour optical frame),
            ``(frames, 3 * len(hand_names))`` float64.
        classes: instance id -> functional class (``None`` for distractors).
        labels: instance id -> object type.
    """

    scenario: str
    activities: tuple[str, ...]
    seed: int
    fps: float
    frames: int
    duration_s: float
    stamp0_ns: int
    depth_every: int
    camera: CameraTruth
    labels: dict[str, str]
    classes: dict[str, str | None]
    segments: tuple[TruthSegment, ...]
    manipulations: tuple[TruthManipulation, ...]
    states: tuple[TruthState, ...]
    hand_names: tuple[str, ...]
    hands_xyz: npt.NDArray[np.float64]

    def state_at(self, frame: int) -> TruthState | None:
        """The static state a frame belongs to, ``None`` while an arm is in view."""
        for state in self.states:
            if state.first_frame <= frame <= state.last_frame:
                return state
        return None

    def hands_at(self, frame: int) -> dict[str, tuple[float, float, float]]:
        """Hand positions (m, optical frame) at a frame."""
        row = self.hands_xyz[frame]
        return {n: (float(row[3 * i]), float(row[3 * i + 1]), float(row[3 * i + 2]))
                for i, n in enumerate(self.hand_names)}


def _object(rec: dict[str, Any]) -> TruthObject:
    bbox = rec.get("bbox")
    return TruthObject(
        id=str(rec["id"]), label=str(rec["label"]),
        functional_class=rec.get("functional_class"),
        x_mm=float(rec["x_mm"]), y_mm=float(rec["y_mm"]), yaw_rad=float(rec["yaw_rad"]),
        height_mm=float(rec["height_mm"]),
        bbox=Box(*(int(v) for v in bbox)) if bbox else None,
        outline=np.array(rec.get("outline") or np.zeros((0, 2)), np.int32).reshape(-1, 2),
        footprint_px=np.array(rec["footprint_px"], np.float64).reshape(-1, 2),
        visible_px=int(rec["visible_px"]), action=str(rec["action"]),
    )


def load_truth(path: Path | str) -> SessionTruth:
    """Read a session's ``NAME.truth.yaml`` into typed records.

    Raises:
        SourceError: the file is missing, not YAML, or not a session truth of this version.
    """
    path = Path(path)
    data = read_yaml(path)
    if not isinstance(data, dict) or "states" not in data:
        raise SourceError(f"{path}: not a session truth file (no 'states'); "
                          "render one with kitchenact synth session")
    if data.get("truth_version") != TRUTH_VERSION:
        raise SourceError(f"{path}: truth_version {data.get('truth_version')!r}, this "
                          f"kitchenact reads {TRUTH_VERSION}; re-render it")
    try:
        hands = data.get("hands") or {"frames": [], "xyz_m": []}
        xyz = np.array(hands["xyz_m"], np.float64).reshape(len(hands["xyz_m"]), -1)
        return SessionTruth(
            scenario=str(data["scenario"]), activities=tuple(data["activities"]),
            seed=int(data["seed"]), fps=float(data["fps"]), frames=int(data["frames"]),
            duration_s=float(data["duration_s"]), stamp0_ns=int(data["stamp0_ns"]),
            depth_every=int(data["depth_every"]), camera=parse_camera(data["camera"]),
            labels={k: str(v["label"]) for k, v in data["objects"].items()},
            classes={k: v.get("functional_class") for k, v in data["objects"].items()},
            segments=tuple(TruthSegment(float(s["start_t"]), float(s["end_t"]), str(s["label"]))
                           for s in data["segments"]),
            manipulations=tuple(
                TruthManipulation(float(m["start_t"]), float(m["end_t"]), str(m["kind"]),
                                  m.get("id"), str(m["hand"]), m.get("pour_into"),
                                  m.get("stir_in"), m.get("activity"))
                for m in data["manipulations"]),
            states=tuple(
                TruthState(int(s["index"]), int(s["first_frame"]), int(s["last_frame"]),
                           float(s["start_t"]), float(s["end_t"]),
                           tuple(_object(o) for o in s["objects"]),
                           tuple(TruthRemoved(str(r["id"]), str(r["label"]), float(r["x_mm"]),
                                              float(r["y_mm"])) for r in s["removed"]))
                for s in data["states"]),
            hand_names=tuple(hands["frames"]), hands_xyz=xyz,
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise SourceError(f"{path}: truth file is incomplete or damaged ({exc!r}); "
                          "re-render it") from exc
