"""``lyapunov``: V of Theorem 1 and the kinematic part 1/2 sum |z|^2 of Lemma 3, summed over
the robots.

V adds terms of different units (|z|^2 in the chained coordinates (7), the kinetic energy
e_nu^T Mbar e_nu in J, a_tilde^T Gamma^-1 a_tilde): its value is the sum of their SI
values, and the axis says so.
"""

from __future__ import annotations

from matplotlib.figure import Figure

from ..sim.timeseries import Timeseries
from .inputs import FigureInputs
from .style import finish_axis, new_figure, positive, scale_for

__all__ = ["draw"]


def draw(ts: Timeseries, inputs: FigureInputs) -> Figure:
    fig, axes = new_figure(1, 1, (9, 4.2))
    ax = axes[0, 0]
    log = scale_for(ts.lyapunov, ts.lyapunov_kinematic) == "log"
    for series, label, colour in (
        (ts.lyapunov, "V (Theorem 1)", "k"),
        (ts.lyapunov_kinematic, "1/2 sum |z|^2 (Lemma 3)", "tab:purple"),
    ):
        ax.plot(ts.time, positive(series) if log else series, color=colour, lw=1.1, label=label)
    if log:
        ax.set_yscale("log")
    finish_axis(ax, "t [s]", "V [SI, terms of mixed units]")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0)
    fig.suptitle(f"{inputs.name}: Lyapunov functions, summed over the robots")
    return fig
