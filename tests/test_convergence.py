"""Parameter convergence: the relative estimate error and the persistent-excitation measure
of a run equal their hand computations, the excitation vanishes on a steady circle and not
on a figure-eight, and a shipped scenario's estimates converge (test_shipped_scenarios)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from coopmj.scenario import build, load_scenario
from coopmj.sim.convergence import EXCITATION_WINDOW, excitation
from coopmj.sim.runner import simulate

from .conftest import SCENARIOS

DURATION = 0.6


def _shortened(name: str, duration: float) -> dict:
    """A shipped scenario cut to ``duration`` seconds (and its ``expect`` dropped)."""
    data = yaml.safe_load((SCENARIOS / f"{name}.yaml").read_text())
    data.update(duration=duration)
    data.pop("expect")
    return data


@pytest.fixture(scope="module")
def mujoco_run():
    """A short MuJoCo run (effective values with the wheels' spin inertia) and the nu_d' the
    controller computed at each recorded sample, captured on the side."""
    seen: list[np.ndarray] = []
    result = simulate(
        build(load_scenario(_shortened("mujoco_circle", DURATION))),
        progress=False,
        on_sample=lambda snap: seen.append(np.array(snap.control.nu_d_dot)),
    )
    return result, np.array(seen)


def test_estimate_error_is_the_componentwise_relative_error(mujoco_run):
    result, _ = mujoco_run
    ts, pr = result.timeseries, result.metrics["per_robot"]
    n, m = ts.estimate_error.shape
    for k in (0, n // 2, n - 1):
        for j in range(m):
            (mh, ih), (me, ie) = ts.estimates[k, j], ts.params_true[k, j]
            want = math.sqrt(((mh - me) / me) ** 2 + ((ih - ie) / ie) ** 2)
            assert ts.estimate_error[k, j] == pytest.approx(want, rel=1e-12)
    for j in range(m):
        mh, ih = pr["mass_estimate_final"][j], pr["inertia_estimate_final"][j]
        me, ie = pr["mass_effective"][j], pr["inertia_effective"][j]
        assert pr["estimate_error_final"][j] == pytest.approx(
            math.hypot((mh - me) / me, (ih - ie) / ie), rel=1e-12
        )
        assert pr["estimate_error_unweighted_final"][j] == pytest.approx(
            math.hypot(mh - me, ih - ie) / math.hypot(me, ie), rel=1e-12
        )
    tail = ts.time >= 0.9 * DURATION
    assert pr["estimate_error_tail_max"] == pytest.approx(ts.estimate_error[tail].max(axis=0))
    # the effective values include the wheels' spin inertia: not the bodies' own mass
    assert not np.allclose(pr["mass_effective"], pr["mass_true"])


def test_excitation_is_lambda_min_of_the_windowed_regressor_gram(mujoco_run):
    result, seen = mujoco_run
    ts, pr = result.timeseries, result.metrics["per_robot"]
    assert ts.nu_d_dot is not None and ts.excitation is not None
    np.testing.assert_array_equal(ts.nu_d_dot, seen)  # the controller's nu_d', recorded
    assert np.abs(seen).max() > 0.1  # the transient: a test with nu_d' = 0 would prove nothing
    t = ts.time  # DURATION < the window: the integral runs over [0, t]
    for k in (5, len(t) - 1):
        for j in range(ts.pose.shape[1]):
            gram = np.zeros((2, 2))
            for i in range(k):  # trapezoid rule, one step at a time
                y0, y1 = np.diag(seen[i, j]), np.diag(seen[i + 1, j])
                gram += 0.5 * (y0.T @ y0 + y1.T @ y1) * (t[i + 1] - t[i])
            want = np.linalg.eigvalsh(gram).min()
            assert ts.excitation[k, j] == pytest.approx(want, rel=1e-9)
    assert pr["excitation_final"] == pytest.approx(ts.excitation[-1], rel=1e-12)
    assert pr["excitation_tail_min"] == pytest.approx(
        ts.excitation[t >= 0.9 * DURATION].min(axis=0)
    )


def test_excitation_slides_its_window():
    """Against closed forms: v_d' = sin t, omega_d' = 2 cos 3t over the window [t - T, t]."""
    t = np.linspace(0.0, 30.0, 3001)
    nu_d_dot = np.stack([np.sin(t), 2 * np.cos(3 * t)], axis=-1)[:, None, :]
    got = excitation(t, nu_d_dot)[:, 0]

    def gram(a: float, b: float) -> tuple[float, float]:
        v = 0.5 * (b - a) - (math.sin(2 * b) - math.sin(2 * a)) / 4
        w = 4 * (0.5 * (b - a) + (math.sin(6 * b) - math.sin(6 * a)) / 12)
        return v, w

    for k in (400, 1000, 1537, 3000):  # t = 4 s (window [0, t]), 10 s, 15.37 s, 30 s
        a = max(0.0, t[k] - EXCITATION_WINDOW)
        assert got[k] == pytest.approx(min(gram(a, t[k])), rel=1e-3)
    assert got[0] == 0.0  # an empty window


def _run(name: str, duration: float):
    return simulate(build(load_scenario(_shortened(name, duration))), progress=False).metrics[
        "per_robot"
    ]


def test_excitation_vanishes_on_a_steady_circle_not_on_a_figure_eight():
    """On a circle at constant speed nu_d' tends to zero once the formation has converged: no
    excitation, and (19) stops. The figure-eight accelerates and turns all the time."""
    circle = np.array(_run("mujoco_circle", 20.0)["excitation_final"])
    figure8 = np.array(_run("mujoco_figure8", 12.0)["excitation_final"])
    assert figure8.min() > 0.1  # [m^2/s^3 | rad^2/s^3] over the last 10 s
    assert circle.max() < 1e-4 * figure8.min()
