"""Beyond the paper: the motors' speed limit (``robots.no_load_speed``), a DC motor's
torque-speed line under a bounded drive voltage (docs/motor_speed_limit.md)."""

import mujoco
import numpy as np
import pytest

from coopmj.kernels.mujoco_loop import (
    ADR_CTRL,
    ADR_WHEEL_QVEL,
    SATURATED,
    STATE_WIDTH,
    TORQUE,
    hold,
)
from coopmj.plants.mujoco_plant import MujocoPlant
from coopmj.scenario import ScenarioError, build, load_scenario
from coopmj.sim.loop import build_controller
from coopmj.sim.runner import simulate


def _hold(tau, limit, back_emf, omega):
    m = len(tau)
    adr = np.zeros((m, 6), np.int64)
    adr[:, ADR_WHEEL_QVEL : ADR_WHEEL_QVEL + 2] = np.arange(2 * m).reshape(m, 2)
    adr[:, ADR_CTRL : ADR_CTRL + 2] = np.arange(2 * m).reshape(m, 2)[:, ::-1]
    ctrl, state = np.full(2 * m, np.nan), np.zeros((m, STATE_WIDTH))
    assert hold(tau, limit, back_emf, adr, omega.reshape(-1).copy(), ctrl, state)
    return ctrl[adr[:, ADR_CTRL : ADR_CTRL + 2]], state


def test_drive_adds_the_back_emf_and_clips_the_voltage():
    """Wheel at 30 rad/s of a 0.5 N m / 60 rad/s motor (k = 1/120 N m s): the drive
    delivers a torque in [-0.75, 0.25] N m, so 0.2 passes, 0.3 is cut to 0.25 and -0.7
    passes; at rest +-0.5 bound as before."""
    tau = np.array([[0.2, 0.3], [-0.7, -0.6], [0.45, -0.55]])
    omega = np.array([[30.0, 30.0], [30.0, 0.0], [0.0, 0.0]])
    ctrl, state = _hold(tau, 0.5, 0.5 / 60.0, omega)
    emf = omega / 120.0
    np.testing.assert_allclose(ctrl, [[0.45, 0.5], [-0.45, -0.5], [0.45, -0.5]])
    np.testing.assert_allclose(state[:, TORQUE : TORQUE + 2], ctrl - emf)
    np.testing.assert_array_equal(state[:, SATURATED : SATURATED + 2], [[0, 1], [0, 1], [0, 1]])


def test_without_a_speed_limit_the_drive_only_clips():
    tau = np.array([[0.2, 0.7], [-0.7, -0.5]])
    ctrl, state = _hold(tau, 0.5, 0.0, np.full((2, 2), 1e3))
    np.testing.assert_array_equal(ctrl, np.clip(tau, -0.5, 0.5))
    np.testing.assert_array_equal(state[:, TORQUE : TORQUE + 2], ctrl)


def test_mujoco_motor_loses_torque_with_wheel_speed(mj):
    """The compiled motor is MuJoCo's affine actuator ctrl - k omega: at the no-load speed
    a full command gives no torque; without the option it is the plain motor."""
    mj["robots"]["no_load_speed"] = 40.0
    for speed_limit in (True, False):
        if not speed_limit:
            mj["robots"]["no_load_speed"] = None
        setup = build(load_scenario(mj))
        plant = MujocoPlant(setup.plant, setup.initial, build_controller(setup))
        model, data, index = plant.physics_view()
        wheels = index.wheel_qvel_adr.reshape(-1)
        data.ctrl[:] = 0.5
        data.qvel[wheels] = np.linspace(0.0, 40.0, wheels.size)
        mujoco.mj_forward(model, data)
        force = data.actuator_force[index.actuator_id.reshape(-1)]
        expected = 0.5 - (0.5 / 40.0) * data.qvel[wheels] if speed_limit else np.full(8, 0.5)
        np.testing.assert_allclose(force, expected, atol=1e-12)


def test_speed_limit_stops_wheels_spinning_up(mj):
    """1 kg robots on 1 N m motors (twice their traction) from 1.5 m offsets at the paper's
    gains: with unlimited motors the wheels slip at 210 m/s within 3 s; with a 60 rad/s
    no-load speed (3 m/s at the tyre) the slip stays under 6 m/s."""
    mj["robots"].update(
        torque_limit=1.0,
        mass={"nominal": 1.0, "spread": 0.0},
        inertia={"nominal": 0.03, "spread": 0.0},
    )
    mj["robots"]["initial"]["position_spread"] = 1.5
    mj["controller"].update(K=[20.0, 2.0], mu=1.0)
    mj["graph"]["weight"] = 1.0
    peaks = []
    for no_load_speed in (None, 60.0):
        mj["robots"]["no_load_speed"] = no_load_speed
        result = simulate(build(load_scenario(mj)), progress=False)
        assert result.diverged is None
        peaks.append(result.metrics["wheel_slip_peak"])
    assert peaks[0] > 50.0 and peaks[1] < 6.0, peaks


@pytest.mark.parametrize("change", ["no_limit", "ideal"])
def test_speed_limit_needs_the_mujoco_motors_torque_limit(mj, change):
    mj["robots"]["no_load_speed"] = 60.0
    if change == "no_limit":
        mj["robots"]["torque_limit"] = None
    else:
        mj.update(plant="ideal")
        mj["robots"]["torque_limit"] = None
    with pytest.raises(ScenarioError, match="robots.no_load_speed"):
        build(load_scenario(mj))
