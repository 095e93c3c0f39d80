"""``kitchenact report``: one self-contained HTML page for a batch of ``run`` results.

Per session: the ``activity.png`` plot, the episodes, every object with its last record
and its actions over the session, a few key frames with what the analyser saw drawn on
them, ``annotated.mp4`` as a video, and the stage timings; given the truth, the evaluation
figures (the plot redrawn with the true segments, recognition, actions, localisation,
activities). A batch starts with a table of contents. Images are inlined (base64 ``data:``
URIs), so the page without its videos is a single file that can be mailed or archived;
the videos are linked relative to the page, to be kept beside it.

Key frames are the analysed states where something changed (an object added, removed or
moved), a few spread over the session. Their pictures come from ``annotated.mp4``
(``run --video``) or, without it, from ``results.mcap`` (``run --mcap``: the image and its
object annotations, drawn here); without either the page says how to get them.
"""

from __future__ import annotations

import base64
import html
import logging
import math
import os
import urllib.parse
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.activity.rescore import still_scenes_of
from kitchenact_cli.errors import SourceError
from kitchenact_cli.evaluation.evaluate import evaluate_session
from kitchenact_cli.outputs.annotate import draw_label
from kitchenact_cli.outputs.results import read_json, read_jsonl, write_text_atomic

log = logging.getLogger("kitchenact")

CHANGES = ("ADD", "REMOVE", "MOVE")
# what a stage's mean time is per, where not per frame (the lifted-object test runs on
# every other moving frame)
STAGE_UNITS = {
    "lifted": "tested moving frame", "segment": "analysed state", "recognise": "analysed state",
    "position": "analysed state", "actions": "analysed state",
}


@dataclass(frozen=True, slots=True)
class SessionSummary:
    """What the report shows of one session (for the command's summary table)."""

    name: str
    frames: int
    episodes: int
    activities: tuple[str, ...]
    objects_seen: int  # every object id the session's states held
    on_counter: int  # objects on the counter at the last state (what run's table counts)
    key_frames: int
    complete: bool
    anchor: str = ""  # the section's id on the page


@dataclass(frozen=True, slots=True)
class KeyFrame:
    """One key frame: JPEG bytes (downscaled, annotations drawn) and its caption."""

    frame: int
    t: float
    jpeg: bytes
    caption: str


def find_sessions(results_dir: Path) -> list[Path]:
    """List the session folders of a ``run --out`` folder (or the folder, if it is one).

    Raises:
        SourceError: the folder does not exist or holds no session results.

    """
    if not results_dir.is_dir():
        raise SourceError(f"{results_dir}: no such folder; pass a `kitchenact run --out` folder")
    if _is_session(results_dir):
        return [results_dir]
    found = sorted(p for p in results_dir.iterdir() if p.is_dir() and _is_session(p))
    if not found:
        raise SourceError(
            f"{results_dir}: no session results (frames.jsonl) in it or its sub-folders; "
            "pass the folder given to `kitchenact run --out`"
        )
    return found


def _is_session(folder: Path) -> bool:
    return (folder / "frames.jsonl").is_file() or (folder / "activities.json").is_file()


def object_histories(events: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """Every object of ``events.jsonl`` records: its last record plus its changes.

    Returns:
        one dict per object id, in order of first appearance: the object's last record
        (``id``, ``label``, ``distance``, ``x_mm``, ``y_mm``, ``bbox``, ``action``) with
        ``changes``: ``[(t, action)]`` of its ADD, REMOVE and MOVE states.

    """
    objects: dict[str, dict[str, Any]] = {}
    for event in events:
        for obj in event["objects"]:
            entry = objects.setdefault(obj["id"], {"changes": []})
            entry.update(obj)
            if obj["action"] in CHANGES:
                entry["changes"].append((float(event["t"]), obj["action"]))
    return list(objects.values())


def pick_key_frames(events: Sequence[dict[str, Any]], count: int) -> list[dict[str, Any]]:
    """Up to ``count`` states where something changed, spread evenly over the session."""
    changed = [e for e in events if any(o["action"] in CHANGES for o in e["objects"])]
    if len(changed) <= count:
        return changed
    picks = np.linspace(0, len(changed) - 1, count).round().astype(int)
    return [changed[i] for i in sorted(set(picks.tolist()))]


def _caption(event: dict[str, Any]) -> str:
    changes = [f"{o['id']} {o['action']}" for o in event["objects"] if o["action"] in CHANGES]
    return f"frame {event['frame']}, {event['t']:.1f} s: " + (", ".join(changes) or "no change")


def _small_jpeg(bgr: npt.NDArray[np.uint8], width: int = 480) -> bytes:
    # 480 px wide: small enough that a page of many sessions stays light
    if bgr.shape[1] > width:
        height = round(bgr.shape[0] * width / bgr.shape[1])
        bgr = np.asarray(cv2.resize(bgr, (width, height), interpolation=cv2.INTER_AREA),
                         np.uint8)
    ok, jpeg = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, 80])
    if not ok:
        raise ValueError("OpenCV could not encode a key frame as JPEG")
    return jpeg.tobytes()


