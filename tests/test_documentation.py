"""The repository documents itself: no file cites a document it does not contain.

A maintainer has only the repository. Every Markdown link in the README and ``docs/`` must
reach a file (and a heading, when it names one) inside it; every ``docs/*.md`` page a source
file cites must exist; and no file may cite the project's private briefs or notes.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TEXT_SUFFIXES = {".py", ".md", ".toml", ".txt", ".c", ".h", ".cfg", ".ini", ".yml", ".yaml"}
FOREIGN = re.compile(r"DESIGN(\.md)? section|DESIGN\.md|EXUDYN_NOTES|issue \d+ (note|figures)|"
                     r"(note|notes|figures) of issue \d+|/work/shared|\.\./shared", re.IGNORECASE)
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
DOC_CITATION = re.compile(r"docs/[\w.-]+\.md(?:#[\w-]+)?")


def _tracked() -> list[Path]:
    try:
        names = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                               check=True).stdout.split()
    except (OSError, subprocess.CalledProcessError):
        names = [str(p.relative_to(ROOT)) for p in ROOT.rglob("*") if p.is_file()
                 and ".venv" not in p.parts and ".git" not in p.parts]
    return [ROOT / n for n in names if Path(n).suffix in TEXT_SUFFIXES]


def _slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading."""
    text = re.sub(r"[`*]", "", heading.strip().lower())
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def _anchors(page: Path) -> set[str]:
    lines = page.read_text(encoding="utf-8").splitlines()
    return {_slug(line.lstrip("#")) for line in lines if line.startswith("#")}


def _pages() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def test_no_file_cites_a_document_outside_the_repository():
    offenders = []
    for path in _tracked():
        if path == Path(__file__).resolve():
            continue
        for number, line in enumerate(path.read_text(encoding="utf-8",
                                                     errors="replace").splitlines(), 1):
            if FOREIGN.search(line):
                offenders.append(f"{path.relative_to(ROOT)}:{number}: {line.strip()[:90]}")
    assert not offenders, "\n".join(offenders)


@pytest.mark.parametrize("page", _pages(), ids=lambda p: p.name)
def test_every_link_of_a_page_reaches_a_file_and_heading_in_the_repository(page):
    broken = []
    for target in LINK.findall(page.read_text(encoding="utf-8")):
        if re.match(r"[a-z]+://", target) or target.startswith("mailto:"):
            continue
        name, _, anchor = target.partition("#")
        destination = (page.parent / name).resolve() if name else page
        outside = not destination.exists() or ROOT not in destination.parents
        if outside or (anchor and destination.suffix == ".md"
                       and anchor not in _anchors(destination)):
            broken.append(target)
    assert not broken, f"{page.name}: {broken}"


def test_every_documentation_page_a_file_cites_exists():
    missing = []
    for path in _tracked():
        for citation in DOC_CITATION.findall(path.read_text(encoding="utf-8",
                                                            errors="replace")):
            name, _, anchor = citation.partition("#")
            page = ROOT / name
            if not page.exists() or (anchor and anchor not in _anchors(page)):
                missing.append(f"{path.relative_to(ROOT)}: {citation}")
    assert not missing, "\n".join(missing)


def test_the_readme_links_every_documentation_page():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    unlinked = [p.name for p in (ROOT / "docs").glob("*.md") if f"docs/{p.name}" not in readme]
    assert not unlinked, unlinked
