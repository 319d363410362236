"""A scenario file read for a command: its errors become :class:`CliError`."""

from __future__ import annotations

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
    """
    from ..scenario import ScenarioError, build, load_scenario

    try:
        scenario = load_scenario(path, overrides)
    except ScenarioError as exc:
        raise CliError(f"{path}: {exc}") from None
    return build(scenario)
