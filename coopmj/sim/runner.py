"""A headless run: drive the closed loop to the scenario's end, record it, compute metrics.

The loop itself (:func:`coopmj.sim.loop.drive`) is the one the renderer and the viewer
drive too; this module adds the recording times, the recorder and the progress bar.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..plants.base import Plant, SimulationDiverged, Snapshot
from ..scenario.build import Setup
from ..scenario.limits import record_period
from .loop import build_controller, drive, make_plant
from .metrics import RunMetrics, compute_metrics
from .recorder import Recorder
from .timeseries import Timeseries

__all__ = ["RunResult", "record_times", "simulate"]


class _NoBar:
    """What the loop sets and refreshes when no progress bar is shown."""

    n = 0.0

    def refresh(self) -> None:
        pass

    def close(self) -> None:
        pass


def _progress_bar(total: float, name: str, progress: bool | None):
    """The run's progress bar (``progress`` None: only on a terminal, as tqdm decides),
    without tqdm's monitor thread: the bar is set and refreshed by the loop itself, and a
    thread left running would keep the figures from being drawn in two processes
    (:mod:`..figures.write` forks only a single-threaded process). tqdm is imported only
    to show one (0.1 s, a tenth of the main job's loop)."""
    terminal = getattr(sys.stderr, "isatty", None)  # (stderr may be None, or not a file)
    if progress is False or (progress is None and not (terminal is not None and terminal())):
        return _NoBar()
    from tqdm import tqdm

    class _Bar(tqdm):
        monitor_interval = 0

    return _Bar(
        total=total,
        unit="sim s",
        disable=False,
        bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} sim s [{elapsed}<{remaining}]",
        desc=name,
        leave=False,
    )


def record_times(setup: Setup) -> np.ndarray:
    s = setup.scenario
    dt = record_period(s)
    if s.plant == "mujoco":  # samples fall on control instants
        dt = s.control_dt * max(1, round(dt / s.control_dt))
    n = int(math.floor(s.duration / dt + 1e-9))
    return np.arange(n + 1) * dt


@dataclass
class RunResult:
    metrics: RunMetrics
    timeseries: Timeseries
    recorder: Recorder
    diverged: str | None
    interrupted: KeyboardInterrupt | None = None
    """The interrupt that stopped the run early (``keep_on_interrupt``), if one did."""


def simulate(
    setup: Setup,
    *,
    plant: Plant | None = None,
    progress: bool | None = None,
    on_sample: Callable[[Snapshot], None] | None = None,
    keep_on_interrupt: bool = False,
    spool: Path | None = None,
) -> RunResult:
    """Run a scenario to its end (or until it diverges) and compute its metrics.

    Parameters
    ----------
    setup
        A built scenario (:func:`coopmj.scenario.build`).
    plant
        The closed loop to drive; default: a fresh one, ``make_plant(setup,
        build_controller(setup))``. It must be at its initial state.
    progress
        Show a progress bar (None: only on a terminal).
    on_sample
        Called with each recorded snapshot (``run --video`` and the benchmark hook in
        here); it costs nothing else per sample (errors: :func:`.recorder.sample_errors`).
        Without it, a plant that takes its samples in compiled code (the MuJoCo plant's
        ``samples`` with ``compiled_physics``) hands them over in blocks: nothing looks at
        it between samples.
    keep_on_interrupt
        On ``KeyboardInterrupt`` (Ctrl-C, or SIGTERM as the CLI maps it) stop and return
        what was recorded, with :attr:`RunResult.interrupted` set, instead of raising (an
        interrupt lands between blocks of samples: what was recorded is whole samples).
    spool
        A folder for the recorded series while the run goes (created if missing; one run's
        alone), used if they would exceed :data:`.recorder.SPOOL_ABOVE`: the returned time
        series then maps files there, which are copied when it is saved
        (:attr:`.output.RunDirectory.spool` is such a folder).

    Returns
    -------
    RunResult
        Metrics, the recorded series (also when the run diverged: what was recorded) and
        the reason it stopped early, if it did.
    """
    if plant is None:
        plant = make_plant(setup, build_controller(setup))
    times = record_times(setup)
    recorder = Recorder.for_run(setup, plant, len(times), spool)
    diverged, interrupted = None, None
    start = time.perf_counter()
    bar = _progress_bar(float(times[-1]), setup.scenario.name, progress)
    batched = on_sample is None and getattr(plant, "compiled_physics", False)
    samples = getattr(plant, "samples", None) if batched else None
    try:
        # Snapshots are finite: drive() and samples() raise SimulationDiverged otherwise.
        if samples is not None:
            for block in samples(times):
                recorder.add_samples(block)
                bar.n = float(block.t[-1])
                bar.refresh()
        else:
            for k, snap in enumerate(drive(plant, times)):
                t = snap.t
                recorder.add(snap)
                if on_sample is not None:
                    on_sample(snap)
                if k % 50 == 0 or k == len(times) - 1:
                    bar.n = float(t)
                    bar.refresh()
    except SimulationDiverged as exc:
        diverged = str(exc)
    except KeyboardInterrupt as exc:
        if not keep_on_interrupt:
            raise
        interrupted = exc
    finally:
        bar.close()
    wall = time.perf_counter() - start
    timeseries = recorder.timeseries()
    metrics = compute_metrics(setup, timeseries, wall, diverged, plant, interrupted is not None)
    return RunResult(metrics, timeseries, recorder, diverged, interrupted)
