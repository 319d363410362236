"""The control laws against the paper: exact eta', error dynamics (11), Lyapunov decrease,
the Lemma 3 erratum, bounded estimates."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from coopmj.control import Circle, ControllerCfg, Figure8, make_graph
from coopmj.control.chained import body_to_chained_inputs, to_chained
from coopmj.control.config import CreepAdaptationCfg
from coopmj.scenario import build, load_scenario
from coopmj.sim.runner import simulate

from .motion import arc, random_state
from .oracle import controller_class, received, z_dynamics

M = 5


def _controller(traj, law="corrected", k3=1.0, mu=1.0, topology="ring", creep=None, compiled=True):
    graph = make_graph(topology, M)
    ang = 2 * np.pi * np.arange(M) / M
    offsets = np.column_stack([np.cos(ang), np.sin(ang)])
    params = ControllerCfg(
        law=law, k=k3, mu=[mu] * M, K=[20.0, 2.0], Gamma=[5.0, 0.5], creep_adaptation=creep
    )
    return controller_class(compiled)(params, graph, offsets, 0.05, 0.16, traj)


@pytest.mark.parametrize(
    "traj",
    [Circle(40.0, 2.0), Circle(4.0, 0.25, (1.0, -2.0)), Figure8(4.0, 0.3)],
    ids=["paper-circle", "offset-circle", "figure8"],
)
@pytest.mark.parametrize("law", ["paper", "corrected"])
def test_exact_eta_dot_matches_finite_difference(traj, law):
    """eta' and nu_d' (complex step, from the robots' and neighbours' velocities) against a
    central difference of eta along the motion of all robots and of the reference."""
    ctrl = _controller(traj, law)
    rng = np.random.default_rng(1)
    a_hat = np.tile([1.0, 0.01], (M, 1))
    for _ in range(5):
        t = rng.uniform(0, 10)
        pose, nu = random_state(ctrl, rng, t)
        out = ctrl.evaluate(t, pose, nu, a_hat)
        h = 1e-5
        plus = ctrl.evaluate(t + h, arc(pose, nu, h), nu, a_hat)
        minus = ctrl.evaluate(t - h, arc(pose, nu, -h), nu, a_hat)
        scale = 1 + np.abs(out.eta_dot).max()
        np.testing.assert_allclose(out.eta_dot, (plus.eta - minus.eta) / (2 * h), atol=1e-5 * scale)
        np.testing.assert_allclose(
            out.nu_d_dot,
            (plus.nu_d - minus.nu_d) / (2 * h),
            atol=1e-5 * (1 + np.abs(out.nu_d_dot).max()),
        )


@pytest.mark.parametrize("compiled", [True, False], ids=["compiled", "numpy"])
@pytest.mark.parametrize(
    "traj", [Circle(4.0, 0.25, (1.0, -2.0)), Figure8(4.0, 0.3)], ids=["offset-circle", "figure8"]
)
def test_exact_eta_dot_with_the_creep_estimate_matches_finite_difference(traj, compiled):
    """With creep adaptation (docs/creep.md) theta_hat enters z2 and theta_hat' enters eta2,
    so z', eta' and nu_d' carry theta_hat' and theta_hat'' (complex step on the lifted
    estimate): against central differences along the motion, with theta_hat moved on from
    a commit at t by its rate there (the controller's Euler step: exact to first order,
    which is what a central difference needs)."""
    ctrl = _controller(traj, creep=CreepAdaptationCfg(gain=2.0, limit=1.0), compiled=compiled)
    assert (ctrl.law is not None) == compiled
    rng = np.random.default_rng(4)
    a_hat = np.tile([1.0, 0.01], (M, 1))
    for _ in range(5):
        t = rng.uniform(0, 10)
        pose, nu = random_state(ctrl, rng, t)
        ctrl._creep_state = (rng.uniform(-0.05, 0.05, M), np.zeros(M), t)
        out = ctrl.evaluate(t, pose, nu, a_hat)
        ctrl.commit(t, out)  # theta_hat(t + s) = theta_hat(t) + s theta_hat'(t)
        assert np.abs(ctrl._creep_state[1]).min() > 1e-4  # the estimate moves
        h = 1e-5
        plus = ctrl.evaluate(t + h, arc(pose, nu, h), nu, a_hat)
        minus = ctrl.evaluate(t - h, arc(pose, nu, -h), nu, a_hat)
        for name in ("z", "eta", "nu_d"):
            exact = getattr(out, f"{name}_dot")
            diff = (getattr(plus, name) - getattr(minus, name)) / (2 * h)
            scale = 1 + np.abs(exact).max()
            np.testing.assert_allclose(exact, diff, atol=1e-5 * scale, err_msg=name)


@pytest.mark.parametrize("law", ["paper", "corrected"])
def test_error_dynamics_match_eq_11(law):
    """The exact z' of the errors (9)-(10) equals the right-hand side of (11) for any inputs
    u, and with u = eta it takes the closed-loop form of the proof of Lemma 3."""
    traj = Figure8(4.0, 0.3)
    ctrl = _controller(traj, law)
    rng = np.random.default_rng(2)
    a_hat = np.zeros((M, 2))
    for _ in range(5):
        t = rng.uniform(0, 20)
        pose, nu = random_state(ctrl, rng, t)
        jet = traj.jet(t)
        out = ctrl.evaluate(t, pose, nu, a_hat)
        q = to_chained(pose, ctrl.offsets)
        u = body_to_chained_inputs(q, nu)
        rhs = z_dynamics(q, out.z, u, 1.0, jet.w1, jet.w1_dot, jet.w2)
        np.testing.assert_allclose(out.z_dot, rhs, rtol=1e-9, atol=1e-9)
        # Closed loop: drive exactly at nu_d, so u = eta.
        closed = ctrl.evaluate(t, pose, out.nu_d, a_hat)
        s = np.column_stack([closed.z[:, 0] + closed.delta, closed.z[:, 1]])
        damped = ctrl.graph.disagreement(s) + ctrl.mu[:, None] * s
        np.testing.assert_allclose(closed.z_dot[:, 0], -damped[:, 0], atol=1e-9)
        expected_z2 = -damped[:, 1] + jet.w1 * (closed.eta[:, 0] - jet.w1) * q[:, 1] * 1.0
        if law == "corrected":
            expected_z2 -= jet.w1 * closed.z[:, 2]
        np.testing.assert_allclose(closed.z_dot[:, 1], expected_z2, atol=1e-9)


def _kinematic_V(ctrl, pose0, T=2.0):
    """V = 1/2 sum |z|^2 along the kinematic closed loop (perfect velocity tracking)."""

    def rhs(t, y):
        pose = y.reshape(M, 3)
        nu = ctrl.evaluate(t, pose, np.zeros((M, 2)), np.zeros((M, 2))).nu_d
        th = pose[:, 2]
        return np.column_stack([nu[:, 0] * np.cos(th), nu[:, 0] * np.sin(th), nu[:, 1]]).ravel()

    ts = np.linspace(0, T, 201)
    sol = solve_ivp(rhs, (0, T), pose0.ravel(), method="DOP853", rtol=1e-11, atol=1e-12, t_eval=ts)
    return np.array(
        [
            0.5
            * np.sum(
                ctrl.evaluate(t, sol.y[:, k].reshape(M, 3), np.zeros((M, 2)), np.zeros((M, 2))).z
                ** 2
            )
            for k, t in enumerate(ts)
        ]
    )


def test_lemma3_erratum_paper_law_lets_V_rise_corrected_does_not():
    """With k3 = 0.2, mu = 0.5 on a ring, lambda_min(L + diag mu) = 0.5 < 1/(4 k3) = 1.25:
    law (14) as printed lets V rise; the corrected law keeps V' <= 0 from the same starts."""
    traj = Circle(4.0, 1.0)
    paper = _controller(traj, "paper", k3=0.2, mu=0.5)
    corrected = _controller(traj, "corrected", k3=0.2, mu=0.5)
    assert paper.graph.damped_min_eigenvalue(paper.mu) < 1 / (4 * 0.2)
    rises = []
    ref = traj.jet(0.0)
    for seed in range(6):
        # Position errors only: the cross term w1 z2 z3 is then not masked by z1.
        pose0 = np.column_stack(
            [
                ref.pose[0] + paper.offsets[:, 0],
                ref.pose[1] + paper.offsets[:, 1],
                np.full(M, ref.pose[2]),
            ]
        )
        pose0[:, :2] += np.random.default_rng(seed).uniform(-0.5, 0.5, (M, 2))
        v_paper = _kinematic_V(paper, pose0)
        v_corr = _kinematic_V(corrected, pose0)
        assert np.all(np.diff(v_corr) <= 1e-10 * v_corr[0]), "corrected law: V rose"
        rises.append(np.max(v_paper / np.minimum.accumulate(v_paper)) - 1)
    assert max(rises) > 0.05, f"paper law: V never rose by 5 % (rises {rises})"


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_full_lyapunov_decreases_and_estimates_stay_bounded(small, seed):
    """Along law (18)-(19) with the corrected (13)-(14) on the ideal plant, the V of the proof
    of Theorem 1 never increases, so each estimate error obeys |a_tilde_i| <= sqrt(2 Gamma_i V(0))."""
    small["seed"] = seed
    setup = build(load_scenario(small))
    result = simulate(setup, progress=False)
    a = result.timeseries
    V = a.lyapunov
    assert result.diverged is None
    assert np.all(np.diff(V) <= 1e-7 * V[0]), f"V rose by {np.diff(V).max():.3g}"
    assert V[-1] < V[0]
    a_tilde = a.params_true - a.estimates
    bound = np.sqrt(2 * np.asarray(setup.controller.Gamma) * V[0])
    assert np.all(np.abs(a_tilde) <= bound + 1e-9)
    assert result.metrics["formation_error_final"] < result.metrics["formation_error_initial"]


