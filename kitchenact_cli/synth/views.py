"""Still views: chessboard views for ``calibrate`` and object views for ``enroll``."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.outputs.results import write_bytes_atomic
from kitchenact_cli.synth.camera import CameraModel
from kitchenact_cli.synth.objects import RECIPE_OBJECTS, rodrigues
from kitchenact_cli.synth.render import Face
from kitchenact_cli.synth.scene import Kitchen, Placement, jpeg_roundtrip
from kitchenact_cli.synth.truth import camera_record, write_yaml
from kitchenact_cli.synth.writers import file_mode

BOARD = (9, 6)  # inner corners
SQUARE_MM = 25.0
BORDER_MM = 18.0
TEX_PX_PER_MM = 4


def _card_extent() -> tuple[float, float, float, float]:
    """The printed card's ``(x0, y0, x1, y1)`` in the board frame (mm): squares and border."""
    nx, ny = BOARD
    return (-SQUARE_MM - BORDER_MM, -SQUARE_MM - BORDER_MM,
            nx * SQUARE_MM + BORDER_MM, ny * SQUARE_MM + BORDER_MM)


def _rectangle(x0: float, y0: float, x1: float, y1: float) -> npt.NDArray[np.float64]:
    """Corners of an axis-aligned rectangle in the board plane (z = 0), ``(4, 3)`` mm."""
    return np.array([(x0, y0, 0), (x1, y0, 0), (x1, y1, 0), (x0, y1, 0)], np.float64)


def board_texture() -> tuple[npt.NDArray[np.uint8], float, float, float, float]:
    """The printed chessboard and its extent (mm) in the board frame.

    The board frame has its origin at the first inner corner, x along the 9 corners and
    y along the 6. Returns ``(image, x0, y0, x1, y1)``: image row 0 is at y1 (top), column
    0 at x0.
    """
    nx, ny = BOARD
    x0, y0, x1, y1 = _card_extent()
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
    # uv are texel coordinates with texel centres at integers: the card's edges are the
    # outer edges of the border texels (-0.5 and w - 0.5), so that every square of the
    # print lies exactly where board_corners() says (mapping the edges to the centres
    # 0 and w - 1 made the print 0.09% too large and 0.125 mm off)
    top = Face(_rectangle(x0, y0, x1, y1),
               texture=img, uv=np.array([[-0.5, h - 0.5], [w - 0.5, h - 0.5], [w - 0.5, -0.5],
                                         [-0.5, -0.5]], np.float64))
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


#: where held boards are aimed: (-1, 0, 1) per axis is the left/top edge, the middle, the
#: right/bottom edge of the image; corners and edges first, since that is where a lens
#: model fitted to boards in the middle only is extrapolated
HELD_ANCHORS = ((-1, -1), (1, 1), (1, -1), (-1, 1), (0, -1), (0, 1), (-1, 0), (1, 0), (0, 0))
#: largest angle (degrees) between a held board's normal and the ray to its centre
MAX_OBLIQUE_DEG = 55.0
#: image positions (fractions of width, height) where the extra table boards lie: spread
#: over the counter, the far side (top of the image) included, so that together with
#: ``table.png`` they fix the counter plane's tilt over the whole view
TABLE_ANCHORS = ((0.22, 0.28), (0.78, 0.28), (0.5, 0.2), (0.17, 0.78), (0.83, 0.78))


def _squares_outline() -> npt.NDArray[np.float64]:
    """Outer corners of the black squares in the board frame (mm), ``(4, 3)``."""
    nx, ny = BOARD
    return _rectangle(-SQUARE_MM, -SQUARE_MM, nx * SQUARE_MM, ny * SQUARE_MM)


