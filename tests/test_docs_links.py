"""Every relative link of the README, the changelog and docs/*.md leads to a file and heading that exist."""

import re
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
DOCUMENTS = sorted([REPO_ROOT / "README.md", REPO_ROOT / "CHANGELOG.md", *(REPO_ROOT / "docs").glob("*.md")])
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
EXTERNAL = ("http://", "https://", "mailto:")


def _prose(text: str) -> str:
    """The text outside fenced code blocks, where brackets are code, not links."""
    return "".join(
        part for index, part in enumerate(re.split(r"^```.*$", text, flags=re.M)) if index % 2 == 0
    )


def _anchors(path: Path) -> set[str]:
    """GitHub's anchors of a markdown file: each heading's slug and each explicit `<a id=...>`."""
    text = path.read_text()
    headings = re.findall(r"^#+\s+(.*?)\s*$", _prose(text), flags=re.M)
    slugs = {re.sub(r"[^\w\- ]", "", heading.lower()).replace(" ", "-") for heading in headings}
    return slugs | set(re.findall(r'<a id="([^"]+)"', text))


def _relative_links(path: Path) -> list[str]:
    return [target for target in LINK.findall(_prose(path.read_text())) if not target.startswith(EXTERNAL)]


@pytest.mark.parametrize("document", DOCUMENTS, ids=lambda path: str(path.relative_to(REPO_ROOT)))
def test_relative_links_resolve(document):
    broken = []
    for target in _relative_links(document):
        file_part, _, anchor = target.partition("#")
        linked = (document.parent / file_part).resolve() if file_part else document
        if not linked.exists():
            broken.append(f"{target} (no such file)")
        elif anchor and linked.suffix == ".md" and anchor not in _anchors(linked):
            broken.append(f"{target} (no heading #{anchor})")
    assert not broken, f"{document.relative_to(REPO_ROOT)} has broken links: {broken}"


def test_the_link_check_sees_links_and_headings():
    closed_loop = REPO_ROOT / "docs" / "closed_loop.md"
    assert "fine-tuning-on-the-demonstrations" in _anchors(closed_loop)
    assert "architecture.md" in " ".join(_relative_links(REPO_ROOT / "README.md"))
