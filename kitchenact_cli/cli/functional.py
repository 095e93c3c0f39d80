"""``kitchenact functional``: interaction strings, string-kernel SVMs, their evaluation."""

from __future__ import annotations

import functools
import json
from collections import Counter
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from kitchenact_cli.cli.common import err, finite, out, reports_errors
from kitchenact_cli.config import load_config
from kitchenact_cli.errors import ConfigError, SourceError

if TYPE_CHECKING:  # loaded where used, so the CLI starts light
    import numpy as np

    from kitchenact_cli.functional.evaluate import KernelResult
    from kitchenact_cli.functional.states import StringOptions
    from kitchenact_cli.functional.strings import Record

app = typer.Typer(
    name="functional",
    help="Functional object classes from hand-object interaction strings (string kernel SVM).",
    no_args_is_help=True,
    rich_markup_mode="rich",
)


class From(StrEnum):
    """Where ``strings`` reads from."""

    run = "run"
    cad120 = "cad120"


class KernelName(StrEnum):
    """The kernels ``train`` offers."""

    ssk = "ssk"
    hist = "hist"


class Frames(StrEnum):
    """Which views of an object make its appearance histogram."""

    one = "one"
    all = "all"


class By(StrEnum):
    """What a random split never divides."""

    instance = "instance"
    subject = "subject"


Flicker = Annotated[
    int, typer.Option(min=0, help="Flicker filter: runs shorter than this (frames) are absorbed.")
]
Compress = Annotated[
    bool, typer.Option("--compress/--no-compress", help="Run-length compression after the filter.")
]
RunUnit = Annotated[
    int, typer.Option(min=0, help="With --compress: frames per kept symbol (0: one per run).")
]
Label = Annotated[str, typer.Option(help="Record key holding the class (e.g. affordance).")]
ConfigFile = Annotated[
    Path | None,
    typer.Option("--config", help="Config YAML (see `config show`): its functional section "
                                  "sets the candidates the inner cross-validation tries."),
]


def _options(flicker: int, compress: bool, run_unit: int) -> StringOptions:
    from kitchenact_cli.functional.states import StringOptions

    return StringOptions(flicker=flicker, compress=compress, run_unit=run_unit)


def _labelled(records: list[Record], label: str, path: Path) -> list[Record]:
    """Keep the records whose ``label`` key is a class (say how many are left out)."""
    if records and all(label not in r for r in records):
        raise ConfigError(f"{path}: no record has the key {label!r} (--label)")
    kept = [r for r in records if isinstance(r.get(label), str)]
    if len(kept) < len(records):
        err.print(f"{len(records) - len(kept)} strings without a {label!r} are left out")
    if not kept:
        raise SourceError(f"{path}: no string has a {label!r}; nothing to train or evaluate")
    return kept


