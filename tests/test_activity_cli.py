"""CLI: rescore, config show, import breakfast, tune (exit codes, one-line errors)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from kitchenact_cli.cli import app
from kitchenact_cli.cli.config_cmd import config_yaml
from kitchenact_cli.config import AnalysisConfig, load_config
from kitchenact_cli.outputs.results import JsonlWriter, read_json, read_jsonl, write_json_atomic


def one_error_line(result) -> str:
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    errors = [line for line in lines if line.startswith("error:")]
    assert len(errors) == 1, result.stderr
    assert "Traceback" not in result.stderr
    return errors[0]


def write_run(folder: Path, with_frames: bool = True) -> Path:
    """A run's results: a person adds coffee and a cup, then pours milk (fps 5)."""
    events = [
        {
            "frame": 6,
            "t": 1.2,
            "objects": [
                {"id": "coffee#1", "label": "coffee", "action": "ADD"},
                {"id": "cup#1", "label": "cup", "action": "ADD"},
            ],
        },
        {
            "frame": 14,
            "t": 2.8,
            "objects": [
                {"id": "coffee#1", "label": "coffee", "action": "UNCHANGED"},
                {"id": "cup#1", "label": "cup", "action": "MOVE"},
                {"id": "milk#1", "label": "milk", "action": "ADD"},
            ],
        },
    ]
    with JsonlWriter(folder / "events.jsonl") as writer:
        for event in events:
            writer.write(event)
    if with_frames:
        with JsonlWriter(folder / "frames.jsonl") as writer:
            for i in range(30):
                moving = 2 <= i < 6 or 9 <= i < 14
                writer.write({"frame": i, "t": i / 5, "motion": "moving" if moving else "static"})
        write_json_atomic(
            folder / "activities.json",
            {"session": folder.name, "fps": 5.0, "frames": 30, "episodes": []},
        )
    return folder


def test_config_show_table_and_yaml_round_trip(runner, tmp_path: Path) -> None:
    result = runner.invoke(app, ["config", "show"])
    assert result.exit_code == 0, result.output
    assert "activity.min_cont" in result.stdout and "activity.episode_gap" in result.stdout
    result = runner.invoke(app, ["config", "show", "--yaml"])
    assert result.exit_code == 0
    path = tmp_path / "c.yaml"
    path.write_text(result.stdout, encoding="utf-8")
    assert load_config(path) == AnalysisConfig()
    assert config_yaml(AnalysisConfig()) == result.stdout


def test_config_show_bad_file(runner, tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("activity:\n  bogus: 1\n", encoding="utf-8")
    result = runner.invoke(app, ["config", "show", "--config", str(bad)])
    assert result.exit_code == 2
    assert "unknown key activity.bogus" in one_error_line(result)


def test_rescore_with_frames(runner, tmp_path: Path) -> None:
    session = write_run(tmp_path / "runs" / "morning")
    out = tmp_path / "out"
    result = runner.invoke(app, ["rescore", str(tmp_path / "runs"), "--out", str(out)])
    assert result.exit_code == 0, result.output
    frames = list(read_jsonl(out / "morning" / "frames.jsonl"))
    assert len(frames) == 30 and frames[2]["motion"] == "moving" and frames[2]["episode"] == 0
    summary = read_json(out / "morning" / "activities.json")
    assert summary["fps"] == 5.0 and summary["episodes"][0]["activity"] == "coffee"
    assert "morning" in result.stdout and session.is_dir()


def test_rescore_counts_the_pause_from_where_the_run_says_it_began(
    runner, tmp_path: Path
) -> None:
    # the last movement is frames 9-13 (t 1.8-2.6); with a detector that waited 1 s to call
    # the scene static, the pause began at 1.8, so a 2.9 s gap ends the episode 0.8 s sooner
    session = write_run(tmp_path / "runs" / "morning")
    summary = read_json(session / "activities.json")
    ends = {}
    for confirm in (0.0, 1.0):
        still = {"analysed": 2, "dismissed": [{"step": "arm_in_view", "count": int(confirm)}]}
        write_json_atomic(session / "activities.json",
                          {**summary, "static_confirm_s": confirm, "still_scenes": still})
        out = tmp_path / f"out{confirm}"
        result = runner.invoke(
            app, ["rescore", str(session), "--episode-gap", "2.9", "--out", str(out)]
        )
        assert result.exit_code == 0, result.output
        rescored = read_json(out / "morning" / "activities.json")
        assert rescored["static_confirm_s"] == confirm
        assert rescored["still_scenes"] == still  # the run's count, written again
        ends[confirm] = rescored["episodes"][0]["end_t"]
    assert ends == {0.0: pytest.approx(5.4), 1.0: pytest.approx(4.6)}


def test_rescore_without_frames_needs_fps(runner, tmp_path: Path) -> None:
    write_run(tmp_path / "s", with_frames=False)
    result = runner.invoke(
        app, ["rescore", str(tmp_path / "s" / "events.jsonl"), "--out", str(tmp_path / "o")]
    )
    assert result.exit_code == 2
    assert "pass --fps" in one_error_line(result)
    result = runner.invoke(
        app, ["rescore", str(tmp_path / "s"), "--fps", "5", "--out", str(tmp_path / "o")]
    )
    assert result.exit_code == 0, result.output
    frames = list(read_jsonl(tmp_path / "o" / "s" / "frames.jsonl"))
    assert len(frames) == 15 and frames[5]["motion"] == "moving"  # 1 s before frame 6


def test_rescore_batch_with_one_bad_session_exits_1(runner, tmp_path: Path) -> None:
    write_run(tmp_path / "good")
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "events.jsonl").write_text('{"frame": "x"}\n', encoding="utf-8")
    result = runner.invoke(
        app,
        ["rescore", str(tmp_path / "good"), str(tmp_path / "bad"), "--out", str(tmp_path / "o")],
    )
    assert result.exit_code == 1
    assert (tmp_path / "o" / "good" / "activities.json").is_file()
    assert "1 of 2 sessions failed" in result.stderr


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["rescore", "nowhere"], "not found"),
        (["rescore", "{run}", "--recipes", "{tmp}/none"], "recipe folder not found"),
        (["rescore", "{run}", "--config", "{tmp}/a.yaml"], "a + b + c must be 1"),
    ],
)
def test_rescore_bad_input_is_one_line(runner, tmp_path: Path, args, message) -> None:
    run = write_run(tmp_path / "run")
    (tmp_path / "a.yaml").write_text("activity: {a: 0.9}\n", encoding="utf-8")
    args = [a.format(run=run, tmp=tmp_path) for a in args]
    result = runner.invoke(app, [*args, "--out", str(tmp_path / "o")])
    assert result.exit_code == 2
    assert message in one_error_line(result)


