"""The file formats the figures are written in (no heavy import: the command line checks
``--format`` before anything runs)."""

from __future__ import annotations

__all__ = ["FORMATS", "format_error"]

FORMATS = ("png", "pdf", "svg")
"""matplotlib's raster (png, 150 dpi) and vector (pdf, svg) formats."""


def format_error(fmt: str, flag: str = "--format") -> str | None:
    """None if ``fmt`` is one of :data:`FORMATS`, else the one-line refusal naming ``flag``."""
    if fmt in FORMATS:
        return None
    return f"{flag} must be one of {', '.join(FORMATS)}, not {fmt!r}"
