"""Beyond the paper: projection of (19) onto a box (``controller.estimate_bounds``) and (19)
stopped while a wheel is at the torque limit (``controller.adapt_when_saturated: false``)."""

import copy
import dataclasses

import numpy as np
import pytest

from coopmj.plants.mujoco_plant import MujocoPlant
from coopmj.scenario import build, load_scenario
from coopmj.sim.loop import build_controller
from coopmj.sim.runner import simulate

BOX = {"mass": [0.5, 10.0], "inertia": [0.005, 0.5]}


def _estimates(data, plant=None):
    setup = build(load_scenario(data))
    result = simulate(setup, plant=plant(setup) if plant else None, progress=False)
    assert result.diverged is None, result.diverged
    return result.timeseries.estimates, result


def _stepwise(setup):
    """The MuJoCo plant's step-by-step path (the one the network model and the numpy law take)."""
    return MujocoPlant(
        dataclasses.replace(setup.plant, fused=False), setup.initial, build_controller(setup)
    )


def _inside(a_hat, box):
    lo = np.array([box["mass"][0], box["inertia"][0]])
    hi = np.array([box["mass"][1], box["inertia"][1]])
    return np.all((a_hat >= lo) & (a_hat <= hi))


@pytest.mark.parametrize("path", ["fused", "stepwise"])
def test_projection_keeps_mujoco_estimates_in_their_bounds(mj, path):
    """Unprojected, m_hat falls from 1 to 0.76 kg and I_hat to -0.0036 kg m^2 within 3 s;
    with the box (m in [0.9, 10], I in [0.005, 0.5]) both stop at their lower bounds."""
    box = {"mass": [0.9, 10.0], "inertia": [0.005, 0.5]}
    plant = _stepwise if path == "stepwise" else None
    plain, _ = _estimates(mj, plant)
    assert not _inside(plain, box)
    assert plain[..., 1].min() < 0  # a negative inertia estimate
    mj["controller"]["estimate_bounds"] = box
    projected, _ = _estimates(mj, plant)
    assert _inside(projected, box)
    # The projection was active: estimates sat on both lower bounds.
    assert projected[..., 0].min() == 0.9 and projected[..., 1].min() == 0.005


@pytest.mark.parametrize("seed", [0, 1])
def test_projection_keeps_ideal_estimates_in_bounds_and_V_non_increasing(small, seed):
    """On the ideal plant the unprojected m_hat leaves [0.5, 10] kg (seed 1: from -6.5 to
    11.2 kg for robots of 2-6 kg). Projected, the estimates stay in the box, which holds the
    true values, and the V of Theorem 1 still never increases (docs/robust_adaptation.md)."""
    small["seed"] = seed
    plain, _ = _estimates(small)
    assert not _inside(plain, BOX)
    small["controller"]["estimate_bounds"] = BOX
    setup = build(load_scenario(small))
    result = simulate(setup, progress=False)
    a = result.timeseries
    assert result.diverged is None
    assert _inside(a.params_true, BOX)  # the premise of the argument
    assert _inside(a.estimates, BOX)
    assert np.isclose(a.estimates[..., 0].min(), 0.5)  # projection was active
    V = a.lyapunov
    assert np.all(np.diff(V) <= 1e-7 * V[0]), f"V rose by {np.diff(V).max():.3g}"
    assert V[-1] < V[0]
    bound = np.sqrt(2 * np.asarray(setup.controller.Gamma) * V[0])
    assert np.all(np.abs(a.params_true - a.estimates) <= bound + 1e-9)


@pytest.mark.parametrize("path", ["fused", "stepwise"])
def test_adaptation_stops_while_a_wheel_is_saturated(mj, path):
    """With adapt_when_saturated: false a robot's estimates do not move over a control
    period in which one of its wheels was held at the limit, and move in the others; the
    paper's law keeps adapting through such periods."""
    mj["robots"]["torque_limit"] = 0.1
    mj.update(duration=2.0, record_dt=0.01)
    plant = _stepwise if path == "stepwise" else None

    def steps(data):
        a_hat, result = _estimates(data, plant)
        a = result.timeseries
        assert np.allclose(np.diff(a.time), data["control_dt"])  # one sample per period
        # saturated[k] flags the torques held over period k, which ends at sample k + 1.
        saturated = a.saturated[:-1].any(axis=-1)
        moved = np.any(np.diff(a_hat, axis=0) != 0, axis=-1)
        return saturated, moved

    saturated, moved = steps(mj)
    assert 0.05 < saturated.mean() < 0.95
    assert moved[saturated].mean() > 0.9  # the paper's law adapts at the limit
    mj["controller"]["adapt_when_saturated"] = False
    saturated, moved = steps(mj)
    assert saturated.any() and not moved[saturated].any()
    assert moved[~saturated].mean() > 0.9


