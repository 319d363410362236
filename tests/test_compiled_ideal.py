"""The ideal plant's compiled path (``integrator.backend: compiled``) computes what the scipy
path does: the same reference, delayed broadcasts and right-hand side to rounding, and the
same run; projection, command limits, delays and divergence included."""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest

from coopmj.control import Circle, Figure8
from coopmj.control.delay import MessageHistory
from coopmj.control.reference import pack_reference
from coopmj.kernels import ideal as k
from coopmj.kernels.history import push, received
from coopmj.kernels.reference import chained_reference
from coopmj.plants.base import SimulationDiverged
from coopmj.plants.dop853 import CompiledDop853
from coopmj.scenario import build, load_scenario
from coopmj.sim.loop import build_controller, make_plant
from coopmj.sim.runner import simulate

from .oracle import OracleController
from .oracle import received as oracle_received

BOX = {"mass": [0.5, 10.0], "inertia": [0.005, 0.5]}
VARIANTS = {
    "plain": {},
    "delays": {"graph": {"topology": "ring", "delays": [0.02, 0.05, 0.0, 0.08]}},
    "box and limits": {
        "controller": {
            "K": [20.0, 2.0],
            "Gamma": [5.0, 0.5],
            "estimate_bounds": BOX,
            "command_limits": {"speed": 3.0, "rate": 1.5},
        }
    },
    "figure8": {"trajectory": {"type": "figure8", "radius": 4.0, "rate": 0.3}},
}


def _scenario(small, variant, backend):
    data = copy.deepcopy(small)
    data.update(VARIANTS[variant])
    data["integrator"] = {"backend": backend}
    return data


@pytest.mark.parametrize(
    "traj",
    [Circle(40.0, 2.0), Circle(4.0, -0.5, (1.0, -2.0)), Figure8(4.0, 0.3, (1.0, 2.0))],
    ids=["circle", "clockwise", "figure8"],
)
def test_compiled_reference_matches_numpy(traj):
    params, out = pack_reference(traj), np.empty(8)
    for t in np.linspace(0.0, 40.0, 173):
        chained_reference(params, t, out)
        expected = traj.chained_reference(float(t))
        np.testing.assert_allclose(out, expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())


