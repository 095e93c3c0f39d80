"""The appearance baseline: SIFT bag of visual words of each object, intersection kernel.

Pieropan et al. (2013) compare their interaction strings with how objects *look*: SIFT features at
interest points inside each object hypothesis' mask, a visual vocabulary of 300 words
learned by k-means on a random subset of all features, each object represented by the
normalised visual-word histogram of one random frame in which it was seen, compared with
the histogram intersection kernel and classified by the same SVM.

Here the frames are the static states ``run`` analysed (``events.jsonl``: every object's
bbox per state); the recording is read again and, per state and object, the mask is the
foreground of its bbox against the empty counter (:func:`~kitchenact_cli.vision.segment.foreground_mask`,
the reference averaged from the first frames as ``run`` does), so ``run`` itself needs no
change. Three steps:

1. :func:`extract_session`: SIFT descriptors of every object in every analysed state,
   written next to the run results as ``appearance.npz`` (:class:`SessionFeatures`).
2. :meth:`Vocabulary.learn`: k-means (scikit-learn's ``MiniBatchKMeans``) on a random
   subset of the descriptors of many sessions; saved as ``.npz`` holding the word centres
   and a JSON metadata string, read with ``allow_pickle=False``.
3. :func:`object_histograms`: per object the word histogram of one random view (the
   protocol of Pieropan et al. 2013) or of all its views pooled; the strings file carries it as
   ``appearance`` (:func:`~kitchenact_cli.functional.strings.run_records`).

The vocabulary is learned without labels on features of all sessions given to it (as the
seed does); the SVM's splits then keep instances apart as for the strings.
"""

from __future__ import annotations

import io
import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from kitchenact_cli.config import FunctionalConfig, SegmentConfig
from kitchenact_cli.errors import ModelError, SourceError
from kitchenact_cli.outputs.results import write_bytes_atomic
from kitchenact_cli.state.actions import ActionKind
from kitchenact_cli.vision.geometry import Box
from kitchenact_cli.user_files import read_text
from kitchenact_cli.vision.segment import exposure_gains, foreground_mask

FEATURES_FILE = "appearance.npz"
"""Name of the per-session descriptor file next to ``events.jsonl``."""

VOCABULARY_FORMAT = "kitchenact-visual-vocabulary"
VOCABULARY_VERSION = 1
DESCRIPTOR_SIZE = 128  # SIFT
CONTEXT_PX = FunctionalConfig().appearance_context_px  # image kept around a bbox (px)
FRAMES = ("one", "all")


def _save_npz_atomic(path: Path, arrays: dict[str, npt.NDArray[Any]]) -> None:
    """``np.savez_compressed``, written atomically."""
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)  # type: ignore[arg-type]
    write_bytes_atomic(path, buffer.getvalue())


def _load_npz(path: Path, what: str) -> dict[str, npt.NDArray[Any]]:
    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    except OSError as exc:
        raise SourceError(f"{path}: cannot read {what} ({exc})") from exc
    except ValueError as exc:  # object arrays (pickle) or a damaged archive
        raise SourceError(f"{path}: not a kitchenact {what} ({exc})") from exc


def object_descriptors(
    bgr: npt.NDArray[np.uint8],
    reference: npt.NDArray[np.float32],
    bbox: Sequence[int],
    sift: cv2.SIFT,
    config: SegmentConfig,
    gains: npt.NDArray[np.float32],
    context_px: int = CONTEXT_PX,
) -> npt.NDArray[np.float32]:
    """SIFT descriptors at the interest points inside one object's mask.

    Args:
        bgr: the frame, BGR ``uint8`` (h, w, 3).
        reference: the empty counter, BGR ``float32`` (h, w, 3).
        bbox: ``(x, y, w, h)`` of the object in image px.
        sift: an OpenCV SIFT detector.
        config: the segmentation thresholds (the mask is the foreground in the bbox).
        gains: exposure gains of the whole frame (:func:`exposure_gains`), shape (3,).
        context_px: image kept around the bbox, so SIFT's gradient windows see the object's
            rim (``functional.appearance_context_px``).

    Returns:
        float32 ``(n, 128)``; ``n`` may be 0.
    """
    height, width = bgr.shape[:2]
    x, y, w, h = (int(v) for v in bbox)
    x0, y0 = max(x - context_px, 0), max(y - context_px, 0)
    x1, y1 = min(x + w + context_px, width), min(y + h + context_px, height)
    if x1 <= x0 or y1 <= y0:
        return np.zeros((0, DESCRIPTOR_SIZE), np.float32)
    crop = bgr[y0:y1, x0:x1]
    mask = foreground_mask(crop, reference[y0:y1, x0:x1], config, gains)
    inside = np.zeros_like(mask)
    inside[y - y0 : y - y0 + h, x - x0 : x - x0 + w] = True  # only this object's bbox
    mask &= inside
    if not mask.any():
        return np.zeros((0, DESCRIPTOR_SIZE), np.float32)
    gray = cv2.cvtColor(crop, cv2.COLOR_BGR2GRAY)
    _, descriptors = sift.detectAndCompute(gray, mask.astype(np.uint8) * 255)
    if descriptors is None:
        return np.zeros((0, DESCRIPTOR_SIZE), np.float32)
    return descriptors.astype(np.float32)


