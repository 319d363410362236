"""Scalar results of a run (``metrics.json``) and the scenario's pass/fail ``expect``.

:class:`RunMetrics` names every key of ``metrics.json``, in the file's order; a plant's
``metrics()`` adds its own keys at the end, declared as the optional :class:`PlantMetrics`.
"""

from __future__ import annotations

import math
from typing import Literal, TypedDict

import numpy as np

from ..plants.base import Plant, PlantMetrics
from ..scenario.build import Setup
from .convergence import estimate_error_unweighted, settling_time
from .timeseries import Timeseries

__all__ = [
    "ExpectCheck",
    "ExpectChecks",
    "ExpectResult",
    "PerRobotMetrics",
    "PlantMetrics",
    "RunMetrics",
    "completed",
    "compute_metrics",
    "evaluate_expect",
    "formation_settling_time",
]

CheckedError = Literal["formation_error", "centroid_error", "heading_error"]


class ExpectCheck(TypedDict):
    """One bound of ``expect``: the worst error over the window against the bound."""

    max_after: float
    below: float
    passed: bool


class ExpectChecks(TypedDict, total=False):
    """The bounds the scenario sets (``<error>_below``), by error. ``heading_error`` is the
    spread of headings between robots, eq. (23)."""

    formation_error: ExpectCheck
    centroid_error: ExpectCheck
    heading_error: ExpectCheck


class ExpectResult(TypedDict):
    """``metrics.json["expect"]``: the scenario's bounds checked from ``after`` on."""

    after: float
    checks: ExpectChecks
    passed: bool


class PerRobotMetrics(TypedDict):
    """``metrics.json["per_robot"]``: one list entry per robot."""

    mass_true: list[float]
    inertia_true: list[float]
    mass_effective: list[float]
    inertia_effective: list[float]
    mass_estimate_final: list[float]
    inertia_estimate_final: list[float]
    mass_estimate_max_abs: list[float]
    inertia_estimate_max_abs: list[float]
    # parameter convergence (sim/convergence.py); tails over the last 10 % of the duration
    estimate_error_final: list[float]  # ||(a_hat - a_eff) / a_eff||, componentwise relative
    estimate_error_tail_max: list[float]
    estimate_error_unweighted_final: list[float]  # ||a_hat - a_eff|| / ||a_eff||
    excitation_final: list[float]  # lambda_min of int Y^T Y over the last 10 s [SI]
    excitation_tail_min: list[float]


class RunMetrics(PlantMetrics):
    """``metrics.json``, keys in the file's order (then the optional :class:`PlantMetrics`);
    errors in m, headings in rad, times in s, torques in N m."""

    scenario: str
    plant: str
    robots: int
    completed: bool
    diverged: str | None  # why the run stopped early, if it did
    interrupted: bool  # stopped early by Ctrl-C or SIGTERM (what was recorded is kept)
    formation_error_initial: float  # eq. (22)
    formation_error_final: float
    formation_error_tail_max: float  # over the last 10 % of the duration
    heading_error_final: float  # the spread of headings between robots, eq. (23)
    centroid_error_final: float  # eq. (24)
    centroid_error_tail_max: float
    lyapunov_initial: float  # V of Theorem 1
    lyapunov_final: float
    torque_peak: float
    expect: ExpectResult | None
    expect_passed: bool | None
    # first time after which the formation error stays below expect.formation_error_below
    # (:func:`.convergence.settling_time`); None without that bound, or if it never settles
    settling_time_s: float | None
    sim_time_s: float
    wall_time_s: float
    real_time_factor: float
    lambda2: float  # algebraic connectivity of the graph
    lambda_min_L_plus_mu: float
    per_robot: PerRobotMetrics


def completed(setup: Setup, ts: Timeseries, diverged: str | None) -> bool:
    """The run neither diverged nor stopped before the scenario's duration."""
    t = ts.time
    return bool(diverged is None and len(t) and t[-1] >= setup.scenario.duration - 1e-9)


def evaluate_expect(setup: Setup, ts: Timeseries, diverged: str | None) -> ExpectResult | None:
    """Each bound of ``expect`` must hold at every recorded time t >= after (the max over the
    window, not just the final value). A diverged or truncated run fails."""
    e = setup.scenario.expect
    if e is None:
        return None
    window = ts.time >= e.after - 1e-12
    complete = completed(setup, ts, diverged)
    bounds: tuple[tuple[CheckedError, float | None, np.ndarray], ...] = (
        ("formation_error", e.formation_error_below, ts.formation_error),
        ("centroid_error", e.centroid_error_below, ts.centroid_error),
        ("heading_error", e.heading_error_below, ts.heading_error),  # eq. (23)
    )
    checks: ExpectChecks = {}
    passed = []
    for key, bound, series in bounds:
        if bound is None:
            continue
        worst = float(np.max(series[window])) if window.any() else float("nan")
        passed.append(bool(complete and worst < bound))
        checks[key] = {"max_after": worst, "below": bound, "passed": passed[-1]}
    return {"after": e.after, "checks": checks, "passed": bool(complete and all(passed))}


