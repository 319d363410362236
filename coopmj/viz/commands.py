"""CLI subcommands ``render`` and ``view`` (placeholders until the viz layer lands)."""

from __future__ import annotations


def add_render_parser(sub, load, refused) -> None:
    pass


def add_view_parser(sub, load, refused) -> None:
    pass