def frames_from_video(video: Path, events: Sequence[dict[str, Any]]) -> list[KeyFrame]:
    """Take the key frames from ``annotated.mp4`` (one video frame per session frame)."""
    capture = cv2.VideoCapture(str(video))
    found = []
    try:
        for event in events:
            capture.set(cv2.CAP_PROP_POS_FRAMES, int(event["frame"]))
            ok, image = capture.read()
            if ok:
                found.append(KeyFrame(event["frame"], event["t"],
                                      _small_jpeg(np.asarray(image, np.uint8)),
                                      _caption(event)))
    finally:
        capture.release()
    return found


def frames_from_mcap(path: Path, events: Sequence[dict[str, Any]]) -> list[KeyFrame]:
    """Take the key frames from ``results.mcap``: images with their annotations drawn.

    Only the chunks around each key frame's time are read (the file's index), so a long
    session costs what a few frames cost.
    """
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    from kitchenact_cli.outputs.results_mcap import TOPICS

    found = []
    with path.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        if summary is None or summary.statistics is None:
            log.warning("%s: no summary (unfinished file?); no key frames from it", path)
            return []
        first_ns = summary.statistics.message_start_time
        for event in events:
            # a frame's stamp is the first frame's plus its t (s, rounded to 1 us)
            stamp = first_ns + round(float(event["t"]) * 1e9)
            image = annotations = None
            for _, channel, _, decoded in reader.iter_decoded_messages(
                topics=[TOPICS["image"], TOPICS["objects"]],
                starting_at=stamp - 2_000_000, ending_at=stamp + 2_000_000,
            ):
                if channel.topic == TOPICS["image"] and image is None:
                    image = decoded
                elif channel.topic == TOPICS["objects"] and annotations is None:
                    annotations = decoded
            if image is None:
                continue
            decoded_image = cv2.imdecode(np.frombuffer(image.data, np.uint8), cv2.IMREAD_COLOR)
            if decoded_image is None:
                continue
            bgr = np.asarray(decoded_image, np.uint8)
            if annotations is not None:
                draw_annotations(bgr, annotations)
            found.append(KeyFrame(event["frame"], event["t"], _small_jpeg(bgr), _caption(event)))
    return found


def draw_annotations(bgr: npt.NDArray[np.uint8], annotations: Any) -> None:
    """Draw a foxglove.ImageAnnotations (outlines and texts) onto ``bgr`` in place."""
    for points in annotations.points:
        colour = _bgr(points.outline_color)
        xy = np.array([[p.x, p.y] for p in points.points], np.int32).reshape(-1, 1, 2)
        if len(xy):
            cv2.polylines(bgr, [xy], True, colour, max(1, round(points.thickness or 1)))
    for text in annotations.texts:
        origin = (round(text.position.x), round(text.position.y))
        draw_label(bgr, text.text, origin, 0.4, _bgr(text.text_color))


def _bgr(colour: Any) -> tuple[int, int, int]:
    return (round(255 * colour.b), round(255 * colour.g), round(255 * colour.r))


def _table(headers: Sequence[str], rows: Iterable[Sequence[Any]], cls: str) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in headers)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(str(v))}</td>" for v in row) + "</tr>" for row in rows
    )
    return f'<table class="{cls}"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


def _img(data: bytes, mime: str, alt: str) -> str:
    encoded = base64.b64encode(data).decode("ascii")
    return f'<img src="data:{mime};base64,{encoded}" alt="{html.escape(alt)}">'


def _number(value: Any, digits: int = 1) -> str:
    return "-" if value is None else f"{float(value):.{digits}f}"


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" + ("" if n == 1 else "s")


