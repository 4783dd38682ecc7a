"""The user documentation stays in shape: a short README that shows the quick start, links
between the documents that resolve, and no issue-tracker references in the user documents."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import pytest

from taxi_planner.params import SECTIONS

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
README_MAX_LINES = 400
# engineering records, kept as they were written: links are checked, wording is not
RECORDS = {"mutation.md", "corpus_routes.md"}

LINKED = [README, ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").glob("*.md"))]
USER_DOCS = [README, *(p for p in sorted((ROOT / "docs").glob("*.md")) if p.name not in RECORDS)]

FENCE = re.compile(r"^```.*?^```", re.S | re.M)
CODE_SPAN = re.compile(r"`[^`\n]*`")
INLINE_LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
REFERENCE_LINK = re.compile(r"^\s*\[[^\]]+\]:\s*<?(\S+?)>?(?:\s+.*)?$", re.M)
EXTERNAL = ("http://", "https://", "mailto:")
# "issue 9", "issue #9", "issue9", "issues 9 and 10", "#14" (not "C#", not an HTML entity)
ISSUE_REFERENCE = re.compile(r"\bissues?[\s_-]*#?\d+|(?<![\w&#/])#\d+\b", re.I)


def _rel(path: Path) -> str:
    return str(path.relative_to(ROOT))


def _prose(text: str) -> str:
    """The text without fenced code blocks and code spans (commands, not links)."""
    return CODE_SPAN.sub("", FENCE.sub("", text))


def link_targets(text: str) -> list[str]:
    """Every link target of a Markdown text: inline links, images and reference definitions."""
    prose = _prose(text)
    return INLINE_LINK.findall(prose) + REFERENCE_LINK.findall(prose)


def broken_links(path: Path) -> list[str]:
    """The relative link targets of a Markdown file that do not exist (anchors stripped)."""
    broken = []
    for target in link_targets(path.read_text(encoding="utf-8")):
        if target.lower().startswith(EXTERNAL):
            continue
        file_part = target.split("#", 1)[0].split("?", 1)[0]
        if not file_part:  # a link to an anchor of the same document
            continue
        if not (path.parent / file_part).exists():
            broken.append(target)
    return broken


def issue_references(text: str) -> list[str]:
    return [m.group(0) for m in ISSUE_REFERENCE.finditer(text)]


def test_readme_is_short_and_shows_the_quick_start():
    text = README.read_text(encoding="utf-8")
    lines = text.count("\n") + (0 if text.endswith("\n") else 1)
    assert lines <= README_MAX_LINES, f"README.md has {lines} lines, more than {README_MAX_LINES}"
    for command in ("make demo", "make test"):
        assert command in text, f"README.md does not show `{command}`"


@pytest.mark.parametrize("path", LINKED, ids=_rel)
def test_relative_links_resolve(path):
    assert path.exists()
    assert broken_links(path) == [], f"{_rel(path)}: links to missing files"


@pytest.mark.parametrize("path", USER_DOCS, ids=_rel)
def test_no_issue_references_in_user_docs(path):
    found = issue_references(path.read_text(encoding="utf-8"))
    assert found == [], f"{_rel(path)}: issue references {found}; say what the thing is instead"


def test_the_checks_catch_what_they_look_for(tmp_path):
    """The helpers find a broken link, skip external links and anchors, and spot issue numbers
    without flagging ordinary text."""
    (tmp_path / "there.md").write_text("x")
    doc = tmp_path / "doc.md"
    doc.write_text("[a](there.md#part) [b](missing.md) ![c](gone.png) [d](https://x.invalid/y)\n"
                   "[e](#local) `[f](in-code.md)`\n\n[g]: also-missing.md\n")
    assert broken_links(doc) == ["missing.md", "gone.png", "also-missing.md"]
    assert issue_references("see issue 9, Issue #10, issue7-merge and #14") == [
        "issue 9", "Issue #10", "issue7", "#14"]
    assert issue_references("C# code, &#39;, (#anchors), 10 issues, eq. (14), x#1") == []


def test_every_parameter_is_in_the_parameter_reference():
    """docs/parameters.md has a row for every core parameter, section.key as in the YAML."""
    text = (ROOT / "docs" / "parameters.md").read_text(encoding="utf-8")
    missing = [f"{section}.{f.name}" for section, cls in SECTIONS.items()
               for f in dataclasses.fields(cls) if f"| `{section}.{f.name}` |" not in text]
    assert missing == [], f"docs/parameters.md has no row for {missing}"
