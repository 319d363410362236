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
    the network model or the numpy controller) run the same closed loop: same torques
    held, same estimates, same physics, same saturation and slip statistics."""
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


NOISE = {"position": 0.01, "heading": 0.005, "velocity": 0.02, "yaw_rate": 0.01}


def _noisy_delays(mj, duration: float):
    """The small scenario with sensor noise and constant delays, run ``duration`` s."""
    mj["duration"] = duration
    mj["graph"]["delays"] = [0.1, 0.15, 0.2, 0.3]
    mj["sensing"] = {"noise": dict(NOISE)}
    return build(load_scenario(mj))


def _assert_same_plants(a, b, *, series=None):
    """Two plants' runs bit for bit: the recorded series (if given), the engine's state,
    the metrics but the wall time, and the delay history."""
    if series is not None:
        x, y = series
        pairs = zip(x.timeseries.arrays().items(), y.timeseries.arrays().values(), strict=True)
        for (name, u), v in pairs:
            np.testing.assert_array_equal(u, v, err_msg=name)
        timing = {"wall_time_s", "real_time_factor"}
        assert {k: v for k, v in x.metrics.items() if k not in timing} == {
            k: v for k, v in y.metrics.items() if k not in timing
        }
    np.testing.assert_array_equal(a.data.qpos, b.data.qpos)
    np.testing.assert_array_equal(a.data.qvel, b.data.qvel)
    ha, hb = a.controller.history, b.controller.history
    assert len(ha) == len(hb)
    np.testing.assert_array_equal(ha.buffers()[0][: len(ha)], hb.buffers()[0][: len(hb)])
    np.testing.assert_array_equal(ha.buffers()[1][: len(ha)], hb.buffers()[1][: len(hb)])


def test_noise_and_delays_run_in_the_block_loop_as_step_by_step(mj):
    """Sensor noise (drawn a block at a time) and constant delays (the history read and
    appended to in the loop) through run_periods, through control_period with mj_step from
    Python, and on the step-by-step reference path: the same run bit for bit, over long
    enough for the history to fill its 1024 samples and make room twice."""
    from coopmj.plants.mujoco_plant import MujocoPlant

    setup = _noisy_delays(mj, 22.0)
    plants = [
        MujocoPlant(dataclasses.replace(setup.plant, **kw), setup.initial, build_controller(setup))
        for kw in ({}, {"compiled_physics": False}, {"fused": False})
    ]
    blocks, periods, stepwise = plants
    assert blocks.fused and blocks.compiled_physics
    assert periods.fused and not periods.compiled_physics and not stepwise.fused
    capacity = len(blocks.controller.history.buffers()[0])
    results = [simulate(setup, plant=blocks, progress=False)] + [
        simulate(setup, plant=p, progress=False, on_sample=lambda snap: None)
        for p in (periods, stepwise)
    ]
    assert all(r.diverged is None for r in results)
    assert blocks.periods == 2200 > 2 * capacity > len(blocks.controller.history)
    for plant, result in zip(plants[1:], results[1:], strict=True):
        _assert_same_plants(blocks, plant, series=(results[0], result))
    # The law saw the noise and the delays: without either, another run.
    z = _at(setup, 1.0).control.z
    clean = {**mj, "sensing": {}}
    current = {**mj, "graph": {k: v for k, v in mj["graph"].items() if k != "delays"}}
    for other in (clean, current):
        assert np.abs(_at(build(load_scenario(other)), 1.0).control.z - z).max() > 1e-4


def test_a_history_that_grows_is_rebound_in_the_block_loop(mj):
    """A delay longer than half the history's 1024 samples (6 s) makes it grow into new
    buffers when full: the block loop takes them up and runs as the step-by-step path."""
    from coopmj.plants.mujoco_plant import MujocoPlant

    _noisy_delays(mj, 12.0)
    mj["graph"]["delays"] = [0.1, 6.0, 0.2, 0.3]
    setup = build(load_scenario(mj))
    blocks = _plant(setup)
    stepwise = MujocoPlant(
        dataclasses.replace(setup.plant, fused=False), setup.initial, build_controller(setup)
    )
    first = blocks.controller.history.buffers()[0]
    a = simulate(setup, plant=blocks, progress=False)
    b = simulate(setup, plant=stepwise, progress=False, on_sample=lambda snap: None)
    assert a.diverged is None and b.diverged is None
    grown = blocks.controller.history.buffers()[0]
    assert grown is not first and len(grown) == 2 * len(first)
    assert len(first) < blocks.periods == 1200
    _assert_same_plants(blocks, stepwise, series=(a, b))


def _at(setup, t):
    """The plant's snapshot at time t."""
    plant = _plant(setup)
    plant.advance(t)
    return plant.snapshot()


