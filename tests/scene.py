"""A tiny generated scene for end-to-end tests: a textured counter seen from straight above,
coloured blocks carried by an arm, enroll views of the blocks, a calibration, two recipes.

Everything is drawn from one seeded generator, so a scene is the same on every run.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from kitchenact_cli.calibration import CameraCalibration, save_calibration

W, H, FPS = 320, 240, 15
MM_PER_PX = 2.0
COLOURS = {"red": (40, 50, 190), "blue": (170, 90, 30), "green": (60, 160, 60)}

# A session's script: ("still", seconds) or ("carry", block, start px, end px); a block
# carried to below the bottom edge leaves the frame.
Step = tuple[str, float] | tuple[str, str, tuple[int, int], tuple[int, int]]
FULL: tuple[Step, ...] = (
    ("still", 1.5),
    ("carry", "red", (80, H - 10), (80, 80)),
    ("still", 2.0),
    ("carry", "blue", (200, H - 10), (200, 150)),
    ("still", 2.0),
    ("carry", "red", (80, 80), (110, 140)),
    ("still", 2.0),
    ("carry", "blue", (200, 150), (200, H + 30)),  # carried out of the frame
    ("still", 2.0),
)
SHORT: tuple[Step, ...] = (  # about 8 s: red added, then moved
    ("still", 1.5),
    ("carry", "red", (80, H - 10), (80, 80)),
    ("still", 1.5),
    ("carry", "red", (80, 80), (110, 140)),
    ("still", 1.5),
)


def counter(rng: np.random.Generator) -> np.ndarray:
    """The empty counter, a wood-like grain, ``float32 (H, W, 3)`` BGR."""
    noise = cv2.GaussianBlur(rng.normal(0, 1, (H, W)).astype(np.float32), (0, 0), 3)
    noise = noise / noise.std()
    yy, xx = np.mgrid[0:H, 0:W]
    grain = np.sin(xx / 3.0 + 2.0 * noise) * 12 + noise * 8
    base = np.stack([95 + grain, 125 + grain, 160 + grain], -1)
    return np.clip(base, 0, 255).astype(np.float32)


def draw(base: np.ndarray, blocks: dict[str, tuple[int, int]], arm: tuple[int, int] | None,
         rng: np.random.Generator) -> np.ndarray:
    """One frame, ``uint8 (H, W, 3)`` BGR: blocks (40 x 30 px) at their centres, the arm."""
    image = base.copy()
    for name, (x, y) in blocks.items():
        cv2.rectangle(image, (x - 20, y - 15), (x + 20, y + 15), COLOURS[name], -1)
    if arm is not None:  # a sleeve from the bottom edge to the hand
        x, y = arm
        cv2.line(image, (x, H + 40), (x, y), (70, 70, 70), 22)
        cv2.circle(image, (x, y), 13, (120, 150, 200), -1)
    image += rng.normal(0, 2.0, image.shape)
    return np.clip(image, 0, 255).astype(np.uint8)


def write_session(path: Path, base: np.ndarray, rng: np.random.Generator,
                  script: Sequence[Step] = FULL) -> None:
    """Write a session video (mp4, FPS) following ``script``."""
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), FPS, (W, H))
    blocks: dict[str, tuple[int, int]] = {}

    def still(seconds: float) -> None:
        for _ in range(int(seconds * FPS)):
            writer.write(draw(base, blocks, None, rng))

    def carry(name: str | None, start: tuple[int, int], end: tuple[int, int]) -> None:
        # arm comes in to `start`, carries `name` (if any) to `end`, leaves
        steps = 10
        for i in range(steps):
            hand = (start[0], int(H + 20 + (start[1] - H - 20) * (i + 1) / steps))
            writer.write(draw(base, blocks, hand, rng))
        blocks.pop(name, None)
        for i in range(steps):
            hand = (int(start[0] + (end[0] - start[0]) * (i + 1) / steps),
                    int(start[1] + (end[1] - start[1]) * (i + 1) / steps))
            shown = dict(blocks)
            if name is not None:
                shown[name] = hand
            writer.write(draw(base, shown, hand, rng))
        if name is not None and end[1] < H:
            blocks[name] = end
        for i in range(steps):
            hand = (end[0], int(end[1] + (H + 20 - end[1]) * (i + 1) / steps))
            writer.write(draw(base, blocks, hand, rng))

    for step in script:
        if step[0] == "still":
            still(float(step[1]))  # type: ignore[arg-type]
        else:
            carry(step[1], step[2], step[3])  # type: ignore[arg-type, misc]
    writer.release()


def make_scene(root: Path, seed: int = 7, sessions: Sequence[tuple[str, Sequence[Step]]] = (
        ("session", FULL),)) -> dict[str, Path]:
    """Enroll views, calibration, recipes and session videos under ``root``.

    Returns:
        paths by name: ``root``, ``enroll`` (the folder for ``kitchenact enroll``),
        ``calib``, ``recipes``, and each session's mp4 under its name.
    """
    rng = np.random.default_rng(seed)
    base = counter(rng)
    enroll_dir = root / "enroll"
    enroll_dir.mkdir()
    cv2.imwrite(str(enroll_dir / "background.png"), draw(base, {}, None, rng))
    for name in COLOURS:
        (enroll_dir / name).mkdir()
        for k, (x, y) in enumerate([(60, 60), (160, 120), (250, 70), (90, 180), (230, 190)]):
            cv2.imwrite(str(enroll_dir / name / f"view_{k + 1}.png"),
                        draw(base, {name: (x, y)}, None, rng))
    calib = root / "camera.yaml"
    f = 1000.0 / MM_PER_PX  # 1000 mm above the counter, looking straight down
    camera = CameraCalibration(
        K=np.array([[f, 0, W / 2], [0, f, H / 2], [0, 0, 1]]),
        dist=np.zeros(5),
        size=(W, H),
        homography=np.diag([MM_PER_PX, MM_PER_PX, 1.0]),
        rvec=np.zeros(3),
        tvec=np.array([-W / 2 * MM_PER_PX, -H / 2 * MM_PER_PX, 1000.0]),
    )
    save_calibration(calib, camera)
    recipes = root / "recipes"
    recipes.mkdir()
    (recipes / "redblue.yaml").write_text(
        "name: redblue\ningredients: [red]\nutensils: [blue]\nsubstitutes: []\n"
    )
    (recipes / "greens.yaml").write_text(
        "name: greens\ningredients: [green]\nutensils: [blue]\nsubstitutes: []\n"
    )
    paths = {"root": root, "enroll": enroll_dir, "calib": calib, "recipes": recipes}
    for name, script in sessions:
        paths[name] = root / f"{name}.mp4"
        write_session(paths[name], base, rng, script)
    return paths


def enroll(scene: dict[str, Path]) -> Path:
    """``kitchenact enroll`` the scene's views (once); the models file."""
    from typer.testing import CliRunner

    from kitchenact_cli.cli import app

    models = scene["root"] / "objects.yaml"
    if not models.is_file():
        done = CliRunner().invoke(app, ["enroll", str(scene["enroll"]), "--out", str(models)])
        assert done.exit_code == 0, done.output
    return models


def enroll_and_run(scene: dict[str, Path], sessions: Sequence[str], out: Path,
                   *extra: str) -> Path:
    """Enroll the scene's views, then ``kitchenact run`` the sessions into ``out`` with
    extra run arguments; returns ``out``."""
    from typer.testing import CliRunner

    from kitchenact_cli.cli import app

    models = enroll(scene)
    done = CliRunner().invoke(app, [
        "run", *(str(scene[name]) for name in sessions), "--calib", str(scene["calib"]),
        "--models", str(models), "--recipes", str(scene["recipes"]), "--out", str(out), *extra,
    ])
    assert done.exit_code == 0, (done.output, done.exception)
    return out
