"""Frames per second of every recording reader, next to the floor of each format.

Writes one generated session (default 60 s, 640x480, 15 fps: a textured counter with a
moving block) in each kind the readers support, then times, in one run:

- the kitchenact reader: ``open_source(path).frames()`` to the end (decoded BGR frames,
  plus depth and hands where the session has them);
- the floor: the same file's raw messages iterated without decoding (``mcap``'s
  ``iter_messages``, rosbags' ``AnyReader.messages``), or plain ``VideoCapture.read``
  for the mp4.

The ratio ``reader / floor`` (frames/s over frames/s) says what decoding and syncing
cost on top of reading the bytes. Each figure is the best of ``--repeat`` timings, the
reader and its floor taken in turn. Run from the repository root:

    python bench/read_speed.py              # 60 s sessions, about 2 GB in a temp folder
    python bench/read_speed.py --seconds 10 # quicker
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from kitchenact_cli.sources import open_source  # noqa: E402
from tests import mcap_fixtures as mf  # noqa: E402


def frames(count: int, width: int, height: int, seed: int = 0) -> Iterator[np.ndarray]:
    """A textured counter with a block moving over it, BGR uint8 (h, w, 3)."""
    rng = np.random.default_rng(seed)
    small = rng.integers(90, 170, size=(height // 16, width // 16, 3), dtype=np.uint8)
    counter = cv2.resize(small, (width, height), interpolation=cv2.INTER_CUBIC)
    counter = cv2.add(counter, rng.integers(0, 8, size=counter.shape, dtype=np.uint8))
    for i in range(count):
        image = counter.copy()
        x = int((i * 7) % (width - 120))
        cv2.rectangle(image, (x, height // 3), (x + 100, height // 3 + 90), (40, 60, 210), -1)
        yield image


def depths(count: int, width: int, height: int) -> Iterator[np.ndarray]:
    """The counter plane at 1.2 m with the block 0.1 m above it, float32 (h, w) m."""
    plane = np.full((height, width), 1.2, np.float32)
    for i in range(count):
        depth = plane.copy()
        x = int((i * 7) % (width - 120))
        depth[height // 3 : height // 3 + 90, x : x + 100] = 1.1
        yield depth


def hands(count: int) -> Iterator[dict[str, tuple[float, float, float]]]:
    for i in range(count):
        yield {"left_hand_1": (0.001 * i, 0.1, 1.0), "right_hand_1": (-0.2, 0.0, 0.9)}


def write_video(path: Path, count: int, width: int, height: int, fps: float) -> Path:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (width, height))
    for image in frames(count, width, height):
        writer.write(image)
    writer.release()
    return path


def floor_mcap(path: Path, topics: list[str], image_topic: str) -> int:
    from mcap.reader import make_reader

    count = 0
    with path.open("rb") as stream:
        for _, channel, _ in make_reader(stream).iter_messages(topics=topics):
            count += channel.topic == image_topic
    return count


def floor_bag(path: Path, topics: list[str], image_topic: str) -> int:
    from rosbags.highlevel import AnyReader

    count = 0
    with AnyReader([path]) as reader:
        wanted = [c for c in reader.connections if c.topic in topics]
        for connection, _, _ in reader.messages(connections=wanted):
            count += connection.topic == image_topic
    return count


def floor_video(path: Path, topics: list[str], image_topic: str) -> int:
    capture = cv2.VideoCapture(str(path))
    count = 0
    while capture.read()[0]:
        count += 1
    capture.release()
    return count


def read_all(path: Path) -> tuple[int, list[str], str]:
    source = open_source(path)
    count = sum(1 for _ in source.frames())
    selection = getattr(source, "selection", None)
    topics = source.used_topics() if hasattr(source, "used_topics") else []
    return count, topics, selection.image if selection else ""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--fps", type=float, default=15.0)
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--repeat", type=int, default=3, help="timings per kind (best kept)")
    parser.add_argument("--dir", type=Path, default=None, help="keep the sessions here")
    args = parser.parse_args()
    count = round(args.seconds * args.fps)
    w, h, fps = args.width, args.height, args.fps
    folder = args.dir or Path(tempfile.mkdtemp(prefix="kitchenact-bench-"))
    folder.mkdir(parents=True, exist_ok=True)

    def session(**options: object) -> Iterator[mf.Item]:
        return mf.iter_session_items(frames(count, w, h), fps=fps, **options)  # type: ignore[arg-type]

    kinds: list[tuple[str, Callable[[], Path], Callable[[Path, list[str], str], int]]] = [
        ("mp4 (mp4v)", lambda: write_video(folder / "s.mp4", count, w, h, fps), floor_video),
        (
            "mcap ROS 1 jpeg + 16UC1 depth + tf",
            lambda: mf.write_ros1_mcap(
                folder / "ros1.mcap",
                session(image="jpeg", depths_m=depths(count, w, h), hands=hands(count)),
            ),
            floor_mcap,
        ),
        (
            "mcap ROS 2 raw rgb8",
            lambda: mf.write_ros2_mcap(folder / "ros2.mcap", session(image="raw", encoding="rgb8")),
            floor_mcap,
        ),
        (
            "mcap foxglove protobuf jpeg",
            lambda: mf.write_foxglove_mcap(folder / "fox.mcap", session(image="jpeg")),
            floor_mcap,
        ),
        (
            ".bag ROS 1 jpeg + 16UC1 depth",
            lambda: mf.write_rosbag1(
                folder / "s.bag", session(image="jpeg", depths_m=depths(count, w, h))
            ),
            floor_bag,
        ),
    ]
    print(f"{count} frames {w}x{h} at {fps:g} fps ({args.seconds:g} s) in {folder}", flush=True)
    header = (
        f"{'source':36} {'MB':>7} {'frames':>6} {'reader f/s':>10} {'floor f/s':>10} {'ratio':>6}"
    )
    print(header)
    for name, write, floor in kinds:
        path = write()
        size = sum(p.stat().st_size for p in ([path] if path.is_file() else path.iterdir()))
        # best of --repeat, reader and floor taken turn about: the machine is shared
        seconds = floor_seconds = float("inf")
        for _ in range(args.repeat):
            start = time.perf_counter()
            delivered, topics, image_topic = read_all(path)
            seconds = min(seconds, time.perf_counter() - start)
            start = time.perf_counter()
            floor_count = floor(path, topics, image_topic)
            floor_seconds = min(floor_seconds, time.perf_counter() - start)
        reader_fps = delivered / seconds
        floor_fps = floor_count / floor_seconds
        print(
            f"{name:36} {size / 1e6:7.1f} {delivered:6d} {reader_fps:10.1f} "
            f"{floor_fps:10.1f} {reader_fps / floor_fps:6.2f}",
            flush=True,
        )
    if args.dir is None:
        shutil.rmtree(folder)


if __name__ == "__main__":
    main()