@app.command("strings")
@reports_errors
def strings(
    sources: Annotated[
        list[Path], typer.Argument(help="run --out folders / objects.json, or CAD-120 qsr files.")
    ],
    out_path: Annotated[Path, typer.Option("--out", help="Strings file to write (.jsonl).")],
    source_kind: Annotated[From, typer.Option("--from", help="Kind of SOURCE.")] = From.run,
    labels: Annotated[
        Path | None,
        typer.Option(help="CAD-120 Segmentation_labeling.txt: adds the affordance label."),
    ] = None,
    classes: Annotated[
        Path | None,
        typer.Option(help="YAML object label -> class, over the built-in table (for run "
                          "results or for the CAD-120 object names)."),
    ] = None,
    hand: Annotated[str, typer.Option(help="CAD-120: closest, right or left hand.")] = "closest",
    margin: Annotated[
        int, typer.Option(min=0, help="CAD-120: frames around a touch searched for movement.")
    ] = 15,  # Cad120Options().margin, written out so the CLI starts without numpy
    plain: Annotated[
        bool,
        typer.Option(
            "--plain", help="CAD-120: every relation change means moved; no head-touch use."
        ),
    ] = False,
    busy_idle: Annotated[
        bool,
        typer.Option(
            "--busy-idle", help="CAD-120: near while every near hand touches another object: I."
        ),
    ] = False,
    lookahead: Annotated[
        bool,
        typer.Option(
            "--lookahead", help="CAD-120: A/L of a near run from both ends (before/after touch)."
        ),
    ] = False,
    vocabulary: Annotated[
        Path | None,
        typer.Option(help="run: visual vocabulary (.npz); adds each object's 'appearance'."),
    ] = None,
    frames: Annotated[
        Frames, typer.Option(help="run + --vocabulary: one random view per object, or all.")
    ] = Frames.one,
    appearance_seed: Annotated[int, typer.Option(help="Seed of the random view.")] = 0,
) -> None:
    """Write a strings file from run results or from the CAD-120 relations.

    Examples:
        kitchenact functional strings results/ --out strings.jsonl

        kitchenact functional strings results/ --vocabulary vocab.npz --out strings.jsonl

        kitchenact functional strings --from cad120 CAD120/qsr
        --labels CAD120/labels/Segmentation_labeling.txt --out cad.jsonl
    """
    import numpy as np

    from kitchenact_cli.functional.appearance import Vocabulary
    from kitchenact_cli.functional.cad120 import Cad120Options, cad120_class_table, cad120_records
    from kitchenact_cli.functional.strings import load_class_table, run_records, write_strings

    if source_kind is From.cad120:
        try:
            options = Cad120Options(
                hand=hand, margin=margin, attribute=not plain, head_use=not plain,
                busy_idle=busy_idle, lookahead=lookahead,
            )  # fmt: skip
        except ValueError as exc:
            raise ConfigError(f"--hand/--margin: {exc}") from exc
        records = cad120_records(sources, labels, options, cad120_class_table(classes))
    else:
        vocab = Vocabulary.load(vocabulary) if vocabulary is not None else None
        records = run_records(sources, load_class_table(classes), vocab, frames.value,
                              appearance_seed)  # fmt: skip
    write_strings(out_path, records)
    table = Table(title=f"{out_path}: {len(records)} strings", title_justify="left")
    for column in ("class", "strings", "objects", "mean length"):
        table.add_column(column, justify="left" if column == "class" else "right")
    by_class: dict[str, list[Record]] = {}
    for r in records:
        by_class.setdefault(r["class"] or "(none)", []).append(r)
    for name, group in sorted(by_class.items()):
        ids = {r["id"] for r in group}
        mean = np.mean([len(r["string"]) for r in group])
        table.add_row(name, str(len(group)), str(len(ids)), f"{mean:.0f}")
    out.print(table)


def _completed(progress: Progress, task: Any, frames: int) -> None:
    progress.update(task, completed=frames)


@app.command("appearance")
@reports_errors
def appearance_command(
    sessions: Annotated[list[Path], typer.Argument(help="Recordings that `run` analysed.")],
    results: Annotated[
        Path, typer.Option("--results", help="The run --out folder of those recordings.")
    ] = Path("results"),
    config: Annotated[
        Path | None,
        typer.Option(help="The config YAML run was given (run --config): its segment section "
                          "makes the empty counter and the objects' masks as run made them, "
                          "functional.appearance_context_px the image kept around them. "
                          "Default: the defaults, as run uses without --config."),
    ] = None,
) -> None:
    """SIFT descriptors of every object at every analysed state, for the appearance kernel.

    Reads each recording again up to its last state in RESULTS/<session>/events.jsonl,
    takes SIFT features inside each object's mask (its bbox's foreground against the empty
    counter) and writes RESULTS/<session>/appearance.npz. The folders are named as `run`
    names them: <stem>, or <stem>_<suffix> when run had two recordings of one stem.

    Examples:
        kitchenact functional appearance sessions/*.mcap --results results

        kitchenact functional vocabulary results --words 300 --out vocab.npz
    """
    from kitchenact_cli.functional.appearance import FEATURES_FILE, extract_session
    from kitchenact_cli.run.session import session_dirs

    settings = load_config(config)
    table = Table(title=f"appearance features in {results}", title_justify="left")
    for column in ("session", "views", "objects", "features", "per view"):
        table.add_column(column, justify="left" if column == "session" else "right")
    with Progress(
        TextColumn("{task.description}"), BarColumn(), TimeElapsedColumn(), console=err,
        transient=True,
    ) as progress:
        for path, out_dir in session_dirs(sessions, results):
            if not out_dir.is_dir():  # run was given both coffee.mp4 and coffee.mcap
                out_dir = results / f"{path.stem}_{path.suffix.lstrip('.')}"
            task = progress.add_task(path.name, total=None)
            found = extract_session(
                path, out_dir, settings.segment,
                progress=functools.partial(_completed, progress, task),
                context_px=settings.functional.appearance_context_px,
            )
            found.save(out_dir / FEATURES_FILE)
            progress.remove_task(task)
            views = found.view_ids.size
            table.add_row(out_dir.name, str(views), str(len(set(found.view_ids.tolist()))),
                          str(found.descriptors.shape[0]),
                          f"{found.descriptors.shape[0] / max(views, 1):.0f}")  # fmt: skip
    out.print(table)