def _held_pose(kitchen: Kitchen, anchor: tuple[int, int], k: int, rng: np.random.Generator):
    """One held-board pose pushed against the image edges of ``anchor``, or ``None``.

    The board's squares (not its white margin, which may leave the image) are moved
    until they touch the anchor's edges a few px inside, at a random range, tilt and roll.
    Returns ``(R, t)`` (board -> counter frame) or ``None`` when the pose does not fit
    (board behind the camera or through the counter).
    """
    cam = kitchen.camera
    squares = _squares_outline()
    outline = _rectangle(*_card_extent())
    centre = board_corners().mean(0)
    corner = bool(anchor[0] and anchor[1])
    # In a corner the inner corners come within a square (plus the margin) of both
    # image edges: smaller squares (a board further away) and little roll (a turned
    # board cannot reach into the corner) bring them closer.
    z = rng.uniform(480, 800) if corner else rng.uniform(330, 650)
    spin = 0.15 if corner else 0.5
    tilt = rodrigues([rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6), 0])
    roll = rodrigues([0, 0, rng.uniform(-spin, spin) + (np.pi if k % 3 == 2 else 0)])
    flip = np.diag([1.0, -1.0, -1.0])  # board z towards the camera
    Rc = tilt @ flip @ roll
    f = float(cam.K[0, 0])
    size = np.array([cam.width - 1, cam.height - 1], np.float64)
    margin = rng.uniform(2, 6, 2) if corner else rng.uniform(3, 14, 2)
    # the middle anchors land anywhere along their edge (or in the middle third)
    target = size * rng.uniform(0.3, 0.7, 2)
    pos = np.array([0.0, 0.0, z])
    for _ in range(6):
        tc = pos - Rc @ centre
        pts = squares @ Rc.T + tc
        if np.min(pts[:, 2]) < 100:
            return None
        px = cam.project_camera(pts)
        lo, hi = px.min(0), px.max(0)
        shift = np.zeros(2)
        for axis in (0, 1):
            side = anchor[axis]
            if side < 0:
                shift[axis] = margin[axis] - lo[axis]
            elif side > 0:
                shift[axis] = size[axis] - margin[axis] - hi[axis]
            else:
                shift[axis] = target[axis] - 0.5 * (lo[axis] + hi[axis])
        pos[:2] += shift * z / f
        if np.abs(shift).max() < 0.5:
            break
    tc = pos - Rc @ centre
    px = cam.project_camera(squares @ Rc.T + tc)
    if px.min() < 1 or np.any(px.max(0) > size - 1):
        return None
    # seen more obliquely than this, OpenCV's corners on the thin squares go astray
    seen = Rc @ centre + tc  # the board centre in the camera frame
    ray = seen / np.linalg.norm(seen)
    if abs(float(ray @ Rc[:, 2])) < np.cos(np.deg2rad(MAX_OBLIQUE_DEG)):
        return None
    if np.min((outline @ Rc.T + tc)[:, 2]) < 100:
        return None
    # counter frame: X_c = R X + t  ->  X = R^T (X_c - t)
    Rw = cam.R.T @ Rc
    tw = cam.R.T @ (tc - cam.t)
    if np.min((outline @ Rw.T + tw)[:, 2]) < 5:
        return None
    return Rw, tw


def _table_pose(kitchen: Kitchen, anchor: tuple[float, float], rng: np.random.Generator):
    """A board lying flat on the counter near an image position, fully in view, or ``None``.

    Returns ``(R, t)`` (board -> counter frame), the board 0.2 mm above the counter as in
    ``table.png``.
    """
    cam = kitchen.camera
    outline = _rectangle(*_card_extent())
    centre = board_corners().mean(0)
    yaw = rng.uniform(-0.6, 0.6) + (np.pi if rng.uniform() < 0.5 else 0.0)
    R = rodrigues([0, 0, yaw])
    frac = np.clip(np.asarray(anchor) + rng.uniform(-0.04, 0.04, 2), 0.05, 0.95)
    middle = np.array([0.5, 0.5])
    for _ in range(12):
        pixel = frac * np.array([cam.width - 1, cam.height - 1])
        at = cam.pixel_to_counter([pixel])[0]
        t = np.array([at[0], at[1], 0.0]) - R @ centre + np.array([0.0, 0.0, 0.2])
        pts = outline @ R.T + t
        if np.min(cam.to_camera(pts)[:, 2]) > 0:
            px = cam.project(pts)
            if (px.min() >= 8 and px[:, 0].max() <= cam.width - 9
                    and px[:, 1].max() <= cam.height - 9):
                return R, t
        frac = middle + 0.9 * (frac - middle)  # pull towards the middle until it fits
    return None


def _found(img: npt.NDArray[np.uint8], sector_based: bool = False) -> bool:
    """Whether OpenCV finds the whole board (as a person calibrating would check).

    Held views must be found by findChessboardCorners itself; the small boards of the
    table views may be found by the sector-based detector (``calibrate`` falls back to it).
    """
    gray = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    if cv2.findChessboardCorners(gray, BOARD)[0]:
        return True
    return sector_based and bool(cv2.findChessboardCornersSB(gray, BOARD)[0])


