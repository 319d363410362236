"""``estimates``: the adaptive law's estimates (19) of each robot's mass and inertia.

Left, the relative error (a_hat - a_eff) / a_eff per robot and parameter against the
effective values the plant reports (``params_true``: on MuJoCo they include the wheels'
spin inertia, which is what (19) can converge to), on a symmetric log axis: linear within
+-1 %, logarithmic beyond, so excursions of thousands of percent and convergence to a
fraction of a percent are both readable. Right, the raw values with the effective ones
dashed; their axis is fitted to the effective values and the second half of the run, so an
early excursion does not flatten them (the title says when it is clipped).
"""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..sim.timeseries import Timeseries
from .inputs import FigureInputs
from .style import NEUTRAL, finish_axis, new_figure, robot_colours, robot_key

__all__ = ["LINEAR_PERCENT", "draw", "relative_error"]

LINEAR_PERCENT = 1.0
"""Half-width [%] of the linear part of the relative errors' symmetric log axis."""

_PARAMS = (("mass", "m", "kg"), ("inertia", "I", "kg m^2"))


def relative_error(ts: Timeseries) -> np.ndarray:
    """(n, m, 2) signed relative error (a_hat - a_eff) / a_eff of (mass, inertia) [-]."""
    return (ts.estimates - ts.params_true) / ts.params_true


def draw(ts: Timeseries, inputs: FigureInputs) -> Figure:
    m = ts.pose.shape[1]
    colours = robot_colours(m)
    fig, axes = new_figure(2, 2, (12, 7), sharex=True)
    rel = 100 * relative_error(ts)
    for row, (name, symbol, unit) in enumerate(_PARAMS):
        _relative(axes[row, 0], ts.time, rel[..., row], colours, name, symbol)
        _raw(axes[row, 1], ts, row, colours, name, symbol, unit)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    robot_key(fig, axes, m, colours)
    fig.suptitle(f"{inputs.name}: parameter estimates of the adaptive law (19)")
    return fig


def _relative(ax: Axes, t, rel: np.ndarray, colours, name: str, symbol: str) -> None:
    for j in range(rel.shape[1]):
        ax.plot(t, rel[:, j], color=colours[j], lw=1)
    ax.axhline(0, color="k", lw=0.6)
    for level in (-10, 10):
        ax.axhline(level, color=NEUTRAL, ls=":", lw=0.8)
    ax.set_yscale("symlog", linthresh=LINEAR_PERCENT)
    ax.set_title(f"{name}: relative error ({symbol}_hat - {symbol}_eff) / {symbol}_eff; "
                 "dotted: +-10 %", fontsize=9)  # fmt: skip
    finish_axis(ax, None, f"{name} error [%] (symlog)")


def _raw(ax: Axes, ts: Timeseries, col: int, colours, name: str, symbol: str, unit: str) -> None:
    t, est, eff = ts.time, ts.estimates[..., col], ts.params_true[..., col]
    for j in range(est.shape[1]):
        ax.plot(t, est[:, j], color=colours[j], lw=1)
        ax.plot(t, eff[:, j], color=colours[j], lw=1, ls="--")
    late = est[t >= 0.5 * t[-1]]
    shown = np.concatenate([eff.ravel(), late.ravel()])
    shown = shown[np.isfinite(shown)]
    title = f"{name}: {symbol}_hat (solid), {symbol}_eff (dashed)"
    if len(shown):
        lo, hi = float(shown.min()), float(shown.max())
        pad = 0.15 * max(hi - lo, 0.05 * max(abs(lo), abs(hi)), 1e-12)
        lo, hi = lo - pad, hi + pad
        full = est[np.isfinite(est)]
        if len(full) and (full.min() < lo or full.max() > hi):
            ax.set_ylim(lo, hi)
            title += f"; clipped, full range {full.min():.3g} to {full.max():.3g} {unit}"
    ax.set_title(title, fontsize=9)
    finish_axis(ax, None, f"{name} [{unit}]")
