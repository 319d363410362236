"""Pushes and payload changes on the MuJoCo plant (beyond the paper): what the engine is
given means what the scenario says (an impulse changes momentum by F t, a payload adds its
mass and inertia to the effective parameters), both paths of the plant agree, the shipped
scenarios recover and re-identify, and bad events are refused in one line."""

from __future__ import annotations

import copy
import dataclasses

import mujoco
import numpy as np
import pytest
import yaml

from coopmj.api import load, simulate
from coopmj.cli import main
from coopmj.plants.events import EventSchedule, Payload, Push, period_of
from coopmj.plants.scene import compose_scene, effective_parameters, robot_spec, settle
from coopmj.scenario import build, load_scenario
from coopmj.sim.runner import simulate as run_setup

DT, SUBSTEPS = 0.01, 5  # control period, physics steps in it (physics_dt 0.002)


def _scene(m: int = 1):
    poses = np.array([[2.0 * j, 0.0, 0.0] for j in range(m)])
    model, index = compose_scene(robot_spec(), np.full(m, 3.0), np.full(m, 0.08), poses)
    model.opt.timestep = DT / SUBSTEPS
    data = mujoco.MjData(model)
    settle(model, data)
    return model, data, index


def _run(model, data, schedule: EventSchedule, periods: int) -> None:
    for k in range(periods):
        schedule.apply(k, model, data)
        mujoco.mj_step(model, data, nstep=SUBSTEPS)


def _body_velocity(model, data, index) -> tuple[float, float]:
    """Forward speed and yaw rate of robot 0's chassis."""
    qv = model.jnt_dofadr[model.body_jntadr[index.chassis_body[0]]]
    return float(data.qvel[qv]), float(data.qvel[qv + 5])


def test_a_push_changes_momentum_by_its_impulse():
    # On a robot at rest whose wheels roll freely, a forward force F for t seconds gives
    # v = F t / m_eff (wheel spin inertia included), and a yaw torque T gives T t / I_eff.
    model, data, index = _scene()
    m_eff, i_eff = (float(a[0]) for a in effective_parameters(model, index))
    pushes = (Push(0, 0, 20, (1.5, 0.0), 0.0), Push(0, 40, 60, (0.0, 0.0), 0.2))
    schedule = EventSchedule(pushes, (), index.chassis_body)
    _run(model, data, schedule, 30)
    v, _ = _body_velocity(model, data, index)
    assert v == pytest.approx(1.5 * 0.2 / m_eff, rel=0.02)
    assert not data.xfrc_applied.any()  # the push ended at its stop period
    _run_from(model, data, schedule, 30, 60)
    _, w = _body_velocity(model, data, index)
    assert w == pytest.approx(0.2 * 0.2 / i_eff, rel=0.05)


def _run_from(model, data, schedule, k0: int, k1: int) -> None:
    for k in range(k0, k1):
        schedule.apply(k, model, data)
        mujoco.mj_step(model, data, nstep=SUBSTEPS)


