"""What every figure shares: one colour per robot, the robot legend (or colour bar), log
axes that only appear when the data span decades, and saving.

Up to :data:`LEGEND_MAX` robots the colours are tab10's, the same the video gives each
robot's deck, slot and trail (:func:`coopmj.palette.palette`), and a legend outside
the axes names them; beyond that, ten colours would repeat and a legend would be a column
of dozens of entries, so robot j takes a continuous colour map's colour and a colour bar
(robot index) replaces the legend.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only: never a window
matplotlib.rcParams["svg.hashsalt"] = "coopmj"  # the same run redraws the same svg
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.colors import BoundaryNorm, ListedColormap  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from ..palette import palette  # noqa: E402

__all__ = [
    "LEGEND_MAX",
    "NEUTRAL",
    "finish_axis",
    "new_figure",
    "positive",
    "robot_colours",
    "robot_key",
    "save",
    "scale_for",
]

LEGEND_MAX = 10
"""Most robots named in a legend; more get a colour bar."""

NEUTRAL = "0.55"
"""Grey for what belongs to no robot: graph edges, the reference, bounds' labels."""

DPI = 150


def robot_colours(m: int) -> np.ndarray:
    """(m, 4) RGBA colour of each robot: tab10 up to :data:`LEGEND_MAX` robots, else
    viridis sampled evenly (robot 0 dark blue, the last yellow)."""
    if m <= LEGEND_MAX:  # the video's and the viewer's own colours, from their one table
        return np.column_stack([palette(m) / 255.0, np.ones(m)])
    return plt.get_cmap("viridis")(np.linspace(0.0, 1.0, m))


def new_figure(rows: int, cols: int, size: tuple[float, float], **kw) -> tuple[Figure, np.ndarray]:
    """A figure with a grid of axes (always a 2-d array) laid out by constrained layout, so
    that labels, titles and the legends placed outside never overlap or get clipped."""
    fig, axes = plt.subplots(rows, cols, figsize=size, squeeze=False, layout="constrained", **kw)
    return fig, axes


def robot_key(fig: Figure, axes, m: int, colours: np.ndarray) -> None:
    """Name the robots' colours outside the axes: a legend of ``m`` entries ("robot j")
    up to :data:`LEGEND_MAX` robots, else a colour bar of the robot index."""
    if m <= LEGEND_MAX:
        handles = [Line2D([], [], color=colours[j], lw=2) for j in range(m)]
        fig.legend(
            handles,
            [f"robot {j}" for j in range(m)],
            loc="outside right upper",
            fontsize=8,
            title="robots",
            title_fontsize=8,
        )
        return
    cmap = ListedColormap(colours)
    norm = BoundaryNorm(np.arange(m + 1) - 0.5, m)
    bar = fig.colorbar(
        matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap), ax=axes, location="right", pad=0.02
    )
    bar.set_label("robot index")
    ticks = range(m) if m <= 20 else np.unique(np.linspace(0, m - 1, 11).round()).tolist()
    bar.set_ticks(list(ticks))


def positive(series: np.ndarray) -> np.ndarray:
    """``series`` with values <= 0 (the exact zeros at t = 0, say) as NaN: a log axis then
    leaves a gap there instead of squashing the axis down to an arbitrary floor."""
    s = np.asarray(series, dtype=float)
    return np.where(s > 0, s, np.nan)


def scale_for(*series: np.ndarray, decades: float = 2.0) -> str:
    """``"log"`` if the positive finite values of ``series`` span more than ``decades``
    decades, else ``"linear"``."""
    values = np.concatenate([np.ravel(s) for s in series]) if series else np.zeros(0)
    values = values[np.isfinite(values) & (values > 0)]
    if len(values) == 0:
        return "linear"
    return "log" if np.log10(values.max() / values.min()) > decades else "linear"


def finish_axis(ax: Axes, xlabel: str | None, ylabel: str) -> None:
    """Label an axis (every axis of every figure carries a unit) and grid it."""
    if xlabel is not None:
        ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, which="major", alpha=0.3)
    if ax.get_yscale() == "log":
        ax.grid(True, which="minor", alpha=0.1)


def save(fig: Figure, out: Path, stem: str, fmt: str) -> str:
    """Write ``fig`` as ``out/stem.fmt`` and close it; returns the file name."""
    name = f"{stem}.{fmt}"
    # No timestamps in pdf/svg metadata: the same run redraws the same bytes.
    metadata = {"png": {}, "pdf": {"CreationDate": None}, "svg": {"Date": None}}[fmt]
    fig.savefig(Path(out) / name, format=fmt, dpi=DPI, metadata=metadata)
    plt.close(fig)
    return name