@dataclass(frozen=True, slots=True)
class SessionFeatures:
    """SIFT descriptors of every object in every analysed state of one session.

    Attributes:
        descriptors: float32 ``(n, 128)``, all views' descriptors one after another.
        owner: int32 ``(n,)``, the view each descriptor belongs to.
        view_ids: the object id of each view, unicode ``(views,)``.
        view_frames: int64 ``(views,)``, the frame index of each view.
    """

    descriptors: npt.NDArray[np.float32]
    owner: npt.NDArray[np.int32]
    view_ids: npt.NDArray[np.str_]
    view_frames: npt.NDArray[np.int64]

    def __post_init__(self) -> None:
        if self.descriptors.ndim != 2 or self.descriptors.shape[1] != DESCRIPTOR_SIZE:
            raise ValueError(f"descriptors must be (n, {DESCRIPTOR_SIZE})")
        if self.owner.shape != (self.descriptors.shape[0],):
            raise ValueError("owner needs one view index per descriptor")
        if self.view_ids.shape != self.view_frames.shape:
            raise ValueError("view_ids and view_frames differ in length")
        if self.owner.size and (self.owner.min() < 0 or self.owner.max() >= self.view_ids.size):
            raise ValueError("owner points outside the views")

    def views_of(self, object_id: str) -> list[npt.NDArray[np.float32]]:
        """The descriptors of each view of one object, ``[(n_i, 128), ...]``."""
        return [
            self.descriptors[self.owner == v] for v in np.flatnonzero(self.view_ids == object_id)
        ]

    def save(self, path: Path) -> None:
        """Write as ``.npz`` (no pickle), atomically."""
        _save_npz_atomic(
            path,
            {
                "descriptors": self.descriptors,
                "owner": self.owner,
                "view_ids": self.view_ids,
                "view_frames": self.view_frames,
            },
        )

    @classmethod
    def load(cls, path: Path) -> SessionFeatures:
        """Read a file of :meth:`save`.

        Raises:
            SourceError: missing, damaged, or not an appearance features file.
        """
        data = _load_npz(path, "appearance features file")
        try:
            return cls(
                descriptors=data["descriptors"].astype(np.float32),
                owner=data["owner"].astype(np.int32),
                view_ids=data["view_ids"].astype(np.str_),
                view_frames=data["view_frames"].astype(np.int64),
            )
        except (KeyError, ValueError) as exc:
            raise SourceError(f"{path}: not a kitchenact appearance features file ({exc})") from exc


def read_events(path: Path) -> dict[int, list[tuple[str, Box]]]:
    """Frame index -> ``[(object id, bbox), ...]`` of the objects present at each state.

    Objects whose action is ``REMOVE`` are left out (the bbox is where they were).

    Raises:
        SourceError: missing or not ``run``'s events.jsonl.
    """
    if not Path(path).is_file():
        raise SourceError(
            f"{path}: cannot read events (no such file); give the --results folder where "
            "`kitchenact run` wrote this recording's results"
        )
    lines = read_text(path, "events file", SourceError).splitlines()
    states: dict[int, list[tuple[str, Box]]] = {}
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            event = json.loads(line)
            objects = [
                (
                    str(o["id"]),
                    Box(int(o["bbox"][0]), int(o["bbox"][1]), int(o["bbox"][2]), int(o["bbox"][3])),
                )
                for o in event["objects"]
                if o.get("action") != ActionKind.REMOVE
            ]
            states[int(event["frame"])] = objects
        except (json.JSONDecodeError, KeyError, TypeError, ValueError, IndexError) as exc:
            raise SourceError(f"{path} line {number}: not a run event ({exc})") from exc
    return states


