"""The documentation in the repository holds together: every relative link in README.md and docs/
resolves (to a file, and to a heading where it names one), every section a code docstring cites
in docs/ exists, and no file cites a document the repository does not have. Pure file reading."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
SOURCES = (".py", ".md", ".toml", ".txt", ".cfg", ".ini", ".yml", ".yaml")
SKIPPED = {".git", "results", "build", "dist", "__pycache__", ".venv", "venv", ".pytest_cache", ".hypothesis"}

LINK = re.compile(r"(?<!!)\[[^\]\n]*\]\(([^)\s]+)\)")
FENCE = re.compile(r"^```.*?^```", re.M | re.S)
CITED_SECTION = re.compile(r"(docs/[\w-]+\.md), \"([^\"]+)\"")
MISSING = "DESIGN" + ".md"  # the original design, outside the repository (docs/design.md replaces it)


def _slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"[`*_]", "", heading.strip().lower())
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def _headings(page: Path) -> list[str]:
    text = FENCE.sub("", page.read_text(encoding="utf-8"))
    return [m.group(1) for m in re.finditer(r"^#{1,6}\s+(.+?)\s*#*$", text, re.M)]


def _links(page: Path) -> list[str]:
    return LINK.findall(FENCE.sub("", page.read_text(encoding="utf-8")))


def _repository_files() -> list[Path]:
    return [
        path
        for path in ROOT.rglob("*")
        if path.suffix in SOURCES
        and path.is_file()
        and not SKIPPED & set(path.relative_to(ROOT).parts)
        and not any(part.endswith(".egg-info") for part in path.relative_to(ROOT).parts)
    ]


def test_the_pages_exist():
    assert (ROOT / "docs" / "design.md").is_file()
    assert len(PAGES) > 1


def test_every_relative_link_resolves():
    broken = []
    for page in PAGES:
        for target in _links(page):
            if re.match(r"[a-z][a-z0-9+.-]*:", target):  # https:, mailto: ...
                continue
            path, _, anchor = target.partition("#")
            resolved = (page.parent / path).resolve() if path else page
            if not resolved.exists():
                broken.append(f"{page.relative_to(ROOT)}: {target} (no such file)")
            elif anchor and resolved.suffix == ".md" and anchor not in {_slug(h) for h in _headings(resolved)}:
                broken.append(f"{page.relative_to(ROOT)}: {target} (no such heading)")
    assert not broken, "\n".join(broken)


def test_every_cited_section_exists():
    missing = []
    for path in _repository_files():
        for page, section in CITED_SECTION.findall(path.read_text(encoding="utf-8", errors="replace")):
            target = ROOT / page
            headings = {" ".join(h.split()) for h in _headings(target)} if target.is_file() else set()
            if " ".join(section.split()) not in headings:
                missing.append(f'{path.relative_to(ROOT)}: {page}, "{section}"')
    assert not missing, "\n".join(missing)


def test_no_file_cites_a_document_outside_the_repository():
    citing = [
        str(path.relative_to(ROOT))
        for path in _repository_files()
        if path != Path(__file__).resolve() and MISSING in path.read_text(encoding="utf-8", errors="replace")
    ]
    assert not citing, f"these files cite {MISSING}, which is not in the repository: {citing}"
