"""Overlay figures of several runs (``coopmj compare --out``): the formation and centroid
errors, the relative estimate error and the wheel torques of every row on shared axes.

Rows may have different robot counts, so each run is first reduced to series of one value
per sample (:func:`reduce_run`), and only those are kept while the next row runs.
matplotlib is imported by :func:`write_overlays` alone.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..sim.timeseries import Timeseries

__all__ = ["OVERLAYS", "OverlayRow", "reduce_run", "write_overlays"]

OVERLAYS = ("errors.png", "estimate_error.png", "torque.png")
"""The files :func:`write_overlays` writes."""

_FLOOR = 1e-12  # a log axis cannot show exact zeros (t = 0, a robot that starts on its slot)


@dataclass(frozen=True)
class OverlayRow:
    """One run of a comparison as the overlays draw it: per sample (n,) each."""

    label: str
    time: np.ndarray
    formation_error: np.ndarray
    """eq. (22) [m]."""
    centroid_error: np.ndarray
    """eq. (24) [m]."""
    estimate_error_mean: np.ndarray
    """The relative estimate error ||(a_hat - a) / a||, mean over robots [-]."""
    estimate_error_max: np.ndarray
    """The same, worst robot."""
    torque_max: np.ndarray
    """max over robots and wheels of |tau| [N m]."""
    formation_bound: float | None = None
    """``expect.formation_error_below``, drawn as a dotted line when set."""
    centroid_bound: float | None = None
    torque_limit: float | None = None


def reduce_run(
    label: str,
    ts: Timeseries,
    *,
    formation_bound: float | None = None,
    centroid_bound: float | None = None,
    torque_limit: float | None = None,
) -> OverlayRow:
    """The per-sample series of ``ts`` that the overlays draw (copies: ``ts`` can go)."""
    est = ts.estimate_error
    empty = np.zeros(len(ts))
    return OverlayRow(
        label=label,
        time=ts.time.copy(),
        formation_error=ts.formation_error.copy(),
        centroid_error=ts.centroid_error.copy(),
        estimate_error_mean=est.mean(axis=1) if est.shape[1] else empty,
        estimate_error_max=est.max(axis=1) if est.shape[1] else empty,
        torque_max=np.abs(ts.torque).max(axis=(1, 2)) if ts.torque.size else empty,
        formation_bound=formation_bound,
        centroid_bound=centroid_bound,
        torque_limit=torque_limit,
    )


def write_overlays(rows: list[OverlayRow], out: Path, title: str = "compare") -> list[str]:
    """Write :data:`OVERLAYS` into ``out``; rows with fewer than two samples are left out
    (nothing to draw). Returns the names written (none without such a row)."""
    # The object-oriented API with its own canvas: no pyplot state, no backend switch.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    rows = [r for r in rows if len(r.time) >= 2]
    if not rows:
        return []

    def figure(nrows: int, height: float):
        fig = Figure(figsize=(9, height), layout="constrained")
        FigureCanvasAgg(fig)
        return fig, fig.subplots(nrows, 1, sharex=True, squeeze=False)[:, 0]

    colours = [f"C{k % 10}" for k in range(len(rows))]
    fig, axes = figure(2, 7)
    for r, c in zip(rows, colours, strict=True):
        for ax, series, bound in (
            (axes[0], r.formation_error, r.formation_bound),
            (axes[1], r.centroid_error, r.centroid_bound),
        ):
            ax.semilogy(r.time, np.maximum(series, _FLOOR), color=c, lw=1, label=r.label)
            if bound is not None:
                ax.axhline(bound, color=c, ls=":", lw=0.8)
    axes[0].set_ylabel("formation error (22) [m]")
    axes[1].set_ylabel("centroid error (24) [m]")
    axes[0].set_title(f"{title}: errors (dotted: each row's expect bound)")
    _finish(axes, fig, out / "errors.png")

    fig, axes = figure(1, 4.5)
    ax = axes[0]
    for r, c in zip(rows, colours, strict=True):
        ax.semilogy(r.time, np.maximum(r.estimate_error_mean, _FLOOR), color=c, lw=1, label=r.label)
        ax.semilogy(r.time, np.maximum(r.estimate_error_max, _FLOOR), color=c, lw=0.7, ls="--")
    ax.axhline(0.1, color="0.5", ls=":", lw=0.8)
    ax.set_ylabel("||(a_hat - a_eff) / a_eff|| [-]")
    ax.set_title(f"{title}: relative estimate error, mean over robots (dashed: worst robot)")
    _finish(axes, fig, out / "estimate_error.png")

    fig, axes = figure(1, 4.5)
    ax = axes[0]
    for r, c in zip(rows, colours, strict=True):
        ax.plot(r.time, r.torque_max, color=c, lw=1, label=r.label)
        if r.torque_limit is not None:
            ax.axhline(r.torque_limit, color=c, ls=":", lw=0.8)
    ax.set_ylabel("max |wheel torque| [N m]")
    ax.set_title(f"{title}: largest wheel torque over robots and wheels (dotted: limit)")
    _finish(axes, fig, out / "torque.png")
    return list(OVERLAYS)


def _finish(axes, fig, path: Path) -> None:
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7, loc="best")
    axes[-1].set_xlabel("t [s]")
    fig.savefig(path, dpi=110, format="png")
