"""``network``: the communication of a run with a network model (issue 14), drawn only when
the run recorded one (``Timeseries.links`` is set).

Three panels over time: the fraction of the links that are up; per robot, the age of the
stalest message it holds over its links that are up (:func:`coopmj.sim.network_state.held_age`:
the oldest neighbour information its consensus term can be using); and per robot, the
messages received per second over a sliding window. A dashed vertical line in the robot's
colour marks where a robot dropped out (``robot_active`` falling to 0).
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..sim.network_state import dropout_indices, held_age, received_rate
from ..sim.timeseries import Timeseries
from .inputs import FigureInputs
from .style import finish_axis, new_figure, positive, robot_colours, robot_key, scale_for

__all__ = ["RATE_WINDOW", "applies", "draw", "rate_window"]

RATE_WINDOW = 1.0
"""Sliding window of the received-message rate [s]; shorter on runs under ten windows."""


def applies(ts: Timeseries) -> bool:
    """Whether the run has the figure: it recorded a network."""
    return ts.links is not None and ts.link_active is not None


def rate_window(time: np.ndarray) -> float:
    """The rate's window: :data:`RATE_WINDOW`, at most a tenth of the run, at least one
    sample spacing."""
    span = float(time[-1] - time[0])
    step = float(np.median(np.diff(time))) if len(time) > 1 else span
    return max(step, min(RATE_WINDOW, span / 10))


def draw(ts: Timeseries, inputs: FigureInputs) -> Figure:
    if not applies(ts):
        raise ValueError("the network figure needs a run with a network model (links)")
    assert ts.links is not None and ts.link_active is not None
    m = ts.pose.shape[1]
    colours = robot_colours(m)
    t = ts.time
    fig, axes = new_figure(3, 1, (9, 9), sharex=True)
    up, age_ax, rate_ax = axes[:, 0]

    e = len(ts.links)
    fraction = ts.link_active.mean(axis=1) if e else np.ones(len(t))
    up.step(t, fraction, where="post", color="k", lw=1.2)
    up.set_ylim(-0.05, 1.05)
    up.set_title(f"links up, of {e}", fontsize=9)
    finish_axis(up, None, "fraction of links up [-]")

    if ts.message_age is not None:
        age = held_age(ts.links, ts.link_active, ts.message_age, m)
        log = scale_for(age) == "log"
        for j in range(m):
            age_ax.plot(t, positive(age[:, j]) if log else age[:, j], color=colours[j], lw=0.9)
        if log:
            age_ax.set_yscale("log")
        if inputs.max_age is not None:
            age_ax.axhline(inputs.max_age, color="k", ls=":", lw=1.0)
            age_ax.annotate(
                f"max_age {inputs.max_age:g} s: older messages are not used",
                (t[0], inputs.max_age),
                xytext=(2, 2),
                textcoords="offset points",
                fontsize=7,
            )
    age_ax.set_title(
        "stalest message each robot holds over its links that are up (gap: no such message)",
        fontsize=9,
    )
    finish_axis(age_ax, None, "message age [s]")

    window = rate_window(t)
    if ts.messages_received is not None:
        rate = received_rate(t, ts.messages_received, window)
        for j in range(m):
            rate_ax.plot(t, rate[:, j], color=colours[j], lw=0.9)
    rate_ax.set_title(f"messages received per second, over the last {window:.3g} s", fontsize=9)
    finish_axis(rate_ax, "t [s]", "received rate [1/s]")

    drops = dropout_indices(ts.robot_active)
    for j, k in drops.items():
        for ax in axes[:, 0]:
            ax.axvline(t[k], color=colours[j], ls="--", lw=1.2)
    if drops:
        key = Line2D([], [], color="k", ls="--", lw=1.2, label="robot drops out (its colour)")
        up.legend(handles=[key], loc="lower left", fontsize=8)
    robot_key(fig, axes, m, colours)
    fig.suptitle(f"{inputs.name}: network")
    return fig
