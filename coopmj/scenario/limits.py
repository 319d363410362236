"""Size limits a scenario is held to before any work starts, from its own numbers.

Each limit keeps one command within what a workstation finishes and holds: a refusal names
the field to change and by how much, instead of a run that allocates terabytes or takes
days with nothing shown. They are far above every shipped scenario and benchmark (the
largest: 500 robots; 30 000 physics steps per minute simulated at the default steps).
"""

from __future__ import annotations

import math

from .errors import ScenarioError
from .schema import Scenario

__all__ = [
    "MAX_EDGES",
    "MAX_MUJOCO_ROBOTS",
    "MAX_PHYSICS_STEPS",
    "MAX_SERIES_BYTES",
    "SERIES_FLOATS_PER_ROBOT",
    "check_limits",
    "edge_count",
    "record_period",
    "series_bytes",
]

MAX_MUJOCO_ROBOTS = 1000
"""Most robots in one MuJoCo model: compiling the scene grows faster than linearly (500
robots took 35 s and 1000 took 106 s on a loaded 2-core host)."""
MAX_EDGES = 200_000
"""Most graph edges (``complete`` on 633 robots); the laws cost one term per edge."""
MAX_PHYSICS_STEPS = 50_000_000
"""Most MuJoCo steps in one run (duration / physics_dt): about 4 h of computing at the
main job's cost per step (host-dependent)."""
MAX_SERIES_BYTES = 2 << 30
"""Most memory the time series may take (recorded and derived): 2 GiB."""
SERIES_FLOATS_PER_ROBOT = 48
"""Floats kept per robot and sample, recorded and derived together, rounded up (the MuJoCo
plant's fields plus the errors, Lyapunov terms and estimate errors derived from them)."""


def edge_count(s: Scenario) -> int:
    """Edges of the scenario's graph, counted without building it."""
    m = s.robots.count
    return {
        "ring": m if m > 2 else 1,
        "line": m - 1,
        "star": m - 1,
        "complete": m * (m - 1) // 2,
        "custom": len(s.graph.edges or ()),
    }[s.graph.topology]


def record_period(s: Scenario) -> float:
    """The recording period asked for: ``record_dt``, default max(control_dt, 0.02) s (the
    runner puts the MuJoCo plant's samples on control instants, :func:`.runner.record_times`)."""
    return s.record_dt or max(s.control_dt, 0.02)


def series_bytes(s: Scenario) -> int:
    """Memory of the run's time series at :data:`SERIES_FLOATS_PER_ROBOT` per robot."""
    return (math.floor(s.duration / record_period(s)) + 1) * _bytes_per_sample(s)


def _bytes_per_sample(s: Scenario) -> int:
    return (s.robots.count * SERIES_FLOATS_PER_ROBOT + 8) * 8


def check_limits(s: Scenario) -> None:
    """Refuse (:class:`ScenarioError`) a scenario beyond :data:`MAX_EDGES`,
    :data:`MAX_PHYSICS_STEPS` or :data:`MAX_SERIES_BYTES`, before anything is allocated."""
    edges = edge_count(s)
    if edges > MAX_EDGES:
        raise ScenarioError(
            "graph.topology" if s.graph.topology != "custom" else "graph.edges",
            f"{s.graph.topology} on {s.robots.count} robots has {edges} edges; allowed: at most "
            f"{MAX_EDGES} (fewer robots, or a sparser topology)",
        )
    if s.plant == "mujoco" and s.robots.count > MAX_MUJOCO_ROBOTS:
        raise ScenarioError(
            "robots.count",
            f"got {s.robots.count}; allowed with plant: mujoco: at most {MAX_MUJOCO_ROBOTS}",
        )
    if s.plant == "mujoco":
        steps = s.duration / s.physics_dt
        if steps > MAX_PHYSICS_STEPS:
            raise ScenarioError(
                "physics_dt",
                f"duration / physics_dt = {steps:.3g} physics steps; allowed: at most "
                f"{MAX_PHYSICS_STEPS:.0e} (physics_dt >= {s.duration / MAX_PHYSICS_STEPS:.3g} s "
                f"for duration {s.duration:g} s)",
            )
    need = series_bytes(s)
    if need > MAX_SERIES_BYTES:
        per_sample = _bytes_per_sample(s)
        raise ScenarioError(
            "record_dt",
            f"the time series would take {need / 2**30:.3g} GiB; allowed: at most "
            f"{MAX_SERIES_BYTES / 2**30:g} GiB (record_dt >= "
            f"{s.duration * per_sample / MAX_SERIES_BYTES:.3g} s, or a shorter duration)",
        )
