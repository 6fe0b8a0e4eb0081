"""The repository speaks of itself: module docstrings point to design notes that exist,
stay short, and cite neither issue numbers nor files outside the repository."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
MODULES = sorted((REPO / "hga_pointing").rglob("*.py"))
DESIGN_HEADINGS = {line[3:].strip() for line in (REPO / "docs" / "design.md").read_text().splitlines()
                   if line.startswith("## ")}
MAX_MODULE_DOCSTRING_LINES = 40
"""What a module is, in a few lines; the rationale lives in docs/design.md."""


def _docstring(path: Path) -> str:
    return ast.get_docstring(ast.parse(path.read_text()), clean=False) or ""


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(REPO)))
def test_a_module_docstring_is_short_and_its_design_notes_exist(path: Path) -> None:
    doc = _docstring(path)
    lines = doc.count("\n") + 1
    assert lines <= MAX_MODULE_DOCSTRING_LINES, f"{path}: a module docstring of {lines} lines"
    for heading in re.findall(r'Design notes: docs/design\.md, "([^"]+)"', doc):
        assert heading in DESIGN_HEADINGS, f"{path}: no section '## {heading}' in docs/design.md"


def test_nothing_cites_an_issue_number_or_the_shared_notes() -> None:
    pattern = re.compile(r"\bissues? #?\d+\b|shared/notes|\.\./shared", re.IGNORECASE)
    texts = [*MODULES, REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
    found = [f"{p.relative_to(REPO)}:{n}: {line.strip()}" for p in texts
             for n, line in enumerate(p.read_text().splitlines(), 1) if pattern.search(line)]
    assert not found, "\n".join(found)
