"""PNG figures of a run: paths with formations (the paper's Fig. 3), errors, estimates and
their relative error with the excitation, V."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .convergence import EXCITATION_WINDOW  # noqa: E402
from .timeseries import Timeseries  # noqa: E402

__all__ = ["write_figures"]


def _paths(a: Timeseries, edges: np.ndarray, out: Path, name: str) -> None:
    t, pose, ref = a.time, a.pose, a.reference
    fig, ax = plt.subplots(figsize=(7, 7))
    ax.plot(ref[:, 0], ref[:, 1], color="0.6", lw=1, ls="--", label="reference")
    for j in range(pose.shape[1]):
        ax.plot(pose[:, j, 0], pose[:, j, 1], lw=0.6, alpha=0.7)
    centroid = pose[:, :, :2].mean(axis=1)
    ax.plot(centroid[:, 0], centroid[:, 1], color="k", lw=1.5, label="centroid")
    for frac in np.linspace(0, 1, 6):
        k = min(len(t) - 1, int(round(frac * (len(t) - 1))))
        xy = pose[k, :, :2]
        for i, j in edges:
            ax.plot(xy[[i, j], 0], xy[[i, j], 1], color="tab:blue", lw=0.8, alpha=0.8)
        ax.scatter(xy[:, 0], xy[:, 1], s=12, color="tab:red", zorder=3)
        ax.annotate(f"t={t[k]:.1f}s", xy.mean(axis=0), fontsize=7, ha="center")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{name}: paths, centroid and formation at several times")
    ax.legend(loc="upper right", fontsize=8)
    fig.savefig(out / "paths.png", dpi=120, bbox_inches="tight")
    plt.close(fig)


def _errors(a: Timeseries, out: Path) -> None:
    fig, ax = plt.subplots(figsize=(8, 4))
    floor = 1e-12  # a log axis cannot show the exact zeros of t = 0
    for series, label in (
        (a.formation_error, "formation [m]"),
        (a.centroid_error, "centroid [m]"),
        (a.heading_error, "heading [rad]"),  # the spread of headings, eq. (23)
    ):
        ax.semilogy(a.time, np.maximum(series, floor), label=label)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("error")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.savefig(out / "errors.png", dpi=120, bbox_inches="tight")
    plt.close(fig)


def _estimates(a: Timeseries, out: Path) -> None:
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    t = a.time
    for col, (ax, label) in enumerate(
        zip(axes, ("mass [kg]", "yaw inertia [kg m^2]"), strict=True)
    ):
        for j in range(a.estimates.shape[1]):
            (line,) = ax.plot(t, a.estimates[:, j, col], lw=1)
            ax.axhline(a.params_true[-1, j, col], color=line.get_color(), ls="--", lw=0.8)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0].set_title("estimates (solid) against the true effective values (dashed)")
    axes[1].set_xlabel("t [s]")
    fig.savefig(out / "estimates.png", dpi=120, bbox_inches="tight")
    plt.close(fig)


def _estimate_error(a: Timeseries, out: Path) -> None:
    """The relative estimate error per robot (log axis) and, below, the excitation that
    lets it shrink (sim/convergence.py)."""
    rows = 1 if a.excitation is None else 2  # runs recorded before nu_d_dot have no excitation
    fig, axes = plt.subplots(rows, 1, figsize=(8, 3 + 2.5 * rows), sharex=True, squeeze=False)
    t, floor = a.time, 1e-12  # the log axes cannot show exact zeros
    ax = axes[0, 0]
    for j in range(a.estimate_error.shape[1]):
        ax.semilogy(t, np.maximum(a.estimate_error[:, j], floor), lw=1, label=f"robot {j}")
    ax.axhline(0.1, color="0.5", ls=":", lw=0.8, label="10 %")
    ax.set_ylabel("||(a_hat - a_eff) / a_eff|| [-]")
    ax.set_title("relative estimate error (mass and inertia, componentwise)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    if a.excitation is not None:
        ax = axes[1, 0]
        # not drawn where zero (t = 0: an empty window) rather than squashing the axis
        positive = np.where(a.excitation > 0, a.excitation, np.nan)
        for j in range(a.excitation.shape[1]):
            ax.semilogy(t, positive[:, j], lw=1)
        ax.set_ylabel("lambda_min int Y^T Y [m^2/s^3 | rad^2/s^3]")
        ax.set_title(f"persistent excitation: the last {EXCITATION_WINDOW:g} s of Y = diag(nu_d')")
        ax.grid(True, which="both", alpha=0.3)
    axes[-1, 0].set_xlabel("t [s]")
    fig.savefig(out / "estimate_error.png", dpi=120, bbox_inches="tight")
    plt.close(fig)


def _lyapunov(a: Timeseries, out: Path) -> None:
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.semilogy(a.time, np.maximum(a.lyapunov, 1e-300), label="V (Theorem 1)")
    ax.semilogy(a.time, np.maximum(a.lyapunov_kinematic, 1e-300), label="1/2 sum |z|^2 (Lemma 3)")
    ax.set_xlabel("t [s]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.savefig(out / "lyapunov.png", dpi=120, bbox_inches="tight")
    plt.close(fig)


def write_figures(ts: Timeseries, edges: np.ndarray, out: Path, name: str) -> list[str]:
    """Write paths.png, errors.png, estimates.png, estimate_error.png and lyapunov.png into
    ``out``."""
    if len(ts) < 2:
        return []
    _paths(ts, edges, out, name)
    _errors(ts, out)
    _estimates(ts, out)
    _estimate_error(ts, out)
    _lyapunov(ts, out)
    return ["paths.png", "errors.png", "estimates.png", "estimate_error.png", "lyapunov.png"]
