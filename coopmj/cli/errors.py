"""The command line's one error for bad input."""

from __future__ import annotations

__all__ = ["CliError"]


class CliError(Exception):
    """Bad input, refused before anything runs: :func:`coopmj.cli.main` prints it as one
    line, ``coopmj: error: <message>``, and returns exit status 2."""
