"""Recipes: the activities kitchenact scores, one YAML file each.

A recipe file (``recipes/coffee.yaml``)::

    name: coffee
    ingredients: [coffee, milk, sugar]
    utensils: [cup, spoon]
    substitutes: [glass]
    average_time: 60        # optional, seconds; else activity.average_time of the config
    weights: {milk: 0.5}    # optional per-object relevance (default 1), see below

``Ingd_j(L)``, the share of recipe j's ingredients found in a list L, becomes the
weighted share ``sum(w_o for o in ingredients if o in L) / sum(w_o for o in ingredients)``
when weights are given (likewise utensils and substitutes); with every weight 1 it is the
thesis' plain share. ``kitchenact tune`` can learn these weights.

New activities are new recipe files, nothing else. Defaults resolve to ``./recipes`` of the
working directory, then to the copy shipped inside the package.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import yaml

from kitchenact_cli.errors import ConfigError
from kitchenact_cli.user_files import quote
from kitchenact_cli.outputs.results import read_yaml, write_text_atomic

PACKAGED_RECIPES = Path(__file__).resolve().parents[1] / "data" / "recipes"
"""The recipes shipped inside the package (the four seed activities, and breakfast/)."""

ROLES = ("ingredients", "utensils", "substitutes")
"""A recipe's object lists, in the order of the weights a, b, c."""

_KEYS = {"name", "average_time", "weights", "actions", *ROLES}


def base_label(label: str) -> str:
    """The object class of a label: ``cup#2`` counts as ``cup``."""
    return label.split("#", 1)[0].strip()


@dataclass(frozen=True, slots=True)
class Recipe:
    """One activity as the thesis' method models it.

    Attributes:
        name: the activity's name (unique among the recipes loaded together).
        ingredients, utensils, substitutes: object labels of each role (no ``#id``).
        average_time: average duration (s) of the activity; ``None`` uses the config's.
        weights: per-object relevance as sorted ``(label, weight)`` pairs; objects not
            listed weigh 1.
        actions: method likelihood, learned by ``kitchenact tune``: the share of the
            recipe's states that handle each set of objects together
            (``egg+pan+spatula``), as sorted ``(set, share)`` pairs; empty: none known.
        source: the file it was read from (``None`` for recipes built in code).
    """

    name: str
    ingredients: tuple[str, ...]
    utensils: tuple[str, ...] = ()
    substitutes: tuple[str, ...] = ()
    average_time: float | None = None
    weights: tuple[tuple[str, float], ...] = ()
    source: Path | None = field(default=None, compare=False)
    actions: tuple[tuple[str, float], ...] = ()

    def __post_init__(self) -> None:
        if not self.ingredients:
            raise ValueError(f"recipe {self.name!r} has no ingredients")

    def role(self, name: str) -> tuple[str, ...]:
        """The objects of one role (``ingredients``, ``utensils`` or ``substitutes``)."""
        return tuple(getattr(self, name))

    @property
    def objects(self) -> frozenset[str]:
        """Every object the recipe names, whatever its role."""
        return frozenset(self.ingredients) | frozenset(self.utensils) | frozenset(self.substitutes)

    def weight(self, label: str) -> float:
        """Relevance of one object within this recipe (1 unless the file says otherwise)."""
        return dict(self.weights).get(label, 1.0)

    def to_mapping(self) -> dict[str, Any]:
        """The recipe as plain data, as its YAML file holds it."""
        data: dict[str, Any] = {"name": self.name}
        for role in ROLES:
            data[role] = list(self.role(role))
        if self.average_time is not None:
            data["average_time"] = self.average_time
        if self.weights:
            data["weights"] = {label: round(w, 6) for label, w in self.weights}
        if self.actions:
            data["actions"] = {handled: round(share, 6) for handled, share in self.actions}
        return data


def _labels(value: Any, key: str, where: str) -> tuple[str, ...]:
    if value is None:
        return ()
    if not isinstance(value, list) or not all(isinstance(v, str) and v.strip() for v in value):
        raise ConfigError(f"{where}: {key} must be a list of object names, got {quote(value)}")
    labels = tuple(base_label(v) for v in value)
    if len(set(labels)) != len(labels):
        raise ConfigError(f"{where}: {key} names an object twice: {list(value)}")
    return labels


