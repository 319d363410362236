"""The viewer's uPlot charts: errors, estimates against true values, wheel torques, and
with a network model the message age (the stalest message each robot holds over its links
that are up, :func:`coopmj.sim.network_state.held_age`).

Live, a chart holds the run so far (:class:`History`, thinned to keep its whole span in
``PLOT_POINTS`` points). A replay's charts hold the whole recording from the start, with
a vertical line at the time shown: the recording is thinned once, and each update only
moves the line. The line is a series of its own that is NaN except at two points inserted
at the cursor's time (bottom and top of the chart); the other series are NaN there. uPlot
leaves NaN points out of its ranges and the canvas skips them when drawing, so the
curves run on unbroken and the line is a single vertical segment.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..scenario.build import Setup
from ..sim.network_state import held_age
from ..sim.timeseries import Timeseries

__all__ = ["PLOT_POINTS", "History", "Plots", "torque_peaks"]

PLOT_POINTS = 1000  # points per series; older ones are thinned
EPS = 1e-12  # log-scale plots cannot show zero
CURSOR = {"label": "now", "stroke": "rgba(0,0,0,0.55)", "width": 1.5, "points": {"show": False}}


def torque_peaks(tau: np.ndarray) -> np.ndarray:
    """(..., m) the larger wheel torque magnitude of each robot from (..., m, 2)."""
    return np.max(np.abs(np.asarray(tau, dtype=float)), axis=-1)


def _row(t: float, errors, a_hat, params_true, tau, ages=None) -> np.ndarray:
    """One sample of every chart's series: t, formation and centroid error, m_hat (m),
    m (m), I_hat (m), I (m), peak torque (m), and the message ages (m) if given."""
    a_hat, params_true = np.asarray(a_hat), np.asarray(params_true)
    return np.concatenate(
        [
            [t, errors[0], errors[1]],
            a_hat[:, 0],
            params_true[:, 0],
            a_hat[:, 1],
            params_true[:, 1],
            torque_peaks(tau),
            np.zeros(0) if ages is None else np.asarray(ages, dtype=float),
        ]
    )


class History:
    """Live chart rows sampled at least ``spacing`` simulated seconds apart, thinned by half
    when full so a long run keeps its whole span in PLOT_POINTS points."""

    def __init__(self, spacing: float, ages: int = 0):
        self.spacing0 = spacing
        self.ages = ages  # message ages per row (the robots' count with a network, else 0)
        self.clear()

    def clear(self) -> None:
        self.rows: list[np.ndarray] = []
        self.spacing, self._last = self.spacing0, -np.inf

    def due(self, t: float) -> bool:
        return t < self._last or t - self._last >= self.spacing - 1e-12

    def add(self, t: float, errors, a_hat, params_true, tau, ages=None) -> None:
        """Add a sample if due; ``ages`` (m,) the message ages, NaN when not given while
        the history keeps them (a snapshot without the network's extras)."""
        if t < self._last:
            self.clear()
        if not self.due(t):
            return
        if self.ages:
            ages = np.full(self.ages, np.nan) if ages is None else ages
        else:
            ages = None
        self.rows.append(_row(t, errors, a_hat, params_true, tau, ages))
        self._last = t
        if len(self.rows) > PLOT_POINTS:
            self.rows, self.spacing = self.rows[::2], 2 * self.spacing

    def columns(self) -> np.ndarray:
        cols = np.array(self.rows, dtype=np.float64).T
        if cols.shape[1] < 2:  # uPlot wants two points to draw a line
            cols = np.repeat(cols, 2, axis=1)
        return cols


def _recording_columns(a: Timeseries) -> np.ndarray:
    """The rows of a whole recording, thinned to at most PLOT_POINTS samples."""
    n, m = len(a), a.pose.shape[1]
    idx = np.unique(np.linspace(0, n - 1, min(n, PLOT_POINTS)).astype(int))
    errors = np.stack([a.formation_error[idx], a.centroid_error[idx]])
    ages = np.zeros((0, len(idx)))
    if a.links is not None and a.link_active is not None:
        age = a.message_age if a.message_age is not None else np.full((n, len(a.links), 2), np.nan)
        ages = held_age(a.links, a.link_active[idx], age[idx], m).T
    return np.vstack(
        [
            a.time[idx],
            errors,
            a.estimates[idx, :, 0].T,
            a.params_true[idx, :, 0].T,
            a.estimates[idx, :, 1].T,
            a.params_true[idx, :, 1].T,
            torque_peaks(a.torque[idx]).T,
            ages,
        ]
    )


def _with_cursor(x: np.ndarray, ys: list[np.ndarray], t: float, log: bool) -> tuple:
    """``(x, *ys, cursor)`` with two points inserted at ``t``: NaN in ``ys``, the bottom and
    top of their finite values in the cursor series, which is NaN elsewhere."""
    stacked = np.vstack(ys)
    finite = stacked[np.isfinite(stacked) & ((stacked > 0) if log else True)]
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (EPS, 1.0)
    if hi <= lo:
        lo, hi = (lo / 2, hi * 2) if log else (lo - 0.5, hi + 0.5)
    p = int(np.searchsorted(x, t, side="right"))
    nan2 = np.full(2, np.nan)
    cursor = np.full(len(x) + 2, np.nan)
    cursor[p : p + 2] = (lo, hi)
    return (
        np.insert(x, p, (t, t)),
        *(np.insert(y, p, nan2) for y in ys),
        cursor,
    )


class Plots:
    """The four charts of a setup in a viser GUI, and a fifth of the message ages when
    ``network``; live (``recording`` None) or of a recording with a time cursor (whose
    network chart follows the recording's ``links``, whatever ``network`` says)."""

    def __init__(
        self,
        gui,
        setup: Setup,
        colours: np.ndarray,
        recording: Timeseries | None,
        network: bool = False,
    ):
        self.m, self.setup = setup.size, setup
        self.limit = setup.scenario.robots.torque_limit
        self.max_age = setup.scenario.graph.max_age  # older held messages are not used
        self.recording = None if recording is None else _recording_columns(recording)
        if recording is not None:
            network = recording.links is not None and recording.link_active is not None
        self.network = network
        spacing = max(setup.scenario.control_dt, setup.scenario.duration / PLOT_POINTS)
        self.history = History(spacing, ages=setup.size if network else 0)
        self._handles = self._build(gui, [f"rgb({r},{g},{b})" for r, g, b in colours])

    def _build(self, gui, colours: list[str]) -> list:
        m, cursor = self.m, self.recording is not None
        x: dict[str, Any] = {"label": "t [s]"}
        # Every count of robots has a legend; values at the mouse only while it stays short.
        legend = {"show": True, "live": m <= 6}
        end = (CURSOR,) if cursor else ()

        def per_robot(symbol: str, width: float, dash=None, suffix="") -> list[dict[str, Any]]:
            out = []
            for j in range(m):
                s: dict[str, Any] = {"label": f"{symbol}{j}{suffix}", "stroke": colours[j]}
                s["width"] = width
                if dash:
                    s["dash"] = dash
                out.append(s)
            return out

        def chart(series: list, title: str, log: bool = False):
            empty = np.ones(2)
            y = {"distr": 3, "log": 10} if log else {"auto": True}
            return gui.add_uplot(
                data=(np.arange(2.0),) + (empty,) * (len(series) + len(end)),
                series=(x, *series, *end),
                scales={"x": {"time": False, "auto": True}, "y": y},
                title=title,
                aspect=1.5,
                legend=legend,
            )

        errors = [
            {"label": "formation [m]", "stroke": "rgb(214,39,40)", "width": 2},
            {"label": "centroid [m]", "stroke": "rgb(31,119,180)", "width": 2},
        ]
        torque = per_robot("|tau|", 1.5)
        if self.limit is not None:
            torque.append({"label": "limit", "stroke": "rgb(0,0,0)", "width": 1, "dash": (4, 4)})
        charts = [
            chart(errors, "errors (log)", log=True),
            chart(
                per_robot("m\u0302", 2) + per_robot("m", 1, (6, 4), " true"),
                "mass estimate vs true [kg]",
            ),
            chart(
                per_robot("I\u0302", 2) + per_robot("I", 1, (6, 4), " true"),
                "inertia estimate vs true [kg m^2]",
            ),
            chart(torque, "wheel torque, larger of each robot's two [N m]"),
        ]
        if self.network:
            ages = per_robot("age", 1.5)
            if self.max_age is not None:
                ages.append(
                    {"label": "max_age", "stroke": "rgb(0,0,0)", "width": 1, "dash": (2, 4)}
                )
            charts.append(chart(ages, "message age: stalest held over links up [s]"))
        return charts

    def series(self, t: float) -> list[tuple[np.ndarray, ...]]:
        """Each chart's data: the run so far (live) or the whole recording with the cursor
        at ``t``."""
        m = self.m
        cols = self.history.columns() if self.recording is None else self.recording
        x = cols[0]
        groups = [
            [np.maximum(np.nan_to_num(c, nan=EPS), EPS) for c in cols[1:3]],
            list(cols[3 : 3 + 2 * m]),
            list(cols[3 + 2 * m : 3 + 4 * m]),
            list(cols[3 + 4 * m : 3 + 5 * m]),
        ]
        if self.network:
            groups.append(list(cols[3 + 5 * m : 3 + 6 * m]))
            if self.max_age is not None:
                groups[4].append(np.full(len(x), float(self.max_age)))
        if self.limit is not None:
            groups[3].append(np.full(len(x), float(self.limit)))
        if self.recording is None:
            return [(x, *ys) for ys in groups]
        return [_with_cursor(x, ys, t, log=i == 0) for i, ys in enumerate(groups)]

    def push(self, t: float) -> None:
        """Send the charts' data (half the bytes as float32); call inside server.atomic()."""
        for handle, data in zip(self._handles, self.series(t), strict=True):
            handle.data = tuple(np.asarray(d, dtype=np.float32) for d in data)
