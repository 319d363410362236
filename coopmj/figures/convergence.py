"""``estimate_error``: the relative estimate error ||(a_hat - a_eff) / a_eff|| per robot and,
below it, the excitation that lets it shrink (:mod:`coopmj.sim.convergence`)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ..sim.convergence import EXCITATION_WINDOW
from ..sim.timeseries import Timeseries
from .inputs import FigureInputs
from .style import NEUTRAL, finish_axis, new_figure, positive, robot_colours, robot_key

__all__ = ["draw"]


def draw(ts: Timeseries, inputs: FigureInputs) -> Figure:
    m = ts.pose.shape[1]
    colours = robot_colours(m)
    rows = 1 if ts.excitation is None else 2  # runs recorded before nu_d_dot have none
    fig, axes = new_figure(rows, 1, (9, 2.5 + 2.7 * rows), sharex=True)
    ax = axes[0, 0]
    for j in range(m):
        ax.plot(ts.time, positive(ts.estimate_error[:, j]), color=colours[j], lw=1)
    ax.axhline(0.1, color=NEUTRAL, ls=":", lw=0.8)
    ax.set_yscale("log")
    ax.set_title("relative estimate error, mass and inertia componentwise; dotted: 10 %",
                 fontsize=9)  # fmt: skip
    finish_axis(ax, None, "||(a_hat - a_eff) / a_eff|| [-]")
    if ts.excitation is not None:
        ax = axes[1, 0]
        exc = positive(ts.excitation)  # t = 0: an empty window
        for j in range(m):
            ax.plot(ts.time, exc[:, j], color=colours[j], lw=1)
        if np.isfinite(exc).any():
            ax.set_yscale("log")
        ax.set_title(f"persistent excitation: lambda_min of int Y^T Y over the last "
                     f"{EXCITATION_WINDOW:g} s, Y = diag(nu_d')", fontsize=9)  # fmt: skip
        finish_axis(ax, None, "lambda_min [m^2/s^3 | rad^2/s^3]")
    axes[-1, 0].set_xlabel("t [s]")
    robot_key(fig, axes, m, colours)
    fig.suptitle(f"{inputs.name}: parameter convergence")
    return fig
