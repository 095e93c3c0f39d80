"""Camera calibration: intrinsics from chessboard views, the counter plane, pixels <-> mm.

Frames and units used throughout:

- *pixels*: raw (distorted) image pixels, x right, y down, of an image of ``size``.
- *undistorted pixels*: the same camera with the lens distortion removed, camera matrix
  ``K`` kept (``cv2.undistortPoints(..., P=K)``).
- *board frame*: the chessboard lying on the counter, in mm, as OpenCV's solvePnP sees
  it. Origin at the board's first inner corner, x along the first board dimension (the 9
  of ``9x6``), y along the second, z = x cross y pointing into the counter, away from the
  camera (a height above the counter is -z; the 3-D helpers take and return heights).
  The first inner corner is the one next to a black corner square of the board: the
  corner ``cv2.findChessboardCorners`` starts at, and the sector-based detector's order
  is turned to match it (see :func:`find_board`), so the origin does not depend on the
  detector.
- *counter frame*: the board frame moved by ``world_transform`` (a 4x4 rigid transform,
  ``p_counter = world_transform @ p_board``, identity by default). ``pixels_to_counter``
  returns x, y in this frame.
- *camera frame*: OpenCV's optical frame (x right, y down, z forward), in metres, as the
  records module uses for hands.

The file is a ROS camera_info YAML (camera_calibration_parsers' layout) plus a
``calibration:`` and a ``table:`` section; :func:`load_calibration` and
:func:`save_calibration` read and write it.
"""

from __future__ import annotations

import logging
import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt
import yaml

from kitchenact_cli.errors import CalibrationError, SourceError
from kitchenact_cli.outputs.results import read_yaml, write_bytes_atomic, write_text_atomic
from kitchenact_cli.sources import open_source
from kitchenact_cli.sources.images import IMAGE_SUFFIXES, image_files

__all__ = [
    "MIN_VIEWS",
    "BoardSpec",
    "CameraCalibration",
    "IntrinsicsFit",
    "TableFit",
    "View",
    "board_pose",
    "calibrate_intrinsics",
    "collect_views",
    "draw_preview",
    "find_board",
    "image_coverage",
    "fit_points",
    "fit_table",
    "load_calibration",
    "load_points",
    "parse_world_origin",
    "save_calibration",
    "subpix_window",
    "write_png",
    "world_transform_from_origin",
]

FloatArray = npt.NDArray[np.float64]

#: fewest views with a board that calibrateCamera is asked to work from (Zhang's method
#: needs three views of a plane for the five intrinsic parameters)
MIN_VIEWS = 3

#: a view is an outlier when its reprojection error exceeds both this many times the
#: median of all views and ``OUTLIER_MIN_PX``
OUTLIER_FACTOR = 3.0
OUTLIER_MIN_PX = 0.5

# cv2.undistortPoints runs a fixed 5 iterations by default, which leaves up to a few
# thousandths of a pixel near the corners of a strongly distorted image; iterate to
# convergence so that pixel -> mm -> pixel round-trips exactly.
_UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-10)
# cornerSubPix as OpenCV's calibration sample ran it for its published result on the
# opencv_left views (half-window 11 px, stop after 30 iterations or a step below 0.1 px):
# these settings reproduce that result to four digits. The half-window is capped at half
# the median corner spacing, so that on a small or distant board (13 px squares) it
# does not reach into the neighbouring corners (which costs several px there).
SUBPIX_WINDOW_MAX = 11
SUBPIX_WINDOW_SHARE = 0.5
_SUBPIX_CRITERIA = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 0.1)
# Boards whose corners are closer than this (px) are re-located on an upsampled crop
# (see _refine_small_board); OpenCV's sample views (30+ px squares) are not touched.
SMALL_SQUARE_PX = 12.0
SMALL_UPSAMPLE = 4
# Detector flags, tried in turn until one finds the board. First OpenCV's sample's
# (FAST_CHECK rejects frames without a board in a few ms); histogram equalisation
# (NORMALIZE_IMAGE) loses boards under vignetting and warm light, so then without it; the
# sector-based detector last (about 0.4 s on a frame without a board; EXHAUSTIVE would
# make that 6 s). Every detection is refined by cornerSubPix.
_CLASSIC_FLAGS = (
    cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_FAST_CHECK,
    cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_FAST_CHECK,
)
_SB_FLAGS = (0, cv2.CALIB_CB_NORMALIZE_IMAGE)

_FLAG_NAMES = {
    cv2.CALIB_FIX_ASPECT_RATIO: "CALIB_FIX_ASPECT_RATIO",
    cv2.CALIB_FIX_PRINCIPAL_POINT: "CALIB_FIX_PRINCIPAL_POINT",
    cv2.CALIB_ZERO_TANGENT_DIST: "CALIB_ZERO_TANGENT_DIST",
    cv2.CALIB_FIX_K3: "CALIB_FIX_K3",
}

DETECTORS = ("auto", "classic", "sb")

log = logging.getLogger("kitchenact")


# --------------------------------------------------------------------------- board


@dataclass(frozen=True, slots=True)
class BoardSpec:
    """A chessboard: inner corners per row and per column, and the square size.

    Attributes:
        cols: inner corners along the first board dimension (9 of ``9x6``).
        rows: inner corners along the second board dimension (6 of ``9x6``).
        square_mm: side of one square (mm).

    """

    cols: int
    rows: int
    square_mm: float

    def __post_init__(self) -> None:
        if self.cols < 2 or self.rows < 2:
            raise ValueError(f"a board needs at least 2x2 inner corners, got {self.text}")
        if not self.square_mm > 0:
            raise ValueError(f"square size must be > 0 mm, got {self.square_mm}")

    @classmethod
    def parse(cls, text: str, square_mm: float) -> BoardSpec:
        """Make a board from ``"9x6"`` (inner corners) and the square size in mm.

        Raises:
            CalibrationError: the text is not ``COLSxROWS`` with both at least 2.

        """
        match = re.fullmatch(r"\s*(\d+)\s*[xX*]\s*(\d+)\s*", text)
        if not match or min(int(match[1]), int(match[2])) < 2:
            raise CalibrationError(
                f"--board {text!r}: expected inner corners as COLSxROWS, e.g. 9x6"
            )
        if not square_mm > 0:
            raise CalibrationError(f"--square-mm {square_mm}: must be > 0")
        return cls(int(match[1]), int(match[2]), float(square_mm))

    @property
    def text(self) -> str:
        """``"9x6"``."""
        return f"{self.cols}x{self.rows}"

    @property
    def count(self) -> int:
        """Number of inner corners."""
        return self.cols * self.rows

    def object_points(self) -> npt.NDArray[np.float32]:
        """Inner corners in the board frame (mm), ``float32 (n, 3)``, z = 0, row by row."""
        grid = np.mgrid[0 : self.cols, 0 : self.rows].T.reshape(-1, 2)
        points = np.zeros((self.count, 3), np.float32)
        points[:, :2] = grid * self.square_mm
        return points


def _gray(image: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
    return (
        image if image.ndim == 2 else np.asarray(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY), np.uint8)
    )


def _shoelace(quad: FloatArray) -> float:
    return 0.5 * float(
        np.sum(quad[:, 0] * np.roll(quad[:, 1], -1) - np.roll(quad[:, 0], -1) * quad[:, 1])
    )


