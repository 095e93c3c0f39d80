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


LINK = re.compile(r"(?<!\!)\[[^\]]*\]\(([^)\s]+)\)|!\[[^\]]*\]\(([^)\s]+)\)", re.S)


def _anchors(markdown: Path) -> set[str]:
    """GitHub's ids of a page's headings."""
    ids = set()
    for line in markdown.read_text(encoding="utf-8").splitlines():
        if line.startswith("#"):
            title = line.lstrip("#").strip().lower()
            ids.add(re.sub(r"\s", "-", re.sub(r"[^\w\- ]", "", title)))
    return ids


def _pages() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def test_every_link_stays_in_the_repo_and_resolves() -> None:
    broken = []
    for page in _pages():
        for match in LINK.finditer(page.read_text(encoding="utf-8")):
            target = match.group(1) or match.group(2)
            where = f"{page.relative_to(ROOT)}: {target}"
            if re.match(r"^[a-z]+:", target):
                broken.append(f"{where} (leaves the repo)")
                continue
            path, _, anchor = target.partition("#")
            file = (page.parent / path).resolve() if path else page
            if not file.is_relative_to(ROOT) or not file.exists():
                broken.append(f"{where} (no such file in the repo)")
            elif anchor and file.suffix == ".md" and anchor not in _anchors(file):
                broken.append(f"{where} (no such heading)")
    assert not broken, "\n".join(broken)


def test_readme_names_no_folder_outside_the_repo() -> None:
    for page in _pages():
        assert "../shared" not in page.read_text(encoding="utf-8"), page


def test_readme_is_for_users() -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(readme.splitlines()) < 300
    assert not SOURCE_METHOD_AS_SEED.search(readme)
    for step in ("pip install -e '.[dev]'", "kitchenact run sample_videos/sessions/coffee.mcap",
                 "kitchenact calibrate", "kitchenact enroll", "kitchenact report"):
        assert step in readme
