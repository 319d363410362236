"""Every figure of a run into a folder."""

from __future__ import annotations

from pathlib import Path

from ..sim.timeseries import Timeseries
from .formats import FORMATS
from .inputs import FigureInputs

__all__ = ["FIGURES", "NETWORK_FIGURES", "FigureInputs", "figures_of", "write_figures"]

FIGURES = ("paths", "errors", "estimates", "estimate_error", "effort", "lyapunov")
"""The figures of every run, by file stem, in the order they are drawn."""

NETWORK_FIGURES = ("network",)
"""The figures drawn after those of :data:`FIGURES` for a run with a network model (its
time series has ``links``)."""


def figures_of(ts: Timeseries) -> tuple[str, ...]:
    """The stems of the figures of the run of ``ts``, in the order they are drawn."""
    return FIGURES + (NETWORK_FIGURES if ts.links is not None else ())


def write_figures(ts: Timeseries, inputs: FigureInputs, out: Path, fmt: str = "png") -> list[str]:
    """Draw every figure of the run (:func:`figures_of`) into ``out`` as ``<stem>.<fmt>``;
    returns the file names (none for fewer than two samples: there is no curve to draw)."""
    from . import convergence, effort, errors, estimates, lyapunov, network, paths  # matplotlib

    if fmt not in FORMATS:
        raise ValueError(f"format must be one of {', '.join(FORMATS)}, not {fmt!r}")
    if len(ts) < 2:
        return []
    from .style import save

    drawers = {
        "paths": paths.draw,
        "errors": errors.draw,
        "estimates": estimates.draw,
        "estimate_error": convergence.draw,
        "effort": effort.draw,
        "lyapunov": lyapunov.draw,
        "network": network.draw,
    }
    return [save(drawers[stem](ts, inputs), Path(out), stem, fmt) for stem in figures_of(ts)]
