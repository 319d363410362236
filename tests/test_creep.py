"""Beyond the paper: creep adaptation (``controller.creep_adaptation``, docs/creep.md).

The kinematic tests drive unicycles that track nu_d exactly but drift sideways at a known
constant v_y = -w1 theta (the creep model of docs/creep.md): the laws'
own layer, without MuJoCo, so the true theta is known and V can be checked. The MuJoCo
test measures what the option is for, the centroid bias of the main job."""

import numpy as np
import pytest

from coopmj.control.lyapunov import lyapunov_kinematic
from coopmj.scenario import build, load_scenario
from coopmj.sim.loop import build_controller, make_plant
from coopmj.sim.runner import simulate

from .conftest import SCENARIOS
from .oracle import OracleController

THETA = 0.02
"""True creep per unit turn rate [m]: 5 mm/s of sideways drift at w1 = 0.25 rad/s, ten
times MuJoCo's, so that the bias it leaves stands out of the transient."""
CREEP = {"gain": 1.0, "limit": 0.05}


def _arc(pose, nu, v_y, dt):
    """Poses after dt at constant body velocity (v, v_y, omega): the exact arc. (An Euler
    step would spiral outward at v omega dt / 2, a creep of its own that theta_hat learns.)"""
    v, w = nu[:, 0], nu[:, 1]
    th0 = pose[:, 2]
    th1 = th0 + w * dt
    small = np.abs(w * dt) < 1e-9
    ws = np.where(small, 1.0, w)
    sin_int = np.where(small, np.sin(th0) * dt, (np.cos(th0) - np.cos(th1)) / ws)  # int sin
    cos_int = np.where(small, np.cos(th0) * dt, (np.sin(th1) - np.sin(th0)) / ws)  # int cos
    dx = v * cos_int - v_y * sin_int
    dy = v * sin_int + v_y * cos_int
    return np.column_stack([pose[:, 0] + dx, pose[:, 1] + dy, th1])


def _drift(creep, duration=120.0, dt=0.01):
    """Unicycles with nu = nu_d (held over each control period) and a lateral drift
    v_y = -w1 THETA, moved along exact arcs (the controller commits every period, as the
    MuJoCo plant does). Returns times, the tracking errors z (n, m, 3) and the estimates
    theta_hat (n, m)."""
    overrides = [f"duration={duration}", f"controller.creep_adaptation={creep or 'null'}"]
    setup = build(load_scenario(SCENARIOS / "mujoco_circle.yaml", overrides=overrides))
    ctrl = OracleController.of(build_controller(setup))
    pose, nu, a_hat = (
        x.copy() for x in (setup.initial.pose, setup.initial.nu, setup.initial.a_hat)
    )
    times, zs, thetas = [], [], []
    for k in range(round(duration / dt) + 1):
        t = k * dt
        out = ctrl.evaluate(t, pose, nu, a_hat)
        ctrl.commit(t, out)
        times.append(t)
        zs.append(out.z.copy())
        thetas.append(ctrl.creep_estimate(t).copy())
        nu = out.nu_d.copy()
        pose = _arc(pose, nu, -setup.trajectory.jet(t).w1 * THETA, dt)
    return np.array(times), np.array(zs), np.array(thetas)


def _lyapunov(z, theta_hat, gain):
    """V of Lemma 3 (1/2 |z|^2, summed over robots) plus theta_tilde^2 / (2 gamma_c)."""
    v = lyapunov_kinematic(z).sum(axis=-1)
    return v if gain is None else v + ((THETA - theta_hat) ** 2).sum(axis=-1) / (2 * gain)


@pytest.fixture(scope="module")
def plain():
    return _drift(None)


@pytest.fixture(scope="module")
def adaptive():
    return _drift(CREEP)


def test_the_papers_law_keeps_a_steady_offset_under_creep(plain):
    """What the option is for: (13)-(14) settles with z3 and z1 off zero under a constant
    drift (no integral action), though it converges without it."""
    t, z, theta_hat = plain
    tail = t >= 100.0
    assert np.abs(z[tail, :, 2]).min() > 0.01, "z3 stays off zero on every robot"
    assert np.abs(z[tail]).max() < 0.05  # bounded, not diverging
    # and V of Lemma 3 is no longer a Lyapunov function: the drift makes it rise
    v = _lyapunov(z, theta_hat, None)[::100]
    assert np.diff(v).max() > 1e-5 * v[0]


def test_creep_adaptation_removes_the_offset_and_learns_theta(plain, adaptive):
    t, z, theta_hat = adaptive
    tail = t >= 100.0
    assert np.abs(z[tail]).max() < 0.1 * np.abs(plain[1][tail]).max(), "the offset goes"
    assert np.abs(theta_hat[-1] - THETA).max() < 0.02 * THETA, theta_hat[-1]


def test_lyapunov_with_the_creep_estimate_does_not_increase(adaptive):
    """V + sum theta_tilde^2 / (2 gamma_c) is nonincreasing (docs/math.md section 12), up
    to the hold of nu_d over each period and the explicit Euler step of theta_hat: sampled
    each second, no rise above 1e-6 of V(0) (the paper's law under the same drift rises
    by 1.5e-4 of it)."""
    t, z, theta_hat = adaptive
    v = _lyapunov(z, theta_hat, CREEP["gain"])[:: round(1.0 / (t[1] - t[0]))]
    assert v[-1] < 0.01 * v[0]
    assert np.diff(v).max() <= 1e-6 * v[0], np.diff(v).max()