def test_noisy_delayed_blocks_cut_anywhere_give_the_same_run(mj):
    """advance() to arbitrary times and samples() at arbitrary instants cut the blocks
    (and so the noise drawn per call) anywhere: the same states as the step-by-step path
    at every cut, the history made room for on the way."""
    from coopmj.plants.mujoco_plant import MujocoPlant

    setup = _noisy_delays(mj, 14.0)
    cut = _plant(setup)
    stepwise = MujocoPlant(
        dataclasses.replace(setup.plant, fused=False), setup.initial, build_controller(setup)
    )
    rng = np.random.default_rng(5)
    stops = np.cumsum(rng.uniform(0.003, 0.9, size=40))
    stops = stops[stops < 12.0]
    for t in stops[::2]:  # advance() to these ...
        cut.advance(float(t))
        stepwise.advance(float(t))
        a, b = cut.snapshot(), stepwise.snapshot()
        assert a.t == b.t
        np.testing.assert_array_equal(a.pose, b.pose)
        np.testing.assert_array_equal(a.control.values, b.control.values)
    times = np.concatenate([stops[-1] + np.sort(rng.uniform(0.0, 2.0, size=30)), [14.0]])
    taken = [block for block in cut.samples(times)]  # ... and samples() at these
    for t, pose, values in zip(
        np.concatenate([b.t for b in taken]),
        np.concatenate([b.pose for b in taken]),
        np.concatenate([b.control.values for b in taken]),
        strict=True,
    ):
        stepwise.advance(float(t))
        snap = stepwise.snapshot()
        assert snap.t == t
        np.testing.assert_array_equal(snap.pose, pose)
        np.testing.assert_array_equal(snap.control.values, values)
    assert cut.periods == stepwise.periods == 1400
    _assert_same_plants(cut, stepwise)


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


def test_a_periods_two_halves_compose_advance(mj):
    """Physics, then closing the period (the step-by-step path's halves, which the benchmark
    times apart) run the same loop as advance(): the same state after 0.5 s."""
    setup = build(load_scenario(mj))
    whole, pieces = _plant(setup), _plant(setup)
    whole.advance(0.5)
    while pieces.periods < 50:
        pieces._step_physics()
        pieces._close_period()
    a, b = whole.snapshot(), pieces.snapshot()
    assert a.t == b.t == pytest.approx(0.5)
    np.testing.assert_array_equal(a.pose, b.pose)
    np.testing.assert_array_equal(a.control.values, b.control.values)


def _stepped(setup):
    """The plant taking one mj_step call from Python per period (the reference path)."""
    from coopmj.plants.mujoco_plant import MujocoPlant

    cfg = dataclasses.replace(setup.plant, compiled_physics=False)
    return MujocoPlant(cfg, setup.initial, build_controller(setup))


def test_compiled_physics_gives_the_same_run_as_stepping_from_python(mj):
    """Whole blocks of periods with mj_step called from compiled code and the samples taken
    there (the default) and one mj_step call from Python per period with a snapshot per
    sample (an on_sample hook keeps the runner on that path) run the same closed loop bit
    for bit: every recorded series, the engine's final state, every metric but the wall
    time."""
    mj["robots"]["torque_limit"] = 0.1  # saturation counted on both paths
    setup = build(load_scenario(mj))
    blocks, stepped = _plant(setup), _stepped(setup)
    assert blocks.compiled_physics and not stepped.compiled_physics
    a = simulate(setup, plant=blocks, progress=False)
    b = simulate(setup, plant=stepped, progress=False, on_sample=lambda snap: None)
    assert a.diverged is None and b.diverged is None
    series = zip(a.timeseries.arrays().items(), b.timeseries.arrays().values(), strict=True)
    for (name, x), y in series:
        np.testing.assert_array_equal(x, y, err_msg=name)
    np.testing.assert_array_equal(blocks.data.qpos, stepped.data.qpos)
    np.testing.assert_array_equal(blocks.data.qvel, stepped.data.qvel)
    assert blocks.periods == stepped.periods == 300
    timing = {"wall_time_s", "real_time_factor"}
    assert {k: v for k, v in a.metrics.items() if k not in timing} == {
        k: v for k, v in b.metrics.items() if k not in timing
    }
    assert 0 < a.metrics["torque_saturation_fraction"] < 1


