"""Still views: chessboard views for ``calibrate`` and object views for ``enroll``."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.results import write_bytes_atomic
from kitchenact_cli.synth.camera import CameraModel
from kitchenact_cli.synth.objects import RECIPE_OBJECTS, SPECS, rodrigues
from kitchenact_cli.synth.render import Face
from kitchenact_cli.synth.scene import Kitchen, Placement, jpeg_roundtrip
from kitchenact_cli.synth.truth import camera_record, write_yaml
from kitchenact_cli.synth.writers import file_mode

BOARD = (9, 6)  # inner corners
SQUARE_MM = 25.0
BORDER_MM = 18.0
TEX_PX_PER_MM = 4


def board_texture() -> tuple[npt.NDArray[np.uint8], float, float, float, float]:
    """The printed chessboard and its extent (mm) in the board frame.

    The board frame has its origin at the first inner corner, x along the 9 corners and
    y along the 6. Returns ``(image, x0, y0, x1, y1)``: image row 0 is at y1 (top), column
    0 at x0.
    """
    nx, ny = BOARD
    x0, y0 = -SQUARE_MM - BORDER_MM, -SQUARE_MM - BORDER_MM
    x1, y1 = nx * SQUARE_MM + BORDER_MM, ny * SQUARE_MM + BORDER_MM
    s = TEX_PX_PER_MM
    w, h = int((x1 - x0) * s), int((y1 - y0) * s)
    img = np.full((h, w, 3), 238, np.uint8)
    for a in range(-1, nx):
        for b in range(-1, ny):
            if (a + b) % 2 == 0:
                continue
            xa, ya = a * SQUARE_MM, b * SQUARE_MM
            c0 = int(round((xa - x0) * s))
            c1 = int(round((xa + SQUARE_MM - x0) * s))
            r0 = int(round((y1 - (ya + SQUARE_MM)) * s))
            r1 = int(round((y1 - ya) * s))
            img[r0:r1, c0:c1] = 25
    return img, x0, y0, x1, y1


def board_faces(R: npt.NDArray[np.float64], t: npt.NDArray[np.float64],
                thickness: float = 4.0) -> list[Face]:
    """The chessboard (a printed card) with pose ``X = R @ X_board + t`` (mm)."""
    img, x0, y0, x1, y1 = board_texture()
    h, w = img.shape[:2]
    top = Face(np.array([(x0, y0, 0), (x1, y0, 0), (x1, y1, 0), (x0, y1, 0)], np.float64),
               texture=img, uv=np.array([[0, h - 1], [w - 1, h - 1], [w - 1, 0], [0, 0]],
                                        np.float64))
    faces = [top]
    if thickness > 0:
        z = -thickness
        edge = (200, 205, 210)
        faces += [
            Face(np.array([(x0, y0, z), (x1, y0, z), (x1, y0, 0), (x0, y0, 0)]), edge),
            Face(np.array([(x1, y0, z), (x1, y1, z), (x1, y1, 0), (x1, y0, 0)]), edge),
            Face(np.array([(x1, y1, z), (x0, y1, z), (x0, y1, 0), (x1, y1, 0)]), edge),
            Face(np.array([(x0, y1, z), (x0, y0, z), (x0, y0, 0), (x0, y1, 0)]), edge),
            Face(np.array([(x0, y1, z), (x1, y1, z), (x1, y0, z), (x0, y0, z)]), (150, 150, 150)),
        ]
    return [f.transformed(R, t) for f in faces]


def board_corners() -> npt.NDArray[np.float64]:
    """Inner corners in the board frame (mm), ``(54, 3)``, row by row along x."""
    nx, ny = BOARD
    return np.array([(i * SQUARE_MM, j * SQUARE_MM, 0.0) for j in range(ny) for i in range(nx)])


def _held_poses(kitchen: Kitchen, count: int, rng: np.random.Generator):
    """Board poses in the counter frame, fully inside the image, varied in tilt and range."""
    cam = kitchen.camera
    corners = board_corners()
    _, bx0, by0, bx1, by1 = board_texture()
    outline = np.array([(bx0, by0, 0), (bx1, by0, 0), (bx1, by1, 0), (bx0, by1, 0)])
    centre = corners.mean(0)
    poses = []
    tries = 0
    while len(poses) < count and tries < 5000:
        tries += 1
        k = len(poses)
        z = rng.uniform(430, 800)
        # board frame in camera coords: facing the camera, tilted and rolled
        tilt = rodrigues([rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6), 0])
        roll = rodrigues([0, 0, rng.uniform(-0.5, 0.5) + (np.pi if k % 3 == 2 else 0)])
        flip = np.diag([1.0, -1.0, -1.0])  # board z towards the camera
        Rc = tilt @ flip @ roll
        half = 0.33 * z
        pos = np.array([rng.uniform(-half, half), rng.uniform(-half * 0.7, half * 0.7), z])
        tc = pos - Rc @ centre
        pts_cam = outline @ Rc.T + tc
        px = cam.project_camera(pts_cam)
        if (px[:, 0].min() < 12 or px[:, 1].min() < 12 or px[:, 0].max() > cam.width - 12
                or px[:, 1].max() > cam.height - 12):
            continue
        # counter frame: X_c = R X + t  ->  X = R^T (X_c - t)
        Rw = cam.R.T @ Rc
        tw = cam.R.T @ (tc - cam.t)
        if np.min((outline @ Rw.T + tw)[:, 2]) < 5:
            continue
        poses.append((Rw, tw))
    return poses


def render_calibration(out: Path | str, seed: int = 1, count: int = 12,
                       kitchen: Kitchen | None = None, image_format: str = "png",
                       ) -> list[Path]:
    """Chessboard views ``view_01.png ...``, ``table.png`` and ``camera_truth.yaml``.

    Args:
        out: folder to write into (created).
        seed: the kitchen (camera, light, counter).
        count: number of held-board views (10-15 is what calibrate wants).
        kitchen: a prepared kitchen of the same seed (saves its set-up time).
        image_format: ``png`` or ``jpg`` (quality 92) for the views; ``table.png`` is
            always PNG.

    Returns:
        the image paths written.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    kitchen = kitchen or _kitchen(seed)
    rng = np.random.default_rng([seed, 606])
    paths = []
    # Like a person calibrating, keep only views in which OpenCV finds the whole board.
    candidates = _held_poses(kitchen, 3 * count, rng)
    for R, t in candidates:
        if len(paths) == count:
            break
        i = len(paths)
        layer = kitchen.render_static([], extra=[board_faces(R, t)])
        img = jpeg_roundtrip(kitchen.finish(layer.color, 2.0 * i, i))
        found, _ = cv2.findChessboardCorners(cv2.cvtColor(img, cv2.COLOR_BGR2GRAY), BOARD)
        if not found:
            continue
        path = out / f"view_{i + 1:02d}.{_suffix(image_format)}"
        _imwrite(path, img)
        paths.append(path)
    path = out / "table.png"
    _imwrite(path, table_image(kitchen))
    paths.append(path)
    write_yaml(out / "camera_truth.yaml", {
        "truth_version": 1, "seed": seed,
        "board": {"inner_corners": list(BOARD), "square_mm": SQUARE_MM},
        "camera": camera_record(truth_camera(kitchen)),
    })
    return paths


