"""The dashboard tab id: one pattern for the stream router and the 3D view's page and bridge.
The frontend's copy (``TAB_ID_RE`` in frontend/src/stream.js, it has to be known before the
first request) is checked against this one by tests/app/test_viewer.py."""

from __future__ import annotations

import re

__all__ = ["TAB_PATTERN", "TAB_RE", "TAB_RULE", "valid_tab"]

TAB_PATTERN = r"^[A-Za-z0-9_-]{1,64}$"
"""A tab id: a random token chosen by the browser (URL-safe, at most 64 characters)."""
TAB_RULE = "1-64 characters of A-Z a-z 0-9 _ -"
"""The pattern in words, for error messages."""
TAB_RE = re.compile(TAB_PATTERN)


def valid_tab(tab: object) -> bool:
    """True if ``tab`` is a string matching :data:`TAB_PATTERN`."""
    return isinstance(tab, str) and TAB_RE.match(tab) is not None
