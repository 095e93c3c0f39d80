"""Recipe files: loading, every error case, defaults, shipped copies."""

from __future__ import annotations

import filecmp
from pathlib import Path

import pytest

from kitchenact_cli.errors import ConfigError
from kitchenact_cli.activity.recipes import (
    PACKAGED_RECIPES,
    Recipe,
    load_recipe,
    load_recipes,
    resolve_recipes_dir,
    unknown_objects,
    with_weights,
    write_recipes,
)

REPO = Path(__file__).resolve().parents[1]


def write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


def test_loads_a_recipe_with_optional_fields(tmp_path: Path) -> None:
    write(
        tmp_path,
        "tea.yaml",
        "name: tea\ningredients: [teabag, water]\nutensils: [cup#1]\n"
        "average_time: 45\nweights: {water: 0.5}\n",
    )
    (recipe,) = load_recipes(tmp_path)
    assert recipe == Recipe("tea", ("teabag", "water"), ("cup",), (), 45.0, (("water", 0.5),))
    assert recipe.weight("water") == 0.5 and recipe.weight("teabag") == 1.0
    assert recipe.source == tmp_path / "tea.yaml"


def test_name_defaults_to_file_stem(tmp_path: Path) -> None:
    recipe = load_recipe(write(tmp_path, "toast.yaml", "ingredients: [bread]\n"))
    assert recipe.name == "toast"


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("name: x\ningredients: [a, b\n", r"x\.yaml line 3: not valid YAML"),
        ("name: x\ningredients: [a]\ntools: [b]\n", "unknown key 'tools'"),
        ("name: x\ningredients: []\n", "empty ingredient list"),
        ("name: x\nutensils: [cup]\n", "empty ingredient list"),
        ("name: x\ningredients: [a]\nweights: {b: 2}\n", "weights names 'b'"),
        ("name: x\ningredients: [a]\nweights: {a: -1}\n", "must be a number >= 0"),
        ("name: x\ningredients: [a]\naverage_time: 0\n", "average_time must be a positive"),
        ("name: x\ningredients: a\n", "must be a list of object names"),
        ("name: x\ningredients: [a]\nutensils: [a]\n", "more than one role"),
        ("- a\n- b\n", "must be a mapping"),
    ],
)
def test_bad_recipe_files_raise_one_clear_error(tmp_path: Path, text: str, match: str) -> None:
    write(tmp_path, "x.yaml", text)
    with pytest.raises(ConfigError, match=match) as info:
        load_recipes(tmp_path)
    assert "\n" not in str(info.value)
    assert str(tmp_path / "x.yaml") in str(info.value)


def test_two_recipes_with_one_name(tmp_path: Path) -> None:
    write(tmp_path, "a.yaml", "name: same\ningredients: [x]\n")
    write(tmp_path, "b.yaml", "name: same\ningredients: [y]\n")
    with pytest.raises(ConfigError, match="two recipes are named 'same'.*a.yaml.*b.yaml"):
        load_recipes(tmp_path)


def test_missing_folder_and_empty_folder(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="recipe folder not found"):
        load_recipes(tmp_path / "nope")
    with pytest.raises(ConfigError, match="no recipe files"):
        load_recipes(tmp_path)


def test_defaults_resolve_to_local_then_packaged(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert resolve_recipes_dir(None) == PACKAGED_RECIPES
    assert {r.name for r in load_recipes()} == {"coffee", "chocolate", "juice", "cereal"}
    (tmp_path / "recipes").mkdir()
    write(tmp_path / "recipes", "toast.yaml", "ingredients: [bread]\n")
    assert [r.name for r in load_recipes()] == ["toast"]


def test_shipped_recipes_are_the_designs_and_packaged_copies_match() -> None:
    seed = {r.name: r for r in load_recipes(REPO / "recipes")}
    assert seed["coffee"].role("ingredients") == ("coffee", "milk", "sugar")
    assert seed["coffee"].utensils == ("cup", "spoon") and seed["coffee"].substitutes == ("glass",)
    assert seed["chocolate"].ingredients == ("chocolate", "milk", "sugar")
    assert seed["chocolate"].utensils == ("glass", "spoon")
    assert seed["chocolate"].substitutes == ("cup",)
    assert (seed["juice"].ingredients, seed["juice"].utensils) == (("juice",), ("glass",))
    assert seed["cereal"].utensils == ("bowl", "spoon") and seed["cereal"].substitutes == ("plate",)
    breakfast = load_recipes(REPO / "recipes" / "breakfast")
    assert len(breakfast) == 10
    for sub in ("", "breakfast"):
        compare = filecmp.dircmp(REPO / "recipes" / sub, PACKAGED_RECIPES / sub)
        assert not compare.diff_files and not compare.left_only and not compare.right_only


def test_unknown_objects_are_listed_per_recipe() -> None:
    recipes = load_recipes(PACKAGED_RECIPES)
    missing = unknown_objects(recipes, ["cup#1", "milk", "coffee", "spoon", "glass"])
    assert missing["coffee"] == ["sugar"]
    assert missing["juice"] == ["juice"]
    assert missing["cereal"] == ["bowl", "cereal", "plate"]
    assert (
        unknown_objects(recipes, ["bowl", "cereal", "plate", "milk", "spoon"]).get("cereal") is None
    )


def test_weights_round_trip_through_files(tmp_path: Path) -> None:
    (recipe,) = [r for r in load_recipes(PACKAGED_RECIPES) if r.name == "coffee"]
    tuned = with_weights(recipe, {"milk": 0.25, "cup": 1.0})
    write_recipes([tuned], tmp_path)
    (back,) = load_recipes(tmp_path)
    assert back == tuned and back.weights == (("milk", 0.25),)


def test_learned_actions_round_trip_and_are_checked(tmp_path) -> None:
    from kitchenact_cli.activity.recipes import load_recipe, write_recipes
    from kitchenact_cli.errors import ConfigError

    path = tmp_path / "egg.yaml"
    path.write_text("name: egg\ningredients: [egg]\nutensils: [pan]\n"
                    "actions: {egg+pan: 0.75, pan: 0.25}\n")
    recipe = load_recipe(path)
    assert recipe.actions == (("egg+pan", 0.75), ("pan", 0.25))
    written = write_recipes([recipe], tmp_path / "out")[0]
    assert load_recipe(written).actions == recipe.actions
    path.write_text("name: egg\ningredients: [egg]\nactions: {egg: -1}\n")
    with pytest.raises(ConfigError, match="actions must map"):
        load_recipe(path)
