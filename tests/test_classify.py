import json
from pathlib import Path

import numpy as np
import pytest

from kitchenact_cli.cli import app
from kitchenact_cli.errors import ModelError
from kitchenact_cli.functional import classify
from kitchenact_cli.functional.classify import (
    FunctionalModel,
    fit_predict,
    fit_svc,
    select_c,
    train,
)
from kitchenact_cli.functional.evaluate import (
    evaluate_kernel,
    evaluate_majority,
    leave_one_out_splits,
    random_splits,
)
from kitchenact_cli.functional.kernel import StringKernel
from kitchenact_cli.functional.states import (
    StringOptions,
    compress_runs,
    remove_flicker,
    states_from_distances,
)
from kitchenact_cli.functional.strings import read_strings

# Each class is a cycle of the same five phases in another order, with random durations:
# the state histograms of the classes have the same distribution, only the order differs.
PHASES = {
    "tool": "IAUCL",  # picked up, used, put down
    "container": "IACUL",  # touched first, then moved
    "ingredient": "ICAUL",  # idle, touched in passing, then carried
}


def synthetic_string(rng, kind: str, flip: float = 0.02) -> str:
    parts = []
    for _ in range(int(rng.integers(2, 5))):
        for state in PHASES[kind]:
            parts.append(state * int(rng.integers(3, 30)))
    chars = np.array(list("".join(parts)))
    noise = rng.random(chars.size) < flip
    chars[noise] = rng.choice(list("IALCU"), int(noise.sum()))
    return "".join(chars)


def synthetic_set(seed: int, per_class: int = 12, instances: int = 4):
    rng = np.random.default_rng(seed)
    strings, classes, ids = [], [], []
    for kind in PHASES:
        for i in range(per_class):
            strings.append(synthetic_string(rng, kind))
            classes.append(kind)
            ids.append(f"{kind}#{i % instances}")
    return strings, classes, ids


def test_separable_classes_reach_high_accuracy() -> None:
    strings, classes, ids = synthetic_set(0)
    options = StringOptions(flicker=3, compress=True)
    texts = [options.apply(s) for s in strings]
    splits = random_splits(classes, ids, 20, seed=1)
    ssk = evaluate_kernel(StringKernel("ssk", 3, 0.9).gram(texts), classes, ids, splits, "ssk")
    assert ssk.mean >= 0.9
    assert ssk.confusion.sum() == sum(len(test) for _, test in splits)
    # histograms cannot see the order: near chance (1/3)
    hist = evaluate_kernel(StringKernel("hist").gram(texts), classes, ids, splits, "hist")
    assert hist.mean < 0.6


def test_splits_keep_groups_apart_and_repeat() -> None:
    strings, classes, ids = synthetic_set(2, per_class=10, instances=5)
    splits = random_splits(classes, ids, 30, seed=5)
    again = random_splits(classes, ids, 30, seed=5)
    for (train_idx, test_idx), (t2, s2) in zip(splits, again, strict=True):
        assert np.array_equal(train_idx, t2) and np.array_equal(test_idx, s2)
        assert not {ids[i] for i in train_idx} & {ids[i] for i in test_idx}
        assert len(train_idx) + len(test_idx) == len(ids)
        for kind in PHASES:  # every class on both sides
            assert any(classes[i] == kind for i in train_idx)
            assert any(classes[i] == kind for i in test_idx)
        assert 0.3 <= len(train_idx) / len(ids) <= 0.7
    assert len({tuple(t) for t, _ in splits}) > 10
    loso = leave_one_out_splits(["a", "b", "a", "c"])
    assert [name for name, _ in loso] == ["a", "b", "c"]
    assert loso[0][1][1].tolist() == [0, 2]