def test_the_creep_estimate_stays_within_its_limit():
    _, _, theta_hat = _drift({"gain": 1.0, "limit": 0.005}, duration=30.0)
    assert np.abs(theta_hat).max() <= 0.005
    assert np.abs(theta_hat).max() == pytest.approx(0.005), "the limit is reached, and holds"


@pytest.mark.slow
def test_mujoco_main_job_needs_the_creep_estimate_for_its_centroid():
    """The main job run to 120 s (so that the law's own transient has died: on the ideal
    plant 0.03 mm of centroid error over 110-120 s) keeps a 6.2 mm centroid bias in MuJoCo
    from the wheels' creep; mujoco_circle_creep.yaml, the same with the estimate, passes
    its 5 mm bound (test_shipped_scenarios)."""
    setup = build(load_scenario(SCENARIOS / "mujoco_circle.yaml", overrides=["duration=120"]))
    ts = simulate(setup, progress=False).timeseries
    tail = ts.time >= 110.0
    assert ts.centroid_error[tail].max() > 0.005
    assert ts.formation_error[tail].max() < 0.01


def test_a_halted_robot_stops_adapting_its_creep_estimate():
    """As with a_hat (docs/network.md): from its fault on, a stopped robot's theta_hat
    stays where it was, while the others' keep moving."""
    overrides = [
        "duration=3",
        "controller.creep_adaptation={gain: 1.0, limit: 1.0}",  # no robot at its limit
        "faults=[{robot: 1, at: 1.0, kind: stop_moving}]",
    ]
    setup = build(load_scenario(SCENARIOS / "mujoco_dropout.yaml", overrides=overrides))
    ts = simulate(setup, progress=False).timeseries
    after = ts.time >= 1.05
    theta = ts.creep_estimate[after]
    assert np.ptp(theta[:, 1]) == 0.0
    assert np.ptp(theta[:, [0, 2, 3, 4]], axis=0).min() > 0.0


def _creep_runs(path, overrides):
    """The same MuJoCo run with the compiled law (the plant's fastest path for the
    scenario) and with the numpy law (the step-by-step path), as time series."""
    setup = build(load_scenario(path, overrides=overrides))
    runs = []
    for compiled in (True, False):
        ctrl = build_controller(setup)
        plant = make_plant(setup, ctrl if compiled else OracleController.of(ctrl))
        runs.append((plant, simulate(setup, plant=plant, progress=False).timeseries))
    return runs


def test_creep_scenarios_run_in_the_compiled_block_loop_as_the_numpy_law_does():
    """mujoco_circle_creep.yaml runs through run_periods (theta_hat integrated in the loop's
    state buffer, sampled from it) and gives the numpy law's closed loop to rounding."""
    (fast, a), (slow, b) = _creep_runs(SCENARIOS / "mujoco_circle_creep.yaml", ["duration=10"])
    assert fast.fused and fast.compiled_physics and fast.controller.law is not None
    assert not slow.fused and slow.controller.law is None
    assert np.abs(b.creep_estimate).max() == pytest.approx(0.003)  # the limit is reached
    np.testing.assert_allclose(a.creep_estimate, b.creep_estimate, rtol=0, atol=1e-14)
    np.testing.assert_allclose(a.pose, b.pose, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.torque, b.torque, rtol=0, atol=1e-10)
    np.testing.assert_allclose(a.estimates, b.estimates, rtol=0, atol=1e-12)


def test_compiled_and_numpy_creep_estimates_agree_on_the_network():
    """With a network model the compiled law runs in the plant's blocks (theta_hat in the
    loop's state buffer) and the numpy one period by period (the controller holds
    theta_hat): the same run, a halted robot's estimate frozen in both."""
    overrides = [
        "duration=3",
        "controller.creep_adaptation={gain: 1.0, limit: 1.0}",
        "faults=[{robot: 1, at: 1.0, kind: stop_moving}]",
    ]
    (fast, a), (slow, b) = _creep_runs(SCENARIOS / "mujoco_dropout.yaml", overrides)
    assert fast.controller.law is not None and fast.fused and not slow.fused
    np.testing.assert_allclose(a.creep_estimate, b.creep_estimate, rtol=0, atol=1e-14)
    np.testing.assert_allclose(a.pose, b.pose, rtol=0, atol=1e-12)
    assert np.ptp(a.creep_estimate[a.time >= 1.05, 1]) == 0.0


def test_the_compiled_ideal_plant_refuses_the_creep_estimate():
    """The ideal plant has no creep, and its compiled integrator does not carry theta_hat
    (scenarios refuse the option there; this is the guard for direct use)."""
    from coopmj.plants.dop853 import CompiledDop853

    setup = build(load_scenario(SCENARIOS / "mujoco_circle_creep.yaml"))
    ctrl = build_controller(setup)
    assert ctrl.law is not None
    m = setup.size
    with pytest.raises(ValueError, match="creep_adaptation"):
        CompiledDop853(
            np.zeros(7 * m),
            ctrl,
            np.ones((m, 2)),
            (0.05, 0.16),
            t_bound=1.0,
            rtol=1e-6,
            atol=1e-9,
            max_step=0.1,
        )
