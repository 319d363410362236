"""The one exception of the scenario layer: a refused scenario, naming the offending key."""

from __future__ import annotations

import reprlib
from typing import Any

__all__ = ["ScenarioError", "check_timed_robot", "shown"]


class ScenarioError(ValueError):
    """A scenario is refused. ``path`` is the dotted key path, e.g. ``robots.mass.spread``."""

    def __init__(self, path: str, message: str):
        path = _printable(path)
        super().__init__(f"{path}: {message}" if path else message)
        self.path = path


def _printable(path: str) -> str:
    """A key path as one printable line: keys come from the file, and a control character
    in one (str.splitlines breaks at \x1c-\x1e, \x85, \u2028 too) would split the refusal;
    each is shown escaped, and a huge key is cut as :func:`shown` cuts values."""
    if not path.isprintable():
        path = "".join(c if c.isprintable() else repr(c)[1:-1] for c in path)
    if len(path) > 2 * SHOWN_CHARS:
        path = f"{path[: SHOWN_CHARS - 2]}...{path[-SHOWN_CHARS + 1 :]}"
    return path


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


def check_timed_robot(path: str, robot: int, at: float, robots: int, duration: float) -> None:
    """Refuse an entry ``path`` (a push, a payload change, a fault) that names a robot the
    scenario lacks or a time ``at`` not before the run's end."""
    if robot >= robots:
        raise ScenarioError(f"{path}.robot", f"got {robot}; allowed: integers 0..{robots - 1}")
    if at >= duration:
        raise ScenarioError(f"{path}.at", f"got {at:g}; allowed: < duration ({duration:g})")
