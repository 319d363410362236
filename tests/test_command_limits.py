"""controller.command_limits (beyond the paper): nu_d stays within its bounds, its exact
derivative survives the limit, nothing changes below the knee, and the paper's gains
converge in MuJoCo at a 0.5 N m torque limit, where the plain law does not."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from coopmj.control import Circle, ControllerCfg, make_graph
from coopmj.control.config import CommandLimitsCfg
from coopmj.kernels.records import KNEE
from coopmj.scenario import ScenarioError, build, load_scenario
from coopmj.sim.runner import simulate

from .motion import arc, random_state
from .oracle import controller_class, soft_limit

CIRCLE = Path(__file__).resolve().parents[1] / "scenarios" / "mujoco_circle.yaml"
M = 5
TRAJ = Circle(4.0, 0.25)  # the main job's reference: 1 m/s, 0.25 rad/s
LIMITS = CommandLimitsCfg(speed=1.5, rate=1.0)
PAPER_GAINS = ["graph.weight=1", "controller.mu=1", "controller.K=[20,2]"]


def _controller(limits, compiled):
    ang = 2 * np.pi * np.arange(M) / M
    offsets = np.column_stack([np.cos(ang), np.sin(ang)])
    cfg = ControllerCfg(mu=1.0, K=[20.0, 2.0], Gamma=[5.0, 0.5], command_limits=limits)
    return controller_class(compiled)(cfg, make_graph("ring", M), offsets, 0.05, 0.16, TRAJ)


def test_soft_limit_is_identity_below_knee_bounded_and_c1_with_exact_complex_step():
    L = 1.5
    x = np.linspace(-20, 20, 40001)
    y = soft_limit(x, L)
    inside = np.abs(x) <= KNEE * L
    np.testing.assert_array_equal(y[inside], x[inside])
    assert np.all(np.abs(y) <= L) and np.all(np.diff(y) >= 0) and np.all(soft_limit(-x, L) == -y)
    assert np.all(np.diff(y[np.abs(x) < 2 * L]) > 0)  # strictly increasing where it matters
    # The complex step on either side of the knee gives sat'(x) to rounding, continuous
    # through the knee (C1): compare with a central difference.
    h = 1e-30
    for x0 in (0.3, KNEE * L - 1e-9, KNEE * L + 1e-9, 1.3, 3.0, -1.3):
        d = soft_limit(np.array([x0 + 1j * h]), L).imag[0] / h
        fd = (soft_limit(np.array([x0 + 1e-7]), L) - soft_limit(np.array([x0 - 1e-7]), L))[0] / 2e-7
        assert d == pytest.approx(fd, rel=1e-6, abs=1e-9), x0
    assert soft_limit(np.array([KNEE * L + 1e-9 + 1j * h]), L).imag[0] / h == pytest.approx(1.0)


@pytest.mark.parametrize("compiled", [False, True], ids=["numpy", "compiled"])
def test_nu_d_stays_within_limits_far_from_the_formation(compiled):
    rng = np.random.default_rng(4)
    plain, limited = _controller(None, compiled), _controller(LIMITS, compiled)
    a_hat = np.tile([1.0, 0.01], (M, 1))
    beyond = 0
    for _ in range(20):
        t = rng.uniform(0, 30)
        pose, nu = random_state(_controller(None, False), rng, t, spread=3.0)
        free = plain.evaluate(t, pose, nu, a_hat).nu_d
        bounded = limited.evaluate(t, pose, nu, a_hat).nu_d
        beyond += np.sum(np.abs(free) > [LIMITS.speed, LIMITS.rate])
        assert np.all(np.abs(bounded) <= [LIMITS.speed, LIMITS.rate])
    assert beyond > 20  # the unlimited law asks for more, often


@pytest.mark.parametrize("compiled", [False, True], ids=["numpy", "compiled"])
def test_law_unchanged_where_nu_d_is_inside_the_knee(compiled):
    """Robot by robot: where the plain nu_d is inside the knee every output is bit-identical;
    where it is beyond, nu_d and the torques differ."""
    rng = np.random.default_rng(5)
    plain, limited = _controller(None, compiled), _controller(LIMITS, compiled)
    a_hat = np.tile([1.0, 0.01], (M, 1))
    knee = KNEE * np.array([LIMITS.speed, LIMITS.rate])
    seen_inside = seen_beyond = 0
    for _ in range(20):
        t = rng.uniform(0, 30)
        pose, nu = random_state(_controller(None, False), rng, t, spread=0.6)
        a = plain.evaluate(t, pose, nu, a_hat)
        b = limited.evaluate(t, pose, nu, a_hat)
        inside = np.all(np.abs(a.nu_d) <= knee, axis=1)
        np.testing.assert_array_equal(b.values[inside], a.values[inside])
        assert np.all(np.any(b.nu_d[~inside] != a.nu_d[~inside], axis=1))
        assert np.all(np.any(b.tau[~inside] != a.tau[~inside], axis=1))
        seen_inside += inside.sum()
        seen_beyond += (~inside).sum()
    assert seen_inside > 10 and seen_beyond > 10


@pytest.mark.parametrize("compiled", [False, True], ids=["numpy", "compiled"])
def test_limited_nu_d_dot_matches_finite_difference(compiled):
    """nu_d' (complex step through the limit) against a central difference of nu_d along
    the motion of all robots and of the reference, with the limit acting on some robots."""
    rng = np.random.default_rng(6)
    ctrl = _controller(LIMITS, compiled)
    a_hat = np.tile([1.0, 0.01], (M, 1))
    knee = KNEE * np.array([LIMITS.speed, LIMITS.rate])
    active = 0
    for _ in range(10):
        t = rng.uniform(0, 30)
        pose, nu = random_state(_controller(None, False), rng, t, spread=1.5)
        out = ctrl.evaluate(t, pose, nu, a_hat)
        h = 1e-5
        plus = ctrl.evaluate(t + h, arc(pose, nu, h), nu, a_hat)
        minus = ctrl.evaluate(t - h, arc(pose, nu, -h), nu, a_hat)
        np.testing.assert_allclose(
            out.nu_d_dot,
            (plus.nu_d - minus.nu_d) / (2 * h),
            atol=1e-5 * (1 + np.abs(out.nu_d_dot).max()),
        )
        active += np.sum(np.abs(out.nu_d) > knee)
        assert np.all(np.abs(out.nu_d) <= [LIMITS.speed, LIMITS.rate])
    assert active >= 5


def test_validate_refuses_limits_the_reference_itself_crosses():
    with pytest.raises(ScenarioError, match=r"command_limits\.speed.*reaches 1 m/s"):
        load_scenario(CIRCLE, ["controller.command_limits={speed: 1.2, rate: 1}"])
    with pytest.raises(ScenarioError, match=r"command_limits\.rate.*reaches 0\.25 rad/s"):
        load_scenario(CIRCLE, ["controller.command_limits={speed: 2, rate: 0.3}"])
    with pytest.raises(ScenarioError, match=r"command_limits\.speed: got 0; allowed: > 0"):
        load_scenario(CIRCLE, ["controller.command_limits={speed: 0, rate: 1}"])
    with pytest.raises(ScenarioError, match=r"command_limits\.rate: required key missing"):
        load_scenario(CIRCLE, ["controller.command_limits={speed: 2}"])
    ok = load_scenario(CIRCLE, ["controller.command_limits={speed: 1.5, rate: 1}"])
    assert ok.controller.command_limits == LIMITS
    assert load_scenario(CIRCLE).controller.command_limits is None


def _paper_gains_run(limits: bool):
    overrides = [*PAPER_GAINS, "duration=30", "expect=null"]
    if limits:
        # (1.5 m/s, 1.0 rad/s) converged with MuJoCo's default wheel contacts, but with the
        # stiffer wheel_contact class it goes unstable at 19 s (README, "Beyond the paper").
        overrides.append("controller.command_limits={speed: 1.25, rate: 0.5}")
    return simulate(build(load_scenario(CIRCLE, overrides)), progress=False)


def test_paper_gains_converge_in_mujoco_with_limits_and_not_without():
    """The issue's target, shortened to 30 s: b = mu = 1, K = (20, 2), 0.5 N m per wheel,
    0.5 m / 0.3 rad offsets. With limits (1.25 m/s, 0.5 rad/s) the formation error falls
    from 0.68 m to a few cm and keeps falling (0.25 m at 10 s, 6.6 cm at 30 s, 8 mm at
    60 s); the plain law's grows to kilometres, with the torques at the limit all the time."""
    limited = _paper_gains_run(True)
    ts = limited.timeseries
    assert limited.metrics["completed"] and not limited.metrics["diverged"]
    at = [ts.formation_error[np.searchsorted(ts.time, T)] for T in (10.0, 20.0)]
    assert ts.formation_error[-1] < 0.1 and ts.formation_error[-1] < at[1] < at[0]
    # The first second's transient (the wheels slip while the torques are at the limit)
    # peaks at 0.76 m at t = 0.86 s; nothing grows after it (0.44 m at 3 s).
    assert np.max(ts.formation_error) < 2.0 and np.max(ts.formation_error[ts.time > 3]) < 0.5
    plain = _paper_gains_run(False)
    assert plain.metrics["diverged"] or np.max(plain.timeseries.formation_error) > 10.0


def test_option_off_is_the_default_and_packs_as_infinite():
    cfg = ControllerCfg()
    assert cfg.command_limits is None
    ctrl = _controller(None, True)
    law = ctrl.law
    assert law is not None and np.isinf(law.speed_limit) and np.isinf(law.rate_limit)
    limited = _controller(dataclasses.replace(LIMITS), True).law
    assert limited is not None
    assert (limited.speed_limit, limited.rate_limit) == (LIMITS.speed, LIMITS.rate)