def test_compiled_physics_sees_floor_contacts_as_stepping_does(mj):
    """A robot rolled onto its side comes to touch the floor off its tread: both paths
    flag it in the same samples, and only it, and in the run's metric."""
    setup = build(load_scenario(mj))
    plants = _plant(setup), _stepped(setup)
    flags = []
    for plant in plants:
        q, geometry = plant.index.qpos_adr[1], plant.index.geometry
        plant.data.qpos[q + 2] = geometry.half_axle + geometry.wheel_radius - 0.001
        plant.data.qpos[q + 3 : q + 7] = [np.cos(np.pi / 4), np.sin(np.pi / 4), 0, 0]
        samples = []
        for t in np.arange(1, 11) * 0.02:
            plant.advance(t)
            samples.append(plant.snapshot().extras["floor_contact"])
        flags.append(np.array(samples))
        assert plant.metrics()["chassis_floor_contact"]
    np.testing.assert_array_equal(flags[0], flags[1])
    assert flags[0][:, 1].any() and not np.delete(flags[0], 1, axis=1).any()
    np.testing.assert_array_equal(plants[0].data.qpos, plants[1].data.qpos)


def test_without_mujocos_library_the_plant_steps_from_python(mj, monkeypatch):
    """No MuJoCo library beside the bindings: a warning says so and the run steps from
    Python, with the same result."""
    from coopmj.plants import mujoco_c

    def missing():
        raise mujoco_c.Unavailable("no MuJoCo library (libmujoco.so*) in /nowhere")

    setup = build(load_scenario(mj))
    monkeypatch.setattr(mujoco_c, "library_path", missing)
    monkeypatch.setattr(mujoco_c, "_library", missing)
    with pytest.warns(RuntimeWarning, match="C API is not usable .*libmujoco"):
        fallback = _plant(setup)
    monkeypatch.undo()
    assert fallback.fused and not fallback.compiled_physics
    reference = _plant(setup)
    assert reference.compiled_physics
    fallback.advance(0.3)
    reference.advance(0.3)
    np.testing.assert_array_equal(fallback.data.qpos, reference.data.qpos)


def test_c_views_follow_mjdata(mj):
    """The views the compiled loop reads (mujoco_c.data_views) show what the bindings do,
    after the contacts have changed many times."""
    import mujoco

    from coopmj.plants import mujoco_c

    plant = _stepped(build(load_scenario(mj)))
    model, data = plant.model, plant.data
    views = mujoco_c.data_views(data)
    arena, _, size, geom, pos = views.layout
    for _ in range(50):
        data.ctrl[:] = np.random.default_rng(0).uniform(-0.3, 0.3, model.nu)
        mujoco.mj_step(model, data, nstep=7)
        n = data.ncon
        assert views.ncon[0] == n > 0 and views.arena[0] == arena
        start = views.contact[0] - arena
        rows = views.arena_i32[start // 4 : start // 4 + n * size // 4].reshape(n, -1)
        words = views.arena_f64[start // 8 : start // 8 + n * size // 8].reshape(n, -1)
        np.testing.assert_array_equal(rows[:, geom // 4 : geom // 4 + 2], data.contact.geom)
        np.testing.assert_array_equal(words[:, pos // 8 : pos // 8 + 3], data.contact.pos)


def test_compiled_samples_stop_where_stepping_stops(mj):
    """A physics step 25 times too long from t = 0.5 s blows the physics up some periods
    later, inside a block: the samples taken in compiled code are those drive() yields
    period by period, up to the same failure with the same message."""
    from coopmj.plants.mujoco_plant import mujoco_warnings
    from coopmj.sim.loop import drive

    setup = build(load_scenario(mj))
    blocks, stepped = _plant(setup), _stepped(setup)
    times = np.arange(101) * 0.02
    for plant in (blocks, stepped):
        plant.advance(0.5)
        plant.model.opt.timestep = 0.05
    got, want = [], []
    with mujoco_warnings(), pytest.raises(SimulationDiverged) as a:
        for block in blocks.samples(times):
            got.extend(zip(block.t, block.pose, block.control.values, strict=True))
    with mujoco_warnings(), pytest.raises(SimulationDiverged) as b:
        for snap in drive(stepped, times):
            want.append((snap.t, snap.pose, snap.control.values))
    assert str(a.value) == str(b.value) and "mjWARN_BADQACC" in str(a.value)
    assert len(got) == len(want) > 26  # some taken in the block after t = 0.5 s
    for x, y in zip(got, want, strict=True):
        assert x[0] == y[0]
        np.testing.assert_array_equal(x[1], y[1])
        np.testing.assert_array_equal(x[2], y[2])