def breakfast_folder(root: Path) -> Path:
    """Generated Breakfast-format sessions: coffee and tea for three persons."""
    segments = root / "segments"
    segments.mkdir(parents=True)
    plans = {
        "coffee": ["take_cup", "pour_coffee", "pour_milk", "stir_coffee"],
        "tea": ["take_cup", "add_teabag", "pour_water"],
    }
    for person in ("P01", "P02", "P03"):
        for dish, labels in plans.items():
            rows = ["0 9 SIL"]
            frame = 10
            for label in labels:
                rows.append(f"{frame} {frame + 14} {label}")
                frame += 15
            rows.append(f"{frame} {frame + 20} SIL")
            (segments / f"{person}_{dish}.txt").write_text("\n".join(rows) + "\n")
    return root


def test_import_breakfast_then_tune(runner, tmp_path: Path) -> None:
    data = breakfast_folder(tmp_path / "bf")
    out = tmp_path / "imported"
    result = runner.invoke(app, ["import", "breakfast", str(data), "--out", str(out)])
    assert result.exit_code == 0, result.output
    truth = yaml.safe_load((out / "truth.yaml").read_text())
    assert truth["sessions"]["P02_tea"] == {"activity": "tea", "group": "P02"}
    assert read_json(out / "P01_coffee" / "activities.json")["episodes"][0]["activity"] == "coffee"
    assert "6 of 6 sessions right" in result.stdout

    tuned = tmp_path / "tuned.yaml"
    result = runner.invoke(
        app,
        [
            "tune",
            str(out),
            "--truth",
            str(out / "truth.yaml"),
            "--recipes",
            str(Path(__file__).resolve().parents[1] / "recipes" / "breakfast"),
            "--out",
            str(tuned),
            "--folds",
            "2",
            "--sweeps",
            "1",
            "--method",
            "formula",
        ],
    )
    assert result.exit_code == 0, result.output
    config = load_config(tuned)
    assert abs(config.activity.a + config.activity.b + config.activity.c - 1) < 1e-6
    assert (tmp_path / "tuned_recipes" / "tea.yaml").is_file()
    assert "CV by group (2 folds)" in result.stdout

    result = runner.invoke(
        app,
        [
            "tune",
            str(data),
            "--from",
            "breakfast",
            "--out",
            str(tmp_path / "t2.yaml"),
            "--folds",
            "2",
            "--sweeps",
            "1",
            "--no-object-weights",
            "--method",
            "formula",
        ],
    )
    assert result.exit_code == 0, result.output
    assert not (tmp_path / "t2_recipes").exists()