@app.command("vocabulary")
@reports_errors
def vocabulary_command(
    sources: Annotated[list[Path], typer.Argument(help="run --out folders with appearance.npz.")],
    out_path: Annotated[Path, typer.Option("--out", help="Vocabulary file to write (.npz).")],
    words: Annotated[int, typer.Option(min=2, help="Visual words (k-means centres).")] = 300,
    sample: Annotated[
        int, typer.Option(min=2, help="Descriptors drawn at random for k-means.")
    ] = 20000,
    seed: Annotated[int, typer.Option(help="Seed of the subset and of k-means.")] = 0,
) -> None:
    """Learn a visual vocabulary by k-means on a random subset of the SIFT descriptors.

    Examples:
        kitchenact functional vocabulary results --words 300 --out vocab.npz

        kitchenact functional strings results --vocabulary vocab.npz --out strings.jsonl
    """
    import numpy as np

    from kitchenact_cli.functional.appearance import FEATURES_FILE, SessionFeatures, Vocabulary

    files = sorted({f for s in sources for f in ([s] if s.is_file() else s.rglob(FEATURES_FILE))})
    if not files:
        raise SourceError(
            f"{', '.join(map(str, sources))}: no {FEATURES_FILE}; run "
            "`kitchenact functional appearance` first"
        )
    descriptors = np.concatenate([SessionFeatures.load(f).descriptors for f in files])
    if descriptors.shape[0] < words:
        raise SourceError(
            f"{len(files)} sessions hold {descriptors.shape[0]} SIFT features, fewer than "
            f"--words {words}; use fewer words or more sessions"
        )
    vocab = Vocabulary.learn(descriptors, words, sample, seed, {"sessions": len(files)})
    vocab.save(out_path)
    table = Table(title=f"{out_path}: {vocab.words} visual words", title_justify="left")
    table.add_column("sessions", justify="right")
    table.add_column("features", justify="right")
    table.add_column("k-means sample", justify="right")
    table.add_row(str(len(files)), str(descriptors.shape[0]), str(vocab.meta["sample"]))
    out.print(table)


@app.command("train")
@reports_errors
def train_command(
    strings_file: Annotated[Path, typer.Argument(help="Strings file (.jsonl) with classes.")],
    out_path: Annotated[Path, typer.Option("--out", help="Model file to write (JSON).")],
    kernel: Annotated[KernelName, typer.Option(help="ssk or hist.")] = KernelName.ssk,
    k: Annotated[int, typer.Option(min=1, max=9, help="SSK subsequence length K.")] = 5,
    lam: Annotated[float, typer.Option(min=1e-9, max=1.0, help="SSK gap decay lambda.",
                                              callback=finite)] = 0.9,
    flicker: Flicker = 10,
    compress: Compress = True,
    run_unit: RunUnit = 0,
    label: Label = "class",
    config: ConfigFile = None,
) -> None:
    """Train an SVM on a precomputed string kernel (C by inner cross-validation).

    The defaults are the recommended settings (docs/functional.md): K = 5, flicker 10,
    run-length compression.

    Examples:
        kitchenact functional train cad.jsonl --out cad.json

        kitchenact functional train strings.jsonl --k 3 --flicker 0 --no-compress --out m.json
    """
    import numpy as np

    from kitchenact_cli.functional.classify import train
    from kitchenact_cli.functional.kernel import StringKernel
    from kitchenact_cli.functional.strings import read_strings

    records = _labelled(read_strings(strings_file), label, strings_file)
    kern = StringKernel(kernel.value, k, lam)
    model, _ = train(
        [r["string"] for r in records],
        [r[label] for r in records],
        [r["id"] for r in records],
        kern,
        _options(flicker, compress, run_unit),
        label=label,
        grid=load_config(config).functional.svm_c_grid,
    )
    model.save(out_path)
    predicted = model.predict([r["string"] for r in records])
    correct = np.mean([p == r[label] for p, r in zip(predicted, records, strict=True)])
    table = Table(title=f"{out_path}: {kern.label}, lambda {lam}", title_justify="left")
    table.add_column("class")
    table.add_column("strings", justify="right")
    table.add_column("support", justify="right")
    counts = Counter(r[label] for r in records)
    for i, name in enumerate(model.classes):
        support = "-" if model.machines is None else str(model.machines.n_support[i])
        table.add_row(name, str(counts[name]), support)
    table.caption = f"C = {model.c:g}; accuracy on the training strings {correct:.1%}"
    out.print(table)


