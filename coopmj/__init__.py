"""coopmj: MuJoCo simulator for Dong & Farrell (2009) adaptive cooperative control.

The Python API (:mod:`coopmj.api`): :func:`load` a scenario with overrides,
:func:`simulate` it, read :attr:`Run.metrics` and :attr:`Run.series`, :meth:`Run.save` the
run directory. ``import coopmj`` itself stays light: the API's modules (numpy, the scenario
and simulation layers) load on first use of one of these names.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

__version__ = "0.1.0"

__all__ = ["Run", "ScenarioError", "load", "simulate"]

if TYPE_CHECKING:
    from .api import Run, load, simulate
    from .scenario import ScenarioError


def __getattr__(name: str):
    # Lazy (PEP 562): the command line imports this package before parsing its options.
    if name in ("Run", "load", "simulate"):
        from . import api

        return getattr(api, name)
    if name == "ScenarioError":
        from .scenario import ScenarioError

        return ScenarioError
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
