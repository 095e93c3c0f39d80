"""kitchenact report: the HTML page of a batch, checked in headless Chromium."""

from __future__ import annotations

import json
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import pytest
from typer.testing import CliRunner

from kitchenact_cli.cli import app
from tests.truth_files import truth_object, write_truth
from kitchenact_cli.outputs.report import object_histories, pick_key_frames
from kitchenact_cli.outputs.results import read_jsonl
from tests.scene import SHORT, enroll_and_run, make_scene

CHROMIUM = Path("/usr/bin/chromium")


@pytest.fixture(scope="module")
def batch(tmp_path_factory) -> Path:
    """Two sessions: one run with --video, one with --mcap, and a third left unfinished."""
    scene = make_scene(tmp_path_factory.mktemp("report_scene"),
                       sessions=[("with_video", SHORT), ("with_mcap", SHORT)])
    out = scene["root"] / "results"
    enroll_and_run(scene, ["with_video"], out, "--video")
    enroll_and_run(scene, ["with_mcap"], out, "--mcap")
    (out / "with_video" / "objects.json").write_text(json.dumps({"objects": [
        {"id": "red#1", "label": "red", "string": "IIAACUUL", "functional_class": "container"}]}))
    unfinished = out / "unfinished"
    unfinished.mkdir()
    (unfinished / "frames.jsonl").write_text(
        (out / "with_mcap" / "frames.jsonl").read_text().splitlines(keepends=True)[0]
    )
    return out


@pytest.fixture(scope="module")
def page(batch: Path) -> Path:
    done = CliRunner().invoke(app, ["report", str(batch), "--out", str(batch / "batch.html")])
    assert done.exit_code == 0, (done.output, done.exception)
    assert "with_video" in done.output and "incomplete" in done.output
    return batch / "batch.html"


class _Texts(HTMLParser):
    """Text of every h2, of the rows of each table class, and the image-check line."""

    def __init__(self) -> None:
        super().__init__()
        self.h2: list[str] = []
        self.rows: dict[str, list[list[str]]] = {}
        self.check: dict[str, str] = {}
        self.captions: list[str] = []
        self._where: list[str] = []
        self._table = ""
        self._row: list[str] | None = None

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        self._where.append(tag)
        if tag == "table":
            self._table = attrs.get("class", "")
            self.rows.setdefault(self._table, [])
        elif tag == "tr" and "tbody" in self._where:
            self._row = []
        elif tag == "p" and attrs.get("id") == "image-check":
            self.check = {k: v or "" for k, v in attrs.items()}

    def handle_endtag(self, tag):
        while self._where and self._where.pop() != tag:
            pass
        if tag == "tr" and self._row is not None:
            self.rows[self._table].append(self._row)
            self._row = None

    def handle_data(self, data):
        if not self._where:
            return
        if self._where[-1] == "h2":
            self.h2.append(data)
        elif self._where[-1] == "td" and self._row is not None:
            self._row.append(data)
        elif self._where[-1] == "figcaption":
            self.captions.append(data)
        elif self._where[-1] == "p" and "id" in self.check and "text" not in self.check:
            self.check["text"] = data