def _canonical_order(
    corners: FloatArray, board: BoardSpec, gray: npt.NDArray[np.uint8]
) -> FloatArray:
    """Order corners row by row, z into the counter, the first next to a black square.

    OpenCV's detectors report the board with z = x cross y pointing away from the camera;
    the classic one starts at a corner next to a black corner square, the sector-based
    one often at the opposite end (the board turned by 180 degrees). On a board of an odd
    and an even number of squares exactly one of the two orders has a dark square between
    corners (0, 0) and (1, 1); comparing the mean grey of the inner squares of the two
    colours picks it.
    """
    grid = corners.reshape(board.rows, board.cols, 2)
    quad = np.array([grid[0, 0], grid[0, -1], grid[-1, -1], grid[-1, 0]])
    if _shoelace(quad) < 0:
        # a mirrored order (z towards the camera): not what OpenCV reports, but be sure
        grid = grid[::-1]
    ideal = np.mgrid[0 : board.cols, 0 : board.rows].T.reshape(-1, 2).astype(np.float64)
    to_image, _ = cv2.findHomography(ideal, grid.reshape(-1, 2), 0)
    if to_image is None:
        return grid.reshape(-1, 2)
    # sample 3x3 points in the middle of every inner square, by colour parity
    offsets = np.array([(a, b) for a in (0.35, 0.5, 0.65) for b in (0.35, 0.5, 0.65)])
    squares = np.mgrid[0 : board.cols - 1, 0 : board.rows - 1].T.reshape(-1, 2)
    samples = (squares[:, None, :] + offsets[None, :, :]).reshape(-1, 2)
    parity = np.repeat(squares.sum(axis=1) % 2, len(offsets))
    pixels = cv2.perspectiveTransform(samples.reshape(-1, 1, 2), to_image).reshape(-1, 2)
    h, w = gray.shape
    xs = np.clip(np.rint(pixels[:, 0]).astype(int), 0, w - 1)
    ys = np.clip(np.rint(pixels[:, 1]).astype(int), 0, h - 1)
    values = gray[ys, xs].astype(np.float64)
    even, odd = values[parity == 0].mean(), values[parity == 1].mean()
    ordered = grid.reshape(-1, 2)
    return ordered if even <= odd else ordered[::-1].copy()


def _corner_spacing(corners: FloatArray, board: BoardSpec) -> float:
    """Median distance (px) between neighbouring corners along the rows and columns."""
    grid = corners.reshape(board.rows, board.cols, 2)
    spacing = np.concatenate(
        [
            np.linalg.norm(np.diff(grid, axis=1), axis=2).ravel(),
            np.linalg.norm(np.diff(grid, axis=0), axis=2).ravel(),
        ]
    )
    return float(np.median(spacing))


def subpix_window(corners: FloatArray, board: BoardSpec) -> int:
    """Pick the cornerSubPix half-window (px): half the median corner spacing, 2 to 11."""
    share = SUBPIX_WINDOW_SHARE * _corner_spacing(corners, board)
    return int(np.clip(np.floor(share), 2, SUBPIX_WINDOW_MAX))


def find_board(
    image: npt.NDArray[np.uint8],
    board: BoardSpec,
    detector: str = "auto",
    *,
    window: int | None = None,
) -> tuple[FloatArray | None, str]:
    """Find the chessboard's inner corners in one image.

    ``classic`` is findChessboardCorners (as OpenCV's calibration sample runs it, then
    without histogram equalisation), ``sb`` the sector-based findChessboardCornersSB,
    ``auto`` classic first and ``sb`` where classic finds no board. The corners found are
    refined by cornerSubPix in every case.

    Args:
        image: BGR ``uint8 (h, w, 3)`` or grey ``uint8 (h, w)``.
        board: the board to look for.
        detector: ``auto``, ``classic`` or ``sb``.
        window: cornerSubPix half-window (px); ``None`` picks
            it by :func:`subpix_window` (11, as OpenCV's sample, unless the board's
            squares are small) and re-locates a board of small squares on an upsampled
            crop (:func:`_refine_small_board`).

    Returns:
        ``(corners, detector used)``; corners are pixels, ``float64 (n, 2)`` in board
        order (row by row, first inner corner first, see :func:`_canonical_order`), or
        ``None`` (and ``""``) when no board is found.

    """
    if detector not in DETECTORS:
        raise ValueError(f"detector must be one of {DETECTORS}, got {detector!r}")
    gray = _gray(image)
    pattern = (board.cols, board.rows)
    found, corners, used = False, None, ""
    attempts = [("classic", flags) for flags in _CLASSIC_FLAGS if detector != "sb"]
    attempts += [("sb", flags) for flags in _SB_FLAGS if detector != "classic"]
    for name, flags in attempts:
        find = cv2.findChessboardCorners if name == "classic" else cv2.findChessboardCornersSB
        found, corners = find(gray, pattern, flags=flags)
        if found:
            used = name
            break
    if not found or corners is None:
        return None, ""
    points = _canonical_order(corners.reshape(-1, 2).astype(np.float64), board, gray)
    # cornerSubPix refines the sector-based corners too (on 8 px squares it halves
    # their error against the rendered truth)
    win = window or subpix_window(points, board)
    refined = cv2.cornerSubPix(
        gray, points.astype(np.float32).reshape(-1, 1, 2), (win, win), (-1, -1), _SUBPIX_CRITERIA
    )
    points = np.asarray(refined, np.float64).reshape(-1, 2)
    if window is None:
        points = _refine_small_board(gray, points, board)
    return points, used


def _refine_small_board(
    gray: npt.NDArray[np.uint8], corners: FloatArray, board: BoardSpec
) -> FloatArray:
    """Re-locate the corners of a board of small squares on an upsampled crop.

    Below ``SMALL_SQUARE_PX`` of corner spacing cornerSubPix's window holds too few
    pixels of each edge (a board lying on a counter a metre away: 7 to 12 px squares);
    the sector-based detector with ``CALIB_CB_ACCURACY`` on the board's crop, upsampled
    ``SMALL_UPSAMPLE`` times (bicubic), about halves the error against rendered truth.
    Its corners replace the given ones only where they match them one to one (each within
    a third of the spacing); otherwise the given corners are returned unchanged.

    Args:
        gray: the image, ``uint8 (h, w)``.
        corners: cornerSubPix-refined corners in board order, ``float64 (n, 2)`` px.
        board: the board.

    Returns:
        ``float64 (n, 2)`` px, in the order of ``corners``.

    """
    spacing = _corner_spacing(corners, board)
    if spacing >= SMALL_SQUARE_PX:
        return corners
    h, w = gray.shape
    pad = 2.5 * spacing + 4
    x0, y0 = (max(int(v), 0) for v in np.floor(corners.min(axis=0) - pad))
    x1 = min(int(np.ceil(corners[:, 0].max() + pad)), w - 1)
    y1 = min(int(np.ceil(corners[:, 1].max() + pad)), h - 1)
    f = SMALL_UPSAMPLE
    crop = cv2.resize(
        gray[y0 : y1 + 1, x0 : x1 + 1], None, fx=f, fy=f, interpolation=cv2.INTER_CUBIC
    )
    found, fine = cv2.findChessboardCornersSB(
        crop, (board.cols, board.rows), flags=cv2.CALIB_CB_ACCURACY
    )
    if not found or fine is None:
        return corners
    # pixel centre i of the crop is centre f*i + (f-1)/2 of the upsampled image
    fine = (np.asarray(fine, np.float64).reshape(-1, 2) - (f - 1) / 2) / f + [x0, y0]
    distance = np.linalg.norm(corners[:, None, :] - fine[None, :, :], axis=2)
    nearest = distance.argmin(axis=1)
    if len(set(nearest.tolist())) != len(corners) or distance.min(axis=1).max() > spacing / 3:
        return corners
    return fine[nearest]