def test_overlapping_pushes_add_up_and_end_on_time():
    model, data, index = _scene(2)
    pushes = (Push(1, 2, 6, (1.0, 0.0), 0.0), Push(1, 4, 8, (0.0, 2.0), 0.5))
    schedule = EventSchedule(pushes, (), index.chassis_body)
    body = index.chassis_body[1]
    seen = {}
    for k in range(10):
        schedule.apply(k, model, data)
        seen[k] = data.xfrc_applied[body].copy()
        assert not data.xfrc_applied[index.chassis_body[0]].any()
    assert not seen[1].any() and not seen[8].any()
    np.testing.assert_array_equal(seen[3], [1, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(seen[5], [1, 2, 0, 0, 0, 0.5])
    np.testing.assert_array_equal(seen[7], [0, 2, 0, 0, 0, 0.5])


def test_payload_adds_its_mass_and_inertia_and_leaves_the_state_alone():
    model, data, index = _scene(2)
    before = np.column_stack(effective_parameters(model, index))
    data.qpos[:3] += 0.1
    qpos = data.qpos.copy()
    schedule = EventSchedule((), (Payload(1, 3, 1.0, 0.01),), index.chassis_body)
    assert not schedule.apply(2, model, data)
    assert schedule.apply(3, model, data)
    after = np.column_stack(effective_parameters(model, index))
    np.testing.assert_allclose(after - before, [[0, 0], [1.0, 0.01]], atol=1e-12)
    np.testing.assert_array_equal(data.qpos, qpos)  # mj_setConst ran on a scratch MjData
    assert model.body_subtreemass[index.chassis_body[1]] == pytest.approx(4.0)


def _events(mj: dict) -> dict:
    mj = copy.deepcopy(mj)
    mj["duration"] = 2.0
    mj["disturbances"] = [
        {"robot": 1, "at": 0.505, "duration": 0.3, "force": [4.0, -2.0], "torque": 0.1}
    ]
    mj["payload"] = [{"robot": 2, "at": 1.0, "mass": 0.8, "inertia": 0.005}]
    return mj


def test_block_loop_and_stepwise_path_give_the_same_run(mj):
    setup = build(load_scenario(_events(mj)))
    plain = dataclasses.replace(setup, plant=dataclasses.replace(setup.plant, pushes=()))
    runs = {}
    for name, s, compiled in (
        ("blocks", setup, True),
        ("stepwise", setup, False),
        ("no push", plain, True),
    ):
        s = dataclasses.replace(s, plant=dataclasses.replace(s.plant, compiled_physics=compiled))
        runs[name] = run_setup(s, progress=False).timeseries
    a, b = runs["blocks"], runs["stepwise"]
    np.testing.assert_array_equal(a.pose, b.pose)
    np.testing.assert_array_equal(a.estimates, b.estimates)
    assert not np.array_equal(a.pose, runs["no push"].pose)  # the push did something
    # The truth steps at the payload's period, on that robot only; the first push period
    # is the first that starts at or after 0.505 s.
    m_eff = a.params_true[:, :, 0]
    step = np.flatnonzero(np.diff(m_eff[:, 2]))
    assert len(step) == 1 and a.time[step[0]] == pytest.approx(1.0)
    assert m_eff[-1, 2] - m_eff[0, 2] == pytest.approx(0.8)
    assert np.ptp(np.delete(m_eff, 2, axis=1), axis=0).max() == 0
    assert period_of(0.505, 0.01) == 51


@pytest.fixture(scope="module")
def shipped():
    return {name: simulate(load(name)) for name in ("mujoco_push", "mujoco_payload")}


@pytest.mark.slow
def test_formation_recovers_from_the_pushes(shipped):
    run = shipped["mujoco_push"]
    t, fe = run.series.time, run.series.formation_error
    before = fe[np.flatnonzero(t <= 40.0)[-1]]
    assert fe[(t >= 40) & (t < 45)].max() > 4 * before  # it was hit (0.042 -> 0.22 m)
    assert run.passed  # and back within 5 cm by 55 s
    assert not run.metrics["chassis_floor_contact"]


@pytest.mark.slow
def test_estimate_follows_a_payload_step(shipped):
    # The target: after a 1 kg payload at 30 s, that robot's mass estimate error
    # is reduced by half within 20 s (on the figure-eight, which excites (19)).
    s = shipped["mujoco_payload"].series
    true, est = s.params_true[:, 1, 0], s.estimates[:, 1, 0]
    error = np.abs(est - true) / true
    at = np.flatnonzero(s.time > 30.0)[0]
    assert true[at] - true[at - 1] == pytest.approx(1.0)
    assert error[at] > 0.2  # the step is seen as an error of about 1 kg / 4.2 kg
    later = np.flatnonzero(s.time >= 50.0)[0]
    assert error[later] < error[at] / 2
    assert error[-1] < error[later]


REFUSALS = [
    ("disturbances on the ideal plant", "ideal", "disturbances", "disturbances"),
    ("payload on the ideal plant", "ideal", "payload", "payload"),
    ("push on a robot that is not there", "robot", "disturbances", "disturbances[0].robot"),
    ("push after the end", "late", "disturbances", "disturbances[0].at"),
    ("force of three numbers", "force", "disturbances", "disturbances[0].force"),
    ("payload below the wheels' mass", "light", "payload", "payload[0].mass"),
    ("push of no duration", "zero", "disturbances", "disturbances[0].duration"),
]


@pytest.mark.parametrize("what,how,key,named", REFUSALS, ids=[r[0] for r in REFUSALS])
def test_bad_events_refused_in_one_line(mj, tmp_path, capsys, what, how, key, named):
    push = {"robot": 0, "at": 1.0, "duration": 0.5, "force": [1.0, 0.0]}
    load_ = {"robot": 0, "at": 1.0, "mass": 0.5}
    event = push if key == "disturbances" else load_
    if how == "ideal":
        mj["plant"], mj["robots"]["torque_limit"] = "ideal", None
        mj.pop("physics_dt")
    elif how == "robot":
        event["robot"] = 4
    elif how == "late":
        event["at"] = 3.0
    elif how == "force":
        event["force"] = [1.0, 0.0, 0.0]
    elif how == "light":
        event["mass"] = -4.5  # robot 0 draws 4.55 kg; wheels and casters hold 0.4
    elif how == "zero":
        event["duration"] = 0.0
    mj[key] = [event]
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(mj))
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f": {named}" in err and "allowed" in err, err
    assert not (tmp_path / "out").exists()
