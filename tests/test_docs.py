"""The docs a user reads: the source methods named, links that stay in the repo."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# "the seed" was the team's word for the source methods; users know them by name
# (a random seed of synth, or a region's seed in segment, is another matter)
SOURCE_METHOD_AS_SEED = re.compile(
    r"\bthe seed\b|\b(first|second) seed\b|\bseed's (table|fig\.|formula|method|protocol)",
    re.IGNORECASE)


def _user_texts() -> list[Path]:
    code = [p for p in (ROOT / "kitchenact_cli").rglob("*") if p.suffix in (".py", ".yaml")]
    return [*code, *(ROOT / "docs").glob("*.md")]


def test_no_text_calls_the_source_methods_the_seed() -> None:
    found = [f"{path.relative_to(ROOT)}:{number}: {line.strip()}"
             for path in _user_texts()
             for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
             if SOURCE_METHOD_AS_SEED.search(line)]
    assert not found, "\n".join(found)