def table_image(kitchen: Kitchen) -> npt.NDArray[np.uint8]:
    """``table.png``: the board lying flat on the empty counter, as the sensor sees it."""
    cached = kitchen.cache.get("table")
    if cached is None:
        layer = kitchen.render_static(
            [], extra=[board_faces(np.eye(3), np.array([0.0, 0.0, 0.2]), thickness=0.0)])
        cached = jpeg_roundtrip(kitchen.finish(layer.color, 0.0, 99))
        kitchen.cache["table"] = cached
    return cached


def truth_frame(kitchen: Kitchen) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """``(Q, o)`` with ``X_truth = Q @ X_internal + o`` (mm).

    The truth's counter frame is the board frame ``calibrate --table`` computes from
    ``table.png``: origin at the first inner corner in the order
    ``cv2.findChessboardCorners`` reports them, x along the 9-corner rows, y along the
    6-corner columns, z = x cross y (into the counter, as solvePnP's board frame is).
    The renderer's own frame has z up, so this finds which of the two mirror-free
    orderings OpenCV picks on this very image.

    Raises:
        RuntimeError: OpenCV does not find the board in the table view (never expected).
    """
    cached = kitchen.cache.get("truth_frame")
    if cached is not None:
        return cached
    gray = cv2.cvtColor(table_image(kitchen), cv2.COLOR_BGR2GRAY)
    ok, found = cv2.findChessboardCorners(gray, BOARD)
    if not ok:
        raise RuntimeError(f"seed {kitchen.seed}: the table view shows no detectable board")
    found = found.reshape(-1, 2)
    nx, ny = BOARD
    corners = board_corners()
    best = None
    # OpenCV's (i, j) -> internal corner index, for both z-down orderings
    for flip_i in (False, True):
        idx = [(nx - 1 - i if flip_i else i) + nx * (j if flip_i else ny - 1 - j)
               for j in range(ny) for i in range(nx)]
        err = float(np.abs(kitchen.camera.project(corners[idx]) - found).max())
        if best is None or err < best[0]:
            best = (err, flip_i)
    if best is None or best[0] > 3.0:
        raise RuntimeError(f"seed {kitchen.seed}: board corners do not match the truth")
    w, h = (nx - 1) * SQUARE_MM, (ny - 1) * SQUARE_MM
    if best[1]:  # OpenCV starts at internal (w, 0): x_t = w - x, y_t = y, z_t = -z
        Q, o = np.diag([-1.0, 1.0, -1.0]), np.array([w, 0.0, 0.0])
    else:  # OpenCV starts at internal (0, h): x_t = x, y_t = h - y, z_t = -z
        Q, o = np.diag([1.0, -1.0, -1.0]), np.array([0.0, h, 0.0])
    kitchen.cache["truth_frame"] = (Q, o)
    return Q, o


