"""Field helpers shared by every layer's configuration classes.

A ``*Cfg`` dataclass documents each field with a docstring under it and, for numbers, its
allowed range through :func:`bound`; :mod:`coopmj.scenario.loader` reads that metadata
when it turns YAML into the classes.
"""

from __future__ import annotations

from dataclasses import MISSING, field
from typing import Any

__all__ = ["bound"]


def bound(
    default: Any = MISSING,
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    factory: Any = None,
) -> Any:
    """A dataclass field with an allowed range (``gt``, ``ge``, ``lt``, ``le``)."""
    meta = {"gt": gt, "ge": ge, "lt": lt, "le": le}
    if factory is not None:
        return field(default_factory=factory, metadata=meta)
    return field(default=default, metadata=meta)
