"""The network model in the MuJoCo plant's compiled blocks (docs/network.md): its random
inputs drawn ahead of each block, the delivery, the law and the faults run in the loop,
and the run is the step-by-step path's, bit for bit."""

from __future__ import annotations

import dataclasses

import numpy as np

from coopmj.scenario import build, load_scenario
from coopmj.sim.loop import build_controller, make_plant
from coopmj.sim.runner import simulate

from .conftest import eventful_network

TIMING = {"wall_time_s", "real_time_factor"}


def _plant(setup, fused: bool, blocks: bool = True):
    cfg = dataclasses.replace(setup.plant, fused=fused, compiled_physics=blocks)
    plant = make_plant(dataclasses.replace(setup, plant=cfg), build_controller(setup))
    assert plant.fused == fused and plant.compiled_physics == (fused and blocks)
    return plant


def _fields(samples) -> dict:
    c = samples.control
    named = {"t": samples.t, "pose": samples.pose, "nu": samples.nu, "a_hat": samples.a_hat}
    named.update(values=c.values, broadcast=c.broadcast, tau=samples.tau)
    named.update(samples.extras)
    return named


def _joined(blocks) -> dict:
    """The fields of a run of stacked samples, joined along the samples."""
    fields = [_fields(b) for b in blocks]
    return {name: np.concatenate([f[name] for f in fields]) for name in fields[0]} if fields else {}


def test_a_network_run_in_blocks_is_the_step_by_step_run(mj):
    """Every recorded series (the network's included), the engine's final state and every
    metric but the wall time, with loss, jitter, random link failures, a maximum age and
    faults that stop a broadcast, a robot's motion and remove one; also with the compiled
    control period called period by period (mj_step from Python)."""
    setup = build(load_scenario(eventful_network(mj)))
    assert setup.network is not None
    plants = _plant(setup, True), _plant(setup, True, blocks=False), _plant(setup, False)
    a, *others = (simulate(setup, plant=p, progress=False) for p in plants)
    assert a.diverged is None
    same = {k: v for k, v in a.metrics.items() if k not in TIMING}
    for b, p in zip(others, plants[1:], strict=True):
        series = zip(a.timeseries.arrays().items(), b.timeseries.arrays().values(), strict=True)
        for (name, x), y in series:
            np.testing.assert_array_equal(x, y, err_msg=name)
        np.testing.assert_array_equal(plants[0].data.qpos, p.data.qpos)
        np.testing.assert_array_equal(plants[0].data.qvel, p.data.qvel)
        assert same == {k: v for k, v in b.metrics.items() if k not in TIMING}
    assert a.metrics["robots_active_final"] == 1.0  # of 4: three faults
    assert 0 < a.metrics["network_message_loss_fraction"] < 1
    assert a.metrics["network_link_uptime_fraction"] < 1
    ts = a.timeseries
    assert np.isnan(ts.message_age).any() and (ts.robot_active == 0).any()


def test_blocks_cut_at_random_times_give_the_same_network_run(mj):
    """Samples taken in blocks cut at random times (advancing in between, and snapshots at
    the plant's own time) against the same calls on the step-by-step path."""
    setup = build(load_scenario(eventful_network(mj)))
    blocked, stepped = _plant(setup, True), _plant(setup, False)
    rng = np.random.default_rng(5)
    dt, t, duration = setup.plant.control_dt, 0.0, float(mj["duration"])
    while t < duration - 0.05:
        start = t + rng.uniform(0.0, 0.2)
        times = start + np.cumsum(rng.integers(0, 7, size=rng.integers(1, 40))) * dt
        times = times[times <= duration]
        if not len(times):
            break
        if rng.random() < 0.3:
            for p in (blocked, stepped):
                p.advance(start)
        got = [_joined(p.samples(times)) for p in (blocked, stepped)]
        assert got[0].keys() == got[1].keys()
        for name in got[0]:
            np.testing.assert_array_equal(got[0][name], got[1][name], err_msg=name)
        assert len(got[0]["t"]) == len(times)
        assert blocked.periods == stepped.periods
        t = float(times[-1]) if len(times) else start
    np.testing.assert_array_equal(blocked.data.qpos, stepped.data.qpos)
    np.testing.assert_array_equal(blocked.data.qvel, stepped.data.qvel)
    assert blocked.metrics() == stepped.metrics()


def test_blocks_end_where_the_drawn_network_inputs_do(mj, monkeypatch):
    """A network's inputs drawn ahead are capped in bytes (a dense graph of many robots):
    blocks then end every few periods, and the run is the same."""
    from coopmj.plants import mujoco_plant

    setup = build(load_scenario(eventful_network(mj)))
    a = simulate(setup, plant=_plant(setup, True), progress=False)
    monkeypatch.setattr(mujoco_plant, "_NETWORK_BLOCK_BYTES", 1)
    capped = _plant(setup, True)
    assert capped._net_rows == 1
    b = simulate(setup, plant=capped, progress=False)
    series = zip(a.timeseries.arrays().items(), b.timeseries.arrays().values(), strict=True)
    for (name, x), y in series:
        np.testing.assert_array_equal(x, y, err_msg=name)