def truth_camera(kitchen: Kitchen) -> CameraModel:
    """The kitchen's camera with its pose relative to the truth's counter frame."""
    Q, o = truth_frame(kitchen)
    cam = kitchen.camera
    R = cam.R @ Q.T
    return CameraModel(cam.K, cam.dist, R, cam.t - R @ o, cam.width, cam.height)


def enroll_placements(kitchen: Kitchen, label: str, rng: np.random.Generator,
                      ) -> list[Placement]:
    """Five poses of an object near the image centre, turned to show different sides."""
    cam = kitchen.camera
    centre = cam.pixel_to_counter([[cam.width / 2, cam.height / 2]])[0]
    out = []
    base = rng.uniform(0, 2 * np.pi)
    for k in range(5):
        yaw = base + k * 2 * np.pi / 5 + rng.uniform(-0.2, 0.2)
        x = centre[0] + rng.uniform(-90, 90)
        y = centre[1] + rng.uniform(-70, 70)
        out.append(Placement(f"{label}#1", label, float(x), float(y), float(yaw)))
    return out


def render_enrollment(out: Path | str, seed: int = 1, labels: tuple[str, ...] = RECIPE_OBJECTS,
                      kitchen: Kitchen | None = None, image_format: str = "png",
                      ) -> list[Path]:
    """``background.png`` and ``<label>/view_1..5.png`` with each object alone.

    Args:
        out: folder to write into (created).
        seed: the kitchen; the object poses follow from it too.
        labels: which objects (default: the 11 recipe objects).
        kitchen: a prepared kitchen of the same seed.
        image_format: ``png`` or ``jpg`` (quality 92).

    Returns:
        the image paths written.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    kitchen = kitchen or _kitchen(seed)
    paths = []
    empty = kitchen.render_static([])
    ext = _suffix(image_format)
    path = out / f"background.{ext}"
    _imwrite(path, jpeg_roundtrip(kitchen.finish(empty.color, 0.0, 0)))
    paths.append(path)
    poses = []
    for n, label in enumerate(labels):
        if label not in SPECS:
            raise ValueError(f"unknown object {label!r}")
        rng = np.random.default_rng([seed, 707, n])
        for k, placement in enumerate(enroll_placements(kitchen, label, rng)):
            layer = kitchen.render_static([placement])
            img = jpeg_roundtrip(kitchen.finish(layer.color, 0.5 + 0.3 * k, 10 * n + k + 1))
            path = out / label / f"view_{k + 1}.{ext}"
            path.parent.mkdir(exist_ok=True)
            _imwrite(path, img)
            paths.append(path)
            poses.append({"image": f"{label}/view_{k + 1}.{ext}", "label": label,
                          "x_mm": round(placement.x, 2), "y_mm": round(placement.y, 2),
                          "yaw_rad": round(placement.yaw, 4)})
    write_yaml(out / "enroll_truth.yaml", {
        "truth_version": 1, "seed": seed, "views": poses,
        "camera": camera_record(kitchen.camera),
    })
    return paths


def _kitchen(seed: int) -> Kitchen:
    from kitchenact_cli.synth.api import kitchen_for  # api imports this module

    return kitchen_for(seed)


def _suffix(image_format: str) -> str:
    fmt = image_format.lower().lstrip(".")
    if fmt in ("jpg", "jpeg"):
        return "jpg"
    if fmt == "png":
        return "png"
    raise ValueError(f"image_format must be png or jpg, got {image_format!r}")


def _imwrite(path: Path, img: npt.NDArray[np.uint8]) -> None:
    """Write an image atomically (JPEG quality 92 for ``.jpg``)."""
    params = [cv2.IMWRITE_JPEG_QUALITY, 92] if path.suffix == ".jpg" else []
    ok, data = cv2.imencode(path.suffix, img, params)
    if not ok:
        raise ValueError(f"cannot encode {path.suffix} image")
    write_bytes_atomic(path, data.tobytes())
    path.chmod(file_mode())
