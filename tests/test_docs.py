"""The documentation pages stay pages: an edit by script once inserted a sentence between
every character of docs/limits.md (7.3 MB, unreadable) and nothing failed."""

from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
PAGES = [*sorted((ROOT / "docs").glob("*.md")), ROOT / "README.md"]


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_a_page_is_prose_of_a_readable_size(page):
    text = page.read_text(encoding="utf-8")
    assert len(text) < 100_000, f"{page.name}: {len(text)} characters"
    longest = max(text.splitlines(), key=len)
    assert len(longest) < 3_000, f"{page.name}: a line of {len(longest)} characters"