@dataclass(frozen=True, slots=True)
class View:
    """One image the board was looked for in.

    Attributes:
        name: where it came from (a file, or ``video.mp4#120`` for frame 120 of a video).
        size: ``(width, height)`` in pixels.
        corners: inner corners in pixels, ``float64 (n, 2)`` in board order, or ``None``
            when no board was found.
        detector: ``classic`` or ``sb`` (``""`` when no board was found).

    """

    name: str
    size: tuple[int, int]
    corners: FloatArray | None
    detector: str = ""


def _read_image(path: Path) -> npt.NDArray[np.uint8]:
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise SourceError(f"{path}: OpenCV cannot read this image")
    return np.asarray(image, np.uint8)


def collect_views(
    paths: Sequence[Path | str],
    board: BoardSpec,
    *,
    every: int = 10,
    detector: str = "auto",
    window: int | None = None,
    exclude: Sequence[Path | str] = (),
    progress: Callable[[str], None] | None = None,
) -> list[View]:
    """Look for the board in images, folders of images, videos or recordings.

    A folder of images (or a single image) gives one view per image; a video, an MCAP
    or a bag gives every ``every``-th frame as a view (read through
    :func:`kitchenact_cli.sources.open_source`, one frame at a time).

    Args:
        paths: image files, folders of images, or recordings.
        board: the board to look for.
        every: take every n-th frame of a recording.
        detector: see :func:`find_board`.
        window: see :func:`find_board`.
        exclude: image files to skip, given or inside folders (the table image).
        progress: called with each view's name after it was looked at.

    Raises:
        SourceError: a path is missing or unreadable.

    """
    if every < 1:
        raise ValueError(f"every must be >= 1, got {every}")
    views: list[View] = []

    def look(name: str, image: npt.NDArray[np.uint8]) -> None:
        corners, used = find_board(image, board, detector, window=window)
        views.append(View(name, (image.shape[1], image.shape[0]), corners, used))
        if progress is not None:
            progress(name)

    skip = {Path(p).resolve() for p in exclude}
    for item in map(Path, paths):
        if not item.exists():
            raise SourceError(f"{item}: no such file or folder")
        if item.is_file() and item.suffix.lower() in IMAGE_SUFFIXES:
            if item.resolve() not in skip:
                look(str(item), _read_image(item))
        elif item.is_dir() and not (item / "metadata.yaml").is_file():
            files = [f for f in image_files(item) if f.resolve() not in skip]
            if not files:
                raise SourceError(f"{item}: no images ({', '.join(IMAGE_SUFFIXES)}) in this folder")
            for file in files:
                look(str(file), _read_image(file))
        else:
            source = open_source(item)
            for frame in source.frames():
                if frame.index % every == 0:
                    look(f"{item}#{frame.index}", frame.bgr)
    return views


# --------------------------------------------------------------------------- intrinsics


@dataclass(frozen=True, slots=True)
class IntrinsicsFit:
    """What calibrateCamera made of the views.

    Attributes:
        K: camera matrix, ``float64 (3, 3)``, pixels.
        dist: plumb-bob distortion ``(k1, k2, p1, p2, k3)``, ``float64 (5,)``.
        size: ``(width, height)`` of the views (px).
        rms: RMS reprojection error over all corners (px), as calibrateCamera returns it.
        per_view: RMS reprojection error of each used view (px), ``float64 (m,)``.
        used: names of the views used, in the order of ``per_view``.
        no_board: names of the views where no board was found.
        outliers: names of used views whose error is an outlier (see ``OUTLIER_FACTOR``).
        dropped: names of outlier views left out of this fit (``drop_outliers``).
        flags: the calibrateCamera flags.
        board: the board.
        detectors: detector that found the board in each used view.
        coverage: share of the image inside the outline of some used view's corners;
            where no view reached, the lens model is extrapolated.

    """

    K: FloatArray
    dist: FloatArray
    size: tuple[int, int]
    rms: float
    per_view: FloatArray
    used: tuple[str, ...]
    no_board: tuple[str, ...]
    outliers: tuple[str, ...]
    dropped: tuple[str, ...]
    flags: int
    board: BoardSpec
    detectors: tuple[str, ...] = ()
    coverage: float = 0.0

    def summary(self) -> dict[str, Any]:
        """Build the ``calibration:`` section of the calibration file (plain YAML data)."""
        names = [name for bit, name in _FLAG_NAMES.items() if self.flags & bit]
        return {
            "rms": float(self.rms),
            "per_view": [
                {"view": name, "error": float(e), "detector": d}
                for name, e, d in zip(
                    self.used,
                    self.per_view,
                    self.detectors or [""] * len(self.used),
                    strict=True,
                )
            ],
            "flags": int(self.flags),
            "flag_names": names,
            "board": self.board.text,
            "square_mm": float(self.board.square_mm),
            "views_used": len(self.used),
            "coverage": round(float(self.coverage), 4),
            "views_rejected": [
                *({"view": n, "reason": "no board found"} for n in self.no_board),
                *({"view": n, "reason": "outlier, dropped"} for n in self.dropped),
            ],
            "outliers": list(self.outliers),
        }


