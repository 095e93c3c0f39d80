"""The chessboard: its geometry, finding it in an image, and the views that show it."""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.calibration.common import FloatArray
from kitchenact_cli.config import CalibrationConfig
from kitchenact_cli.user_files import read_image
from kitchenact_cli.errors import CalibrationError, SourceError
from kitchenact_cli.sources import open_source
from kitchenact_cli.sources.images import IMAGE_SUFFIXES, image_files

# cornerSubPix as OpenCV's calibration sample ran it for its published result on the
# opencv_left views (half-window calibration.subpix_window_max, stop after 30 iterations
# or a step below 0.1 px): these settings reproduce that result to four digits.
_SUBPIX_CRITERIA = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 0.1)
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

DETECTORS = ("auto", "classic", "sb")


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


def subpix_window(
    corners: FloatArray, board: BoardSpec, config: CalibrationConfig | None = None
) -> int:
    """Pick the cornerSubPix half-window (px): ``calibration.subpix_window_share`` of the
    median corner spacing, 2 to ``calibration.subpix_window_max``."""
    config = config or CalibrationConfig()
    share = config.subpix_window_share * _corner_spacing(corners, board)
    return int(np.clip(np.floor(share), 2, config.subpix_window_max))


def find_board(
    image: npt.NDArray[np.uint8],
    board: BoardSpec,
    detector: str = "auto",
    *,
    window: int | None = None,
    config: CalibrationConfig | None = None,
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
        config: the window and small-board settings (``calibration.*``); None: defaults.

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
    win = window or subpix_window(points, board, config)
    refined = cv2.cornerSubPix(
        gray, points.astype(np.float32).reshape(-1, 1, 2), (win, win), (-1, -1), _SUBPIX_CRITERIA
    )
    points = np.asarray(refined, np.float64).reshape(-1, 2)
    if window is None:
        points = _refine_small_board(gray, points, board, config or CalibrationConfig())
    return points, used


def _refine_small_board(
    gray: npt.NDArray[np.uint8], corners: FloatArray, board: BoardSpec,
    config: CalibrationConfig,
) -> FloatArray:
    """Re-locate the corners of a board of small squares on an upsampled crop.

    Below ``calibration.small_square_px`` of corner spacing cornerSubPix's window holds too few
    pixels of each edge (a board lying on a counter a metre away: 7 to 12 px squares);
    the sector-based detector with ``CALIB_CB_ACCURACY`` on the board's crop, upsampled
    ``calibration.small_upsample`` times (bicubic), about halves the error against rendered truth.
    Its corners replace the given ones only where they match them one to one (each within
    a third of the spacing); otherwise the given corners are returned unchanged.

    Args:
        gray: the image, ``uint8 (h, w)``.
        corners: cornerSubPix-refined corners in board order, ``float64 (n, 2)`` px.
        board: the board.
        config: ``small_square_px`` and ``small_upsample``.

    Returns:
        ``float64 (n, 2)`` px, in the order of ``corners``.

    """
    spacing = _corner_spacing(corners, board)
    if spacing >= config.small_square_px:
        return corners
    h, w = gray.shape
    pad = 2.5 * spacing + 4
    x0, y0 = (max(int(v), 0) for v in np.floor(corners.min(axis=0) - pad))
    x1 = min(int(np.ceil(corners[:, 0].max() + pad)), w - 1)
    y1 = min(int(np.ceil(corners[:, 1].max() + pad)), h - 1)
    f = config.small_upsample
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
    return np.asarray(read_image(path, "a calibration view", SourceError), np.uint8)


def collect_views(
    paths: Sequence[Path | str],
    board: BoardSpec,
    *,
    every: int = 10,
    detector: str = "auto",
    window: int | None = None,
    exclude: Sequence[Path | str] = (),
    progress: Callable[[str], None] | None = None,
    config: CalibrationConfig | None = None,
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
        config: see :func:`find_board`.

    Raises:
        SourceError: a path is missing or unreadable.

    """
    if every < 1:
        raise ValueError(f"every must be >= 1, got {every}")
    views: list[View] = []

    def look(name: str, image: npt.NDArray[np.uint8]) -> None:
        corners, used = find_board(image, board, detector, window=window, config=config)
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
