"""Every relative link of README.md and docs/*.md leads to a file of the repository, and every
#anchor to a heading of that file (GitHub's slugs), so the docs' cross-references stay true."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from conftest import ROOT

DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"\]\(([^)\s]+)\)")


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation but - and _ dropped, spaces -."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def anchors(path: Path) -> set[str]:
    return {slug(line.lstrip("#")) for line in path.read_text(encoding="utf-8").splitlines()
            if line.startswith("#")}


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_relative_links_resolve(doc: Path) -> None:
    broken = []
    for target in LINK.findall(doc.read_text(encoding="utf-8")):
        if re.match(r"[a-z]+://", target):
            continue
        file, _, anchor = target.partition("#")
        path = (doc.parent / file).resolve() if file else doc
        if not path.exists():
            broken.append(target)
        elif anchor and path.suffix == ".md" and anchor not in anchors(path):
            broken.append(target)
    assert not broken, f"{doc.relative_to(ROOT)}: {broken}"


def test_slug_follows_github() -> None:
    assert slug(" Ctrl-C at any moment exits 0") == "ctrl-c-at-any-moment-exits-0"
    assert slug("The main job: `oval_mission`") == "the-main-job-oval_mission"
    assert slug("Deviations from the paper, and why") == "deviations-from-the-paper-and-why"


CODE_PATH = re.compile(r"`((?:oval_ros|sim_bridge|test|benchmarks|config|launch|scripts|"
                       r"msg_schemas|results|docs)/[\w./-]*\w)`")


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_paths_named_in_code_spans_exist(doc: Path) -> None:
    # `oval_ros/memory/feed.py`, `config/real_robot.yaml`: a file renamed must be renamed here.
    missing = sorted({p for p in CODE_PATH.findall(doc.read_text(encoding="utf-8"))
                      if not (ROOT / p).exists()})
    assert not missing, f"{doc.relative_to(ROOT)} names paths that do not exist: {missing}"