def extract_session(
    recording: Path,
    results_dir: Path,
    config: SegmentConfig | None = None,
    progress: Callable[[int], None] | None = None,
    context_px: int = CONTEXT_PX,
) -> SessionFeatures:
    """Read a recording again and take SIFT descriptors of each object at each state.

    Args:
        recording: the recording ``run`` analysed.
        results_dir: its ``run`` results folder (``events.jsonl``).
        config: segmentation thresholds (``reference_frames`` first frames make the empty
            counter, as in ``run``).
        progress: called with the frames read, now and then.
        context_px: see :func:`object_descriptors`.

    Raises:
        SourceError: unreadable recording or events, or the events point past its end.
    """
    from kitchenact_cli.sources import open_source  # heavy import, only when extracting

    config = config or SegmentConfig()
    states = read_events(Path(results_dir) / "events.jsonl")
    wanted = {f for f, objs in states.items() if objs}
    sift = cv2.SIFT_create()  # type: ignore[attr-defined]  # missing from the stubs
    reference: npt.NDArray[np.float32] | None = None
    learned = 0
    chunks: list[npt.NDArray[np.float32]] = []
    owners: list[npt.NDArray[np.int32]] = []
    view_ids: list[str] = []
    view_frames: list[int] = []
    last = max(wanted, default=-1)
    for count, frame in enumerate(open_source(recording).frames(), start=1):
        if progress is not None and count % 50 == 0:
            progress(count)
        if learned < config.reference_frames:
            # the empty counter at the session start, as run's reference
            image = frame.bgr.astype(np.float32)
            learned += 1
            reference = (
                image
                if reference is None
                else (reference + (image - reference) / np.float32(learned)).astype(np.float32)
            )
        if frame.index in wanted and reference is not None:
            gains = exposure_gains(frame.bgr, reference, stride=4)
            for object_id, bbox in states[frame.index]:
                found = object_descriptors(frame.bgr, reference, bbox, sift, config, gains,
                                           context_px)
                owners.append(np.full(len(found), len(view_ids), np.int32))
                chunks.append(found)
                view_ids.append(object_id)
                view_frames.append(frame.index)
            wanted.discard(frame.index)
        if frame.index >= last:
            break
    if wanted:
        raise SourceError(
            f"{recording}: {len(wanted)} states of {results_dir}/events.jsonl lie past the "
            "recording's end; give the recording that run analysed"
        )
    empty = np.zeros((0, DESCRIPTOR_SIZE), np.float32)
    return SessionFeatures(
        descriptors=np.concatenate(chunks) if chunks else empty,
        owner=np.concatenate(owners) if owners else np.zeros(0, np.int32),
        view_ids=np.array(view_ids, dtype=np.str_),
        view_frames=np.array(view_frames, dtype=np.int64),
    )


@dataclass(frozen=True, slots=True)
class Vocabulary:
    """A visual vocabulary: k-means centres of SIFT descriptors.

    Attributes:
        centres: float32 ``(words, 128)``.
        meta: how it was learned (``sample``, ``seed``, ``features``, ``sessions``), JSON.
    """

    centres: npt.NDArray[np.float32]
    meta: dict[str, Any]

    @property
    def words(self) -> int:
        """Number of visual words."""
        return int(self.centres.shape[0])

    @classmethod
    def learn(
        cls,
        descriptors: npt.NDArray[np.float32],
        words: int = 300,
        sample: int = 20000,
        seed: int = 0,
        meta: dict[str, Any] | None = None,
    ) -> Vocabulary:
        """k-means (``MiniBatchKMeans``) on a random subset of the descriptors.

        Args:
            descriptors: float32 ``(n, 128)``.
            words: vocabulary size (at most ``n``).
            sample: descriptors drawn at random, without replacement, for k-means.
            seed: seed of the subset and of k-means.
            meta: extra JSON-able facts to store.

        Raises:
            ValueError: fewer descriptors than words.
        """
        from sklearn.cluster import MiniBatchKMeans

        n = descriptors.shape[0]
        if n < words:
            raise ValueError(f"{n} descriptors cannot make {words} visual words")
        rng = np.random.default_rng(seed)
        subset = descriptors[rng.choice(n, size=min(sample, n), replace=False)]
        kmeans = MiniBatchKMeans(
            n_clusters=words, random_state=seed, n_init=3, batch_size=max(1024, 3 * words)
        )
        kmeans.fit(subset.astype(np.float32))
        info = {
            "words": words,
            "sample": int(subset.shape[0]),
            "features": int(n),
            "seed": seed,
            "method": "sklearn MiniBatchKMeans",
            "descriptor": "OpenCV SIFT",
        }
        info.update(meta or {})
        return cls(kmeans.cluster_centers_.astype(np.float32), info)

    def assign(self, descriptors: npt.NDArray[np.float32]) -> npt.NDArray[np.intp]:
        """Nearest word (Euclidean) of each descriptor ``(n, 128)`` -> ``(n,)``."""
        if descriptors.shape[0] == 0:
            return np.zeros(0, np.intp)
        c = self.centres.astype(np.float64)
        d = descriptors.astype(np.float64)
        # |d - c|^2 = |d|^2 - 2 d.c + |c|^2; |d|^2 does not change the argmin
        return np.argmin((c * c).sum(axis=1)[None, :] - 2.0 * d @ c.T, axis=1)

    def histogram(self, descriptors: npt.NDArray[np.float32]) -> npt.NDArray[np.float64]:
        """Normalised word histogram ``(words,)`` (sums to 1; all zeros without features)."""
        counts = np.bincount(self.assign(descriptors), minlength=self.words).astype(np.float64)
        total = counts.sum()
        return counts / total if total > 0 else counts

    def save(self, path: Path) -> None:
        """Write ``centres`` and the JSON metadata into one ``.npz`` (no pickle), atomically."""
        header = {"format": VOCABULARY_FORMAT, "version": VOCABULARY_VERSION, **self.meta}
        _save_npz_atomic(
            path, {"centres": self.centres, "meta": np.array(json.dumps(header), dtype=np.str_)}
        )

    @classmethod
    def load(cls, path: Path) -> Vocabulary:
        """Read a vocabulary file.

        Raises:
            ModelError: missing, damaged, or not a vocabulary of this version.
        """
        try:
            data = _load_npz(path, "vocabulary")
        except SourceError as exc:
            raise ModelError(str(exc)) from exc
        try:
            meta = json.loads(str(data["meta"]))
            centres = data["centres"].astype(np.float32)
        except (KeyError, json.JSONDecodeError) as exc:
            raise ModelError(f"{path}: not a kitchenact visual vocabulary ({exc})") from exc
        if not isinstance(meta, dict) or meta.get("format") != VOCABULARY_FORMAT:
            raise ModelError(f"{path}: not a kitchenact visual vocabulary")
        if meta.get("version") != VOCABULARY_VERSION:
            raise ModelError(
                f"{path}: vocabulary version {meta.get('version')}, this kitchenact reads "
                f"{VOCABULARY_VERSION}; learn it again with `kitchenact functional vocabulary`"
            )
        if centres.ndim != 2 or centres.shape[1] != DESCRIPTOR_SIZE or centres.shape[0] < 1:
            raise ModelError(f"{path}: vocabulary centres must be (words, {DESCRIPTOR_SIZE})")
        meta = {k: v for k, v in meta.items() if k not in ("format", "version")}
        return cls(centres, meta)


