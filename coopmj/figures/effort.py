"""``effort``: the wheel torques each robot's law commands (after the plant's limit), the
limit, and a timeline of which robots were at the limit or slipping, when.

The timeline marks the recorded samples at which a wheel of the robot was clipped to the
torque limit (``saturated``) or slipped faster than the plant's traction threshold
(``wheel_slip``): a sampled view, so a clip between two samples does not show (the
``torque_saturation_fraction`` of ``metrics.json`` counts every control step). The ideal
plant has neither limit nor slip, and its figure only the torques.
"""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from ..sim.timeseries import Timeseries
from .inputs import FigureInputs
from .style import finish_axis, new_figure, robot_colours, robot_key

__all__ = ["draw", "intervals"]

WHEELS = ("right", "left")  # the torque columns, as in the paper's B matrix
LIMIT_COLOUR = "tab:red"
EVENTS = {"saturated": ("at the torque limit", "0.15"), "slip": ("slip over threshold", "0.6")}


def intervals(t: np.ndarray, flags: np.ndarray) -> list[tuple[float, float]]:
    """(start, width) of each run of True in ``flags`` (n,), a sample covering the time to
    the next one (the last sample: one median period)."""
    flags = np.asarray(flags, bool)
    if len(t) == 0 or not flags.any():
        return []
    period = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    ends = np.append(t[1:], t[-1] + period)
    edges = np.diff(np.concatenate([[0], flags.astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return [(float(t[a]), float(ends[b] - t[a])) for a, b in zip(starts, stops, strict=True)]


def draw(ts: Timeseries, inputs: FigureInputs) -> Figure:
    m = ts.pose.shape[1]
    colours = robot_colours(m)
    events = _events(ts, inputs)
    rows = 2 + (events is not None)
    heights = [1.0, 1.0] + ([max(0.6, 0.12 * m)] if events is not None else [])
    fig, axes = new_figure(rows, 1, (10, 2.2 + 2.4 * rows),
                           sharex=True, gridspec_kw={"height_ratios": heights})  # fmt: skip
    for w, wheel in enumerate(WHEELS):
        _torques(axes[w, 0], ts, w, wheel, colours, inputs.torque_limit)
    if events is not None:
        _timeline(axes[2, 0], ts.time, events, m, inputs)
    axes[-1, 0].set_xlabel("t [s]")
    robot_key(fig, axes[:2], m, colours)
    limit = "unlimited" if inputs.torque_limit is None else f"limit {inputs.torque_limit:g} N m"
    fig.suptitle(f"{inputs.name}: control effort (wheel torques, {limit})")
    return fig


def _torques(ax: Axes, ts: Timeseries, w: int, wheel: str, colours, limit) -> None:
    for j in range(ts.torque.shape[1]):
        ax.plot(ts.time, ts.torque[:, j, w], color=colours[j], lw=0.8)
    if limit is not None:
        for sign in (-1, 1):
            ax.axhline(sign * limit, color=LIMIT_COLOUR, ls="--", lw=1.1)
        ax.set_title(f"{wheel} wheel; dashed: the torque limit +-{limit:g} N m", fontsize=9)
    else:
        ax.set_title(f"{wheel} wheel", fontsize=9)
    finish_axis(ax, None, f"{wheel} torque [N m]")


def _events(ts: Timeseries, inputs: FigureInputs) -> dict[str, np.ndarray] | None:
    """Per event kind, (n, m) booleans of the robots concerned; None without diagnostics."""
    out: dict[str, np.ndarray] = {}
    if ts.saturated is not None:
        out["saturated"] = np.any(ts.saturated > 0, axis=-1)
    if ts.wheel_slip is not None and inputs.slip_threshold is not None:
        out["slip"] = np.any(ts.wheel_slip > inputs.slip_threshold, axis=-1)
    return out or None


def _timeline(ax: Axes, t, events: dict[str, np.ndarray], m: int, inputs: FigureInputs) -> None:
    # Robot j's row spans [j - 0.4, j + 0.4]: saturation in the upper half, slip below.
    lanes = {"saturated": 0.0, "slip": -0.4}
    for kind, flags in events.items():
        _, colour = EVENTS[kind]
        for j in range(m):
            spans = intervals(t, flags[:, j])
            if spans:
                ax.broken_barh(spans, (j + lanes[kind], 0.4), facecolors=colour, lw=0)
    ax.set_ylim(m - 0.5, -0.5)  # robot 0 on top, as in the legends
    ticks = np.unique(np.linspace(0, m - 1, min(m, 12)).round().astype(int))
    ax.set_yticks(ticks, [str(j) for j in ticks])
    slip = "" if inputs.slip_threshold is None else f" (slip > {inputs.slip_threshold:g} m/s)"
    ax.set_title(f"at the recorded samples: a wheel at the torque limit, or slipping{slip}",
                 fontsize=9)  # fmt: skip
    handles = [Patch(color=EVENTS[k][1], label=EVENTS[k][0]) for k in events]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8,
              borderaxespad=0)  # fmt: skip
    finish_axis(ax, None, "robot index")
    ax.grid(False)