def _dismissed(still_scenes: Any) -> str:
    """The meta line's ``, 2 still scenes dismissed (hand_in_view 2)``, from activities.json's
    ``still_scenes`` (empty when none was, or the run did not count them)."""
    known = still_scenes_of(still_scenes)
    if known is None or not known["dismissed"]:
        return ""
    steps = known["dismissed"]
    by_step = ", ".join(f"{d['step']} {d['count']}" for d in steps)
    return f", {_count(sum(d['count'] for d in steps), 'still scene')} dismissed ({by_step})"


def _top_scores(accumulated: dict[str, float], count: int = 3) -> str:
    best = sorted(accumulated.items(), key=lambda kv: -kv[1])[:count]
    return ", ".join(f"{name} {score:.2f}" for name, score in best)


def on_counter_at_end(events: Sequence[dict[str, Any]]) -> int:
    """Objects on the counter at the last analysed state (not removed): run's count."""
    if not events:
        return 0
    return len({o["id"] for o in events[-1]["objects"] if o["action"] != "REMOVE"})


def _pct(value: float | None) -> str:
    return "-" if value is None or math.isnan(value) else f"{100 * value:.1f}%"


def _evaluation(folder: Path, truth_file: Path, known_labels: Sequence[str] | None,
                episodes: Sequence[dict[str, Any]], title: str) -> list[str]:
    """The evaluation figures of one session against its truth, as HTML parts."""
    from kitchenact_cli.synth.truth import load_truth
    from kitchenact_cli.outputs.plot import render_activity

    try:
        summary = evaluate_session(folder, truth_file, known_labels).summary()
        segments = load_truth(truth_file).segments
    except SourceError as exc:
        return ["<h3>Evaluation</h3>", f'<p class="warning">{html.escape(str(exc))}</p>']
    loc = summary["localisation_mm"]
    parts = [f"<h3>Evaluation</h3><p>against {html.escape(str(truth_file))}</p>"]
    plot = render_activity(read_jsonl(folder / "frames.jsonl"), episodes, title,
                           [(s.start_t, s.end_t, s.label) for s in segments])
    parts.append(f'<figure class="plot">{_img(plot, "image/png", title + " with truth")}'
                 "<figcaption>scores with the true segments beside the episodes "
                 "found</figcaption></figure>")
    parts.append(_table(["measure", "value"], [
        ("objects recognised", _pct(summary["recognition"]["rate"])),
        ("actions correct", _pct(summary["actions"]["accuracy"])),
        ("localisation median (mm)", _number(loc["median"])),
        ("localisation p95 (mm)", _number(loc["p95"])),
        ("static states found", f"{summary['states']['matched']} / "
                                f"{summary['states']['total']}"),
        ("episodes right", f"{_pct(summary['episodes']['accuracy'])} of "
                           f"{summary['episodes']['count']}"),
        ("frame-wise activity", _pct(summary["frames"]["accuracy"])),
    ], "evaluation"))
    parts.append(_table(
        ["object", "TP", "FN", "FP", "TN", "accuracy", "localisation median (mm)"],
        ([r["object"], r["TP"], r["FN"], r["FP"], r["TN"], _pct(r["accuracy"]),
          _number(r["localisation_mm"]["median"])]
         for r in summary["recognition"]["per_object"]),
        "recognition",
    ))
    parts.append(_table(["true action", "found", "count"],
                        ([c["true"], c["found"], c["count"]]
                         for c in summary["actions"]["confusion"]), "actions"))
    return parts


def _video(folder: Path, page_dir: Path | None) -> str:
    video = folder / "annotated.mp4"
    if page_dir is None or not video.is_file():
        return ""
    link = urllib.parse.quote(Path(os.path.relpath(video, page_dir)).as_posix())
    return (f'<h3>Annotated video</h3><video class="annotated" controls muted '
            f'preload="auto" src="{html.escape(link)}"></video>'
            '<p class="note">annotated.mp4 (run --video), linked beside the page</p>')