def _dump_dom(page: Path, profile: Path) -> str:
    done = subprocess.run(
        [str(CHROMIUM), "--headless", "--no-sandbox", "--disable-gpu",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--no-first-run", f"--user-data-dir={profile}", "--virtual-time-budget=5000",
         "--dump-dom", page.as_uri()],
        capture_output=True, text=True, timeout=90, check=False,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


@pytest.mark.skipif(not CHROMIUM.is_file(),
                    reason="no /usr/bin/chromium (apt-get install chromium)")
def test_page_shows_sessions_episodes_and_decoded_images(page: Path, batch: Path,
                                                        tmp_path: Path) -> None:
    parsed = _Texts()
    parsed.feed(_dump_dom(page, tmp_path / "profile"))
    assert parsed.h2 == ["unfinished", "with_mcap", "with_video"]
    episodes = sum(len(json.loads((batch / s / "activities.json").read_text())["episodes"])
                   for s in ("with_mcap", "with_video"))
    assert episodes >= 2
    assert len(parsed.rows["episodes"]) == episodes
    assert all(row[3] == "redblue" for row in parsed.rows["episodes"])
    # objects: red#1 in both sessions, added then moved
    objects = parsed.rows["objects"]
    assert [row[0] for row in objects] == ["red#1", "red#1"]
    assert all(row[5] == "MOVE" and row[6].startswith("ADD at") for row in objects)
    # the functional class where the session has objects.json (with_video only)
    assert len(objects[0]) == 7 and objects[1][7] == "container"
    # the overview says which session is unfinished
    overview = {row[0]: row[-1] for row in parsed.rows["overview"]}
    assert overview == {"unfinished": "incomplete", "with_mcap": "complete",
                        "with_video": "complete"}
    # two plots and key frames from the video and from the MCAP, every one decoded
    key_frames = [c for c in parsed.captions if c.startswith("frame ")]
    assert len(key_frames) == 4 and all("red#1" in c for c in key_frames)
    assert parsed.check["data-total"] == str(2 + len(key_frames))
    assert parsed.check["data-shown"] == parsed.check["data-total"]
    assert len(parsed.rows["timing"]) >= 4


def test_page_is_self_contained(page: Path) -> None:
    text = page.read_text()
    assert "src=\"http" not in text and "href=\"http" not in text
    assert text.count("data:image/png;base64,") == 2
    assert text.count("data:image/jpeg;base64,") == 4


def test_histories_and_key_frame_choice(batch: Path) -> None:
    events = list(read_jsonl(batch / "with_mcap" / "events.jsonl"))
    histories = object_histories(events)
    assert [h["id"] for h in histories] == ["red#1"]
    assert [a for _, a in histories[0]["changes"]] == ["ADD", "MOVE"]
    assert histories[0] == {**events[-1]["objects"][0], "changes": histories[0]["changes"]}
    made = [{"frame": i, "t": i / 10, "objects": [
        {"id": "a#1", "action": "MOVE" if i % 3 == 0 else "UNCHANGED"}]} for i in range(30)]
    picked = pick_key_frames(made, 4)
    assert [e["frame"] for e in picked] == [0, 9, 18, 27]
    assert pick_key_frames(made[:4], 4) == [made[0], made[3]]


def test_report_of_a_folder_without_results_fails_clearly(tmp_path: Path) -> None:
    done = CliRunner().invoke(app, ["report", str(tmp_path)])
    assert done.exit_code == 2
    assert "no session results" in done.output



def _truth_from_results(session: Path, out: Path) -> Path:
    """A truth file that says what the session's results say (so every score is right)."""
    events = list(read_jsonl(session / "events.jsonl"))
    activities = json.loads((session / "activities.json").read_text())
    states = [{"t": e["t"], "objects": [
        truth_object(o["label"], o["id"], o["x_mm"], o["y_mm"], o["action"])
        for o in e["objects"] if o["action"] != "REMOVE"]} for e in events]
    segments = [{"start_t": e["start_t"], "end_t": e["end_t"], "label": e["activity"]}
                for e in activities["episodes"] if e["activity"]]
    return write_truth(out, activities["frames"], states, segments)


@pytest.fixture(scope="module")
def evaluated(batch: Path, tmp_path_factory) -> tuple[Path, str]:
    truth = tmp_path_factory.mktemp("truth")
    _truth_from_results(batch / "with_video", truth / "with_video.truth.yaml")
    page = batch / "evaluated.html"
    done = CliRunner().invoke(app, ["report", str(batch), "--out", str(page), "--truth",
                                    str(truth), "--models", str(batch.parent / "objects.yaml")])
    assert done.exit_code == 0, (done.output, done.exception)
    return page, page.read_text()


def test_evaluation_figures_beside_the_session_with_truth(evaluated) -> None:
    page, text = evaluated
    parsed = _Texts()
    parsed.feed(text)
    measures = {row[0]: row[1] for row in parsed.rows["evaluation"]}  # with_video only
    assert measures["objects recognised"] == "100.0%"
    assert measures["actions correct"] == "100.0%"
    assert measures["episodes right"].startswith("100.0%")
    assert [row[0] for row in parsed.rows["recognition"]] == ["red"]
    assert "scores with the true segments beside the episodes found" in parsed.captions
    # the plot redrawn with the truth replaces activity.png there: still two plots
    assert text.count("data:image/png;base64,") == 2


def test_contents_link_every_section_and_the_video_is_linked_beside_the_page(
        page: Path, batch: Path) -> None:
    import re

    text = page.read_text()
    links = re.findall(r'<nav class="contents">.*?</nav>', text, re.S)[0]
    targets = re.findall(r'href="#([^"]+)"', links)
    assert len(targets) == 3
    assert all(f'id="{t}"' in text for t in targets)
    videos = re.findall(r'<video[^>]* src="([^"]+)"', text)
    assert len(videos) == 1  # with_video only
    assert (page.parent / videos[0]).resolve() == (batch / "with_video" / "annotated.mp4")


def test_functional_column_only_when_an_object_has_a_class(batch: Path, tmp_path) -> None:
    import shutil

    from kitchenact_cli.outputs.report import session_section

    copy = tmp_path / "with_video"
    shutil.copytree(batch / "with_video", copy)
    (copy / "objects.json").write_text(json.dumps({"objects": [
        {"id": "red#1", "label": "red", "string": "IIAACUUL", "functional_class": None}]}))
    section, _ = session_section(copy, key_frames=0)
    assert "functional class" not in section
    (copy / "objects.json").write_text(json.dumps({"objects": [
        {"id": "red#1", "label": "red", "string": "IIAACUUL", "functional_class": "tool"}]}))
    section, _ = session_section(copy, key_frames=0)
    assert "<th>functional class</th>" in section and "<td>tool</td>" in section


def test_the_still_scenes_dismissed_are_said_by_step(batch: Path, tmp_path) -> None:
    import shutil

    from kitchenact_cli.outputs.report import session_section

    copy = tmp_path / "with_video"
    shutil.copytree(batch / "with_video", copy)
    activities = json.loads((copy / "activities.json").read_text())
    assert activities["still_scenes"]["dismissed"] == []  # none in the test scene
    section, _ = session_section(copy, key_frames=0)
    assert "dismissed" not in section
    activities["still_scenes"]["dismissed"] = [{"step": "arm_in_view", "count": 2},
                                               {"step": "hand_in_view", "count": 1}]
    (copy / "activities.json").write_text(json.dumps(activities))
    section, _ = session_section(copy, key_frames=0)
    assert "3 still scenes dismissed (arm_in_view 2, hand_in_view 1), " in section


def test_objects_seen_and_on_counter_at_end_are_named_and_match_run(batch: Path) -> None:
    from kitchenact_cli.outputs.report import on_counter_at_end, session_section

    _, summary = session_section(batch / "with_mcap", key_frames=0)
    events = list(read_jsonl(batch / "with_mcap" / "events.jsonl"))
    assert summary.objects_seen == len(object_histories(events))
    assert summary.on_counter == on_counter_at_end(events) == 1
    result = CliRunner().invoke(app, ["report", str(batch), "--out", str(batch / "x.html")],
                                env={"COLUMNS": "200"})
    assert "objects seen" in result.output and "on counter at end" in result.output


@pytest.mark.skipif(not CHROMIUM.is_file(),
                    reason="no /usr/bin/chromium (apt-get install chromium)")
def test_the_annotated_video_plays_in_the_page(page: Path, tmp_path: Path) -> None:
    parsed = _Texts()
    parsed.feed(_dump_dom(page, tmp_path / "profile"))
    assert parsed.check["data-videos"] == "1"
    assert parsed.check["data-videos-playable"] == "1"