def image_coverage(views: Sequence[View], size: tuple[int, int]) -> float:
    """Measure the share of the image inside the convex outline of some view's corners."""
    w, h = size
    scale = 4  # a quarter-resolution mask is plenty for a share
    mask = np.zeros((max(h // scale, 1), max(w // scale, 1)), np.uint8)
    for view in views:
        if view.corners is not None:
            hull = cv2.convexHull(np.asarray(view.corners / scale, np.float32))
            cv2.fillConvexPoly(mask, np.rint(hull).astype(np.int32), 1)
    return float(mask.mean())


def _outliers(errors: FloatArray) -> npt.NDArray[np.bool_]:
    median = float(np.median(errors))
    return errors > max(OUTLIER_FACTOR * median, OUTLIER_MIN_PX)


def calibrate_intrinsics(
    views: Sequence[View],
    board: BoardSpec,
    *,
    fix_aspect: bool = False,
    drop_outliers: bool = False,
) -> IntrinsicsFit:
    """Intrinsics and distortion from the views with a board (cv2.calibrateCamera).

    Args:
        views: every view looked at, with or without a board.
        board: the board in them.
        fix_aspect: keep fx = fy (``CALIB_FIX_ASPECT_RATIO`` with aspect ratio 1).
        drop_outliers: calibrate again without the outlier views.

    Raises:
        CalibrationError: no board in any view, fewer than ``MIN_VIEWS`` views with a
            board, or views of different sizes.

    """
    if not views:
        raise CalibrationError("no calibration images given")
    sizes = {v.size for v in views}
    if len(sizes) > 1:
        first = views[0]
        other = next(v for v in views if v.size != first.size)
        raise CalibrationError(
            f"images of different sizes: {first.name} is {first.size[0]}x{first.size[1]}, "
            f"{other.name} is {other.size[0]}x{other.size[1]}; calibrate one camera "
            "resolution at a time"
        )
    size = views[0].size
    found = [v for v in views if v.corners is not None]
    no_board = tuple(v.name for v in views if v.corners is None)
    if not found:
        raise CalibrationError(
            f"no {board.text} chessboard found in any of the {len(views)} images; "
            "check --board (inner corners, e.g. 9x6 for a board of 10x7 squares)"
        )
    if len(found) < MIN_VIEWS:
        raise CalibrationError(
            f"a {board.text} board was found in only {len(found)} of {len(views)} images; "
            f"calibration needs at least {MIN_VIEWS} views at different angles"
        )
    flags = cv2.CALIB_FIX_ASPECT_RATIO if fix_aspect else 0

    def run(selected: list[View]) -> tuple[float, FloatArray, FloatArray, FloatArray]:
        objects = [board.object_points()] * len(selected)
        images = [v.corners.astype(np.float32).reshape(-1, 1, 2) for v in selected]  # type: ignore[union-attr]
        # with CALIB_FIX_ASPECT_RATIO only the ratio fx/fy of this guess is used (1)
        guess = np.eye(3)
        rms, K, dist, _r, _t, _si, _se, per_view = cv2.calibrateCameraExtended(
            objects, images, size, guess, np.zeros(5), flags=flags
        )
        return (
            float(rms),
            np.asarray(K, np.float64),
            np.asarray(dist, np.float64).reshape(-1)[:5],
            np.asarray(per_view, np.float64).reshape(-1),
        )

    try:
        rms, K, dist, per_view = run(found)
    except cv2.error as exc:
        raise CalibrationError(
            f"calibrateCamera failed on {len(found)} views ({exc.err}); "
            "use more views with the board tilted at different angles"
        ) from exc
    outlier_mask = _outliers(per_view)
    outliers = tuple(v.name for v, bad in zip(found, outlier_mask, strict=True) if bad)
    dropped: tuple[str, ...] = ()
    used = found
    if drop_outliers and outliers and len(found) - len(outliers) >= MIN_VIEWS:
        used = [v for v, bad in zip(found, outlier_mask, strict=True) if not bad]
        dropped = outliers
        rms, K, dist, per_view = run(used)
    _check_intrinsics(K, dist, "calibrateCamera")
    return IntrinsicsFit(
        K=K,
        dist=dist,
        size=size,
        rms=rms,
        per_view=per_view,
        used=tuple(v.name for v in used),
        no_board=no_board,
        outliers=outliers,
        dropped=dropped,
        flags=flags,
        board=board,
        detectors=tuple(v.detector for v in used),
        coverage=image_coverage(used, size),
    )


def _check_intrinsics(K: FloatArray, dist: FloatArray, where: str) -> None:
    if not (np.all(np.isfinite(K)) and np.all(np.isfinite(dist))):
        raise CalibrationError(f"{where}: the camera matrix or distortion is not finite")
    if not (K[0, 0] > 0 and K[1, 1] > 0) or abs(K[2, 2] - 1) > 1e-9 or np.any(K[2, :2] != 0):
        raise CalibrationError(
            f"{where}: not a camera matrix (fx, fy must be > 0, last row 0 0 1): {K.tolist()}"
        )


# --------------------------------------------------------------------------- planes


def _rotation(rvec: FloatArray) -> FloatArray:
    R, _ = cv2.Rodrigues(np.asarray(rvec, np.float64).reshape(3))
    return np.asarray(R, np.float64)


def _normalise_homography(H: npt.ArrayLike, reference_px: FloatArray, where: str) -> FloatArray:
    """Scale H so that w = 1 at ``reference_px`` (a pixel seeing the counter)."""
    H = np.asarray(H, np.float64)
    if not np.all(np.isfinite(H)):
        raise CalibrationError(f"{where}: the homography is not finite")
    w = float(H[2] @ np.array([reference_px[0], reference_px[1], 1.0]))
    singular = np.linalg.svd(H / np.abs(H).max(), compute_uv=False)
    if abs(w) < 1e-12 or singular[-1] < 1e-10 * singular[0]:
        raise CalibrationError(
            f"{where}: the homography is degenerate (singular); the points or the board "
            "view do not span the counter plane"
        )
    return H / w


def homography_from_pose(K: FloatArray, rvec: FloatArray, tvec: FloatArray) -> FloatArray:
    """Homography from undistorted pixels to the board plane (mm), ``float64 (3, 3)``.

    A board point (X, Y, 0) projects to the undistorted pixel ``K [r1 r2 t] (X, Y, 1)``;
    the inverse of that matrix maps pixels back to the plane. Scaled so that w = 1 at the
    pixel of the board origin.
    """
    R = _rotation(rvec)
    forward = K @ np.column_stack([R[:, 0], R[:, 1], np.asarray(tvec, np.float64).reshape(3)])
    try:
        H = np.linalg.inv(forward)
    except np.linalg.LinAlgError as exc:
        raise CalibrationError(
            "the board pose gives a singular homography: the camera looks along the counter"
        ) from exc
    origin = forward @ np.array([0.0, 0.0, 1.0])
    return _normalise_homography(H, origin[:2] / origin[2], "board pose")


@dataclass(frozen=True, slots=True)
class TableFit:
    """The counter plane: from a board lying on it, or from pixel/mm pairs.

    Attributes:
        source: ``board`` or ``points``.
        rvec, tvec: board (counter) frame -> camera frame: Rodrigues vector ``(3,)`` and
            translation ``(3,)`` in mm, as solvePnP returns them.
        homography: undistorted pixels -> board plane (mm), ``float64 (3, 3)``.
        rms_px: RMS reprojection error of the pose (px).
        residuals_mm: per point, distance (mm) between the known position and the pixel
            mapped through the homography, ``float64 (n,)``.
        inliers: per point, whether RANSAC kept it (all True for a board), ``bool (n,)``.
        corners: the board corners (px, ``(n, 2)``) for a board (of all table images,
            one after the other), else the given pixels.
        boards: number of table images the plane was fitted to (0 for points).

    """

    source: str
    rvec: FloatArray
    tvec: FloatArray
    homography: FloatArray
    rms_px: float
    residuals_mm: FloatArray
    inliers: npt.NDArray[np.bool_]
    corners: FloatArray
    boards: int = 0

    @property
    def rms_mm(self) -> float:
        """RMS of the inlier residuals (mm)."""
        r = self.residuals_mm[self.inliers]
        return float(np.sqrt(np.mean(r**2))) if len(r) else float("nan")

    def summary(self) -> dict[str, Any]:
        """Extra keys of the ``table:`` section (plain YAML data)."""
        return {
            "source": self.source,
            "rms": float(self.rms_px),
            "rms_mm": self.rms_mm,
            "max_mm": float(self.residuals_mm.max()),
            "points": int(len(self.residuals_mm)),
            "inliers": int(self.inliers.sum()),
            **({"boards": self.boards} if self.boards else {}),
        }


def _undistort(points_px: FloatArray, K: FloatArray, dist: FloatArray) -> FloatArray:
    if len(points_px) == 0:
        return np.zeros((0, 2))
    src = np.ascontiguousarray(points_px, np.float64).reshape(-1, 1, 2)
    out = cv2.undistortPoints(src, K, dist, P=K, criteria=_UNDISTORT_CRITERIA)
    return np.asarray(out, np.float64).reshape(-1, 2)


def _apply_h(H: npt.ArrayLike, points: FloatArray) -> tuple[FloatArray, FloatArray]:
    H = np.asarray(H, np.float64)
    homog = np.asarray(points, np.float64).reshape(-1, 2) @ H[:, :2].T + H[:, 2]
    return homog[:, :2] / homog[:, 2:3], homog[:, 2]


def board_pose(
    corners: FloatArray, board: BoardSpec, K: FloatArray, dist: FloatArray
) -> tuple[FloatArray, FloatArray, float]:
    """Pose of the board from its corners (solvePnP IPPE, refined by Levenberg-Marquardt).

    Returns:
        ``(rvec (3,), tvec (3,) mm, rms reprojection error px)``.

    """
    objects = board.object_points().astype(np.float64)
    image = corners.reshape(-1, 1, 2).astype(np.float64)
    ok, rvec, tvec = cv2.solvePnP(objects, image, K, dist, flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        raise CalibrationError("solvePnP found no pose for the table board")
    rvec, tvec = cv2.solvePnPRefineLM(objects, image, K, dist, rvec, tvec)
    projected, _ = cv2.projectPoints(objects, rvec, tvec, K, dist)
    rms = float(np.sqrt(np.mean(np.sum((projected.reshape(-1, 2) - corners) ** 2, axis=1))))
    return np.asarray(rvec, np.float64).reshape(3), np.asarray(tvec, np.float64).reshape(3), rms


#: an extra table board whose pose leaves the first board's plane by more than this
#: (mm along the normal, or degrees of tilt) is not lying on the same counter
TABLE_PLANE_MM = 15.0
TABLE_PLANE_DEG = 3.0


def _in_plane(
    rvec0: FloatArray, tvec0: FloatArray, rvec: FloatArray, tvec: FloatArray
) -> tuple[FloatArray, float, float]:
    """Pose of a board relative to the first one: ``(x, y, yaw)`` and its out-of-plane part.

    Returns:
        ``(array([x mm, y mm, yaw rad]), distance along the normal mm, tilt degrees)``.

    """
    R0, R = _rotation(rvec0), _rotation(rvec)
    R_rel = R0.T @ R
    t_rel = R0.T @ (np.asarray(tvec, np.float64) - np.asarray(tvec0, np.float64))
    tilt = math.degrees(math.acos(float(np.clip(R_rel[2, 2], -1.0, 1.0))))
    yaw = math.atan2(R_rel[1, 0], R_rel[0, 0])
    return np.array([t_rel[0], t_rel[1], yaw]), float(t_rel[2]), tilt


def _placed(board: BoardSpec, xy_yaw: FloatArray) -> FloatArray:
    """The board's corners turned by yaw and moved by (x, y) in the plane, ``(n, 3)`` mm."""
    x, y, yaw = xy_yaw
    c, s = math.cos(yaw), math.sin(yaw)
    obj = board.object_points().astype(np.float64)
    out = np.zeros_like(obj)
    out[:, 0] = c * obj[:, 0] - s * obj[:, 1] + x
    out[:, 1] = s * obj[:, 0] + c * obj[:, 1] + y
    return out


def fit_table(
    corners: FloatArray | Sequence[FloatArray],
    board: BoardSpec,
    K: FloatArray,
    dist: FloatArray,
    *,
    names: Sequence[str] | None = None,
) -> TableFit:
    """Find the counter plane from a board lying flat on it, in one or more table images.

    With one image the plane is the board's pose (:func:`board_pose`). The board covers
    only a small part of a counter seen from a metre away, so a tenth of a pixel of
    corner noise tilts the plane enough to move far counter points by several mm; every
    further image of the board lying elsewhere on the same counter constrains the tilt
    over a wider base. All boards are then fitted at once (Levenberg-Marquardt over the
    reprojection error of all corners): the pose of the first board, which keeps
    defining the counter frame, and for each other board its position and turn in that
    plane.

    Args:
        corners: the board corners (px, ``(n, 2)``) of the first table image, or a list
            of them, one per table image (the first defines the counter frame).
        board: the board.
        K: camera matrix ``(3, 3)``.
        dist: distortion ``(5,)``.
        names: the table images, for error messages.

    Raises:
        CalibrationError: a board's pose cannot be found, or a board is not lying on the
            plane of the first one.

    """
    sets = (
        [np.asarray(corners, np.float64).reshape(-1, 2)]
        if isinstance(corners, np.ndarray)
        else [np.asarray(c, np.float64).reshape(-1, 2) for c in corners]
    )
    if not sets:
        raise ValueError("fit_table needs the corners of at least one board")
    labels = (
        list(names) if names is not None else [f"table board {i + 1}" for i in range(len(sets))]
    )
    rvec, tvec, rms = board_pose(sets[0], board, K, dist)
    placements = [np.zeros(3)]
    kept = [sets[0]]
    for label, found in zip(labels[1:], sets[1:], strict=True):
        r, t, _ = board_pose(found, board, K, dist)
        xy_yaw, off_mm, tilt = _in_plane(rvec, tvec, r, t)
        if abs(off_mm) > TABLE_PLANE_MM:
            raise CalibrationError(
                f"{label}: the board is {off_mm:.0f} mm off and {tilt:.1f} degrees tilted "
                f"from the plane of the first table board ({labels[0]}); every --table "
                "image must show the board lying flat on the same counter"
            )
        if tilt > TABLE_PLANE_DEG:
            # on the counter yet tilted: its own pose is wrong (a board in an image corner
            # the lens model fits worst), not the board; the others make the plane
            log.warning(
                "%s: the board's pose is %.1f degrees off the plane of %s though it lies on "
                "it (%.0f mm); left out of the counter plane (the lens model may fit that "
                "part of the image poorly)", label, tilt, labels[0], off_mm,
            )
            continue
        placements.append(xy_yaw)
        kept.append(found)
    sets = kept
    if len(sets) > 1:
        rvec, tvec, placements, rms = _refine_plane(sets, board, K, dist, rvec, tvec, placements)
    H = homography_from_pose(K, rvec, tvec)
    residuals = []
    for found, xy_yaw in zip(sets, placements, strict=True):
        mm, _ = _apply_h(H, _undistort(found, K, dist))
        residuals.append(np.linalg.norm(mm - _placed(board, xy_yaw)[:, :2], axis=1))
    all_corners = np.concatenate(sets)
    return TableFit(
        source="board",
        rvec=rvec,
        tvec=tvec,
        homography=H,
        rms_px=rms,
        residuals_mm=np.concatenate(residuals),
        inliers=np.ones(len(all_corners), bool),
        corners=all_corners,
        boards=len(sets),
    )


def _refine_plane(
    sets: list[FloatArray],
    board: BoardSpec,
    K: FloatArray,
    dist: FloatArray,
    rvec: FloatArray,
    tvec: FloatArray,
    placements: list[FloatArray],
) -> tuple[FloatArray, FloatArray, list[FloatArray], float]:
    """Fit the plane pose and the boards' in-plane placements to all corners at once."""
    from scipy.optimize import least_squares  # scipy is slow to import; only needed here

    observed = np.concatenate(sets).reshape(-1)

    def unpack(p: FloatArray) -> tuple[FloatArray, FloatArray, list[FloatArray]]:
        rest = p[6:].reshape(-1, 3)
        return p[:3], p[3:6], [np.zeros(3), *rest]

    def residual(p: FloatArray) -> FloatArray:
        r, t, placed = unpack(p)
        points = np.concatenate([_placed(board, q) for q in placed])
        projected, _ = cv2.projectPoints(points, r, t, K, dist)
        return np.asarray(projected, np.float64).reshape(-1) - observed

    start = np.concatenate([rvec, tvec, *placements[1:]])
    result = least_squares(residual, start, method="lm", xtol=1e-12, ftol=1e-12)
    r, t, placed = unpack(result.x)
    rms = float(np.sqrt(np.mean(result.fun.reshape(-1, 2) ** 2) * 2))
    return r, t, placed, rms


def _check_spread(points: FloatArray, what: str, where: str) -> None:
    centred = points - points.mean(axis=0)
    singular = np.linalg.svd(centred, compute_uv=False)
    if singular[0] == 0 or singular[1] < 1e-3 * singular[0]:
        raise CalibrationError(
            f"{where}: the {what} are collinear (or all the same); a homography needs four "
            "or more points spread over the counter, no three on one line"
        )


def fit_points(
    pixels_px: FloatArray,
    counter_mm: FloatArray,
    K: FloatArray,
    dist: FloatArray,
    *,
    ransac_mm: float = 5.0,
    where: str = "points",
) -> TableFit:
    """Find the counter plane from four or more pixel/mm pairs (findHomography, RANSAC).

    Args:
        pixels_px: raw image pixels of the points, ``(n, 2)``.
        counter_mm: the same points on the counter (mm), ``(n, 2)``.
        K: camera matrix ``(3, 3)``, to undistort the pixels.
        dist: distortion ``(5,)``.
        ransac_mm: RANSAC's inlier threshold (mm on the counter).
        where: how to name the points in error messages (the file).

    Raises:
        CalibrationError: fewer than 4 points, non-finite values, collinear points, or a
            degenerate homography.

    """
    pixels_px = np.asarray(pixels_px, np.float64).reshape(-1, 2)
    counter_mm = np.asarray(counter_mm, np.float64).reshape(-1, 2)
    if len(pixels_px) != len(counter_mm):
        raise ValueError("pixels_px and counter_mm must have the same length")
    if len(pixels_px) < 4:
        raise CalibrationError(
            f"{where}: {len(pixels_px)} point(s) given; a homography needs at least 4"
        )
    if not (np.all(np.isfinite(pixels_px)) and np.all(np.isfinite(counter_mm))):
        raise CalibrationError(f"{where}: a point has a non-finite (NaN or inf) coordinate")
    _check_spread(pixels_px, "pixels", where)
    _check_spread(counter_mm, "counter positions", where)
    undistorted = _undistort(pixels_px, K, dist)
    H, mask = cv2.findHomography(undistorted, counter_mm, cv2.RANSAC, ransac_mm)
    if H is None:
        raise CalibrationError(
            f"{where}: findHomography found no homography; check that pixel and mm "
            "coordinates belong to the same points"
        )
    inliers = mask.reshape(-1).astype(bool)
    _check_spread(counter_mm[inliers], "inlier points", where) if inliers.sum() >= 3 else None
    if inliers.sum() < 4:
        raise CalibrationError(f"{where}: only {inliers.sum()} points agree with one plane")
    H = _normalise_homography(H, undistorted[inliers].mean(axis=0), where)
    mapped, w = _apply_h(H, undistorted)
    if np.any(w[inliers] <= 0):
        raise CalibrationError(f"{where}: the homography puts points behind the camera")
    residuals = np.linalg.norm(mapped - counter_mm, axis=1)
    objects = np.column_stack([counter_mm[inliers], np.zeros(int(inliers.sum()))])
    ok, rvec, tvec = cv2.solvePnP(
        objects, pixels_px[inliers].reshape(-1, 1, 2), K, dist, flags=cv2.SOLVEPNP_IPPE
    )
    if not ok:
        raise CalibrationError(f"{where}: solvePnP found no camera pose for these points")
    rvec, tvec = cv2.solvePnPRefineLM(
        objects, pixels_px[inliers].reshape(-1, 1, 2), K, dist, rvec, tvec
    )
    projected, _ = cv2.projectPoints(objects, rvec, tvec, K, dist)
    rms = float(
        np.sqrt(np.mean(np.sum((projected.reshape(-1, 2) - pixels_px[inliers]) ** 2, axis=1)))
    )
    return TableFit(
        source="points",
        rvec=np.asarray(rvec, np.float64).reshape(3),
        tvec=np.asarray(tvec, np.float64).reshape(3),
        homography=H,
        rms_px=rms,
        residuals_mm=residuals,
        inliers=inliers,
        corners=pixels_px,
    )


def load_points(path: Path | str) -> tuple[FloatArray, FloatArray]:
    """Read pixel/mm pairs from YAML.

    Format (a top-level list is accepted too)::

        points:
          - {pixel: [412.5, 288.0], mm: [0, 0]}
          - {pixel: [530.1, 290.2], mm: [200, 0]}

    Returns:
        ``(pixels (n, 2) px, counter positions (n, 2) mm)``.

    Raises:
        CalibrationError: unreadable file, missing keys, non-numeric or non-finite values.

    """
    path = Path(path)
    data = _read_calibration_yaml(path)
    items = data.get("points") if isinstance(data, dict) else data
    if not isinstance(items, list):
        raise CalibrationError(
            f"{path}: expected a list under 'points:' of {{pixel: [u, v], mm: [x, y]}}"
        )
    pixels, mm = [], []
    for i, item in enumerate(items):
        if not isinstance(item, dict) or "pixel" not in item or "mm" not in item:
            raise CalibrationError(f"{path}: point {i} needs the keys 'pixel' and 'mm'")
        pair = []
        for key in ("pixel", "mm"):
            value = item[key]
            try:
                xy = np.asarray(value, dtype=np.float64)
            except (TypeError, ValueError):
                xy = np.zeros(0)
            if xy.shape != (2,):
                raise CalibrationError(f"{path}: point {i} {key}: expected [x, y], got {value!r}")
            if not np.all(np.isfinite(xy)):
                raise CalibrationError(f"{path}: point {i} {key} is not finite: {value!r}")
            pair.append(xy)
        pixels.append(pair[0])
        mm.append(pair[1])
    return np.array(pixels).reshape(-1, 2), np.array(mm).reshape(-1, 2)


# --------------------------------------------------------------------------- world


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


def _check_world(T: FloatArray, where: str) -> FloatArray:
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
    data = _read_calibration_yaml(path)
    value = data.get("world_transform") if isinstance(data, dict) else None
    if value is None:
        raise CalibrationError(f"{path}: no 'world_transform:' key")
    return _check_world(_matrix_value(value, 4, 4, f"{path}: world_transform"), str(path))


# --------------------------------------------------------------------------- camera


def _f64(array: Any, shape: tuple[int, ...]) -> FloatArray:
    out = np.array(array, dtype=np.float64, copy=True).reshape(shape)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, slots=True)
class CameraCalibration:
    """A calibrated camera looking at the counter: everything ``run`` needs.

    Attributes:
        K: camera matrix, ``float64 (3, 3)``, pixels.
        dist: plumb-bob distortion ``(k1, k2, p1, p2, k3)``, ``float64 (5,)``.
        size: image ``(width, height)`` in pixels.
        homography: undistorted pixels -> board plane (mm), ``float64 (3, 3)``, scaled so
            that w > 0 for pixels that see the counter; ``None`` without a table section.
        world_transform: board frame -> counter frame, ``float64 (4, 4)`` rigid, turning
            only about the plane normal (identity by default).
        rvec, tvec: board frame -> camera frame, ``(3,)`` Rodrigues vector and ``(3,)``
            translation in mm; ``None`` without a table section.
        camera_name: the ROS camera name.

    """

    K: FloatArray
    dist: FloatArray
    size: tuple[int, int]
    homography: FloatArray | None = None
    world_transform: FloatArray = field(default_factory=lambda: np.eye(4))
    rvec: FloatArray | None = None
    tvec: FloatArray | None = None
    camera_name: str = "camera"
    # derived once: a state maps a few points at a time, where building these matrices
    # again cost more than the mapping; _planar is the world transform restricted to the
    # plane (homogeneous 2-D)
    _planar: FloatArray = field(init=False, repr=False, compare=False)
    _planar_inverse: FloatArray = field(init=False, repr=False, compare=False)
    _pixels_to_counter_h: FloatArray | None = field(init=False, repr=False, compare=False)
    _K_inverse: FloatArray = field(init=False, repr=False, compare=False)
    _R: FloatArray | None = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # frozen dataclass: store read-only float64 copies so no caller can change them
        object.__setattr__(self, "K", _f64(self.K, (3, 3)))
        object.__setattr__(self, "dist", _f64(np.asarray(self.dist).reshape(-1)[:5], (5,)))
        object.__setattr__(self, "world_transform", _f64(self.world_transform, (4, 4)))
        object.__setattr__(self, "size", (int(self.size[0]), int(self.size[1])))
        if self.homography is not None:
            object.__setattr__(self, "homography", _f64(self.homography, (3, 3)))
        for name in ("rvec", "tvec"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _f64(getattr(self, name), (3,)))
        if (self.rvec is None) != (self.tvec is None):
            raise ValueError("rvec and tvec go together")
        T = self.world_transform
        planar = _f64([[T[0, 0], T[0, 1], T[0, 3]], [T[1, 0], T[1, 1], T[1, 3]],
                       [0.0, 0.0, 1.0]], (3, 3))
        derived = {
            "_planar": planar,
            "_planar_inverse": _f64(np.linalg.inv(planar), (3, 3)),
            # the board's homography and then the world transform, as one matrix: its w is
            # the homography's (the world transform's last row is 0, 0, 1)
            "_pixels_to_counter_h": (None if self.homography is None
                                     else _f64(planar @ self.homography, (3, 3))),
            "_K_inverse": _f64(np.linalg.inv(self.K), (3, 3)),
            "_R": None if self.rvec is None else _f64(_rotation(self.rvec), (3, 3)),
        }
        for name, value in derived.items():
            object.__setattr__(self, name, value)

    # -- planar mapping

    def _require_table(self) -> FloatArray:
        if self.homography is None:
            raise CalibrationError(
                "the calibration has no counter plane (table: section); run "
                "kitchenact calibrate with --table IMG or --points FILE"
            )
        return self.homography

    def undistort_pixels(self, points_px: npt.ArrayLike) -> FloatArray:
        """Raw pixels ``(n, 2)`` -> undistorted pixels ``(n, 2)`` (same K)."""
        return _undistort(_points(points_px), self.K, self.dist)

    def pixels_to_counter(self, points_px: npt.ArrayLike) -> FloatArray:
        """Raw image pixels ``(n, 2)`` -> counter positions ``(n, 2)`` in mm.

        Undistorts (cv2.undistortPoints with P=K, iterated to convergence), maps through
        the homography, then the world transform. A pixel whose ray does not meet the
        counter in front of the camera (above the horizon) gives a NaN row.

        Raises:
            CalibrationError: the calibration has no counter plane.
            ValueError: non-finite input.

        """
        self._require_table()
        to_counter = self._pixels_to_counter_h
        assert to_counter is not None  # set with the homography
        counter, w = _apply_h(to_counter, self.undistort_pixels(points_px))
        counter[w <= 0] = np.nan
        return counter

    def counter_to_pixels(self, points_mm: npt.ArrayLike) -> FloatArray:
        """Counter positions ``(n, 2)`` mm -> raw image pixels ``(n, 2)`` (distortion applied).

        A counter point behind the camera gives a NaN row.
        """
        H = self._require_table()
        board, _ = _apply_h(self._planar_inverse, _points(points_mm))
        if len(board) == 0:
            return np.zeros((0, 2))
        undistorted, w = _apply_h(np.linalg.inv(H), board)
        normalised = np.linalg.solve(
            self.K, np.column_stack([undistorted, np.ones(len(board))]).T
        ).T
        projected, _ = cv2.projectPoints(normalised, np.zeros(3), np.zeros(3), self.K, self.dist)
        pixels = np.asarray(projected, np.float64).reshape(-1, 2)
        pixels[w <= 0] = np.nan
        return pixels

    # -- 3-D

    def _require_pose(self) -> tuple[FloatArray, FloatArray]:
        if self.rvec is None or self.tvec is None:
            raise CalibrationError(
                "the calibration has no counter pose (table: rvec/tvec); run "
                "kitchenact calibrate with --table IMG or --points FILE"
            )
        assert self._R is not None  # set with rvec
        return self._R, self.tvec

    def rays(self, points_px: npt.ArrayLike) -> FloatArray:
        """Return the unit viewing rays ``(n, 3)`` (camera frame) of raw pixels ``(n, 2)``."""
        undistorted = self.undistort_pixels(points_px)
        K_inverse = self._K_inverse
        rays = undistorted @ K_inverse[:, :2].T + K_inverse[:, 2]
        return rays / np.sqrt(np.einsum("ij,ij->i", rays, rays))[:, None]

    def counter_to_camera(
        self, points_mm: npt.ArrayLike, height_mm: npt.ArrayLike = 0.0
    ) -> FloatArray:
        """Counter positions ``(n, 2)`` mm (and heights above it) -> camera frame ``(n, 3)`` m.

        Args:
            points_mm: x, y in the counter frame (mm), ``(n, 2)``.
            height_mm: height above the counter, towards the camera (mm), scalar or ``(n,)``.

        """
        R, t = self._require_pose()
        xy = _apply_h(self._planar_inverse, _points(points_mm))[0]
        # the board's z points into the counter: a height above it is -z
        heights = np.broadcast_to(np.asarray(height_mm, np.float64), len(xy))
        board = np.column_stack([xy, -heights])
        return (board @ R.T + t) / 1000.0

    def camera_to_counter(self, points_m: npt.ArrayLike) -> FloatArray:
        """Camera-frame points ``(n, 3)`` m -> ``(n, 3)``: counter x, y (mm) and height (mm).

        The height is above the counter plane, positive towards the camera.
        """
        R, t = self._require_pose()
        xyz = np.asarray(points_m, np.float64).reshape(-1, 3) * 1000.0
        if not np.all(np.isfinite(xyz)):
            raise ValueError("camera_to_counter: non-finite input")
        board = (xyz - t) @ R
        xy = _apply_h(self._planar, board[:, :2])[0]
        return np.column_stack([xy, -board[:, 2]])

    def pixels_to_camera(self, points_px: npt.ArrayLike) -> FloatArray:
        """Raw pixels ``(n, 2)`` -> the counter point they see, camera frame ``(n, 3)`` m."""
        R, t = self._require_pose()
        rays = self.rays(points_px)
        normal = R[:, 2]
        # the plane is {X : normal . X = normal . t}; intersect each ray with it
        depth = float(normal @ t) / (rays @ normal)
        depth[depth <= 0] = np.nan
        return rays * depth[:, None] / 1000.0


def _points(points: npt.ArrayLike) -> FloatArray:
    array = np.asarray(points, np.float64)
    if array.size == 0:
        return np.zeros((0, 2))
    array = array.reshape(-1, 2)
    if not np.all(np.isfinite(array)):
        raise ValueError("points must be finite")
    return array


# --------------------------------------------------------------------------- file


def _read_calibration_yaml(path: Path) -> Any:
    return read_yaml(path, "calibration", CalibrationError)


def _matrix_value(value: Any, rows: int, cols: int, where: str) -> FloatArray:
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


def load_calibration(path: Path | str) -> CameraCalibration:
    """Read a calibration file (ROS camera_info YAML with an optional ``table:``).

    Raises:
        CalibrationError: the file is missing or not YAML, a required key is missing, a
            matrix has the wrong shape or non-finite values, the distortion model is not
            plumb_bob, or the homography is singular.

    """
    path = Path(path)
    data = _read_calibration_yaml(path)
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
    K = _matrix_value(data["camera_matrix"], 3, 3, f"{path}: camera_matrix")
    _check_intrinsics(K, np.zeros(5), f"{path}: camera_matrix")
    raw_dist = data["distortion_coefficients"]
    n = raw_dist.get("cols", 5) if isinstance(raw_dist, dict) else len(raw_dist or [])
    dist = _matrix_value(raw_dist, 1, n, f"{path}: distortion_coefficients").reshape(-1)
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
        H = _matrix_value(table["homography"], 3, 3, f"{where}.homography")
        # scale-free check: a (near) singular matrix maps the plane to a line
        singular = np.linalg.svd(H / np.abs(H).max(), compute_uv=False)
        if singular[-1] < 1e-10 * singular[0]:
            raise CalibrationError(
                f"{where}.homography is singular (maps the counter to a line); "
                "re-run kitchenact calibrate --table IMG"
            )
        if "world_transform" in table:
            world = _check_world(
                _matrix_value(table["world_transform"], 4, 4, f"{where}.world_transform"),
                f"{where}.world_transform",
            )
        if ("rvec" in table) != ("tvec" in table):
            raise CalibrationError(f"{where}: rvec and tvec go together")
        if "rvec" in table:
            rvec = _matrix_value(table["rvec"], 3, 1, f"{where}.rvec").reshape(3)
            tvec = _matrix_value(table["tvec"], 3, 1, f"{where}.tvec").reshape(3)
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
    data = _read_calibration_yaml(Path(path))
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


# --------------------------------------------------------------------------- preview


def visible_counter_box(camera: CameraCalibration, limit_mm: float = 3000.0) -> FloatArray:
    """Bounding box ``(x0, y0, x1, y1)`` (counter mm) of what the image sees of the counter.

    The image border is mapped to the counter; rays above the horizon are left out and
    the box is clipped to ``limit_mm`` around the origin.
    """
    w, h = camera.size
    t = np.linspace(0.0, 1.0, 41)
    border = np.concatenate(
        [
            np.column_stack([t * (w - 1), np.zeros_like(t)]),
            np.column_stack([t * (w - 1), np.full_like(t, h - 1)]),
            np.column_stack([np.zeros_like(t), t * (h - 1)]),
            np.column_stack([np.full_like(t, w - 1), t * (h - 1)]),
        ]
    )
    mm = camera.pixels_to_counter(border)
    mm = mm[np.all(np.isfinite(mm), axis=1)]
    if len(mm) == 0:
        raise CalibrationError("the image sees no part of the counter plane")
    mm = np.clip(mm, -limit_mm, limit_mm)
    return np.array([*mm.min(axis=0), *mm.max(axis=0)])


_NICE_STEPS_MM = (5.0, 10.0, 20.0, 25.0, 50.0, 100.0, 200.0, 250.0, 500.0, 1000.0)


def draw_preview(
    image: npt.NDArray[np.uint8],
    camera: CameraCalibration,
    *,
    step_mm: float | None = None,
    corners: FloatArray | None = None,
) -> npt.NDArray[np.uint8]:
    """Draw the counter's mm grid and axes, projected through the calibration, on an image.

    Grid lines every ``step_mm`` (by default a round step giving at most 30 lines over
    the visible counter), every fifth one brighter with its counter coordinates written at
    the crossings; the x axis red, the y axis green, from the origin. Lines are sampled
    densely so that they bend with the lens distortion as the real counter edges do.
    Detected board corners (``(n, 2)`` px) are drawn as small circles.

    Returns:
        A BGR ``uint8 (h, w, 3)`` copy of ``image``.

    """
    canvas = image.copy() if image.ndim == 3 else cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    x0, y0, x1, y1 = visible_counter_box(camera)
    if step_mm is None:
        extent = max(x1 - x0, y1 - y0)
        step_mm = next((s for s in _NICE_STEPS_MM if extent / s <= 30), _NICE_STEPS_MM[-1])
    h, w = canvas.shape[:2]
    samples = np.linspace(0.0, 1.0, 200)

    def polyline(points_mm: FloatArray, colour: tuple[int, int, int], thickness: int) -> None:
        px = camera.counter_to_pixels(points_mm)
        inside = (
            np.all(np.isfinite(px), axis=1)
            & (px[:, 0] > -w)
            & (px[:, 0] < 2 * w)
            & (px[:, 1] > -h)
            & (px[:, 1] < 2 * h)
        )
        # only the pieces whose counter point is in front of the camera and near the image
        seen = camera.pixels_to_counter(np.where(inside[:, None], px, 0.0))
        inside &= np.linalg.norm(seen - points_mm, axis=1) < 1.0
        for run in np.split(np.arange(len(px)), np.flatnonzero(~inside)):
            run = run[inside[run]]
            if len(run) >= 2:
                pts = np.rint(px[run] * 16).astype(np.int32).reshape(-1, 1, 2)
                cv2.polylines(canvas, [pts], False, colour, thickness, cv2.LINE_AA, shift=4)

    def text(at: FloatArray, label: str, colour: tuple[int, int, int], size: float) -> None:
        if np.all(np.isfinite(at)) and 0 <= at[0] < w and 0 <= at[1] < h:
            xy = (int(at[0]) + 3, int(at[1]) - 3)
            # a dark outline keeps the label legible on a light counter
            from kitchenact_cli.outputs.annotate import draw_label

            draw_label(canvas, label, xy, size, colour, line_type=cv2.LINE_AA)

    kx = range(int(np.ceil(x0 / step_mm)), int(np.floor(x1 / step_mm)) + 1)
    ky = range(int(np.ceil(y0 / step_mm)), int(np.floor(y1 / step_mm)) + 1)
    for k in kx:
        line = np.column_stack([np.full_like(samples, k * step_mm), y0 + samples * (y1 - y0)])
        polyline(line, (235, 235, 235) if k % 5 == 0 else (140, 140, 140), 1)
    for k in ky:
        line = np.column_stack([x0 + samples * (x1 - x0), np.full_like(samples, k * step_mm)])
        polyline(line, (235, 235, 235) if k % 5 == 0 else (140, 140, 140), 1)
    for i in (k for k in kx if k % 5 == 0):
        for j in (k for k in ky if k % 5 == 0):
            if i == 0 and j == 0:
                continue
            at = camera.counter_to_pixels([[i * step_mm, j * step_mm]])[0]
            text(at, f"{i * step_mm:.0f},{j * step_mm:.0f}", (255, 255, 255), 0.33)
    if corners is not None:
        corners = np.asarray(corners, np.float64).reshape(-1, 2)
        spacing = float(np.median(np.linalg.norm(np.diff(corners, axis=0), axis=1)))
        radius = int(np.clip(spacing / 4, 1, 3) * 16)
        for u, v in corners:
            centre = (int(round(u * 16)), int(round(v * 16)))
            cv2.circle(canvas, centre, radius, (0, 200, 255), 1, cv2.LINE_AA, shift=4)
    length = 2 * step_mm
    axis = np.linspace(0.0, length, 100)
    zeros = np.zeros_like(axis)
    polyline(np.column_stack([axis, zeros]), (0, 0, 255), 2)
    polyline(np.column_stack([zeros, axis]), (0, 200, 0), 2)
    origin = camera.counter_to_pixels([[0.0, 0.0]])[0]
    text(origin, "0", (255, 255, 255), 0.45)
    text(camera.counter_to_pixels([[length, 0.0]])[0], f"x {length:.0f} mm", (80, 80, 255), 0.5)
    text(camera.counter_to_pixels([[0.0, length]])[0], f"y {length:.0f} mm", (80, 255, 80), 0.5)
    return np.asarray(canvas, np.uint8)
