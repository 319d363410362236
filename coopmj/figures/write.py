"""Every figure of a run into a folder, drawn in two processes where that is safe.

Why two: matplotlib's layout and text measurement make each figure cost a few tenths of a
second of one core, so the six figures of the main job took four to five times the wall
time of its 60 s simulation loop. Each figure is independent of the others, so on Linux a forked child
draws every other one while this process draws the rest (the child inherits the series,
nothing is copied or pickled). Only a process with no other Python thread forks (a fork
copies one thread, and any lock another held); anywhere else, and with ``workers=1``, the
figures are drawn here one after another. The files are the same either way (a test
compares them).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from ..sim.timeseries import Timeseries
from .formats import FORMATS
from .inputs import FigureInputs

if TYPE_CHECKING:
    from ..scenario.build import Setup
    from ..sim.runner import RunResult

__all__ = [
    "FIGURES",
    "NETWORK_FIGURES",
    "FigureInputs",
    "figures_of",
    "run_figures",
    "write_figures",
]

FIGURES = ("paths", "errors", "estimates", "estimate_error", "effort", "lyapunov")
"""The figures of every run, by file stem, in the order they are drawn."""

NETWORK_FIGURES = ("network",)
"""The figures drawn after those of :data:`FIGURES` for a run with a network model (its
time series has ``links``)."""


def figures_of(ts: Timeseries) -> tuple[str, ...]:
    """The stems of the figures of the run of ``ts``, in the order they are drawn."""
    return FIGURES + (NETWORK_FIGURES if ts.links is not None else ())


def fork_is_safe() -> bool:
    """Whether this process may fork to draw: Linux, and no Python thread but this one."""
    return sys.platform == "linux" and threading.active_count() == 1


def auto_workers() -> int:
    """2 where a fork is safe (:func:`fork_is_safe`) and useful (at least two cores this
    process may run on), else 1."""
    return 2 if fork_is_safe() and len(os.sched_getaffinity(0)) >= 2 else 1


def write_figures(
    ts: Timeseries, inputs: FigureInputs, out: Path, fmt: str = "png", workers: int | None = None
) -> list[str]:
    """Draw every figure of the run (:func:`figures_of`) into ``out`` as ``<stem>.<fmt>``;
    returns the file names (none for fewer than two samples: there is no curve to draw).
    ``workers``: 1 draws them here, 2 shares them with a forked child where a fork is safe
    (:func:`fork_is_safe`; else 1), None chooses (:func:`auto_workers`)."""
    from . import convergence, effort, errors, estimates, lyapunov, network, paths  # matplotlib

    if fmt not in FORMATS:
        raise ValueError(f"format must be one of {', '.join(FORMATS)}, not {fmt!r}")
    if len(ts) < 2:
        return []
    from .style import save

    drawers = {
        "paths": paths.draw,
        "errors": errors.draw,
        "estimates": estimates.draw,
        "estimate_error": convergence.draw,
        "effort": effort.draw,
        "lyapunov": lyapunov.draw,
        "network": network.draw,
    }

    def draw(stem: str) -> str:
        return save(drawers[stem](ts, inputs), Path(out), stem, fmt)

    stems = figures_of(ts)
    if (auto_workers() if workers is None else workers) < 2 or not fork_is_safe():
        for stem in stems:
            draw(stem)
    else:
        _in_two_processes(stems, draw)
    return [f"{stem}.{fmt}" for stem in stems]


def run_figures(setup: Setup, result: RunResult, fmt: str = "png") -> Callable[[Path], list[str]]:
    """What draws the figures of a run into the folder it is given (:func:`write_figures`
    of its series): the ``figures`` of :meth:`coopmj.sim.output.RunDirectory.write`. Their
    inputs are read, and matplotlib imported, only when it is called."""

    def draw(out: Path) -> list[str]:
        return write_figures(result.timeseries, FigureInputs.of(setup, result.metrics), out, fmt)

    return draw


def _in_two_processes(stems: tuple[str, ...], draw: Callable[[str], str]) -> None:
    """Draw ``stems[1::2]`` in a forked child and the others here. A failure in the child
    raises here, naming its figures; an error or an interrupt here stops the child first,
    so no process outlives the call."""
    theirs = stems[1::2]
    # The only other threads here are native pools such as numpy's OpenBLAS (started at its
    # import), which handle a fork themselves; the child runs nothing but Agg drawing.
    pid = os.fork()
    if pid == 0:  # the child: draw, then leave at once (no atexit, no parent's cleanup)
        status = 1
        try:
            for stem in theirs:
                draw(stem)
            status = 0
        except BaseException as exc:  # noqa: BLE001 -- reported through the exit status
            print(f"coopmj: drawing {', '.join(theirs)}: {exc}", file=sys.stderr)
        finally:
            os._exit(status)
    try:
        for stem in stems[0::2]:
            draw(stem)
    except BaseException:
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        raise
    _, status = os.waitpid(pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        raise RuntimeError(f"drawing the figures {', '.join(theirs)} failed in the worker process")
