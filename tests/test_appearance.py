"""The appearance baseline: SIFT in masks, the vocabulary file, histograms, the combined kernel."""

from __future__ import annotations

import json
import zipfile

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from kitchenact_cli.cli import app
from kitchenact_cli.config import SegmentConfig
from kitchenact_cli.errors import ModelError
from kitchenact_cli.functional import evaluate as ev
from kitchenact_cli.functional.appearance import (
    SessionFeatures,
    Vocabulary,
    intersection_gram,
    object_descriptors,
    object_histograms,
)
from kitchenact_cli.functional.kernel import StringKernel
from kitchenact_cli.functional.strings import read_strings, run_records


def _features(rng: np.random.Generator, objects: int = 3, views: int = 4) -> SessionFeatures:
    chunks, owners, ids, frames = [], [], [], []
    for v in range(objects * views):
        n = int(rng.integers(0, 30)) if v % 5 else 0  # some views without any feature
        chunks.append(rng.random((n, 128), dtype=np.float32) * 100 + 20 * (v % objects))
        owners.append(np.full(n, v, np.int32))
        ids.append(f"obj#{v % objects + 1}")
        frames.append(10 * (v // objects))
    return SessionFeatures(
        np.concatenate(chunks),
        np.concatenate(owners),
        np.array(ids, dtype=np.str_),
        np.array(frames, np.int64),
    )


def test_vocabulary_round_trip_without_pickle(tmp_path):
    rng = np.random.default_rng(1)
    descriptors = rng.random((600, 128), dtype=np.float32)
    vocab = Vocabulary.learn(descriptors, words=12, sample=400, seed=3)
    assert vocab.meta["sample"] == 400 and vocab.words == 12
    path = tmp_path / "vocab.npz"
    vocab.save(path)
    with np.load(path, allow_pickle=False) as data:  # raises on any pickled array
        assert set(data.files) == {"centres", "meta"}
        assert data["centres"].dtype == np.float32
    with zipfile.ZipFile(path) as archive:
        assert sorted(archive.namelist()) == ["centres.npy", "meta.npy"]
    loaded = Vocabulary.load(path)
    np.testing.assert_array_equal(loaded.centres, vocab.centres)
    assert loaded.meta == vocab.meta
    probe = rng.random((50, 128), dtype=np.float32)
    np.testing.assert_array_equal(loaded.assign(probe), vocab.assign(probe))
    # nearest centre by brute force
    brute = np.argmin(((probe[:, None, :] - vocab.centres[None]) ** 2).sum(axis=2), axis=1)
    np.testing.assert_array_equal(vocab.assign(probe), brute)


def test_vocabulary_file_errors(tmp_path):
    bad = tmp_path / "bad.npz"
    np.savez(bad, centres=np.zeros((3, 128), np.float32))
    with pytest.raises(ModelError, match="not a kitchenact visual vocabulary"):
        Vocabulary.load(bad)
    with pytest.raises(ModelError, match="cannot read"):
        Vocabulary.load(tmp_path / "missing.npz")
    with pytest.raises(ValueError, match="cannot make"):
        Vocabulary.learn(np.zeros((5, 128), np.float32), words=10)


def test_histograms_sum_to_one(tmp_path):
    rng = np.random.default_rng(2)
    features = _features(rng)
    features.save(tmp_path / "appearance.npz")
    features = SessionFeatures.load(tmp_path / "appearance.npz")
    vocab = Vocabulary.learn(features.descriptors, words=8, seed=0)
    for frames in ("one", "all"):
        hists = object_histograms(features, vocab, frames, np.random.default_rng(0))
        assert sorted(hists) == ["obj#1", "obj#2", "obj#3"]
        for h in hists.values():
            assert h.shape == (8,) and h.min() >= 0
            assert h.sum() == pytest.approx(1.0)
    # "all" pools every view: the counts of all of obj#1's descriptors
    pooled = np.concatenate(features.views_of("obj#1"))
    expected = np.bincount(vocab.assign(pooled), minlength=8) / len(pooled)
    np.testing.assert_allclose(object_histograms(features, vocab, "all")["obj#1"], expected)


def _textured(rng: np.random.Generator, size: int = 40) -> np.ndarray:
    """A coloured object with corners and blobs, BGR uint8 (size, size, 3)."""
    patch = np.full((size, size, 3), (40, 60, 200), np.uint8)
    for _ in range(8):
        x, y = (int(v) for v in rng.integers(4, size - 4, 2))
        colour = tuple(int(v) for v in rng.integers(0, 255, 3))
        cv2.circle(patch, (x, y), int(rng.integers(2, 6)), colour, -1)
        cv2.rectangle(patch, (x - 3, y - 3), (x + 2, y + 4), colour[::-1], 1)
    return patch


def test_object_descriptors_only_inside_the_mask():
    rng = np.random.default_rng(3)
    counter = np.full((120, 160, 3), 150, np.uint8) + rng.integers(
        0, 6, (120, 160, 3), dtype=np.uint8
    )
    reference = counter.astype(np.float32)
    sift = cv2.SIFT_create()
    gains = np.ones(3, np.float32)
    alone = counter.copy()
    alone[40:80, 20:60] = _textured(rng)
    both = alone.copy()
    both[40:80, 100:140] = _textured(rng)  # another object, right of the bbox
    bbox = (20, 40, 40, 40)
    found = object_descriptors(alone, reference, bbox, sift, SegmentConfig(), gains)
    assert found.shape[0] > 5 and found.shape[1] == 128
    again = object_descriptors(both, reference, bbox, sift, SegmentConfig(), gains)
    assert again.shape == found.shape  # the other object's features are not this one's
    wide = object_descriptors(both, reference, (20, 40, 120, 40), sift, SegmentConfig(), gains)
    assert wide.shape[0] > found.shape[0] + 5
    # the gap between the two objects is counter: a bbox over it alone has no feature
    gap = object_descriptors(both, reference, (68, 40, 26, 40), sift, SegmentConfig(), gains)
    assert gap.shape == (0, 128)
    # a bbox of plain counter has no foreground, so no feature
    empty = object_descriptors(counter, reference, bbox, sift, SegmentConfig(), gains)
    assert empty.shape == (0, 128)


def test_intersection_gram_psd_unit_diagonal():
    rng = np.random.default_rng(4)
    rows = rng.random((9, 20))
    rows /= rows.sum(axis=1, keepdims=True)
    rows[3] = 0.0  # an object without features
    gram = intersection_gram(rows)
    np.testing.assert_allclose(np.diag(gram), 1.0)
    assert gram[3, [0, 1, 2, 4]].max() == 0.0
    assert np.linalg.eigvalsh(gram).min() > -1e-10
    np.testing.assert_allclose(
        intersection_gram(rows[:4], rows),
        gram[:4] * (1 - np.eye(4, 9)) + np.eye(4, 9) * (rows[:4].sum(axis=1) > 0)[:, None],
    )


def _toy(rng: np.random.Generator, n_per: int = 6):
    """Strings that tell classes a/b apart, histograms that tell classes a/c apart."""
    strings, classes, ids, hists = [], [], [], []
    patterns = {"a": "IACUCLI", "b": "ILACCAI", "c": "IACUCLI"}
    looks = {"a": 0, "b": 0, "c": 1}
    for c, pattern in patterns.items():
        for i in range(n_per):
            strings.append("".join(ch * int(rng.integers(2, 6)) for ch in pattern))
            h = rng.random(10) * 0.3
            h[looks[c] * 5 : looks[c] * 5 + 5] += 1.0
            hists.append(h / h.sum())
            classes.append(c)
            ids.append(f"{c}{i}")
    return strings, classes, ids, np.array(hists)


def test_combined_kernel_psd_and_helps():
    rng = np.random.default_rng(5)
    strings, classes, ids, hists = _toy(rng)
    s_gram = StringKernel("ssk", 2, 0.9).gram(strings)
    a_gram = intersection_gram(hists)
    for w in ev.WEIGHTS:
        assert np.linalg.eigvalsh(ev.combine(s_gram, a_gram, w)).min() > -1e-9
    splits = ev.random_splits(classes, ids, 20, seed=1)
    string_only = ev.evaluate_kernel(s_gram, classes, ids, splits, "ssk")
    appearance = ev.evaluate_kernel(a_gram, classes, ids, splits, "appearance")
    combined = ev.evaluate_combined(s_gram, a_gram, classes, ids, splits, "combined")
    # neither kernel alone separates the three classes, the sum does
    assert combined.mean > max(string_only.mean, appearance.mean) + 0.1
    assert combined.chosen_weight is not None
    assert np.all((combined.chosen_weight > 0) & (combined.chosen_weight < 1))
    assert "weight" in combined.to_dict()


def test_weight_chosen_inside_the_training_half(monkeypatch):
    rng = np.random.default_rng(6)
    strings, classes, ids, hists = _toy(rng)
    s_gram = StringKernel("ssk", 2, 0.9).gram(strings)
    a_gram = intersection_gram(hists)
    splits = ev.random_splits(classes, ids, 5, seed=2)
    seen: list[int] = []
    real = ev.select_weight_c

    def spy(sg, ag, codes, groups, *args):
        seen.append(sg.shape[0])
        return real(sg, ag, codes, groups, *args)

    monkeypatch.setattr(ev, "select_weight_c", spy)
    first = ev.evaluate_combined(s_gram, a_gram, classes, ids, splits, "combined")
    assert seen == [train.size for train, _ in splits]
    # spoil every kernel value that involves a test string: the chosen weights and C
    # cannot change, as the choice never sees them
    for s, (train, test) in enumerate(splits):
        spoilt_s, spoilt_a = s_gram.copy(), a_gram.copy()
        spoilt_s[test] = spoilt_s[:, test] = 0.123
        spoilt_a[test] = spoilt_a[:, test] = 0.456
        again = ev.evaluate_combined(spoilt_s, spoilt_a, classes, ids, [(train, test)], "c")
        assert again.chosen_weight[0] == first.chosen_weight[s]
        assert again.chosen_c[0] == first.chosen_c[s]


def _run_results(root, rng: np.random.Generator):
    """Two sessions of run results with objects.json and appearance.npz."""
    patterns = {"cup": "IACUCLI", "spoon": "ILACCAI", "milk": "IAUUUCLI"}
    for session in ("s1", "s2", "s3"):
        folder = root / session
        folder.mkdir(parents=True)
        objects = [{"id": f"{label}#1", "label": label,
                    "string": "".join(ch * int(rng.integers(2, 6)) for ch in p)}
                   for label, p in patterns.items()]  # fmt: skip
        (folder / "objects.json").write_text(json.dumps({"objects": objects}))
        chunks, owners, view_ids = [], [], []
        for v, label in enumerate(list(patterns) * 2):
            n = int(rng.integers(5, 20))
            shift = 40 * list(patterns).index(label)
            chunks.append(rng.random((n, 128), dtype=np.float32) * 20 + shift)
            owners.append(np.full(n, v, np.int32))
            view_ids.append(f"{label}#1")
        SessionFeatures(np.concatenate(chunks), np.concatenate(owners),
                        np.array(view_ids, np.str_), np.arange(6, dtype=np.int64)
                        ).save(folder / "appearance.npz")  # fmt: skip


def test_cli_vocabulary_strings_evaluate_plots(tmp_path):
    rng = np.random.default_rng(7)
    results = tmp_path / "results"
    _run_results(results, rng)
    runner = CliRunner()
    vocab = tmp_path / "vocab.npz"
    done = runner.invoke(app, ["functional", "vocabulary", str(results), "--words", "6",
                               "--out", str(vocab)])  # fmt: skip
    assert done.exit_code == 0, done.output
    strings = tmp_path / "s.jsonl"
    done = runner.invoke(app, ["functional", "strings", str(results), "--vocabulary", str(vocab),
                               "--out", str(strings)])  # fmt: skip
    assert done.exit_code == 0, done.output
    records = read_strings(strings)
    assert {r["id"] for r in records} >= {"s1/cup#1", "s2/cup#1", "s3/milk#1"}
    assert all(sum(r["appearance"]) == pytest.approx(1.0, abs=1e-4) for r in records)
    plots = tmp_path / "plots"
    done = runner.invoke(app, ["functional", "evaluate", str(strings), "--splits", "4", "--k", "2",
                               "--plots", str(plots), "--json"])  # fmt: skip
    assert done.exit_code == 0, done.output
    report = json.loads(done.stdout)
    names = [r["kernel"] for r in report["random_splits"]]
    assert names == ["ssk K=2", "hist", "appearance", "combined (ssk K=3 + appearance)"]
    pngs = sorted(p.name for p in plots.glob("*.png"))
    assert "similarity_appearance.png" in pngs and "confusion_appearance.png" in pngs
    assert len([p for p in pngs if p.startswith("confusion_")]) == 4
    assert len([p for p in pngs if p.startswith("similarity_")]) == 4
    for png in plots.glob("*.png"):
        image = cv2.imread(str(png))
        assert image is not None and image.shape[0] > 200 and image.std() > 5


def test_strings_without_appearance_file_is_an_error(tmp_path):
    rng = np.random.default_rng(8)
    _run_results(tmp_path / "r", rng)
    (tmp_path / "r" / "s2" / "appearance.npz").unlink()
    vocab = Vocabulary(rng.random((4, 128), dtype=np.float32) * 40, {})
    with pytest.raises(Exception, match="functional appearance"):
        run_records([tmp_path / "r"], {"cup": "container"}, vocab)


def test_appearance_command_reads_the_states_of_run(tmp_path):
    rng = np.random.default_rng(9)
    counter = np.full((120, 160, 3), (90, 120, 150), np.uint8)
    thing = _textured(rng)
    video = tmp_path / "session.mp4"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"mp4v"), 15, (160, 120))
    for i in range(20):
        image = cv2.add(counter, rng.integers(0, 4, counter.shape, dtype=np.uint8))
        if i >= 8:
            image[40:80, 60:100] = thing
        writer.write(image)
    writer.release()
    results = tmp_path / "results" / "session"
    results.mkdir(parents=True)
    events = [
        {"frame": 5, "t": 0.33, "objects": []},
        {"frame": 12, "t": 0.8, "objects": [
            {"id": "cup#1", "label": "cup", "bbox": [60, 40, 40, 40], "action": "ADD"}]},
        {"frame": 16, "t": 1.07, "objects": [
            {"id": "cup#1", "label": "cup", "bbox": [60, 40, 40, 40], "action": "UNCHANGED"},
            {"id": "milk#1", "label": "milk", "bbox": [5, 5, 30, 30], "action": "REMOVE"}]},
    ]  # fmt: skip
    (results / "events.jsonl").write_text("".join(json.dumps(e) + "\n" for e in events))
    done = CliRunner().invoke(
        app, ["functional", "appearance", str(video), "--results", str(tmp_path / "results")]
    )
    assert done.exit_code == 0, done.output
    found = SessionFeatures.load(results / "appearance.npz")
    assert found.view_ids.tolist() == ["cup#1", "cup#1"]  # the removed milk is left out
    assert found.view_frames.tolist() == [12, 16]
    views = found.views_of("cup#1")
    assert all(v.shape[0] > 5 for v in views)
    # a state past the recording's end: one line, exit 2
    events.append({"frame": 99, "t": 6.6, "objects": events[1]["objects"]})
    (results / "events.jsonl").write_text("".join(json.dumps(e) + "\n" for e in events))
    done = CliRunner().invoke(
        app, ["functional", "appearance", str(video), "--results", str(tmp_path / "results")]
    )
    assert done.exit_code == 2
    assert "past the recording's end" in done.output