def session_section(folder: Path, key_frames: int, page_dir: Path | None = None,
                    truth_file: Path | None = None,
                    known_labels: Sequence[str] | None = None) -> tuple[str, SessionSummary]:
    """Render the HTML section of one session folder; also return what it showed.

    Args:
        folder: the session's results.
        key_frames: at most this many key frames.
        page_dir: the folder of the page, to link ``annotated.mp4`` from (None: no video).
        truth_file: the session's truth, for the evaluation figures (None: none).
        known_labels: the enrolled objects (see ``evaluate_session``).
    """
    name = folder.name
    activities_path = folder / "activities.json"
    activities = read_json(activities_path) if activities_path.is_file() else None
    events = list(read_jsonl(folder / "events.jsonl")) \
        if (folder / "events.jsonl").is_file() else []
    anchor = "session-" + "".join(c if c.isalnum() else "-" for c in name)
    parts = [f'<section class="session" id="{anchor}"><h2>{html.escape(name)}</h2>']
    if activities is None:
        parts.append('<p class="warning">incomplete: no activities.json (the run did not '
                     "finish this session)</p>")
        frames = sum(1 for _ in read_jsonl(folder / "frames.jsonl")) \
            if (folder / "frames.jsonl").is_file() else 0
        episodes: list[dict[str, Any]] = []
    else:
        frames = int(activities["frames"])
        episodes = list(activities["episodes"])
        fps = float(activities["fps"])
        parts.append(
            f'<p class="meta">{frames} frames at {fps:.1f} fps ({frames / fps:.1f} s), '
            f"{_count(len(events), 'analysed state')}"
            f"{html.escape(_dismissed(activities.get('still_scenes')))}, "
            f"{_count(len(episodes), 'episode')}</p>"
        )
    plot = folder / "activity.png"
    if truth_file is not None and activities is not None:
        parts.extend(_evaluation(folder, truth_file, known_labels, episodes, name))
    elif plot.is_file():
        parts.append(f'<figure class="plot">{_img(plot.read_bytes(), "image/png", name)}'
                     "<figcaption>scores over time, episodes shaded</figcaption></figure>")

    parts.append("<h3>Episodes</h3>")
    if episodes:
        parts.append(_table(
            ["#", "start (s)", "end (s)", "activity", "accumulated (best three)"],
            ([e["index"], _number(e["start_t"]), _number(e["end_t"]), e["activity"] or "-",
              _top_scores(e.get("accumulated", {}))] for e in episodes),
            "episodes",
        ))
    else:
        parts.append("<p>no episode</p>")

    objects = object_histories(events)
    classes = _functional_classes(folder)
    parts.append("<h3>Objects</h3>")
    if objects:
        parts.append(_table(
            ["id", "label", "distance", "x (mm)", "y (mm)", "last action", "changes",
             *(["functional class"] if classes else [])],
            ([o["id"], o["label"], _number(o.get("distance"), 3), _number(o.get("x_mm")),
              _number(o.get("y_mm")), o["action"],
              ", ".join(f"{a} at {t:.1f} s" for t, a in o["changes"]) or "-",
              *([classes.get(o["id"], "-")] if classes else [])] for o in objects),
            "objects",
        ))
    else:
        parts.append("<p>no object seen</p>")

    pictures = _key_frames(folder, events, key_frames)
    parts.append("<h3>Key frames</h3>")
    if pictures:
        parts.append('<div class="keyframes">' + "".join(
            f'<figure class="keyframe">{_img(k.jpeg, "image/jpeg", k.caption)}'
            f"<figcaption>{html.escape(k.caption)}</figcaption></figure>" for k in pictures
        ) + "</div>")
    elif key_frames > 0:
        parts.append("<p>no key frames: run with --video or --mcap to have them</p>")
    parts.append(_video(folder, page_dir))

    if activities is not None and activities.get("timing_ms"):
        timing = activities["timing_ms"]
        parts.append("<h3>Timing</h3>")
        parts.append(_table(
            ["stage", "mean (ms)", "per"],
            ([stage, f"{ms:.2f}", STAGE_UNITS.get(stage, "frame")]
             for stage, ms in timing.items()),
            "timing",
        ))
    parts.append("</section>")
    summary = SessionSummary(
        name=name, frames=frames, episodes=len(episodes),
        activities=tuple(e["activity"] for e in episodes if e.get("activity")),
        objects_seen=len(objects), on_counter=on_counter_at_end(events),
        key_frames=len(pictures), complete=activities is not None, anchor=anchor,
    )
    return "\n".join(parts), summary


def _key_frames(folder: Path, events: Sequence[dict[str, Any]], count: int) -> list[KeyFrame]:
    picked = pick_key_frames(events, count) if count > 0 else []
    if not picked:
        return []
    if (folder / "annotated.mp4").is_file():
        return frames_from_video(folder / "annotated.mp4", picked)
    if (folder / "results.mcap").is_file():
        return frames_from_mcap(folder / "results.mcap", picked)
    return []


