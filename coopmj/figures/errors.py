"""``errors``: the formation and centroid errors (metres) and the heading spread (radians)
on separate axes, each with the scenario's ``expect`` bound and the time it applies from."""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..sim.timeseries import Timeseries
from .inputs import FigureInputs
from .style import NEUTRAL, finish_axis, new_figure, positive, scale_for

__all__ = ["SERIES", "draw"]

SERIES = {  # per axis: (series, label, colour)
    "m": (
        ("formation_error", "formation error, eq. (22)", "tab:blue"),
        ("centroid_error", "centroid error, eq. (24)", "tab:orange"),
    ),
    "rad": (("heading_error", "heading spread max|theta_l - theta_j|, eq. (23)", "tab:green"),),
}
"""The error series drawn, grouped by unit: one axis each."""

_YLABEL = {"m": "error [m]", "rad": "heading spread [rad]"}


def draw(ts: Timeseries, inputs: FigureInputs) -> Figure:
    fig, axes = new_figure(2, 1, (9, 6.5), sharex=True)
    for ax, unit in zip(axes[:, 0], SERIES, strict=True):
        _axis(ax, ts, inputs, unit)
    axes[-1, 0].set_xlabel("t [s]")
    title = f"{inputs.name}: errors"
    if inputs.after is not None:
        title += f" and the expect bounds (checked for t >= {inputs.after:.4g} s)"
    fig.suptitle(title)
    return fig


def _axis(ax: Axes, ts: Timeseries, inputs: FigureInputs, unit: str) -> None:
    series = {key: np.asarray(getattr(ts, key), float) for key, _, _ in SERIES[unit]}
    bounds = {key: b for key in series if (b := inputs.bounds.get(key)) is not None}
    log = scale_for(*series.values(), np.array(list(bounds.values()))) == "log"
    for key, label, colour in SERIES[unit]:
        # zeros (t = 0 on an exact start) are gaps on a log axis, not a squashed floor
        ax.plot(ts.time, positive(series[key]) if log else series[key], color=colour, lw=1.1,
                label=label)  # fmt: skip
        if key in bounds:
            ax.hlines(bounds[key], inputs.after or 0.0, ts.time[-1], color=colour, ls="--",
                      lw=1.2, label=f"expect bound, {bounds[key]:g} {unit}")  # fmt: skip
    if log:
        ax.set_yscale("log")
    if bounds and inputs.after is not None:
        ax.axvline(
            inputs.after, color=NEUTRAL, ls="-.", lw=1.0, label=f"after = {inputs.after:.4g} s"
        )
    finish_axis(ax, None, _YLABEL[unit])
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0)
