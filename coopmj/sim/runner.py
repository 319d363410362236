"""One loop for every consumer: advance the plant, sample it, record, report.

The runner, the off-screen renderer and the browser viewer all drive a plant through
:func:`make_plant` and read :class:`~coopmj.plants.base.Snapshot` objects.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from ..control.controller import CooperativeController
from ..plants.base import Plant, SimulationDiverged, Snapshot
from ..scenario.build import Setup
from .metrics import RunMetrics, compute_metrics
from .recorder import Recorder, sample_errors
from .timeseries import Timeseries

__all__ = ["RunResult", "make_plant", "record_times", "simulate"]


def make_plant(setup: Setup, horizon: float | None = None) -> Plant:
    """The scenario's plant with its controller; the controller gets only R and L."""
    from ..plants.scene import robot_geometry

    geometry = robot_geometry()
    controller = CooperativeController(
        setup.params,
        setup.graph,
        setup.offsets,
        geometry.wheel_radius,
        geometry.half_axle,
        setup.trajectory,
        delays=setup.delays,
    )
    if setup.scenario.plant == "ideal":
        from ..plants.ideal import IdealPlant

        return IdealPlant(setup, controller, horizon)
    from ..plants.mujoco_plant import MujocoPlant

    return MujocoPlant(setup, controller)


def record_times(setup: Setup) -> np.ndarray:
    s = setup.scenario
    dt = s.record_dt or max(s.control_dt, 0.02)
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


def simulate(
    setup: Setup,
    *,
    progress: bool | None = None,
    on_sample: Callable[[Snapshot, dict], None] | None = None,
) -> RunResult:
    """Run a scenario to its end (or until it diverges) and compute its metrics.

    ``progress``: show a progress bar (None: only on a terminal). ``on_sample`` is called with
    each recorded snapshot and its errors (the video renderer hooks in here)."""
    plant = make_plant(setup)
    times = record_times(setup)
    recorder = Recorder(
        len(times),
        setup.size,
        setup.offsets,
        setup.trajectory,
        setup.params.Gamma,
        getattr(plant, "extra_shapes", None),
    )
    diverged = None
    start = time.perf_counter()
    bar = tqdm(
        total=float(times[-1]),
        unit="sim s",
        disable=None if progress is None else not progress,
        bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} sim s [{elapsed}<{remaining}]",
        desc=setup.scenario.name,
        leave=False,
    )
    try:
        for k, t in enumerate(times):
            if k:
                plant.advance(float(t))
            snap = plant.snapshot()  # finite: advance() raises SimulationDiverged otherwise
            recorder.add(snap)
            if on_sample is not None:
                on_sample(snap, sample_errors(snap, setup.offsets, setup.trajectory))
            if k % 50 == 0 or k == len(times) - 1:
                bar.n = float(t)
                bar.refresh()
    except SimulationDiverged as exc:
        diverged = str(exc)
    finally:
        bar.close()
    wall = time.perf_counter() - start
    timeseries = recorder.timeseries()
    metrics = compute_metrics(setup, timeseries, wall, diverged, plant)
    return RunResult(metrics, timeseries, recorder, diverged)
