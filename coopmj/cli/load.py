"""A scenario file read for a command: its errors become :class:`CliError`."""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

from .errors import CliError

if TYPE_CHECKING:
    from ..scenario.build import Setup

__all__ = ["load_setup"]


def load_setup(path: str, overrides: list[str] | None = None) -> Setup:
    """The built setup of the scenario file ``path`` with ``--set``-style ``overrides``.

    Parameters
    ----------
    path
        Scenario YAML file.
    overrides
        ``key.path=value`` strings applied before validation.

    Raises
    ------
    CliError
        The file is missing or malformed: the message names the file and the key.

    Notes of the loader (an expect window moved with ``--set duration``) go to stderr.
    """
    from ..scenario import ScenarioError, build, load_scenario

    notes: list[str] = []
    try:
        scenario = load_scenario(path, overrides, notes)
        for note in notes:
            print(f"coopmj: note: {note}", file=sys.stderr)
        return build(scenario)  # draws the true parameters: refuses impossible robots
    except ScenarioError as exc:
        raise CliError(f"{path}: {exc}") from None
