"""``paths``: the robots' paths with the formation at several times (the paper's Fig. 3),
and beside it the transient, each robot's offset from its slot.

A run of several laps draws every lap over the first, so the left panel shows where the
robots went, not how they got into formation; the right panel does, at its own scale:
p_j - (p_d + phi_j), the position part of the formation goal (22) with the world-frame
offsets phi_j, which starts at the initial placement error and tends to the origin.

A run with a network model draws, at each formation snapshot, only the links that are up
then (``link_active``), and marks with an x where each robot that dropped out was when it
did (``robot_active`` falling to 0).
"""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..sim.errors import formation_centre
from ..sim.network_state import dropout_indices
from ..sim.timeseries import Timeseries
from .inputs import FigureInputs
from .style import NEUTRAL, finish_axis, new_figure, robot_colours, robot_key

__all__ = ["SNAPSHOTS", "draw", "snapshot_edges"]

SNAPSHOTS = 6
"""Times at which the formation is drawn on the paths, evenly spaced from start to end."""

START, END = "o", "s"  # marker of a robot's first and last recorded position
DROPPED = "x"  # marker of where a robot was when it dropped out


def draw(ts: Timeseries, inputs: FigureInputs) -> Figure:
    m = ts.pose.shape[1]
    colours = robot_colours(m)
    fig, axes = new_figure(1, 2, (12.5, 6))
    world, slot = axes[0]
    _world(world, ts, inputs, colours)
    _transient(slot, ts, inputs, colours)
    robot_key(fig, axes, m, colours)
    dropped = bool(dropout_indices(ts.robot_active))
    key = _marker_key(dropped, network=ts.link_active is not None)
    fig.legend(handles=key, loc="outside right lower", fontsize=8)
    fig.suptitle(f"{inputs.name}: paths and formation (left), offset from the slot (right)")
    return fig


def _ends(ax: Axes, xy: np.ndarray, colours: np.ndarray) -> None:
    """Start and end markers of (n, m, 2) positions."""
    for k, marker, size in ((0, START, 36), (-1, END, 30)):
        ax.scatter(xy[k, :, 0], xy[k, :, 1], s=size, marker=marker, c=colours,
                   edgecolors="k", linewidths=0.6, zorder=4)  # fmt: skip


def _world(ax: Axes, ts: Timeseries, inputs: FigureInputs, colours: np.ndarray) -> None:
    t, pose, ref = ts.time, ts.pose, ts.reference
    ax.plot(ref[:, 0], ref[:, 1], color=NEUTRAL, lw=1, ls="--")
    for j in range(pose.shape[1]):
        ax.plot(pose[:, j, 0], pose[:, j, 1], color=colours[j], lw=0.7, alpha=0.8)
    # eq. (24)'s centroid: with faults, that of the active robots less their offsets' mean
    centre = formation_centre(ts.pose, np.asarray(inputs.offsets, float), ts.robot_active)
    ax.plot(*centre.T, color="k", lw=1.2)
    for frac in np.linspace(0, 1, SNAPSHOTS):
        k = min(len(t) - 1, int(round(frac * (len(t) - 1))))
        xy = pose[k, :, :2]
        for i, j in snapshot_edges(ts, inputs, k):
            ax.plot(xy[[i, j], 0], xy[[i, j], 1], color=NEUTRAL, lw=0.8, zorder=2)
        ax.scatter(xy[:, 0], xy[:, 1], s=10, c=colours, zorder=3)
        ax.annotate(f"t = {t[k]:.3g} s", xy.mean(axis=0), fontsize=7, ha="center", va="center")
    _ends(ax, pose[:, :, :2], colours)
    drops = dropout_indices(ts.robot_active)
    if drops:
        robots, at = list(drops), list(drops.values())
        ax.scatter(pose[at, robots, 0], pose[at, robots, 1], s=70, marker=DROPPED,
                   c=colours[robots], linewidths=2, zorder=6)  # fmt: skip
    ax.set_aspect("equal", adjustable="datalim")
    what = "links up then" if ts.link_active is not None else "graph edges"
    ax.set_title(f"paths; {what} at evenly spaced times", fontsize=10)
    finish_axis(ax, "x [m]", "y [m]")


def _transient(ax: Axes, ts: Timeseries, inputs: FigureInputs, colours: np.ndarray) -> None:
    offset = ts.pose[:, :, :2] - ts.reference[:, None, :2] - inputs.offsets[None]
    for j in range(offset.shape[1]):
        ax.plot(offset[:, j, 0], offset[:, j, 1], color=colours[j], lw=0.9)
    _ends(ax, offset, colours)
    ax.scatter([0], [0], marker="+", s=120, color="k", zorder=5)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(
        f"offset from the slot, p_j - (p_d + phi_j), t = 0 to {ts.time[-1]:.3g} s", fontsize=10
    )
    finish_axis(ax, "x offset [m]", "y offset [m]")


def snapshot_edges(ts: Timeseries, inputs: FigureInputs, k: int) -> np.ndarray:
    """(E, 2) robot pairs drawn at sample ``k``: the links up then in a run with a network
    model, else the graph's edges."""
    if ts.links is None or ts.link_active is None:
        return inputs.edges
    return ts.links[ts.link_active[k] > 0.5].astype(int)


def _marker_key(dropped: bool, network: bool) -> list[Line2D]:
    def marker(m: str, label: str, **kw) -> Line2D:
        return Line2D([], [], ls="none", marker=m, color="w", mec="k", label=label, **kw)

    key = [
        marker(START, "start", ms=7),
        marker(END, "end", ms=6),
        Line2D([], [], ls="none", marker="+", color="k", ms=10, label="slot (right)"),
        Line2D([], [], color=NEUTRAL, ls="--", label="reference p_d"),
        Line2D([], [], color="k", lw=1.2, label="centroid"),
        Line2D([], [], color=NEUTRAL, lw=0.8, label="link up" if network else "graph edge"),
    ]
    if dropped:
        key.append(Line2D([], [], ls="none", marker=DROPPED, color="k", mew=2, label="dropped out"))
    return key