def object_histograms(
    features: SessionFeatures,
    vocabulary: Vocabulary,
    frames: str = "one",
    rng: np.random.Generator | None = None,
) -> dict[str, npt.NDArray[np.float64]]:
    """Word histogram of every object of a session.

    Args:
        features: the session's descriptors.
        vocabulary: the visual words.
        frames: ``one``: one view drawn at random among the views with features (the
            protocol of Pieropan et al. 2013); ``all``: every view's descriptors pooled.
        rng: the random draw of ``one`` (``default_rng(0)`` when omitted).

    Returns:
        Object id -> float64 ``(words,)`` summing to 1 (all zeros when no view of the
        object has a feature).
    """
    if frames not in FRAMES:
        raise ValueError(f"frames must be one of {FRAMES}, got {frames!r}")
    rng = rng or np.random.default_rng(0)
    out: dict[str, npt.NDArray[np.float64]] = {}
    for object_id in dict.fromkeys(features.view_ids.tolist()):
        views = [v for v in features.views_of(object_id) if v.shape[0]]
        if not views:
            out[object_id] = np.zeros(vocabulary.words)
        elif frames == "all":
            out[object_id] = vocabulary.histogram(np.concatenate(views))
        else:
            out[object_id] = vocabulary.histogram(views[int(rng.integers(len(views)))])
    return out


def intersection_gram(
    rows: npt.NDArray[np.float64], columns: npt.NDArray[np.float64] | None = None
) -> npt.NDArray[np.float64]:
    """Histogram intersection kernel ``sum_w min(h_s[w], h_t[w])`` of normalised histograms.

    Args:
        rows: float64 ``(n, words)``, each row summing to 1 or all zeros.
        columns: float64 ``(m, words)``; ``rows`` when omitted (the Gram matrix).

    Returns:
        float64 ``(n, m)``. In the Gram matrix an all-zero histogram (an object without any
        feature) gets 1 on the diagonal, like a string shorter than K: its own indicator
        feature, so the matrix stays positive semi-definite with a unit diagonal.
    """
    gram_of_self = columns is None
    cols = rows if columns is None else columns
    out = np.empty((rows.shape[0], cols.shape[0]))
    step = max(1, 2**22 // max(1, cols.shape[0] * cols.shape[1]))  # ~32 MB of minima
    for start in range(0, rows.shape[0], step):
        block = rows[start : start + step]
        out[start : start + step] = np.minimum(block[:, None, :], cols[None, :, :]).sum(axis=2)
    if gram_of_self:
        empty = rows.sum(axis=1) <= 0
        out[empty, empty] = 1.0
    return out