def _functional_classes(folder: Path) -> dict[str, str]:
    path = folder / "objects.json"
    if not path.is_file():
        return {}
    objects = read_json(path).get("objects", [])
    classes = {o["id"]: o.get("functional_class") or "-" for o in objects if "id" in o}
    # the column only when some object has a class (run --functional-model)
    return classes if any(c != "-" for c in classes.values()) else {}


STYLE = """
body { font-family: system-ui, sans-serif; margin: 1.5em; color: #222; }
table { border-collapse: collapse; margin: 0.5em 0 1em; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.6em; text-align: left; }
th { background: #f0f0f0; }
section.session { border-top: 2px solid #888; margin-top: 2em; }
figure { margin: 0.5em; display: inline-block; vertical-align: top; }
figure.plot img { max-width: 100%; }
figcaption { font-size: 0.85em; color: #555; max-width: 480px; }
video.annotated { max-width: 100%; }
nav.contents ol { columns: 3; }
.warning { color: #a00; }
#image-check { color: #555; font-size: 0.85em; }
"""

# Says on the page whether every picture and video decoded (and lets a headless browser
# check it).
CHECK_SCRIPT = """
function showCheck() {
  var images = Array.prototype.slice.call(document.images);
  var shown = images.filter(function (i) { return i.complete && i.naturalWidth > 0; });
  var videos = Array.prototype.slice.call(document.getElementsByTagName("video"));
  var playable = videos.filter(function (v) { return v.readyState >= 2 && v.videoWidth > 0; });
  var line = document.getElementById("image-check");
  line.dataset.shown = shown.length;
  line.dataset.total = images.length;
  line.dataset.videosPlayable = playable.length;
  line.dataset.videos = videos.length;
  line.textContent = shown.length + " of " + images.length + " images shown" +
    (videos.length ? ", " + playable.length + " of " + videos.length + " videos playable" : "");
}
window.addEventListener("load", function () {
  showCheck();
  Array.prototype.forEach.call(document.getElementsByTagName("video"), function (v) {
    v.addEventListener("loadeddata", showCheck);
    if (v.readyState < 2) { v.load(); }
  });
});
"""


def build_report(results_dir: Path, out: Path | None = None, key_frames: int = 4,
                 title: str | None = None, truth: dict[Path, Path] | None = None,
                 known_labels: Sequence[str] | None = None,
                 ) -> tuple[Path, list[SessionSummary]]:
    """Write the HTML report of a batch.

    Args:
        results_dir: a ``run --out`` folder (or one session's folder).
        out: the page to write (default ``results_dir/report.html``), atomically.
        key_frames: at most this many key frames per session (0: none).
        title: the page's title (default: the folder's name).
        truth: session folder -> its truth file, for the evaluation figures.
        known_labels: the enrolled objects (distractors found unknown are right).

    Returns:
        the page written and what it shows of each session.

    Raises:
        SourceError: no session results in the folder, or a result file is damaged.

    """
    folders = find_sessions(results_dir)
    out = out if out is not None else results_dir / "report.html"
    title = title or f"kitchenact report: {results_dir.resolve().name}"
    sections, summaries = [], []
    truth = {folder.resolve(): file for folder, file in (truth or {}).items()}
    for folder in folders:
        section, summary = session_section(folder, key_frames, out.resolve().parent,
                                           truth.get(folder.resolve()), known_labels)
        sections.append(section)
        summaries.append(summary)
    overview = _table(
        ["session", "frames", "episodes", "activities", "objects seen", "on counter at end",
         "state"],
        ([s.name, s.frames, s.episodes, ", ".join(s.activities) or "-", s.objects_seen,
          s.on_counter, "complete" if s.complete else "incomplete"] for s in summaries),
        "overview",
    )
    contents = ""
    if len(summaries) > 1:
        contents = '<nav class="contents"><strong>Contents</strong><ol>' + "".join(
            f'<li><a href="#{s.anchor}">{html.escape(s.name)}</a></li>' for s in summaries
        ) + "</ol></nav>"
    page = (
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
        f"<title>{html.escape(title)}</title><style>{STYLE}</style></head><body>"
        f"<h1>{html.escape(title)}</h1><p>{_count(len(summaries), 'session')} from "
        f"{html.escape(str(results_dir))}</p>{contents}{overview}\n" + "\n".join(sections)
        + '\n<p id="image-check">images not checked yet</p>'
        f"<script>{CHECK_SCRIPT}</script></body></html>\n"
    )
    write_text_atomic(out, page)
    return out, summaries
