"""The one exception of the scenario layer: a refused scenario, naming the offending key."""

from __future__ import annotations

import reprlib
from typing import Any

__all__ = ["ScenarioError", "shown"]


class ScenarioError(ValueError):
    """A scenario is refused. ``path`` is the dotted key path, e.g. ``robots.mass.spread``."""

    def __init__(self, path: str, message: str):
        super().__init__(f"{path}: {message}" if path else message)
        self.path = path


_REPR = reprlib.Repr()  # (keyword arguments only from Python 3.12 on)
_REPR.maxlevel, _REPR.maxlist, _REPR.maxtuple, _REPR.maxdict = 2, 4, 4, 4
_REPR.maxstring = _REPR.maxother = 40


SHOWN_CHARS = 120
"""Longest quotation of a value in a refusal."""


def shown(value: Any) -> str:
    """``value`` as a refusal message quotes it: a short repr, truncated with ``...``, at
    a cost bounded whatever the value (a nested list that aliases expand to 10^9 items is
    never printed whole) and at most :data:`SHOWN_CHARS` long."""
    text = _REPR.repr(value)
    if len(text) > SHOWN_CHARS:
        half = (SHOWN_CHARS - 3) // 2
        text = f"{text[:half]}...{text[-half:]}"
    return text
