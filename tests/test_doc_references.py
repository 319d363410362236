"""Every document the code, the scenarios and the docs point to is in the repository."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# A path-like mention of a Markdown document: docs/math.md, README.md, ...
REFERENCE = re.compile(r"(?<![\w/.-])((?:[\w.-]+/)*[\w.-]+\.md)\b")
SECTION = re.compile(r"docs/math\.md section (\d+)")


def _texts():
    for pattern in ("coopmj/**/*.py", "scenarios/**/*.yaml", "tests/*.py", "docs/*.md", "*.md"):
        for path in ROOT.glob(pattern):
            yield path, path.read_text()


def test_referenced_documents_exist():
    missing = []
    for path, text in _texts():
        for ref in REFERENCE.findall(text):
            if not ((ROOT / ref).is_file() or (path.parent / ref).is_file()):
                missing.append(f"{path.relative_to(ROOT)}: {ref}")
    assert not missing, missing


def test_referenced_math_sections_exist():
    headings = set(re.findall(r"^## (\d+)\.", (ROOT / "docs/math.md").read_text(), re.M))
    missing = [
        f"{path.relative_to(ROOT)}: section {n}"
        for path, text in _texts()
        for n in SECTION.findall(text)
        if n not in headings
    ]
    assert not missing, missing


def test_no_text_carries_merge_conflict_markers():
    marked = [
        f"{path.relative_to(ROOT)}:{i}"
        for path, text in _texts()
        for i, line in enumerate(text.splitlines(), 1)
        if line.startswith(("<<<<<<< ", ">>>>>>> "))
    ]
    assert not marked, marked
