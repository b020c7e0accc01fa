"""The README's and docs/' relative links lead somewhere: the file exists, and a ``#heading`` it names is one
of that markdown file's headings (as GitHub spells their anchors)."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
DOCUMENTS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"\]\(([^)\s]+)\)")


def anchor(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation but ``-`` and ``_`` dropped, spaces as ``-``."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def anchors(document: Path) -> set[str]:
    found, fenced = set(), False
    for line in document.read_text().splitlines():
        fenced ^= line.startswith("```")
        if not fenced and line.startswith("#"):
            found.add(anchor(line.lstrip("#")))
    return found


def test_anchor_spells_headings_as_github_does():
    assert anchor(" The claim: training seeds and capacity controls (`claims`)") == (
        "the-claim-training-seeds-and-capacity-controls-claims"
    )
    assert anchor("Where the force enters: the paper's Table 2") == "where-the-force-enters-the-papers-table-2"


@pytest.mark.parametrize("document", DOCUMENTS, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_relative_link_resolves(document):
    broken = []
    for link in LINK.findall(document.read_text()):
        if link.startswith(("http://", "https://", "mailto:")):
            continue
        target, _, heading = link.partition("#")
        path = (document.parent / target) if target else document
        if not path.exists():
            broken.append(f"{link}: no such file")
        elif heading and path.suffix == ".md" and heading not in anchors(path):
            broken.append(f"{link}: no such heading in {path.name}")
    assert not broken