def test_delayed_run_converges(small):
    """Theorem 2: constant per-sender delays, formation and centroid still converge."""
    small.update(duration=16.0)
    small["graph"]["delays"] = [0.05, 0.1, 0.15, 0.2]
    result = simulate(build(load_scenario(small)), progress=False)
    m = result.metrics
    assert result.diverged is None
    # 0.58 m -> 9.2 mm measured (the same as without delays at this horizon).
    assert m["formation_error_final"] < 0.03 * m["formation_error_initial"]
    assert m["centroid_error_final"] < 1e-2


def test_delays_change_the_run(small):
    """The delayed law really uses old values: same start, different trajectory."""
    no_delay = simulate(build(load_scenario(small)), progress=False).timeseries.pose
    small["graph"]["delays"] = 0.2
    delayed = simulate(build(load_scenario(small)), progress=False).timeseries.pose
    assert np.abs(no_delay - delayed).max() > 1e-3


def test_same_seed_same_metrics(small):
    first = simulate(build(load_scenario(small)), progress=False).metrics
    second = simulate(build(load_scenario(small)), progress=False).metrics
    for key in (
        "formation_error_final",
        "centroid_error_final",
        "heading_error_final",
        "lyapunov_final",
    ):
        assert first[key] == second[key]
    assert first["per_robot"] == second["per_robot"]
    small["seed"] = 5
    other = simulate(build(load_scenario(small)), progress=False).metrics
    assert other["per_robot"]["mass_true"] != first["per_robot"]["mass_true"]