@app.command("classify")
@reports_errors
def classify_command(
    strings_file: Annotated[Path, typer.Argument(help="Strings file (.jsonl).")],
    model_path: Annotated[Path, typer.Option("--model", help="Model file from train.")],
    out_path: Annotated[Path, typer.Option("--out", help="Strings file with 'predicted'.")],
) -> None:
    """Add the predicted class to every string.

    Examples:
        kitchenact functional classify new.jsonl --model m.json --out predicted.jsonl
    """
    import numpy as np

    from kitchenact_cli.functional.classify import FunctionalModel
    from kitchenact_cli.functional.strings import read_strings, write_strings

    model = FunctionalModel.load(model_path)
    records = read_strings(strings_file)
    predicted = model.predict([r["string"] for r in records])
    for record, name in zip(records, predicted, strict=True):
        record["predicted"] = name
    write_strings(out_path, records)
    table = Table(title=f"{out_path}: {len(records)} strings", title_justify="left")
    table.add_column("predicted")
    table.add_column("strings", justify="right")
    table.add_column(f"of which {model.label} agrees", justify="right")
    known = [r for r in records if isinstance(r.get(model.label), str)]
    for name, count in sorted(Counter(predicted).items()):
        agree = sum(1 for r in known if r["predicted"] == name and r[model.label] == name)
        table.add_row(name, str(count), str(agree) if known else "-")
    if known:
        acc = np.mean([r["predicted"] == r[model.label] for r in known])
        table.caption = f"accuracy {acc:.1%} on the {len(known)} strings with a {model.label}"
    out.print(table)


def _write_plots(
    folder: Path,
    grams: dict[str, np.ndarray],
    results: list[KernelResult],
    classes: list[str],
    ids: list[str],
) -> list[Path]:
    """``similarity_<kernel>.png`` per Gram matrix, ``confusion_<kernel>.png`` per result."""
    from kitchenact_cli.functional.plots import plot_confusion, plot_similarity, slug

    written = [
        plot_similarity(gram, classes, ids, f"{name}: similarity, ordered by class",
                        folder / f"similarity_{slug(name)}.png")  # fmt: skip
        for name, gram in grams.items()
    ]
    for r in results:
        title = f"{r.kernel}: {r.mean:.1%} over {r.accuracies.size} splits"
        written.append(plot_confusion(r.confusion, r.classes, title,
                                      folder / f"confusion_{slug(r.kernel)}.png"))  # fmt: skip
    return written


def _result_tables(
    title: str,
    results: list[KernelResult],
    loso: list[KernelResult],
    baseline: tuple[KernelResult, KernelResult | None],
) -> None:
    """The accuracy table (the majority baseline as its last row) and the confusions."""
    import numpy as np

    table = Table(title=title, title_justify="left")
    for column in ("kernel", "splits", "accuracy", "std", "min", "max", "leave-one-subject-out"):
        table.add_column(column, justify="left" if column == "kernel" else "right")
    loso_by = {r.kernel: r for r in loso}
    if baseline[1] is not None:
        loso_by[baseline[1].kernel] = baseline[1]
    for r in [*results, baseline[0]]:
        lo = loso_by.get(r.kernel)
        lo_text = "-"
        if lo is not None:
            lo_text = f"{lo.mean:.1%} (" + ", ".join(f"{a:.0%}" for a in lo.accuracies) + ")"
        table.add_row(
            r.kernel,
            str(r.accuracies.size),
            f"{r.mean:.1%}",
            f"{r.std:.1%}",
            f"{np.nanmin(r.accuracies):.1%}",
            f"{np.nanmax(r.accuracies):.1%}",
            lo_text,
        )
    for r in results:
        if r.chosen_weight is not None:
            w = r.chosen_weight[np.isfinite(r.chosen_weight)]
            values, counts = np.unique(w, return_counts=True)
            table.caption = f"{r.kernel}: string weight w chosen per split: " + ", ".join(
                f"{v:g} in {c}" for v, c in zip(values, counts, strict=True)
            )
    out.print(table)
    for r in results:
        confusion = Table(title=f"{r.kernel}: confusion over all splits (rows: true)",
                          title_justify="left")  # fmt: skip
        confusion.add_column("true \\ predicted")
        for name in r.classes:
            confusion.add_column(name, justify="right")
        totals = r.confusion.sum(axis=1, keepdims=True)
        shares = r.confusion / np.maximum(totals, 1)
        for name, row in zip(r.classes, shares, strict=True):
            confusion.add_row(name, *(f"{v:.0%}" for v in row))
        out.print(confusion)