def test_import_and_tune_errors(runner, tmp_path: Path) -> None:
    data = breakfast_folder(tmp_path / "bf")
    (data / "segments" / "P04_tea.txt").write_text("0 5 juggle_eggs\n")
    result = runner.invoke(app, ["import", "breakfast", str(data), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2
    assert "juggle_eggs" in one_error_line(result)
    result = runner.invoke(app, ["import", "breakfast", str(tmp_path / "none")])
    assert result.exit_code == 2 and "not found" in one_error_line(result)
    run = write_run(tmp_path / "run")
    result = runner.invoke(app, ["tune", str(run), "--out", str(tmp_path / "t.yaml")])
    assert result.exit_code == 2 and "pass --truth" in one_error_line(result)
    truth = tmp_path / "truth.yaml"
    truth.write_text("run: pancakes\n")
    result = runner.invoke(
        app, ["tune", str(run), "--truth", str(truth), "--out", str(tmp_path / "t.yaml")]
    )
    assert result.exit_code == 2 and "without a recipe: pancakes" in one_error_line(result)


def test_tune_likelihood_writes_an_editable_config_and_recipes(runner, tmp_path: Path) -> None:
    data = breakfast_folder(tmp_path / "bf")
    tuned = tmp_path / "lik.yaml"
    result = runner.invoke(app, ["tune", str(data), "--from", "breakfast", "--out", str(tuned),
                                 "--folds", "2", "--method", "likelihood"])
    assert result.exit_code == 0, result.output
    text = tuned.read_text()
    assert "method: likelihood" in text and "# tuned by kitchenact tune (method likelihood)" in text
    config = load_config(tuned)
    assert config.activity.method == "likelihood"
    recipe = yaml.safe_load((tmp_path / "lik_recipes" / "tea.yaml").read_text())
    assert set(recipe["weights"]) <= set(recipe["ingredients"]) | set(recipe["utensils"]) | set(
        recipe["substitutes"])
    # the tuned model scores the sessions it was fitted on: rescore them with it
    imported = tmp_path / "imported"
    assert runner.invoke(app, ["import", "breakfast", str(data), "--out", str(imported)]
                         ).exit_code == 0
    result = runner.invoke(app, ["rescore", str(imported), "--config", str(tuned), "--recipes",
                                 str(tmp_path / "lik_recipes"), "--out", str(tmp_path / "r")])
    assert result.exit_code == 0, result.output
    frame = list(read_jsonl(tmp_path / "r" / "P01_coffee" / "frames.jsonl"))[-1]
    assert abs(sum(frame["confidence"].values()) - 1.0) < 1e-4
    result = runner.invoke(app, ["tune", str(data), "--from", "breakfast", "--out", str(tuned),
                                 "--method", "bayes"])
    assert result.exit_code == 2 and "activity.method" in one_error_line(result)


def test_rescore_refuses_recipes_that_name_none_of_the_events_objects(runner, tmp_path: Path
                                                                      ) -> None:
    run = write_run(tmp_path / "run")
    recipes = tmp_path / "recipes"
    recipes.mkdir()
    (recipes / "salad.yaml").write_text("name: salad\ningredients: [lettuce]\n")
    result = runner.invoke(app, ["rescore", str(run), "--recipes", str(recipes),
                                 "--out", str(tmp_path / "o")])
    assert result.exit_code == 2
    line = one_error_line(result)
    assert "name none of the events' objects (coffee, cup, milk)" in line
    assert not (tmp_path / "o").exists()


def test_rescore_with_truth_reports_early_and_corrupted_shares(runner, tmp_path: Path) -> None:
    data = breakfast_folder(tmp_path / "bf")
    imported = tmp_path / "imported"
    assert runner.invoke(app, ["import", "breakfast", str(data), "--out", str(imported)]
                         ).exit_code == 0
    recipes = str(Path(__file__).resolve().parents[1] / "recipes" / "breakfast")
    args = ["rescore", str(imported), "--recipes", recipes, "--out", str(tmp_path / "r")]
    result = runner.invoke(app, [*args, "--corrupt", "0.2"])
    assert result.exit_code == 2 and "--corrupt needs --truth" in one_error_line(result)
    result = runner.invoke(app, [*args, "--truth", str(imported / "truth.yaml"),
                                 "--corrupt", "0.5", "--draws", "2"])
    assert result.exit_code == 0, result.output
    assert "sessions right after a share of their frames" in result.stdout
    assert "drop" in result.stdout and "wrong" in result.stdout
    assert "6 of 6 sessions right" in result.stdout


def test_score_session_takes_the_activity_after_each_share() -> None:
    from kitchenact_cli.activity.rescore import RecordedSession, score_session
    from kitchenact_cli.activity.recipes import load_recipes
    from kitchenact_cli.config import ActivityConfig

    # 40 frames: nothing until frame 10, a cup (coffee, tea, chocolate milk alike) at
    # frame 10, coffee at 30
    moving = np.zeros(40, dtype=bool)
    moving[8:12] = moving[28:32] = True
    events = [{"frame": 10, "objects": [{"id": "cup#1", "label": "cup", "action": "ADD"}]},
              {"frame": 30, "objects": [{"id": "cup#1", "label": "cup", "action": "UNCHANGED"},
                                        {"id": "coffee#1", "label": "coffee", "action": "ADD"}]}]
    session = RecordedSession.from_records("s", 5.0, moving, events)
    recipes = load_recipes(Path(__file__).resolve().parents[1] / "recipes")
    result = score_session(session, recipes, ActivityConfig(method="likelihood", episode_gap=10),
                           fractions=(0.1, 0.5, 1.0))
    assert result.early[0] is None  # frame 3: nothing handled
    assert result.early[1] in {"coffee", "chocolate", "juice"}
    assert result.early[2] == "coffee" == result.activity
