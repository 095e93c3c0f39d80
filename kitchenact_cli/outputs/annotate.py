"""``run --video``: the session with what the analyser saw drawn over it.

Like the two interfaces of the thesis' colour-histogram method in one picture: each object
of the last analysed state (outline, label, id, distance, action) and the activity scores
(instantaneous and accumulated bars, the episode's activity).
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction
from pathlib import Path
from typing import Any

import av
import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.errors import SourceError

ACTION_COLOURS = {  # BGR
    "ADD": (80, 220, 80),
    "REMOVE": (80, 80, 230),
    "MOVE": (0, 200, 255),
    "UNCHANGED": (220, 220, 220),
    "UNDETERMINED": (200, 160, 120),
}
FONT = cv2.FONT_HERSHEY_SIMPLEX
# the 8 neighbours a dark outline is stamped at, one pixel away
_OUTLINE_OFFSETS = [(dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1) if (dx, dy) != (0, 0)]


def draw_label(image: npt.NDArray[Any], text: str, origin: tuple[int, int],
               scale: float, colour: tuple[int, int, int],
               outline: tuple[int, int, int] = (0, 0, 0), line_type: int = cv2.LINE_8) -> None:
    """Draw ``text`` with a dark outline that stays on the glyphs on any OpenCV.

    The outline is the text itself at thickness 1 stamped one pixel around, not a second
    pass at a larger thickness: OpenCV 5 advances each character further at a larger
    thickness, so an outline drawn thicker drifts off the text ("MOVEE").
    """
    x, y = origin
    for dx, dy in _OUTLINE_OFFSETS:
        cv2.putText(image, text, (x + dx, y + dy), FONT, scale, outline, 1, line_type)
    cv2.putText(image, text, origin, FONT, scale, colour, 1, line_type)


class Annotator:
    """Writes the annotated video of one session, frame by frame.

    H.264 (yuv420p, ``+faststart``) through PyAV, whose wheel ships the encoder, so that
    browsers and the report page play it; OpenCV's own writer gives MPEG-4 Part 2,
    which they do not.

    Args:
        path: the video to write (mp4).
        fps: the session's frame rate.
        size: ``(width, height)`` of the session's frames.
        activities: the recipe names, in the order the bars are drawn.
        panel_width: width (px) of the panel beside the frame.
    """

    def __init__(self, path: Path, fps: float, size: tuple[int, int],
                 activities: Sequence[str], panel_width: int = 220) -> None:
        self.path = path
        self.activities = list(activities)
        width, height = size
        self._size = (width + panel_width, height)
        self._tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
        try:
            self._container = av.open(str(self._tmp), mode="w", format="mp4",
                                      options={"movflags": "+faststart"})
        except (OSError, av.FFmpegError) as exc:
            raise SourceError(f"{path}: cannot write a video here ({exc})") from None
        rate = Fraction(fps).limit_denominator(1001)
        self._stream = self._container.add_stream("libx264", rate=rate)
        # 4:2:0 needs even sides: the frame is padded by a row or column if odd
        self._stream.width = self._size[0] + self._size[0] % 2
        self._stream.height = self._size[1] + self._size[1] % 2
        self._stream.pix_fmt = "yuv420p"
        # the fastest preset on one thread: about what OpenCV's MPEG-4 writer costs a frame
        self._stream.options = {"preset": "ultrafast", "crf": "23", "threads": "1"}
        self._outlines: list[tuple[npt.NDArray[np.int32], dict[str, Any]]] = []

    def state(self, event: dict[str, Any], masks: dict[str, npt.NDArray[np.bool_]]) -> None:
        """A new analysed state: its objects and their full-frame masks by id."""
        self._outlines = []
        for obj in event["objects"]:
            if obj["action"] == "REMOVE":
                continue  # gone: nothing to outline
            mask = masks.get(obj["id"])
            contour = np.zeros((0, 1, 2), np.int32)
            if mask is not None:
                found, _ = cv2.findContours(
                    mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE
                )
                if found:
                    contour = max(found, key=cv2.contourArea)
            self._outlines.append((contour, obj))

    def frame(self, bgr: npt.NDArray[np.uint8], record: dict[str, Any]) -> None:
        """Draw and write one frame with its ``frames.jsonl`` record."""
        canvas = np.zeros((self._size[1], self._size[0], 3), np.uint8)
        image = canvas[:, : bgr.shape[1]]
        image[:] = bgr
        for contour, obj in self._outlines:
            colour = ACTION_COLOURS.get(obj["action"], (255, 255, 255))
            x, y, w, h = obj["bbox"]
            if len(contour):
                cv2.drawContours(image, [contour], -1, colour, 2)
            else:
                cv2.rectangle(image, (x, y), (x + w, y + h), colour, 2)
            text = f"{obj['id']} {obj['distance']:.2f} {obj['action']}"
            draw_label(image, text, (x, max(12, y - 4)), 0.4, colour)
        cv2.putText(image, f"t {record['t']:.1f}s {record['motion']}", (8, 18), FONT, 0.5,
                    (255, 255, 255), 1)
        self._panel(canvas[:, bgr.shape[1]:], record)
        self._encode(canvas)

    def _encode(self, canvas: npt.NDArray[np.uint8]) -> None:
        pad_y, pad_x = self._stream.height - canvas.shape[0], self._stream.width - canvas.shape[1]
        if pad_x or pad_y:
            canvas = np.pad(canvas, ((0, pad_y), (0, pad_x), (0, 0)), mode="edge")
        picture = av.VideoFrame.from_ndarray(canvas, format="bgr24")
        for packet in self._stream.encode(picture):
            self._container.mux(packet)

    def _panel(self, panel: npt.NDArray[np.uint8], record: dict[str, Any]) -> None:
        panel[:] = 30
        y = 22
        episode = record.get("episode")
        title = f"episode {episode}: {record.get('activity') or '-'}" if episode is not None \
            else "no episode"
        cv2.putText(panel, title, (8, y), FONT, 0.45, (255, 255, 255), 1)
        accumulated = record["accumulated"]
        top = max(accumulated.values(), default=0.0) or 1.0
        for name in self.activities:
            y += 34
            instant = float(record["instant"].get(name, 0.0))
            acc = max(0.0, float(accumulated.get(name, 0.0)) / top)
            cv2.putText(panel, name, (8, y - 12), FONT, 0.4, (230, 230, 230), 1)
            cv2.rectangle(panel, (8, y - 8), (8 + int(200 * instant), y - 2), (0, 200, 255), -1)
            cv2.rectangle(panel, (8, y), (8 + int(200 * acc), y + 6), (80, 220, 80), -1)
        legend = ("orange: confidence, green: evidence" if "confidence" in record
                  else "orange: instant, green: accumulated")
        cv2.putText(panel, legend, (8, panel.shape[0] - 10), FONT, 0.33, (180, 180, 180), 1)

    def close(self) -> None:
        """Finish the file and move it into place."""
        for packet in self._stream.encode(None):  # what the encoder still holds
            self._container.mux(packet)
        self._container.close()
        self._tmp.replace(self.path)