@app.command("evaluate")
@reports_errors
def evaluate_command(
    strings_file: Annotated[Path, typer.Argument(help="Strings file (.jsonl) with classes.")],
    splits: Annotated[int, typer.Option(min=1, help="Random half/half splits.")] = 500,
    by: Annotated[By, typer.Option(help="What no split divides.")] = By.instance,
    seed: Annotated[int, typer.Option(help="Seed of the random splits.")] = 0,
    ks: Annotated[str, typer.Option("--k", help="Comma-separated SSK lengths K.")] = "2,3,5,7",
    lam: Annotated[float, typer.Option(min=1e-9, max=1.0, help="SSK gap decay lambda.",
                                              callback=finite)] = 0.9,
    flicker: Flicker = 0,
    compress: Compress = False,
    run_unit: RunUnit = 0,
    label: Label = "class",
    combine_k: Annotated[
        int, typer.Option(min=1, max=9, help="SSK K of the combined (string + appearance) kernel.")
    ] = 3,
    plots: Annotated[
        Path | None,
        typer.Option(help="Folder for PNGs: similarity matrices by class, confusion matrices."),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON instead of tables.")] = False,
    config: ConfigFile = None,
) -> None:
    """Accuracy of SSK (every K) and the histogram baseline over the same random splits.

    Each split puts half of every class's instances (or, with --by subject, subjects) in
    training, never one on both sides; C is chosen inside the training half. Also
    leave-one-subject-out when the strings have subjects. When every string has an
    'appearance' histogram, also the appearance kernel (visual-word histogram
    intersection) and the combined kernel w * SSK + (1 - w) * appearance, w and C chosen
    inside the training half.

    Examples:
        kitchenact functional evaluate strings.jsonl

        kitchenact functional evaluate strings.jsonl --plots figures/

        kitchenact functional evaluate cad.jsonl --flicker 10 --compress --by subject --json
    """
    import numpy as np

    from kitchenact_cli.functional.appearance import intersection_gram
    from kitchenact_cli.functional.evaluate import (
        evaluate_combined,
        evaluate_kernel,
        evaluate_majority,
        leave_one_out_splits,
        random_splits,
        strict_json,
    )
    from kitchenact_cli.functional.kernel import StringKernel
    from kitchenact_cli.functional.strings import read_strings

    try:
        k_values = [int(v) for v in ks.split(",") if v.strip()]
    except ValueError as exc:
        raise ConfigError(f"--k {ks!r}: expected comma-separated integers") from exc
    if not k_values or min(k_values) < 1:
        raise ConfigError(f"--k {ks!r}: every K must be >= 1")
    search = load_config(config).functional
    c_grid, w_grid = search.svm_c_grid, search.kernel_weights
    records = _labelled(read_strings(strings_file), label, strings_file)
    options = _options(flicker, compress, run_unit)
    texts = [options.apply(r["string"]) for r in records]
    y = [r[label] for r in records]
    ids = [r["id"] for r in records]
    subjects = [r["subject"] for r in records]
    has_subjects = all(isinstance(s, str) for s in subjects)
    if by is By.subject and not has_subjects:
        raise ConfigError(f"{strings_file}: --by subject needs a subject on every string")
    split_groups = subjects if by is By.subject else ids
    chosen = random_splits(y, split_groups, splits, seed)
    if all(test.size == 0 for _, test in chosen):
        raise SourceError(
            f"{strings_file}: every class has a single {by.value}, so no split can test "
            f"anything; strings of several {by.value}s per class are needed"
        )
    loso = leave_one_out_splits(subjects) if has_subjects and len(set(subjects)) > 1 else []
    kernels = [StringKernel("ssk", k, lam) for k in k_values] + [StringKernel("hist")]
    grams = {kern.label: kern.gram(texts) for kern in kernels}  # once, sliced per split
    with_appearance = all(isinstance(r.get("appearance"), list) for r in records)
    combined_name = ""
    string_gram = np.empty(0)
    if with_appearance:
        sizes = {len(r["appearance"]) for r in records}
        if len(sizes) > 1:
            raise SourceError(
                f"{strings_file}: appearance histograms of {sorted(sizes)} words; make them "
                "with one vocabulary"
            )
        grams["appearance"] = intersection_gram(
            np.array([r["appearance"] for r in records], dtype=np.float64)
        )
        string_kernel = StringKernel("ssk", combine_k, lam)
        string_gram = grams.get(string_kernel.label, np.empty(0))
        if string_gram.size == 0:
            string_gram = string_kernel.gram(texts)
        combined_name = f"combined ({string_kernel.label} + appearance)"
    elif any(isinstance(r.get("appearance"), list) for r in records):
        err.print("some strings have no 'appearance': appearance and combined kernels left out")
    results: list[KernelResult] = []
    loso_results: list[KernelResult] = []
    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=err,
        transient=True,
        disable=as_json,
    ) as progress:
        loso_splits = [s for _, s in loso]
        for name, gram in grams.items():
            task = progress.add_task(name, total=len(chosen) + len(loso))
            step = functools.partial(progress.advance, task)
            results.append(evaluate_kernel(gram, y, split_groups, chosen, name, c_grid,
                                           progress=step))
            if loso:
                loso_results.append(
                    evaluate_kernel(gram, y, ids, loso_splits, name, c_grid, progress=step)
                )
        if combined_name:
            task = progress.add_task(combined_name, total=len(chosen) + len(loso))
            step = functools.partial(progress.advance, task)
            results.append(evaluate_combined(string_gram, grams["appearance"], y, split_groups,
                                             chosen, combined_name, w_grid, c_grid,
                                             progress=step))  # fmt: skip
            if loso:
                loso_results.append(evaluate_combined(string_gram, grams["appearance"], y, ids,
                                                      loso_splits, combined_name, w_grid,
                                                      c_grid, progress=step))  # fmt: skip
    if plots is not None:
        if combined_name:
            # the combined kernel at the weight chosen most often
            picked = results[-1].chosen_weight
            assert picked is not None
            weights, counts = np.unique(picked[np.isfinite(picked)], return_counts=True)
            w = float(weights[np.argmax(counts)])
            grams[f"{combined_name}, w={w:g}"] = w * string_gram + (1 - w) * grams["appearance"]
        written = _write_plots(plots, grams, results, y, ids)
        err.print(f"{len(written)} plots written to {plots}")
    majority = Counter(y).most_common(1)[0]
    base = evaluate_majority(y, split_groups, chosen)
    base_loso = evaluate_majority(y, ids, loso_splits) if loso else None
    if as_json:
        report: dict[str, Any] = {
            "strings": len(records),
            "label": label,
            "by": by.value,
            "seed": seed,
            "lambda": lam,
            "options": options.to_dict(),
            "majority": {
                "class": majority[0],
                "share": majority[1] / len(y),
                "random_splits": base.to_dict(),
                "leave_one_subject_out": None if base_loso is None else base_loso.to_dict(),
            },
            "random_splits": [r.to_dict() for r in results],
            "leave_one_subject_out": [
                {**r.to_dict(), "subjects": [name for name, _ in loso]} for r in loso_results
            ],
        }
        out.print_json(json.dumps(strict_json(report), allow_nan=False))
        return
    title = (
        f"{strings_file}: {len(records)} strings, {len(set(ids))} instances, {label!r}; "
        f"{splits} splits by {by.value}; lambda {lam}; always {majority[0]!r}: "
        f"{majority[1] / len(y):.1%}"
    )
    _result_tables(title, results, loso_results, (base, base_loso))
    if loso:
        out.print("leave-one-subject-out order: " + ", ".join(name for name, _ in loso))
