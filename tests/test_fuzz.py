"""Fuzzed loaders: every damaged or random input ends in a KitchenactError or a result.

Properties (hypothesis, bounded for CI; ``bench/fuzz.py --minutes N`` runs them longer):
recipe files, config mappings and files, calibration files, model files, and the MCAP
reading path (random truncations and byte flips of a small valid recording). Anything
other than a :class:`~kitchenact_cli.errors.KitchenactError` (a ``KeyError``, a
``TypeError`` from a comparison of mixed keys, a reader's own exception...) or a case
that runs past :data:`LIMIT_S` (a hang) fails the property.
"""

from __future__ import annotations

import dataclasses
import os
import signal
import tempfile
from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from functools import cache
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kitchenact_cli.calibration import CameraCalibration, load_calibration, save_calibration
from kitchenact_cli.config import AnalysisConfig, from_mapping, load_config, to_mapping
from kitchenact_cli.run.defaults import resolve_file
from kitchenact_cli.errors import KitchenactError
from kitchenact_cli.activity.recipes import load_recipe
from kitchenact_cli.vision.recognise import load_models
from kitchenact_cli.sources import open_source

# A case taking longer than this (s) counts as a hang.
LIMIT_S = 10.0
# Cases per property in the test suite; bench/fuzz.py raises it (KITCHENACT_FUZZ_EXAMPLES).
EXAMPLES = int(os.environ.get("KITCHENACT_FUZZ_EXAMPLES", "40"))

CASES: Counter[str] = Counter()  # cases tried, by property (bench/fuzz.py prints them)
T = TypeVar("T")