def test_adapt_when_saturated_needs_the_limit_from_the_plant(mj):
    """build_controller hands the MuJoCo motors' limit to the controller; the ideal plant
    has none, so there the option changes nothing."""
    mj["controller"]["adapt_when_saturated"] = False
    assert build_controller(build(load_scenario(mj))).torque_limit == 0.5
    ideal = copy.deepcopy(mj)
    ideal.update(plant="ideal")
    ideal["robots"]["torque_limit"] = None
    assert build_controller(build(load_scenario(ideal))).torque_limit is None


def test_robust_mass_sweep_is_the_plain_one_with_both_options():
    """The shipped robust sweep runs the plain sweep's 120 points, each with the box,
    directional conditional integration and speed-limited motors (and each point's box
    holds its initial estimate: it loads)."""
    import yaml

    from coopmj.sweep.spec import load_spec

    from .conftest import SCENARIOS

    folder = SCENARIOS / "sweeps"
    plain = yaml.safe_load((folder / "mass_uncertainty.yaml").read_text())
    robust = load_spec(folder / "mass_uncertainty_robust.yaml")
    assert yaml.safe_load(robust.text)["axes"] == plain["axes"]
    assert len(robust.points) == 120
    for point in robust.points:
        assert point.scenario["controller"]["estimate_bounds"] is not None
        assert point.scenario["controller"]["adapt_when_saturated"] == "directional"
        assert point.scenario["robots"]["no_load_speed"] == 60.0


def test_directional_stop_keeps_only_rates_that_do_not_deepen_saturation():
    """The oracle's stop_saturating (the law's directional stop) on one robot (R = 0.05, L = 0.16, limit 0.5) accelerating
    (nu_d,v' = 1) and turning left (nu_d,w' = 1): tau = Bbar^-1 diag(nu_d') a_hat rises
    on both wheels with m_hat and on the right wheel with I_hat (falls on the left)."""
    from .oracle import stop_saturating

    R, L, nd = np.array([0.05]), np.array([0.16]), np.array([[1.0, 1.0]])

    def stop(tau, rate):
        return stop_saturating(np.array([rate]), np.array([tau]), nd, R, L, 0.5)[0].tolist()

    # Right wheel at +limit: a rising m_hat or I_hat would push it further, falling ones not.
    assert stop([0.5, 0.1], [1.0, 1.0]) == [0.0, 0.0]
    assert stop([0.5, 0.1], [-1.0, -1.0]) == [-1.0, -1.0]
    # Left wheel at +limit: I_hat lowers its torque when it rises, so only m_hat stops.
    assert stop([0.1, 0.5], [1.0, 1.0]) == [0.0, 1.0]
    # At -limit the directions flip: a falling m_hat or I_hat deepens the right wheel's.
    assert stop([-0.5, 0.1], [1.0, -1.0]) == [1.0, 0.0]
    assert stop([-0.5, 0.1], [-1.0, 1.0]) == [0.0, 1.0]
    # Both wheels at opposite limits (turning): a rising m_hat deepens the right wheel's,
    # so it stops although it eases the left; a falling I_hat eases both and is kept.
    assert stop([0.5, -0.5], [1.0, -1.0]) == [0.0, -1.0]
    assert stop([0.5, -0.5], [-1.0, 1.0]) == [0.0, 0.0]
    # Off the limit, or with nu_d' = 0 (the torque does not depend on a_hat), (19) is kept.
    assert stop([0.49, -0.49], [1.0, 1.0]) == [1.0, 1.0]
    zero = stop_saturating(np.array([[1.0, 1.0]]), np.array([[0.5, 0.5]]), 0 * nd, R, L, 0.5)
    assert zero.tolist() == [[1.0, 1.0]]


def test_directional_stop_lets_an_overestimate_fall_at_the_limit(mj):
    """Estimates starting at 32 kg for robots of 2-6 kg saturate the wheels from the first
    commands. Stopped wholly at the limit they stay there (31.5-32 kg after 3 s); stopped
    only in the direction that deepens saturation, they fall below 4 kg."""
    mj["controller"]["initial_estimates"] = {"mass": 32.0, "inertia": 0.01}
    finals = {}
    for mode in (False, "directional"):
        mj["controller"]["adapt_when_saturated"] = mode
        a_hat, result = _estimates(mj)
        assert result.timeseries.saturated[:50].any()  # saturated within the first 0.5 s
        finals[mode] = a_hat[-1, :, 0]
    assert np.all(finals[False] > 31.0), finals
    assert np.all(finals["directional"] < 4.0), finals