def test_history_delivers_delayed_values_and_rates():
    """Broadcasts arrive delta_i late, with their rates; before t = delta_i the earliest."""
    from coopmj.control.delay import MessageHistory

    h = 1e-30
    delays = np.array([0.0, 0.05, 0.3])
    hist = MessageHistory(delays, h, capacity=8)  # small capacity exercises compaction

    def signal(t):  # a cubic, which the Hermite interpolant reproduces exactly
        x = np.array([t**3 - t, 2 * t**2]) * np.ones((3, 1))
        dx = np.array([3 * t**2 - 1, 4 * t]) * np.ones((3, 1))
        return x + 1j * h * dx

    for t in np.arange(0, 1.0001, 0.02):
        hist.push(t, signal(t))
    t_now = 1.013
    got = received(hist, t_now, signal(t_now))
    for i, d in enumerate(delays):
        want = signal(t_now - d)[i]
        np.testing.assert_allclose(got[i].real, want.real, atol=1e-12)
        np.testing.assert_allclose(got[i].imag / h, want.imag / h, atol=1e-10)
    early = MessageHistory(delays, h)
    early.push(0.0, signal(0.0))
    early.push(0.02, signal(0.02))
    np.testing.assert_allclose(received(early, 0.04, signal(0.04))[2], signal(0.0)[2])


def test_history_of_solver_steps_reproduces_degree_seven():
    """Fed three samples per solver step (the ideal plant's), the history interpolates each
    step with one degree-7 polynomial: a degree-7 signal comes back exactly, value and rate,
    anywhere inside the stored steps and after compaction; a cubic between samples would
    miss it."""
    from coopmj.control.delay import MessageHistory

    h = 1e-30
    poly = np.polynomial.Polynomial([0.3, -1.0, 2.0, 0.5, -0.7, 0.2, 1.1, -0.4])
    rate = poly.deriv()

    def signal(t):
        return np.full((3, 2), poly(t) + 1j * h * rate(t))

    delays = np.array([0.0, 0.5, 3.0])
    steps, cubic = MessageHistory(delays, h, capacity=16, step_nodes=3), MessageHistory(delays, h)
    t = 0.0
    steps.push(t, signal(t))
    cubic.push(t, signal(t))
    for step in np.tile([0.13, 0.21, 0.08], 30):
        steps.make_room(t)
        for k in (1, 2, 3):
            steps.push(t + step * k / 3, signal(t + step * k / 3))
        cubic.push(t + step, signal(t + step))
        t += step
    for d in (0.017, 0.561, 2.999):  # queries t - d - delta_i inside the stored steps
        got = received(steps, t - d, signal(t - d))
        miss = received(cubic, t - d, signal(t - d))
        for i, delay in enumerate(delays):
            want = signal(t - d - delay)[i, 0]
            np.testing.assert_allclose(got[i].real, want.real, rtol=1e-12)
            np.testing.assert_allclose(got[i].imag / h, want.imag / h, rtol=1e-10)
            assert abs(miss[i, 0].real - want.real) > 1e-10 * abs(want.real)
