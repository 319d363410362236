"""The MuJoCo plant: hidden parameters, determinism, honest physics reporting, divergence."""

import copy
import dataclasses

import numpy as np
import pytest

from coopmj.plants.base import SimulationDiverged
from coopmj.scenario import build, load_scenario
from coopmj.sim.loop import build_controller, make_plant
from coopmj.sim.runner import simulate


def _plant(setup):
    return make_plant(setup, build_controller(setup))


def test_true_parameters_are_hidden_from_the_controller(mj):
    """Changing the true masses and inertias changes nothing the controller reads at t = 0:
    measured poses, velocities, its estimates, and so its torques."""
    light = _plant(build(load_scenario(mj)))
    heavy_cfg = copy.deepcopy(mj)
    heavy_cfg["robots"]["mass"] = {"nominal": 9.0, "spread": 0.1}
    heavy_cfg["robots"]["inertia"] = {"nominal": 0.3, "spread": 0.1}
    heavy = _plant(build(load_scenario(heavy_cfg)))
    assert not np.allclose(light.snapshot().params_true, heavy.snapshot().params_true)
    a, b = light.snapshot(), heavy.snapshot()
    np.testing.assert_allclose(a.pose, b.pose, atol=1e-9)
    np.testing.assert_allclose(a.nu, b.nu, atol=1e-9)
    np.testing.assert_array_equal(a.a_hat, b.a_hat)
    np.testing.assert_allclose(a.control.tau, b.control.tau, atol=1e-7)


def test_fixed_seed_is_deterministic(mj):
    first = simulate(build(load_scenario(mj)), progress=False).timeseries
    second = simulate(build(load_scenario(mj)), progress=False).timeseries
    for a, b in zip(first.arrays().values(), second.arrays().values(), strict=True):
        np.testing.assert_array_equal(a, b)


def test_torque_limit_and_traction_are_reported(mj):
    mj["robots"]["torque_limit"] = 0.02
    limited = simulate(build(load_scenario(mj)), progress=False).metrics
    assert limited["torque_saturation_fraction"] > 0.1
    assert limited["torque_peak"] <= 0.02 + 1e-12
    # Far beyond traction (about 0.5 N m for 2 kg robots), with stiff gains: wheels spin.
    mj["robots"]["torque_limit"] = 20.0
    mj["robots"]["mass"] = {"nominal": 2.0, "spread": 0.0}
    mj["controller"].update(mu=1.0, K=[200.0, 20.0])
    mj["graph"]["weight"] = 1.0
    spun = simulate(build(load_scenario(mj)), progress=False).metrics
    assert spun["traction_exceeded"] and spun["wheel_slip_peak"] > spun["wheel_slip_threshold"]


def test_estimates_are_reported_against_effective_values(mj):
    m = simulate(build(load_scenario(mj)), progress=False).metrics["per_robot"]
    # The engine's effective mass includes the wheels' spin inertia: m + 2 I_w / R^2 > m.
    assert all(e > t for e, t in zip(m["mass_effective"], m["mass_true"], strict=True))
    assert len(m["mass_estimate_final"]) == len(m["mass_true"])


def test_unstable_physics_stops_and_keeps_the_record(mj):
    setup = build(load_scenario(mj))
    plant = _plant(setup)
    plant.advance(0.5)
    plant.data.qvel[0] = np.nan
    with pytest.raises(SimulationDiverged, match="MuJoCo"):
        plant.advance(0.6)


def test_run_that_diverges_keeps_what_it_recorded(mj, tmp_path):
    """Physics blown up at t = 1 s: the run stops with a message, keeps 1 s of record, and
    its files are written."""
    from coopmj.sim.output import write_run

    setup = build(load_scenario(mj))
    plant = _plant(setup)

    def corrupt(snap):
        if snap.t >= 1.0:
            plant.data.qvel[:] = np.inf

    result = simulate(setup, plant=plant, progress=False, on_sample=corrupt)
    assert result.diverged and "MuJoCo physics went unstable" in result.diverged
    assert 0.99 <= result.timeseries.time[-1] < 1.02
    assert result.metrics["expect_passed"] in (None, False)
    out = write_run(tmp_path / "run", setup, result)
    assert (out / "metrics.json").exists() and (out / "timeseries.npz").exists()