FUZZ = settings(
    max_examples=EXAMPLES, deadline=None, database=None, print_blob=False,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


class Hang(Exception):
    """A case ran past LIMIT_S."""


@contextmanager
def time_limit(seconds: float) -> Iterator[None]:
    """Raise :class:`Hang` in the main thread when the block runs longer than ``seconds``."""

    def ring(signum: int, frame: Any) -> None:
        raise Hang(f"no answer within {seconds} s")

    previous = signal.signal(signal.SIGALRM, ring)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def clean(name: str, call: Callable[[], T]) -> T | None:
    """Run one case: its result, or None when it ended in a KitchenactError."""
    CASES[name] += 1
    with time_limit(LIMIT_S):
        try:
            return call()
        except KitchenactError as exc:
            assert str(exc).strip(), "an error with no message"
            return None


@cache
def workdir() -> Path:
    return Path(tempfile.mkdtemp(prefix="kitchenact-fuzz-"))


def _file(name: str, data: str | bytes) -> Path:
    path = workdir() / name
    if isinstance(data, str):
        path.write_text(data, encoding="utf-8", errors="surrogatepass")
    else:
        path.write_bytes(data)
    return path


# ---------------------------------------------------------------- valid seeds
RECIPE = (
    "name: coffee\ningredients: [coffee, milk]\nutensils: [cup, spoon]\n"
    "substitutes: [sugar]\naverage_time: 60\nweights: {coffee: 2.0}\n"
)


@cache
def config_text() -> str:
    return yaml.safe_dump(to_mapping(AnalysisConfig()), sort_keys=False)


@cache
def calibration_text() -> str:
    f = 500.0
    camera = CameraCalibration(
        K=np.array([[f, 0, 160], [0, f, 120], [0, 0, 1]]), dist=np.zeros(5), size=(320, 240),
        homography=np.diag([2.0, 2.0, 1.0]), rvec=np.zeros(3),
        tvec=np.array([-320.0, -240.0, 1000.0]),
    )
    return save_calibration(workdir() / "seed_camera.yaml", camera).read_text()


@cache
def models_text() -> str:
    """The packaged models cut to two objects of one view each (a valid, small file)."""
    path = resolve_file("models", None)
    assert path is not None
    data = yaml.safe_load(path.read_text())
    data["objects"] = {
        k: dict(v, views=v["views"][:1]) for k, v in list(data["objects"].items())[:2]
    }
    return yaml.safe_dump(data, sort_keys=False)


@cache
def mcap_bytes() -> bytes:
    """A valid 12-frame 32x24 ROS 1 MCAP with depth, in small chunks."""
    from tests import mcap_fixtures as mf

    path = mf.write_ros1_mcap(
        workdir() / "seed.mcap",
        mf.session_items(mf.make_frames(12, (32, 24)), mf.make_depths(12, (32, 24))),
        chunk_size=2000,
    )
    return path.read_bytes()


# ---------------------------------------------------------------- strategies
SCALARS = (
    st.none() | st.booleans() | st.integers(-10**9, 10**9) | st.floats()
    | st.text(max_size=12)
)
VALUES = st.recursive(
    SCALARS,
    lambda inner: st.lists(inner, max_size=4)
    | st.dictionaries(st.text(max_size=8) | st.integers(-3, 3), inner, max_size=4),
    max_leaves=12,
)


def _names(cls: Any) -> list[str]:
    return [f.name for f in dataclasses.fields(cls)]


SECTIONS = _names(AnalysisConfig)
FIELDS = sorted({n for s in dataclasses.fields(AnalysisConfig) for n in _names(s.default_factory)})
CONFIGS = st.dictionaries(
    st.sampled_from(SECTIONS) | VALUES.filter(lambda v: isinstance(v, str | int | None)),
    st.dictionaries(st.sampled_from(FIELDS) | st.text(max_size=6) | st.integers(), VALUES,
                    max_size=5) | VALUES,
    max_size=4,
)
RECIPES = st.dictionaries(
    st.sampled_from(["name", "ingredients", "utensils", "substitutes", "average_time",
                     "weights"]) | st.text(max_size=6),
    VALUES | st.lists(st.sampled_from(["coffee", "milk", "cup"]), max_size=4),
    max_size=6,
)


@st.composite
def damaged(draw: st.DrawFn, seed: str | bytes) -> str | bytes:
    """``seed`` cut at a random place and with a few characters (bytes) replaced."""
    cut = draw(st.integers(0, len(seed)))
    data = seed[:cut] if draw(st.booleans()) else seed
    if not data:
        return data
    flips = draw(st.lists(st.integers(0, len(data) - 1), max_size=8))
    if isinstance(data, bytes):
        out = bytearray(data)
        for at in flips:
            out[at] = draw(st.integers(0, 255))
        return bytes(out)
    chars = list(data)
    for at in flips:
        chars[at] = draw(st.sampled_from(list(":-[]{}#&*!|>'\"%@`,? \n\t0.e") + ["\x00"])
                         | st.characters(max_codepoint=0x2FFF))
    return "".join(chars)


def _dump(data: Any) -> str:
    return yaml.safe_dump(data, allow_unicode=True)


# ---------------------------------------------------------------- properties
@FUZZ
@given(damaged(RECIPE))
def test_recipe_text(text: str) -> None:
    clean("recipe", lambda: load_recipe(_file("recipe.yaml", text)))


@FUZZ
@given(RECIPES)
def test_recipe_mapping(data: dict[Any, Any]) -> None:
    recipe = clean("recipe", lambda: load_recipe(_file("recipe.yaml", _dump(data))))
    if recipe is not None:
        assert recipe.ingredients


@FUZZ
@given(CONFIGS)
def test_config_mapping(data: dict[Any, Any]) -> None:
    config = clean("config", lambda: from_mapping(AnalysisConfig, data))
    if config is not None:
        assert isinstance(config, AnalysisConfig)


@FUZZ
@given(st.data())
def test_config_file(data: st.DataObject) -> None:
    text = data.draw(damaged(config_text()))
    clean("config", lambda: load_config(_file("config.yaml", text)))


@FUZZ
@given(st.data())
def test_calibration_file(data: st.DataObject) -> None:
    text = data.draw(damaged(calibration_text()))
    camera = clean("calibration", lambda: load_calibration(_file("camera.yaml", text)))
    if camera is not None:
        assert np.all(np.isfinite(camera.K))


@FUZZ
@given(st.data())
def test_model_file(data: st.DataObject) -> None:
    text = data.draw(damaged(models_text()))
    models = clean("models", lambda: load_models(_file("objects.yaml", text)))
    if models is not None:
        assert models.labels


@FUZZ
@given(st.data())
def test_mcap_reading(data: st.DataObject) -> None:
    damaged_bytes = data.draw(damaged(mcap_bytes()))
    path = _file("session.mcap", damaged_bytes)

    def read() -> int:
        source = open_source(path)
        info = source.info()
        count = 0
        for frame in source.frames():
            assert frame.bgr.shape == (info.height, info.width, 3)
            count += 1
        return count

    count = clean("mcap", read)
    assert count is None or 0 <= count <= 12


BREAKFAST = "# 15 fps\n1 30 SIL\n31 120 pour_coffee\n121 200 take_cup\n201 260 SIL\n"


@cache
def functional_model_text() -> str:
    from kitchenact_cli.functional.classify import train
    from kitchenact_cli.functional.kernel import StringKernel

    model, _ = train(["IAC", "IACC", "ILU", "ILLU", "IAU", "ICLU"],
                     ["tool", "tool", "food", "food", "tool", "food"],
                     ["a", "b", "c", "a", "b", "c"], StringKernel("ssk", 2))
    path = workdir() / "seed_model.json"
    model.save(path)
    return path.read_text()


@st.composite
def aliased(draw: st.DrawFn) -> str:
    """A config whose values reach each other through anchors and aliases, nested and
    repeated (the shapes of an alias bomb, most of them small enough to be read)."""
    levels = draw(st.integers(1, 12))
    width = draw(st.integers(1, 12))
    lines = [f"a0: &a0 {draw(st.sampled_from(['1', '.nan', 'x', '[1, 2]', '{k: v}']))}"]
    for n in range(1, levels):
        lines.append(f"a{n}: &a{n} [{', '.join([f'*a{n - 1}'] * width)}]")
    section = draw(st.sampled_from(SECTIONS))
    field = draw(st.sampled_from(FIELDS))
    return "\n".join(lines) + f"\n{section}:\n  {field}: *a{levels - 1}\n"


@FUZZ
@given(aliased())
def test_config_with_aliases(text: str) -> None:
    from kitchenact_cli.config import load_config as load

    # the aliases' keys are no config keys: an error, never a MemoryError or a hang
    clean("yaml", lambda: load(_file("aliased.yaml", text)))


@FUZZ
@given(st.data())
def test_breakfast_label_file(data: st.DataObject) -> None:
    from kitchenact_cli.activity.breakfast import read_session

    text = data.draw(damaged(BREAKFAST))
    session = clean("breakfast", lambda: read_session(_file("P03_coffee.txt", text)))
    if session is not None:
        assert 0 < session.fps <= 1000 and session.frames < session.fps * 86_400 + 1


@FUZZ
@given(st.data())
def test_functional_model_file(data: st.DataObject) -> None:
    from kitchenact_cli.functional.classify import FunctionalModel

    text = data.draw(damaged(functional_model_text()))
    model = clean("functional", lambda: FunctionalModel.load(_file("model.json", text)))
    if model is not None:
        assert all(set(s) <= set("IALCU") for s in model.train_strings)
        model.predict(["IAC", "ULI"])  # a model that loads predicts


@FUZZ
@given(st.data())
def test_events_file(data: st.DataObject) -> None:
    from kitchenact_cli.user_files import read_jsonl

    lines = "".join(f'{{"frame": {i}, "objects": [{{"id": "o{i}"}}]}}\n' for i in range(8))
    raw = data.draw(damaged(lines.encode()))
    clean("jsonl", lambda: list(read_jsonl(_file("events.jsonl", raw))))


PROPERTIES = [
    test_recipe_text, test_recipe_mapping, test_config_mapping, test_config_file,
    test_calibration_file, test_model_file, test_mcap_reading, test_config_with_aliases,
    test_breakfast_label_file, test_functional_model_file, test_events_file,
]