def formation_settling_time(setup: Setup, ts: Timeseries, diverged: str | None) -> float | None:
    """When the formation error, eq. (22), last enters ``expect.formation_error_below`` and
    stays below it to the end (:func:`.convergence.settling_time`). None if the scenario sets
    no such bound, the error is not below it at the end, or the run did not complete."""
    e = setup.scenario.expect
    bound = None if e is None else e.formation_error_below
    if bound is None:
        return None
    t = settling_time(ts.time, ts.formation_error, bound, completed(setup, ts, diverged))
    return None if math.isnan(t) else t


def _final(series: np.ndarray) -> float:
    return float(series[-1]) if len(series) else float("nan")


def _abs_max(series: np.ndarray, axis: int | None = None) -> np.ndarray:
    """max |series| along ``axis``, without the |series| temporary (a 500-robot minute's
    torques are 24 MB): max(max x, -min x), the same value, NaN if any is NaN."""
    return np.maximum(np.max(series, axis=axis), -np.min(series, axis=axis))


def _tail(series: np.ndarray | None, tail: np.ndarray, reduce) -> list[float]:
    """Per robot ``reduce`` over the tail samples of an (n, m) series (NaN if none)."""
    if series is None or not tail.any():
        return [float("nan")] * (0 if series is None else series.shape[1])
    return reduce(series[tail], axis=0).tolist()


def compute_metrics(
    setup: Setup,
    ts: Timeseries,
    wall_time: float,
    diverged: str | None,
    plant: Plant,
    interrupted: bool = False,
) -> RunMetrics:
    """The run's :class:`RunMetrics`, the plant's own :meth:`Plant.metrics` last."""
    t = ts.time
    sim_time = float(t[-1]) if len(t) else 0.0
    tail = t >= 0.9 * setup.scenario.duration
    expect = evaluate_expect(setup, ts, diverged)
    est = ts.estimates[-1] if len(t) else np.full((setup.size, 2), np.nan)
    true = ts.params_true[-1] if len(t) else np.full((setup.size, 2), np.nan)
    plant_metrics = plant.metrics()
    excitation = ts.excitation
    return {
        "scenario": setup.scenario.name,
        "plant": setup.scenario.plant,
        "robots": setup.size,
        "completed": completed(setup, ts, diverged),
        "diverged": diverged,
        "interrupted": interrupted,
        "formation_error_initial": float(ts.formation_error[0]) if len(t) else float("nan"),
        "formation_error_final": _final(ts.formation_error),
        "formation_error_tail_max": float(np.max(ts.formation_error[tail]))
        if tail.any()
        else float("nan"),
        "heading_error_final": _final(ts.heading_error),
        "centroid_error_final": _final(ts.centroid_error),
        "centroid_error_tail_max": float(np.max(ts.centroid_error[tail]))
        if tail.any()
        else float("nan"),
        "lyapunov_initial": float(ts.lyapunov[0]) if len(t) else float("nan"),
        "lyapunov_final": _final(ts.lyapunov),
        "torque_peak": float(_abs_max(ts.torque)) if len(t) else float("nan"),
        "expect": expect,
        "expect_passed": None if expect is None else expect["passed"],
        "settling_time_s": formation_settling_time(setup, ts, diverged),
        "sim_time_s": sim_time,
        "wall_time_s": wall_time,
        "real_time_factor": sim_time / wall_time if wall_time > 0 else float("inf"),
        "lambda2": setup.graph.algebraic_connectivity(),
        "lambda_min_L_plus_mu": setup.graph.damped_min_eigenvalue(
            setup.controller.mu_for(setup.size)
        ),
        "per_robot": {
            "mass_true": setup.mass_true.tolist(),
            "inertia_true": setup.inertia_true.tolist(),
            "mass_effective": true[:, 0].tolist(),
            "inertia_effective": true[:, 1].tolist(),
            "mass_estimate_final": est[:, 0].tolist(),
            "inertia_estimate_final": est[:, 1].tolist(),
            "mass_estimate_max_abs": _abs_max(ts.estimates[..., 0], axis=0).tolist()
            if len(t)
            else [],
            "inertia_estimate_max_abs": _abs_max(ts.estimates[..., 1], axis=0).tolist()
            if len(t)
            else [],
            "estimate_error_final": ts.estimate_error[-1].tolist() if len(t) else [],
            "estimate_error_tail_max": _tail(ts.estimate_error, tail, np.max),
            "estimate_error_unweighted_final": estimate_error_unweighted(est, true).tolist(),
            "excitation_final": [] if excitation is None or not len(t) else excitation[-1].tolist(),
            "excitation_tail_min": _tail(excitation, tail, np.min),
        },
        **plant_metrics,
    }