@pytest.mark.parametrize("step_nodes", [1, 3], ids=["samples", "steps of three"])
def test_compiled_history_matches_numpy(step_nodes):
    """push and received on the history's own buffers read what MessageHistory reads:
    before the first delay, between samples (cubics) or inside steps (degree 7), past the
    last one (closed by the current values), with a zero delay, and after the buffers
    were compacted."""
    rng = np.random.default_rng(4)
    delays, h = np.array([0.0, 0.03, 0.1, 0.07]), 1e-30
    reference, twin = (
        MessageHistory(delays, h, capacity=16, step_nodes=step_nodes) for _ in range(2)
    )
    t = 0.0

    def store(t):
        s = rng.normal(size=(4, 2)) + 1j * h * rng.normal(size=(4, 2))
        reference.push(t, s)
        assert push(*twin.buffers(), t, s)

    store(t)
    for _ in range(60):
        step = rng.uniform(0.002, 0.015)
        reference.make_room(t)
        twin.make_room(t)
        for node in range(1, step_nodes + 1):
            store(t + step * node / step_nodes)
        t += step
        assert len(twin) == len(reference)
        current = rng.normal(size=(4, 2)) + 1j * h * rng.normal(size=(4, 2))
        for query in (t, t + 0.004, t + 0.011, t - 0.0013):
            got = np.empty((4, 2), complex)
            received(*twin.buffers(), delays, h, step_nodes, query, current, got)
            expected = oracle_received(reference, query, current)
            np.testing.assert_allclose(got.real, expected.real, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(got.imag / h, expected.imag / h, rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_compiled_rhs_matches_the_scipy_paths(small, variant):
    """The kernel's y' equals IdealPlant._rhs (the scipy path's) at random states, with the
    estimates also outside the projection box (both clip them) and a filled history."""
    setup = build(load_scenario(_scenario(small, variant, "scipy")))
    plant = make_plant(setup, build_controller(setup))
    controller, m = plant.controller, setup.size
    rng = np.random.default_rng(7)
    y0 = np.concatenate([setup.initial.pose.ravel(), setup.initial.nu.ravel(), np.ones(2 * m)])
    for step in range(1, 30):  # fill the history as accepted steps would
        if controller.history is not None:
            plant._commit(0.005 * step, y0 + 0.01 * step * rng.normal(size=y0.size))
    geometry = (plant.cfg.wheel_radius, plant.cfg.half_axle)
    compiled = CompiledDop853(
        y0, controller, plant._params, geometry, t_bound=2.0, rtol=1e-9, atol=1e-11, max_step=np.inf
    )
    work = k.work_arrays(m)
    for t in (0.0, 0.031, 0.147, 0.3):
        y = y0 + rng.normal(size=y0.size) * 0.3
        y[5 * m :] = rng.choice([0.1, 0.5, 2.0, 12.0, 0.001, 0.7], 2 * m)
        expected, got = plant._rhs(t, y), np.empty(y.size)
        k.rhs(t, y, compiled._loop(), work, got)
        np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-10 * np.abs(expected).max())


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_compiled_and_scipy_paths_give_the_same_run(small, variant):
    runs = {}
    for backend in ("compiled", "scipy"):
        setup = build(load_scenario(_scenario(small, variant, backend)))
        plant = make_plant(setup, build_controller(setup))
        runs[backend] = plant, simulate(setup, plant=plant, progress=False)
    (fast, a), (ref, b) = runs["compiled"], runs["scipy"]
    assert a.diverged is None and b.diverged is None
    assert fast._compiled is not None and ref._compiled is None
    scale = np.abs(ref._y).max()
    np.testing.assert_allclose(fast._y, ref._y, rtol=1e-6, atol=1e-6 * scale)
    tol = 1e-6  # delays too: both store the broadcasts at the same nodes of each step
    for name in ("pose", "velocity", "estimates", "torque"):
        x, y = getattr(a.timeseries, name), getattr(b.timeseries, name)
        np.testing.assert_allclose(x, y, rtol=tol, atol=tol * np.abs(y).max(), err_msg=name)
    for key in ("formation_error_final", "centroid_error_final", "lyapunov_final"):
        assert a.metrics[key] == pytest.approx(b.metrics[key], rel=tol), key
    if variant != "delays":  # (with delays every step needs its dense output)
        # Dense output only for the steps that hold a record time: fewer evaluations.
        assert a.metrics["rhs_evaluations"] < b.metrics["rhs_evaluations"]
    if variant == "box and limits":  # the projection and the command limits acted
        est = a.timeseries.estimates
        assert np.isclose(est[..., 0].min(), BOX["mass"][0])
        assert np.all((est[..., 0] >= 0.5) & (est[..., 1] >= 0.005))
        speed = np.abs(a.timeseries.velocity - a.timeseries.e_nu)[..., 0]  # |v_d|
        assert 0.8 * 3.0 < speed.max() <= 3.0


def test_compiled_path_reports_divergence_like_scipy(small):
    """A state that overflows at once: both paths raise SimulationDiverged, same message."""
    messages = {}
    for backend in ("compiled", "scipy"):
        setup = build(load_scenario(_scenario(small, "plain", backend)))
        pose = setup.initial.pose.copy()
        pose[0, 0] = 1e100
        setup = dataclasses.replace(setup, initial=dataclasses.replace(setup.initial, pose=pose))
        with np.errstate(all="ignore"), pytest.raises(SimulationDiverged) as info:
            make_plant(setup, build_controller(setup)).advance(0.5)
        messages[backend] = str(info.value)
    assert messages["compiled"] == messages["scipy"], messages


def test_compiled_backend_needs_the_compiled_law(small):
    setup = build(load_scenario(_scenario(small, "plain", "compiled")))
    with pytest.raises(ValueError, match="integrator.backend"):
        make_plant(setup, OracleController.of(build_controller(setup)))