def test_sensor_noise_reaches_the_controller_only(mj):
    """sensing.noise perturbs what the controller measures, not the engine's state, and the
    same seed gives the same noise."""
    mj["sensing"] = {
        "noise": {"position": 0.01, "heading": 0.005, "velocity": 0.02, "yaw_rate": 0.01}
    }
    noisy = _plant(build(load_scenario(mj)))
    clean = _plant(build(load_scenario({**mj, "sensing": {}})))
    a, b = noisy.snapshot(), clean.snapshot()
    np.testing.assert_allclose(a.pose, b.pose, atol=1e-12)  # the true state is the same
    assert np.abs(a.control.z - b.control.z).max() > 1e-4  # the controller saw noise
    again = _plant(build(load_scenario(mj))).snapshot()
    np.testing.assert_array_equal(again.control.tau, a.control.tau)
    result = simulate(build(load_scenario(mj)), progress=False)
    assert result.diverged is None
    assert result.metrics["formation_error_final"] < result.metrics["formation_error_initial"]


def test_fused_control_period_matches_step_by_step_path(mj):
    """The single compiled call per control period and the step-by-step path (taken with
    delays, noise or the numpy controller) run the same closed loop: same torques held,
    same estimates, same physics, same saturation and slip statistics."""
    from coopmj.plants.mujoco_plant import MujocoPlant

    mj["robots"]["torque_limit"] = 0.1  # low enough to be reached
    setup = build(load_scenario(mj))
    fused = _plant(setup)
    stepwise = MujocoPlant(
        dataclasses.replace(setup.plant, fused=False), setup.initial, build_controller(setup)
    )
    assert fused.fused and not stepwise.fused
    for t in np.arange(1, 51) * 0.02:
        fused.advance(t)
        stepwise.advance(t)
    a, b = fused.snapshot(), stepwise.snapshot()
    assert a.t == b.t == pytest.approx(1.0)
    for name in ("pose", "nu", "a_hat", "tau"):
        np.testing.assert_allclose(
            getattr(a, name), getattr(b, name), rtol=1e-9, atol=1e-11, err_msg=name
        )
    np.testing.assert_allclose(a.control.values, b.control.values, rtol=1e-9, atol=1e-9)
    assert np.any(a.a_hat != setup.initial.a_hat)  # the estimates did move
    ma, mb = fused.metrics(), stepwise.metrics()
    assert 0 < ma["torque_saturation_fraction"] < 1
    for key in (
        "torque_saturation_fraction",
        "torque_saturation_fraction_wheels",
        "wheel_slip_peak",
        "traction_exceeded_fraction",
        "chassis_floor_contact",
    ):
        assert ma[key] == pytest.approx(mb[key], rel=1e-9), key


def test_mujoco_warnings_are_collected_not_printed(mj, capfd, tmp_path, monkeypatch):
    """In a sweep MuJoCo's own warning text goes into the point's row: nothing printed, no
    MUJOCO_LOG.TXT in the working folder, and the previous handler back afterwards."""
    import mujoco

    from coopmj.plants.mujoco_plant import mujoco_warnings

    monkeypatch.chdir(tmp_path)
    plant = _plant(build(load_scenario(mj)))
    plant.data.qvel[:] = np.inf
    before = mujoco.get_mju_user_warning()
    with mujoco_warnings() as messages, pytest.raises(SimulationDiverged, match="MuJoCo"):
        plant.advance(0.1)
    assert messages and "unstable" in messages[0]
    assert mujoco.get_mju_user_warning() is before
    assert "unstable" not in capfd.readouterr().out
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def test_step_physics_and_end_period_compose_advance(mj):
    """The benchmark's public pieces run the same loop as advance(): same state after 0.5 s."""
    setup = build(load_scenario(mj))
    whole, pieces = _plant(setup), _plant(setup)
    whole.advance(0.5)
    while pieces.periods < 50:
        pieces.step_physics()
        pieces.end_period()
    a, b = whole.snapshot(), pieces.snapshot()
    assert a.t == b.t == pytest.approx(0.5)
    np.testing.assert_array_equal(a.pose, b.pose)
    np.testing.assert_array_equal(a.control.values, b.control.values)