def render_calibration(out: Path | str, seed: int = 1, count: int = 18,
                       kitchen: Kitchen | None = None, image_format: str = "png",
                       tables: int = 4) -> list[Path]:
    """Chessboard views ``view_01.png ...``, ``table.png``, ``table_2.png ...``, truth.

    The held boards are aimed at the image corners and edges in turn (then the middle):
    a lens model is only as good as the part of the image its views cover.
    ``table.png`` (the board lying flat at the counter origin) defines the counter frame;
    ``table_2 ...`` show the same board lying elsewhere on the counter, spread over the
    view, for ``calibrate --table`` to fit the counter plane to all of them.

    Args:
        out: folder to write into (created).
        seed: the kitchen (camera, light, counter).
        count: number of held-board views; 18 reach into all image corners and edges
            twice (fewer leave corners uncovered, where the lens model is extrapolated).
        kitchen: a prepared kitchen of the same seed (saves its set-up time).
        image_format: ``png`` or ``jpg`` (quality 92) for the views and the extra table
            views; ``table.png`` is always PNG.
        tables: number of extra table views (``table_2 ...``), 0 for none.

    Returns:
        the image paths written: the held views, ``table.png``, the extra table views.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    kitchen = kitchen or _kitchen(seed)
    rng = np.random.default_rng([seed, 606])
    ext = _suffix(image_format)
    paths = []
    # Like a person calibrating, keep only views in which OpenCV finds the whole board;
    # an anchor is tried with up to three poses, then left for the next one.
    slot = tries = 0
    while len(paths) < count and slot < 6 * count:
        anchor = HELD_ANCHORS[slot % len(HELD_ANCHORS)]
        i = len(paths)
        img = None
        for _ in range(50):
            pose = _held_pose(kitchen, anchor, i, rng)
            if pose is not None:
                layer = kitchen.render_static([], extra=[board_faces(*pose)])
                img = jpeg_roundtrip(kitchen.finish(layer.color, 2.0 * i, i))
                break
        tries += 1
        if img is not None and _found(img):
            path = out / f"view_{i + 1:02d}.{ext}"
            _imwrite(path, img)
            paths.append(path)
        elif tries < 3:
            continue
        slot, tries = slot + 1, 0
    path = out / "table.png"
    _imwrite(path, table_image(kitchen))
    paths.append(path)
    # a stream of its own: the held views and the extra tables do not shift each other
    trng = np.random.default_rng([seed, 608])
    written = 0
    for anchor in TABLE_ANCHORS:
        if written == tables:
            break
        pose = _table_pose(kitchen, anchor, trng)
        if pose is None:
            continue
        layer = kitchen.render_static(
            [], extra=[board_faces(*pose, thickness=0.0)])
        img = jpeg_roundtrip(kitchen.finish(layer.color, 0.0, 99 - written - 1))
        if not _found(img, sector_based=True):
            continue
        written += 1
        path = out / f"table_{written + 1}.{ext}"
        _imwrite(path, img)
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


def truth_xy(Q: npt.NDArray[np.float64], o: npt.NDArray[np.float64], x: float, y: float,
             ) -> tuple[float, float]:
    """An internal counter position (mm) in the truth counter frame (:func:`truth_frame`)."""
    p = Q @ np.array([x, y, 0.0]) + o
    return float(p[0]), float(p[1])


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
        out.append(Placement(f"{label}#1", label, float(x), float(y), float(yaw),
                             kitchen.specs))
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
    Q, o = truth_frame(kitchen)
    for n, label in enumerate(labels):
        if label not in kitchen.specs:
            raise ValueError(f"unknown object {label!r}")
        rng = np.random.default_rng([seed, 707, n])
        for k, placement in enumerate(enroll_placements(kitchen, label, rng)):
            layer = kitchen.render_static([placement])
            img = jpeg_roundtrip(kitchen.finish(layer.color, 0.5 + 0.3 * k, 10 * n + k + 1))
            path = out / label / f"view_{k + 1}.{ext}"
            path.parent.mkdir(exist_ok=True)
            _imwrite(path, img)
            paths.append(path)
            counter_x, counter_y = truth_xy(Q, o, placement.x, placement.y)
            poses.append({"image": f"{label}/view_{k + 1}.{ext}", "label": label,
                          "x_mm": round(placement.x, 2), "y_mm": round(placement.y, 2),
                          "yaw_rad": round(placement.yaw, 4),
                          "counter_x_mm": round(counter_x, 2),
                          "counter_y_mm": round(counter_y, 2)})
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
