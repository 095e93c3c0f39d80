"""The package's layout rules (issue 31): thresholds in config/, modules and functions of
a size one can read.

A module- or class-level numeric constant outside ``config/`` and ``synth/`` must be a unit
or a physical fact; at most 30 of them stand in the package. These tests fail until every
part of the package follows the rules: they name what is over.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "kitchenact_cli"
MAX_CONSTANTS = 30
MAX_MODULE_LINES = 900
MAX_FUNCTION_LINES = 100


def _modules() -> list[tuple[str, ast.Module, int]]:
    out = []
    for path in sorted(PACKAGE.rglob("*.py")):
        text = path.read_text(encoding="utf-8")
        out.append((path.relative_to(PACKAGE).as_posix(), ast.parse(text), len(text.splitlines())))
    return out


def _numeric(node: ast.expr) -> bool:
    """A number, a negated one, a tuple of numbers, or arithmetic of a number with a number
    or a name (``1 << 17``, ``8 + WINDOW // 2``)."""
    if isinstance(node, ast.Constant):
        return isinstance(node.value, int | float) and not isinstance(node.value, bool)
    if isinstance(node, ast.UnaryOp):
        return _numeric(node.operand)
    if isinstance(node, ast.BinOp):
        left, right = node.left, node.right
        return (_numeric(left) and (_numeric(right) or isinstance(right, ast.Name))) or (
            isinstance(left, ast.Name) and _numeric(right))
    if isinstance(node, ast.Tuple):
        return bool(node.elts) and all(_numeric(e) for e in node.elts)
    return False


def numeric_constants() -> list[str]:
    """``module:line NAME`` of every module-level numeric constant, and of every class-level
    one in capitals (a dataclass field's default is not one), outside config/ and synth/."""
    found = []
    for name, tree, _ in _modules():
        if name.startswith(("config/", "synth/")):
            continue
        bodies = [(tree.body, False)] + [
            (n.body, True) for n in tree.body if isinstance(n, ast.ClassDef)]
        for body, in_class in bodies:
            for node in body:
                if not isinstance(node, ast.Assign | ast.AnnAssign) or node.value is None:
                    continue
                if not _numeric(node.value):
                    continue
                targets = node.targets if isinstance(node, ast.Assign) else [node.target]
                for target in targets:
                    if isinstance(target, ast.Name) and (not in_class or target.id.isupper()):
                        found.append(f"{name}:{node.lineno} {target.id}")
    return found


def test_the_counter_sees_the_kinds_of_constant_it_counts() -> None:
    tree = ast.parse("A = 3\nB = -0.5\nC = 1 << 17\nD = 8 + A // 2\nE = (1, 2.5)\n"
                     "F = 'x'\nG = True\nH = f(3)\n")
    assert [_numeric(n.value) for n in tree.body] == [True] * 5 + [False] * 3


def test_at_most_30_numeric_constants_outside_config_and_synth() -> None:
    found = numeric_constants()
    assert len(found) <= MAX_CONSTANTS, (
        f"{len(found)} numeric constants outside config/ and synth/ (at most "
        f"{MAX_CONSTANTS}, each a unit or a physical fact; a threshold is a setting in "
        "config/):\n" + "\n".join(found))


def test_no_module_over_900_lines() -> None:
    long = [f"{name}: {lines} lines" for name, _, lines in _modules() if lines > MAX_MODULE_LINES]
    assert not long, "modules over 900 lines:\n" + "\n".join(long)


def test_no_function_over_100_lines_outside_cli() -> None:
    long = []
    for name, tree, _ in _modules():
        if name.startswith("cli/"):
            continue
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                lines = node.end_lineno - node.lineno + 1  # type: ignore[operator]
                if lines > MAX_FUNCTION_LINES:
                    long.append(f"{name}:{node.lineno} {node.name}: {lines} lines")
    assert not long, "functions over 100 lines outside cli/:\n" + "\n".join(long)