def recipe_from_mapping(data: Any, where: str, default_name: str = "") -> Recipe:
    """Build a recipe from parsed YAML, checking every key.

    Args:
        data: the parsed file.
        where: the file name, for error messages.
        default_name: the name when the file sets none (the file's stem).

    Raises:
        ConfigError: not a mapping, an unknown key, an empty ingredient list, a weight that
            is not a non-negative number or names an object the recipe does not have.
    """
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: a recipe must be a mapping with name and ingredients")
    unknown = sorted(set(data) - _KEYS)
    if unknown:
        raise ConfigError(
            f"{where}: unknown key {quote(unknown[0])}; known keys: {', '.join(sorted(_KEYS))}"
        )
    name = data.get("name", default_name)
    if not isinstance(name, str) or not name.strip():
        raise ConfigError(f"{where}: name must be a non-empty text, got {quote(name)}")
    roles = {role: _labels(data.get(role), role, where) for role in ROLES}
    if not roles["ingredients"]:
        raise ConfigError(
            f"{where}: recipe {name!r} has an empty ingredient list; name at least one object"
        )
    named: list[str] = [o for role in ROLES for o in roles[role]]
    if len(set(named)) != len(named):
        raise ConfigError(f"{where}: an object stands in more than one role of {name!r}")
    average_time = data.get("average_time")
    if average_time is not None and (
        isinstance(average_time, bool)
        or not isinstance(average_time, int | float)
        or not 0 < average_time < math.inf  # NaN fails this too
    ):
        raise ConfigError(f"{where}: average_time must be a positive number of seconds")
    raw_weights = data.get("weights") or {}
    if not isinstance(raw_weights, dict):
        raise ConfigError(f"{where}: weights must map object names to numbers")
    weights: dict[str, float] = {}
    for label, value in raw_weights.items():
        if base_label(str(label)) not in named:
            raise ConfigError(f"{where}: weights names {label!r}, which {name!r} does not use")
        if isinstance(value, bool) or not isinstance(value, int | float) \
                or not 0 <= value < math.inf:  # NaN fails this too
            raise ConfigError(f"{where}: weight of {label!r} must be a number >= 0")
        weights[base_label(str(label))] = float(value)
    raw_actions = data.get("actions") or {}
    if not isinstance(raw_actions, dict) or not all(
        isinstance(v, int | float) and not isinstance(v, bool) and v >= 0
        for v in raw_actions.values()
    ):
        raise ConfigError(f"{where}: actions must map 'object+object' to shares >= 0")
    return Recipe(
        name=name.strip(),
        ingredients=roles["ingredients"],
        utensils=roles["utensils"],
        substitutes=roles["substitutes"],
        average_time=None if average_time is None else float(average_time),
        weights=tuple(sorted(weights.items())),
        actions=tuple(sorted((str(k), float(v)) for k, v in raw_actions.items())),
    )


def load_recipe(path: Path) -> Recipe:
    """Read one recipe file.

    Raises:
        ConfigError: unreadable file, YAML syntax error (with its line), or a bad recipe.
    """
    data = read_yaml(path, "recipe")
    return replace(recipe_from_mapping(data, str(path), default_name=path.stem), source=path)


def check_unique(recipes: Iterable[Recipe]) -> tuple[Recipe, ...]:
    """The recipes, checked for two with the same name.

    Raises:
        ConfigError: two recipes share a name (both files named).
    """
    seen: dict[str, Recipe] = {}
    for recipe in recipes:
        if recipe.name in seen:
            first = seen[recipe.name].source or "<built-in>"
            raise ConfigError(
                f"two recipes are named {recipe.name!r}: {first} and "
                f"{recipe.source or '<built-in>'}; rename one"
            )
        seen[recipe.name] = recipe
    return tuple(seen.values())


def resolve_recipes_dir(directory: Path | str | None) -> Path:
    """The recipe folder to use: the one given, else ``./recipes``, else the packaged copy.

    Raises:
        ConfigError: the folder given does not exist.
    """
    if directory is not None:
        path = Path(directory)
        if not path.is_dir():
            raise ConfigError(f"{path}: recipe folder not found; pass --recipes DIR")
        return path
    local = Path.cwd() / "recipes"
    if local.is_dir() and any(local.glob("*.yaml")):
        return local
    return PACKAGED_RECIPES


def load_recipes(directory: Path | str | None = None) -> tuple[Recipe, ...]:
    """Every ``*.yaml`` recipe of a folder (not its sub-folders), sorted by file name.

    Args:
        directory: the folder; ``None`` resolves as :func:`resolve_recipes_dir` says.

    Raises:
        ConfigError: no recipe in the folder, or any file is bad, or two share a name.
    """
    folder = resolve_recipes_dir(directory)
    files = sorted(p for p in folder.iterdir() if p.suffix in (".yaml", ".yml") and p.is_file())
    if not files:
        raise ConfigError(f"{folder}: no recipe files (*.yaml) in this folder")
    return check_unique(load_recipe(path) for path in files)


def with_weights(recipe: Recipe, weights: Mapping[str, float]) -> Recipe:
    """A copy of a recipe with other per-object weights (objects not named weigh 1)."""
    clean = {k: float(v) for k, v in weights.items() if abs(float(v) - 1.0) > 1e-9}
    return Recipe(
        name=recipe.name,
        ingredients=recipe.ingredients,
        utensils=recipe.utensils,
        substitutes=recipe.substitutes,
        average_time=recipe.average_time,
        weights=tuple(sorted(clean.items())),
        source=recipe.source,
        actions=recipe.actions,
    )


def write_recipes(recipes: Iterable[Recipe], directory: Path) -> list[Path]:
    """Write recipes as YAML files ``<name>.yaml`` into a folder (atomically each)."""
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for recipe in recipes:
        path = directory / f"{recipe.name}.yaml"
        write_text_atomic(path, yaml.safe_dump(recipe.to_mapping(), sort_keys=False))
        paths.append(path)
    return paths


def unknown_objects(recipes: Iterable[Recipe], known_labels: Iterable[str]) -> dict[str, list[str]]:
    """Objects each recipe names that no model knows.

    The pipeline calls this with the labels of the enrolled models and logs a warning for
    each recipe returned: such a recipe still scores (those objects are simply never
    seen), so it is a warning, not an error.

    Args:
        recipes: the recipes in use.
        known_labels: labels the object models can produce (``cup#1`` counts as ``cup``).

    Returns:
        ``{recipe name: [unknown objects, sorted]}`` for the recipes that have any.
    """
    known = {base_label(label) for label in known_labels}
    missing: dict[str, list[str]] = {}
    for recipe in recipes:
        absent = sorted(recipe.objects - known)
        if absent:
            missing[recipe.name] = absent
    return missing