@pytest.mark.parametrize("n_classes", [2, 3])
def test_model_round_trip_matches_sklearn(tmp_path: Path, n_classes: int) -> None:
    strings, classes, ids = synthetic_set(3, per_class=10)
    keep = [i for i, c in enumerate(classes) if c in list(PHASES)[:n_classes]]
    strings = [strings[i] for i in keep]
    classes = [classes[i] for i in keep]
    ids = [ids[i] for i in keep]
    kernel = StringKernel("ssk", 2, 0.8)
    options = StringOptions(flicker=2, compress=True)
    model, svc = train(strings, classes, ids, kernel, options)
    path = tmp_path / "model.json"
    model.save(path)
    assert "pickle" not in path.read_text()
    loaded = FunctionalModel.load(path)
    rng = np.random.default_rng(9)
    # hard cases: strings from every class with heavy noise, plus random strings
    tests = [synthetic_string(rng, k, flip=0.3) for k in PHASES for _ in range(15)]
    tests += ["".join(rng.choice(list("IALCU"), int(rng.integers(0, 40)))) for _ in range(30)]
    cross = kernel.between(
        kernel.features([options.apply(s) for s in tests]),
        kernel.features([options.apply(s) for s in strings]),
    )
    assert loaded.predict(tests) == list(svc.predict(cross))
    svc.decision_function_shape = "ovo"
    reference = svc.decision_function(cross).reshape(len(tests), -1)
    if n_classes == 2:  # scikit-learn's binary sign is the opposite of libsvm's
        reference = -reference
    np.testing.assert_allclose(loaded.decision(tests), reference, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("n_classes", [2, 3])
def test_direct_libsvm_fit_equals_svc(monkeypatch, n_classes: int) -> None:
    strings, classes, ids = synthetic_set(5, per_class=12)
    rng = np.random.default_rng(6)
    strings = [s if rng.random() < 0.7 else synthetic_string(rng, "tool", 0.4) for s in strings]
    keep = [i for i, c in enumerate(classes) if c in list(PHASES)[:n_classes]]
    gram = StringKernel("ssk", 3, 0.9).gram([strings[i] for i in keep])
    codes = np.unique([classes[i] for i in keep], return_inverse=True)[1]
    train_idx, test_idx = np.arange(0, len(keep), 2), np.arange(1, len(keep), 2)
    sub, cross = gram[np.ix_(train_idx, train_idx)], gram[np.ix_(test_idx, train_idx)]
    for c in (0.1, 1.0, 100.0):
        fast = fit_predict(sub, codes[train_idx], cross, c)
        svc = fit_svc(sub, codes[train_idx], c)
        assert fast.tolist() == svc.predict(cross).tolist()
        monkeypatch.setitem(classify._FAST, "libsvm", False)
        assert fit_predict(sub, codes[train_idx], cross, c).tolist() == fast.tolist()
        monkeypatch.setitem(classify._FAST, "libsvm", True)


def test_single_class_and_damaged_model(tmp_path: Path) -> None:
    model, svc = train(["IAC", "IACC", "ICC"], ["tool"] * 3, ["a", "b", "c"], StringKernel())
    assert svc is None and model.predict(["UUU", ""]) == ["tool", "tool"]
    path = tmp_path / "m.json"
    model.save(path)
    assert FunctionalModel.load(path).predict(["I"]) == ["tool"]
    path.write_text('{"format": "something else"}')
    with pytest.raises(ModelError, match="not a kitchenact functional model"):
        FunctionalModel.load(path)
    path.write_text("not json")
    with pytest.raises(ModelError, match="not a JSON model"):
        FunctionalModel.load(path)


def test_select_c_prefers_what_generalises() -> None:
    strings, classes, ids = synthetic_set(4)
    gram = StringKernel("ssk", 3, 0.9).gram([StringOptions(3, True).apply(s) for s in strings])
    y = np.unique(classes, return_inverse=True)[1]
    chosen = select_c(gram, y, np.array(ids), grid=(1e-6, 10.0))
    assert chosen == 10.0  # C = 1e-6 predicts one class for everything
    assert select_c(gram, y, np.array(["one"] * len(y)), grid=(0.5, 10.0)) == 0.5


def test_states_rules() -> None:
    d = [0.5, 0.25, 0.2, 0.2, 0.05, 0.05, 0.1, 0.2, 0.2, np.nan, 0.4]
    moving = [False] * 5 + [True] + [False] * 5
    assert states_from_distances(d, 0.3, 0.08, moving) == "IAAACULLLII"
    assert states_from_distances([0.2, 0.2], 0.3, 0.08) == "AA"  # no change yet: approaching
    with pytest.raises(ValueError, match="D2"):
        states_from_distances([1.0], 0.1, 0.2)
    assert remove_flicker("IIIIACACACACCCC", 3) == "IIIIIIIIIIICCCC"
    assert remove_flicker("AIIICCCCUCCCIA", 3) == "IIIICCCCCCCCCC"
    assert remove_flicker("IAIA", 3) == "IAIA"
    assert compress_runs("IIIAACCCCC") == "IAC"
    assert compress_runs("IIIAACCCCC", 2) == "IIACCC"
    assert StringOptions(3, True).apply("IIIIACACACACCCC") == "IC"


def write_run_results(root: Path, seed: int) -> None:
    rng = np.random.default_rng(seed)
    labels = {"tool": "spoon", "container": "cup", "ingredient": "milk"}
    for session in range(6):
        objects = []
        for kind, label in labels.items():
            objects.append(
                {
                    "id": f"{label}#{session % 3 + 1}",  # three instances per class
                    "label": label,
                    "string": synthetic_string(rng, kind),
                    "functional_class": None,
                }
            )
        folder = root / f"session{session}"
        folder.mkdir(parents=True)
        (folder / "objects.json").write_text(json.dumps({"objects": objects}))


def test_cli_strings_train_classify_evaluate(runner, tmp_path: Path) -> None:
    write_run_results(tmp_path / "results", 11)
    strings = tmp_path / "s.jsonl"
    result = runner.invoke(
        app, ["functional", "strings", str(tmp_path / "results"), "--out", str(strings)]
    )
    assert result.exit_code == 0, result.output
    records = read_strings(strings)
    assert len(records) == 18
    assert {r["class"] for r in records} == {"tool", "container", "ingredient"}
    assert {r["group"] for r in records} == {f"session{i}" for i in range(6)}
    model = tmp_path / "m.json"
    result = runner.invoke(
        app,
        ["functional", "train", str(strings), "--out", str(model), "--flicker", "3",
         "--compress"],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    # the config's candidates are the only C the inner cross-validation may choose
    only = tmp_path / "only_c.yaml"
    only.write_text("functional:\n  svm_c_grid: [7.5]\n")
    chosen = runner.invoke(app, ["functional", "train", str(strings), "--out",
                                 str(tmp_path / "m7.json"), "--config", str(only)])
    assert chosen.exit_code == 0, chosen.output
    assert "C = 7.5;" in chosen.stdout
    predicted = tmp_path / "p.jsonl"
    result = runner.invoke(
        app,
        ["functional", "classify", str(strings), "--model", str(model), "--out",
         str(predicted)],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    lines = read_strings(predicted)
    assert all("predicted" in r for r in lines)
    assert np.mean([r["predicted"] == r["class"] for r in lines]) >= 0.9
    result = runner.invoke(
        app,
        ["functional", "evaluate", str(strings), "--splits", "4", "--k", "2,3", "--flicker",
         "3", "--compress", "--json"],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    assert [r["kernel"] for r in report["random_splits"]] == ["ssk K=2", "ssk K=3", "hist"]
    assert all(len(r["accuracies"]) == 4 for r in report["random_splits"])
    assert report["leave_one_subject_out"] == []  # run results carry no subject
    assert len(report["majority"]["random_splits"]["accuracies"]) == 4
    assert report["majority"]["leave_one_subject_out"] is None


def test_majority_baseline_answers_the_training_sides_largest_class() -> None:
    rng = np.random.default_rng(5)
    classes = rng.choice(["a", "b", "c"], size=40, p=[0.5, 0.3, 0.2]).tolist()
    ids = [f"i{k}" for k in range(40)]
    splits = random_splits(classes, ids, 30, seed=1)
    result = evaluate_majority(classes, ids, splits)
    y = np.array(classes)
    for (tr, te), accuracy in zip(splits, result.accuracies, strict=True):
        values, counts = np.unique(y[tr], return_counts=True)
        assert accuracy == pytest.approx(np.mean(y[te] == values[np.argmax(counts)]))
    # all predictions go to one column per split
    assert result.confusion.sum() == sum(test.size for _, test in splits)
    assert result.kernel == "majority (training side)"


def test_cli_errors_exit_2(runner, tmp_path: Path) -> None:
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"id": "a", "class": "tool", "string": "IAX", "group": "g", "subject": null}\n')
    result = runner.invoke(app, ["functional", "evaluate", str(bad), "--splits", "2"])
    assert result.exit_code == 2 and "allowed IALCU" in result.output
    assert "Traceback" not in result.output
    result = runner.invoke(
        app, ["functional", "classify", str(bad), "--model", str(tmp_path / "none.json"),
              "--out", str(tmp_path / "p.jsonl")],
    )  # fmt: skip
    assert result.exit_code == 2 and "cannot read model" in result.output
    result = runner.invoke(app, ["functional", "strings", str(tmp_path / "nothing"), "--out",
                                 str(tmp_path / "s.jsonl")])  # fmt: skip
    assert result.exit_code == 2 and "no such file" in result.output
    good = tmp_path / "good.jsonl"
    good.write_text('{"id": "a", "class": "tool", "string": "IA", "group": "g", "subject": null}\n')
    result = runner.invoke(app, ["functional", "evaluate", str(good), "--by", "subject"])
    assert result.exit_code == 2 and "subject" in result.output
    result = runner.invoke(app, ["functional", "evaluate", str(good), "--splits", "2"])
    assert result.exit_code == 2 and "single instance" in result.output


def test_subject_splits_are_not_stratified() -> None:
    classes = ["a", "b", "c"] * 6
    subjects = [f"s{i // 6}" for i in range(18)]  # every subject has every class
    splits = random_splits(classes, subjects, 40, seed=2)
    trained = {tuple(sorted({subjects[i] for i in tr})) for tr, _ in splits}
    assert len(trained) >= 3  # different subjects train, not always the same one
    for tr, te in splits:
        assert not {subjects[i] for i in tr} & {subjects[i] for i in te}
        assert tr.size and te.size
