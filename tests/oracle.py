"""An independent implementation of the law in numpy: the test oracle of the kernels.

Every run evaluates the law in :mod:`coopmj.kernels.law` (numba, robot by robot). This is
the same law written a second time, array-wise over robots, from the paper's equations:
(9)-(10) and Delta_j of Lemma 3 (:func:`tracking_errors`, :func:`coupling`), (13)-(14) and
(20)-(21) (:func:`kinematic_law`), (18)-(19) in body velocities (:func:`adaptive_law`), and
the options beyond the paper (command limits, projection, stops at the torque limit, the
creep estimate); and the MuJoCo loop's read-out of wheel slip and floor contacts
(:func:`wheel_slip`, :func:`floor_contacts`, which :mod:`coopmj.kernels.mujoco_loop` computes
robot by robot). No run uses it: the tests compare the kernels against it at random states
(:func:`evaluate`), and :class:`OracleController` runs it in a plant, on the plant's Python
path, for whole-run comparisons.

Every function broadcasts over robots and accepts the complex lift x + i h x' of the
controller (docs/math.md), so derivatives come out exact as in the kernels.
"""

from __future__ import annotations

import copy

import numpy as np

from coopmj.control._arrays import stack_last
from coopmj.control.chained import (
    body_to_chained_inputs,
    chained_rates,
    chained_to_body,
    to_chained,
)
from coopmj.control.config import GainFrame, KinematicLaw
from coopmj.control.controller import _H, ControlOutput, CooperativeController
from coopmj.control.delay import SOLVER_STEP_NODES, MessageHistory
from coopmj.control.network import neighbour_sum
from coopmj.control.wheels import velocity_loop, wheel_torques
from coopmj.kernels.records import KNEE
from coopmj.plants.scene import ROLE_CHASSIS, ROLE_WHEEL

# Kinematic law (n = 3), docs/math.md section 3.


def tracking_errors(
    q: np.ndarray, qd: np.ndarray, w1: np.ndarray, k3: float, theta_hat=0.0
) -> np.ndarray:
    """Tracking errors z_j = q_j - q_d - phi_j, eqs. (9)-(10) with n = 3 (phi_2 = -k3 w1 z3).

    ``theta_hat`` (m,) is the creep estimate of :mod:`.creep` (beyond the paper), which adds
    -theta_hat to phi_2; 0 (the default) is the paper's phi_2."""
    z1 = q[..., 0] - qd[..., 0]
    z3 = q[..., 2] - qd[..., 2]
    z2 = q[..., 1] - qd[..., 1] + k3 * w1 * z3 + theta_hat
    return stack_last(z1, z2, z3)


def coupling(q: np.ndarray, z: np.ndarray, w1: np.ndarray, k3: float) -> np.ndarray:
    """Delta_j = -z2 (d phi_2 / d z3) e_3 + z3 e_3 = (k3 w1 z2 + z3) q2 (Lemma 3, n = 3)."""
    return (k3 * w1 * z[..., 1] + z[..., 2]) * q[..., 1]


def consensus_state(z: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """The pair s_j = (z1_j + Delta_j, z2_j) that robot j sends to its neighbours; it is also
    Lambda_j of Theorem 1."""
    return stack_last(z[..., 0] + delta, z[..., 1])


def kinematic_law(
    z: np.ndarray,
    s: np.ndarray,
    disagreement: np.ndarray,
    mu: np.ndarray,
    k3: float,
    w1,
    w1_dot,
    w2,
    law: KinematicLaw = "corrected",
    theta_hat_dot=0.0,
) -> np.ndarray:
    """Cooperative kinematic law eta_j = (eta1_j, eta2_j): eqs. (13)-(14), or (20)-(21) when
    ``disagreement`` was formed from delayed neighbour values.

    ``disagreement`` is sum_i b_ji (s_j - s_i) (see :meth:`Graph.disagreement`). With
    ``law="corrected"`` eta2 gains the backstepping term -w1 z3 that cancels the cross term
    w1 z2 z3 left in V' (docs/math.md section 3, erratum to Lemma 3); ``law="paper"`` is (14) as
    printed. ``theta_hat_dot`` is the creep estimate's rate (:mod:`.creep`, beyond the paper),
    which eta2 cancels: 0 (the default) is the paper's law.
    """
    z2, z3 = z[..., 1], z[..., 2]
    eta1 = -disagreement[..., 0] - mu * s[..., 0] + w1
    eta2 = (
        -disagreement[..., 1]
        - mu * s[..., 1]
        - k3 * z3 * w1_dot
        - k3 * w1 * (-k3 * w1 * w1 * z3 + w1 * z2)
        + w2
        - theta_hat_dot
    )
    if law == "corrected":
        eta2 = eta2 - w1 * z3
    return stack_last(eta1, eta2)


def z_dynamics(
    q: np.ndarray, z: np.ndarray, u: np.ndarray, k3: float, w1, w1_dot, w2
) -> np.ndarray:
    """Right-hand side of the error dynamics (11) for n = 3, given chained inputs u:

    z1' = u1 - w1
    z2' = u2 - w2 + k3 w1' z3 + k3 w1 (w1 z2 - k3 w1^2 z3) + k3 w1 (u1 - w1) e3
    z3' = -k3 w1^2 z3 + w1 z2 + (u1 - w1) e3,      e3 = q2.
    """
    z2, z3, e3 = z[..., 1], z[..., 2], q[..., 1]
    du1 = u[..., 0] - w1
    dz3 = -k3 * w1 * w1 * z3 + w1 * z2 + du1 * e3
    dz2 = (
        u[..., 1]
        - w2
        + k3 * w1_dot * z3
        + k3 * w1 * (w1 * z2 - k3 * w1 * w1 * z3)
        + k3 * w1 * du1 * e3
    )
    return stack_last(du1, dz2, dz3)


# Adaptive dynamic law (18)-(19) in body velocities, docs/math.md section 4.


def desired_velocity(q: np.ndarray, eta: np.ndarray) -> np.ndarray:
    """nu_d = P(q)^-1 eta: the body velocity that realises the kinematic law (13)-(14)."""
    return chained_to_body(q, eta)


def adaptive_law(
    q: np.ndarray,
    nu: np.ndarray,
    nu_d: np.ndarray,
    nu_d_dot: np.ndarray,
    lam: np.ndarray,
    a_hat: np.ndarray,
    K: np.ndarray,
    Gamma: np.ndarray,
    adapt: bool = True,
    gain_frame: GainFrame = "body",
) -> tuple[np.ndarray, np.ndarray]:
    """Generalised forces F = Bbar tau of control law (18) and the update a_hat' of (19).

    ``lam`` is Lambda_j = (z1_j + Delta_j, z2_j); ``K``, ``Gamma`` are the diagonals (2,) of
    the paper's K_j, Gamma_j; ``a_hat`` (m, 2) = (m_hat, I_hat). Returns (F, a_hat_dot) with
    F = (force along the heading [N], yaw torque [N m]).
    """
    e_nu = nu - nu_d
    if gain_frame == "chained":
        k_e = _pt(q, K * body_to_chained_inputs(q, e_nu))  # P^T K (u - eta), as printed
    else:
        k_e = K * e_nu
    F = -k_e + nu_d_dot * a_hat - _pt(q, lam)
    a_hat_dot = -Gamma * nu_d_dot * e_nu if adapt else np.zeros_like(a_hat)
    return F, a_hat_dot


def project_rate(a_hat: np.ndarray, a_hat_dot: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """(19) projected onto the box ``bounds`` (2, 2) = ((m_lo, m_hi), (I_lo, I_hi)): the
    projection operator of Ioannou & Sun (beyond the paper). A component of ``a_hat_dot``
    is 0 where a_hat is at (or beyond) a bound and the unprojected rate points out of the
    box; elsewhere the rate is unchanged. With diagonal Gamma this is the Gamma^-1-weighted
    orthogonal projection onto the box's tangent cone, so V' <= 0 of Theorem 1 still holds
    while the true parameters lie in the box (docs/robust_adaptation.md). Any estimate
    with a box per last-axis component serves, such as the creep estimate of :mod:`.creep`
    (one row, [-limit, limit])."""
    lo, hi = bounds[:, 0], bounds[:, 1]
    rate = np.real(a_hat_dot)  # the sign of the rate itself, also for a complex lift
    outward = ((a_hat <= lo) & (rate < 0)) | ((a_hat >= hi) & (rate > 0))
    return np.where(outward, 0.0, a_hat_dot)


def freeze_saturated(a_hat_dot: np.ndarray, tau: np.ndarray, limit: float) -> np.ndarray:
    """(19) stopped for every robot with a wheel torque at the limit, |tau| >= ``limit``
    (conditional integration, beyond the paper: the plant clips such a torque, so the
    velocity error it leaves is not one that a_hat can explain)."""
    saturated = np.any(np.abs(tau) >= limit, axis=-1, keepdims=True)
    return np.where(saturated, 0.0, a_hat_dot)


def stop_saturating(
    a_hat_dot: np.ndarray,
    tau: np.ndarray,
    nu_d_dot: np.ndarray,
    R: np.ndarray,
    L: np.ndarray,
    limit: float,
) -> np.ndarray:
    """(19) stopped only where it would drive a saturated wheel further into its limit
    (directional conditional integration, beyond the paper; docs/robust_adaptation.md).

    The estimates enter the torques of (18) through tau = Bbar^-1 diag(nu_d') a_hat, so
    component i of a_hat' changes wheel k's torque at the rate c_ki a_hat'_i with
    c_k = (R nu_d,v' / 2, +-R nu_d,w' / (2 L)) (+ right wheel, - left). For every wheel with
    |tau_k| >= ``limit``, a component with sign(tau_k) c_ki a_hat'_i > 0 is set to 0; the
    others, which lower |tau_k| or leave it, keep (19)'s rate. ``R``, ``L`` (m,)."""
    cv = (0.5 * R * nu_d_dot[..., 0])[..., None]  # (m, 1), the same for both wheels
    cw = (R * nu_d_dot[..., 1] / (2 * L))[..., None] * np.array([1.0, -1.0])  # (m, 2)
    push = np.sign(tau) * (np.abs(tau) >= limit)  # (m, 2): +-1 at the limit, else 0
    raises_v = np.any(push * cv * a_hat_dot[..., :1] > 0, axis=-1)
    raises_w = np.any(push * cw * a_hat_dot[..., 1:] > 0, axis=-1)
    stopped = np.stack([raises_v, raises_w], axis=-1)
    return np.where(stopped, 0.0, a_hat_dot)


def _pt(q: np.ndarray, x: np.ndarray) -> np.ndarray:
    """P(q)^T x = (x2, x1 - q3 x2) (P is symmetric)."""
    return stack_last(x[..., 1], x[..., 0] - q[..., 2] * x[..., 1])


# Command limits (beyond the paper, docs/command_limits.md).


def soft_limit(x: np.ndarray, limit: float) -> np.ndarray:
    """sat_L(x) elementwise (module docstring), real or complex-lifted ``x``; the branch is
    chosen by the real part, so on x + i h x' the imaginary part is h sat'(x) x'."""
    a = KNEE * limit
    span = limit - a
    r = np.real(x)
    sign = np.where(r < 0, -1.0, 1.0)
    beyond = sign * (a + span * np.tanh((sign * x - a) / span))
    return np.where(np.abs(r) > a, beyond, x)


def limit_command(nu_d: np.ndarray, speed: float, rate: float) -> np.ndarray:
    """nu_d (..., 2) = (v_d, omega_d) with sat_speed on v_d and sat_rate on omega_d."""
    return np.stack([soft_limit(nu_d[..., 0], speed), soft_limit(nu_d[..., 1], rate)], axis=-1)


# Creep estimate (beyond the paper, docs/creep.md).


def creep_rate(z: np.ndarray, w1, k3: float, gain: float) -> np.ndarray:
    """theta_hat_j' = gamma_c w1 (z3 + k3 w1 z2), the gradient of V along the creep."""
    return gain * w1 * (z[..., 2] + k3 * w1 * z[..., 1])


def evaluate(
    ctrl: CooperativeController, t: float, pose: np.ndarray, nu: np.ndarray, a_hat: np.ndarray
) -> ControlOutput:
    """What ``ctrl.evaluate`` computes, in numpy: torques (18) and update (19) at time t from
    poses (m, 3) with continuous headings, body velocities nu (m, 2) and estimates a_hat
    (m, 2), with ``ctrl``'s gains, options, graph, delay history or network model. Like
    ``ctrl.evaluate`` it readies the creep estimate of instant t for ``ctrl.commit``."""
    p = ctrl.cfg
    jet = ctrl.trajectory.jet(t)
    q = to_chained(pose, ctrl.offsets)
    q_dot = chained_rates(q, body_to_chained_inputs(q, nu))
    # Lift every time-varying input to x + i h x' (see module docstring).
    qc = q + 1j * _H * q_dot
    qd_dot = np.array([jet.w1, jet.w2, jet.w1 * jet.qd[1]])
    qdc = jet.qd + 1j * _H * qd_dot
    w1 = jet.w1 + 1j * _H * jet.w1_dot
    w1_dot = jet.w1_dot + 1j * _H * jet.w1_ddot
    w2 = jet.w2 + 1j * _H * jet.w2_dot

    theta_hat: float | np.ndarray = 0.0  # creep estimate (docs/creep.md), lifted
    theta_hat_dot: float | np.ndarray = 0.0
    if ctrl.creep is not None:
        # theta_hat enters z2, so its lift needs its rate, which needs z: take z's
        # real part first (it does not depend on the lifts), then lift theta_hat.
        theta = ctrl.creep_estimate(t)
        rate = creep_rate(
            tracking_errors(q, jet.qd, jet.w1, p.k, theta),
            jet.w1,
            p.k,
            ctrl.creep.gain,
        )
        box = np.array([[-ctrl.creep.limit, ctrl.creep.limit]])  # theta_hat's projection
        rate = project_rate(theta, rate, box)
        theta_hat = theta + 1j * _H * rate
    z = tracking_errors(qc, qdc, w1, p.k, theta_hat)
    if ctrl.creep is not None:
        theta_hat_dot = project_rate(
            theta, creep_rate(z, w1, p.k, ctrl.creep.gain), box
        )  # real part: ``rate``; imaginary: h theta_hat''
        ctrl._creep_pending = (theta, rate, t)
    delta = coupling(qc, z, w1, p.k)
    s = consensus_state(z, delta)
    if ctrl.network is not None:
        held, weights, degree = ctrl.network.exchange(t, s)
        dis = degree[:, None] * s - neighbour_sum(ctrl.network.indptr, weights, held)
    else:
        held = None if ctrl.history is None else received(ctrl.history, t, s)
        dis = ctrl.graph.disagreement(s, held)
    eta = kinematic_law(z, s, dis, ctrl.mu, p.k, w1, w1_dot, w2, p.law, theta_hat_dot)
    nu_d = desired_velocity(qc, eta)
    if p.command_limits is not None:  # on the complex lift: nu_d' stays exact
        nu_d = limit_command(nu_d, p.command_limits.speed, p.command_limits.rate)

    nu_d_real, nu_d_dot = nu_d.real, nu_d.imag / _H
    if p.dynamics == "kinematic":
        force, a_hat_dot = velocity_loop(nu, nu_d_real, ctrl.K), np.zeros_like(a_hat)
    else:
        force, a_hat_dot = adaptive_law(
            q, nu, nu_d_real, nu_d_dot, s.real, a_hat, ctrl.K, ctrl.Gamma, p.adapt, p.gain_frame
        )
    tau = wheel_torques(force, ctrl.R, ctrl.L)
    if p.estimate_bounds is not None:
        a_hat_dot = project_rate(a_hat, a_hat_dot, ctrl.estimate_bounds)
    if ctrl._freeze_limit is not None and ctrl._directional:
        a_hat_dot = stop_saturating(a_hat_dot, tau, nu_d_dot, ctrl.R, ctrl.L, ctrl._freeze_limit)
    elif ctrl._freeze_limit is not None:
        a_hat_dot = freeze_saturated(a_hat_dot, tau, ctrl._freeze_limit)
    return _output(
        s,
        tau=tau,
        a_hat_dot=a_hat_dot,
        force=force,
        z=z.real,
        z_dot=z.imag / _H,
        delta=delta.real,
        eta=eta.real,
        eta_dot=eta.imag / _H,
        nu_d=nu_d_real,
        nu_d_dot=nu_d_dot,
        e_nu=nu - nu_d_real,
    )


def _output(broadcast: np.ndarray, **fields: np.ndarray) -> ControlOutput:
    from coopmj.kernels.layout import COLUMNS, WIDTH

    m = broadcast.shape[0]
    values = np.empty((m, WIDTH))
    for name, (a, b) in COLUMNS.items():
        values[:, a:b] = np.reshape(fields[name], (m, b - a))
    return ControlOutput(values, broadcast)


class OracleController(CooperativeController):
    """A controller whose law is :func:`evaluate` (numpy), for whole runs against the
    kernels: it has no compiled law, so a plant runs it on its Python path."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.law = None

    @classmethod
    def of(cls, controller: CooperativeController) -> OracleController:
        """``controller`` with the numpy law (a copy: the original is left unchanged)."""
        oracle = copy.copy(controller)
        oracle.__class__ = cls
        oracle.law = None
        return oracle

    def evaluate(self, t, pose, nu, a_hat):
        return evaluate(self, t, pose, nu, a_hat)


def controller_class(compiled: bool) -> type[CooperativeController]:
    """The controller with the kernels' law (True) or with this module's (False)."""
    return CooperativeController if compiled else OracleController


# The MuJoCo loop's read-out (kernels/mujoco_loop.py: read_robots, floor_contacts_into).


def wheel_slip(model, data, index) -> np.ndarray:
    """Longitudinal slip speed (m, 2) in m/s, (right, left): |v_c - R omega_w|.

    v_c is the wheel centre's velocity along the chassis' forward axis and omega_w the
    wheel's absolute spin rate about its axle (hinge rate plus the chassis' pitch rate);
    zero for pure rolling. Large values mean the commanded torque exceeds traction.
    """
    q = data.qpos[index.qpos_idx]
    qd = data.qvel[index.qvel_idx]
    w, x, y, z = q[:, 3], q[:, 4], q[:, 5], q[:, 6]
    # The chassis' forward axis (first column of its rotation matrix), written out as the
    # loop's kernel (kernels.mujoco_loop.read_robots) does.
    forward_speed = (
        (1 - 2 * (y * y + z * z)) * qd[:, 0]
        + 2 * (x * y + w * z) * qd[:, 1]
        + 2 * (x * z - w * y) * qd[:, 2]
    )
    omega = qd[:, 3:]  # body frame
    # Wheel centres sit at (0, -+L, 0) in the chassis frame: omega x r adds -w_z * y.
    centre = forward_speed[:, None] - omega[:, 2:3] * index.wheel_y
    spin = data.qvel[index.wheel_qvel_adr] + omega[:, 1:2]
    return np.abs(centre - index.geometry.wheel_radius * spin)


def floor_contacts(model, data, index) -> np.ndarray:
    """Per robot (m,) bool: a part other than tyre tread or caster touches the floor.

    A chassis geom against the floor always counts. A wheel contact counts as a hub contact
    when its point lies off the tread, measured about the wheel's hinge axle: radial
    distance below R - tol, or axial offset from the wheel plane beyond the tyre's half
    width + tol (the contact sphere reaches that only when the wheel tilts by ~24 deg).
    tol = 0.1 R absorbs penetration (MuJoCo places the point midway). Contacts between
    floor and casters are expected and ignored.
    """
    hit = np.zeros(index.n_robots, dtype=bool)
    n = data.ncon
    if n == 0:
        return hit
    pair = data.contact.geom[:n]
    first_is_floor = pair[:, 0] == index.floor_geom
    on_floor = first_is_floor | (pair[:, 1] == index.floor_geom)
    other = np.where(first_is_floor, pair[:, 1], pair[:, 0])[on_floor]
    role = index.geom_role[other]

    hit[index.geom_robot[other[role == ROLE_CHASSIS]]] = True

    wheel = role == ROLE_WHEEL
    if np.any(wheel):
        g = other[wheel]
        joint = model.body_jntadr[model.geom_bodyid[g]]
        axle = data.xaxis[joint]
        rel = data.contact.pos[:n][on_floor][wheel] - data.xanchor[joint]
        axial = np.einsum("ck,ck->c", rel, axle)
        radial = np.linalg.norm(rel - axial[:, None] * axle, axis=1)
        geo = index.geometry
        tol = 0.1 * geo.wheel_radius
        hub = (radial < geo.wheel_radius - tol) | (np.abs(axial) > geo.tread_half_width + tol)
        hit[index.geom_robot[g[hub]]] = True
    return hit


# The delay history's read-out (kernels/history.py: received), laws (20)-(21).


def received(history: MessageHistory, t: float, current: np.ndarray) -> np.ndarray:
    """What each sender's neighbours hold at time t in ``history``: s_i(t - delta_i), shape like ``current``.

    ``current`` (m, width) are the values at t itself, not yet stored; they close the
    interpolation interval for delays shorter than the last stored step."""
    times_all, values, count = history.buffers()
    h, n = history.derivative_scale, int(count[0])
    senders = np.arange(len(history.delays))
    query = t - history.delays
    if n == 0:
        return current.copy()
    times = times_all[:n]
    # Append (t, current) virtually as the newest sample.
    idx = np.searchsorted(times, query, side="right")  # first stored sample after query
    past = idx < n
    lo = np.clip(idx - 1, 0, n - 1)
    hi = np.minimum(idx, n - 1)
    t_lo, t_hi = times[lo], np.where(past, times[hi], t)
    v_lo = values[lo, senders]
    v_hi = np.where(past[:, None], values[hi, senders], current)
    span = t_hi - t_lo
    safe = np.where(span > 0, span, 1.0)
    u = np.clip(np.where(span > 0, (query - t_lo) / safe, 1.0), 0.0, 1.0)[:, None]
    dt = span[:, None]
    x0, x1 = v_lo.real, v_hi.real
    d0, d1 = v_lo.imag / h * dt, v_hi.imag / h * dt  # derivatives in u
    u2, u3 = u * u, u * u * u
    value = (
        (2 * u3 - 3 * u2 + 1) * x0
        + (u3 - 2 * u2 + u) * d0
        + (-2 * u3 + 3 * u2) * x1
        + (u3 - u2) * d1
    )
    slope = (
        (6 * u2 - 6 * u) * x0
        + (3 * u2 - 4 * u + 1) * d0
        + (-6 * u2 + 6 * u) * x1
        + (3 * u2 - 2 * u) * d1
    )
    rate = np.where(dt > 0, slope / safe[:, None], v_hi.imag / h)
    out = value + 1j * h * rate
    if history.step_nodes == SOLVER_STEP_NODES:
        _inside_steps(history, query, out)
    return out


def _inside_steps(history: MessageHistory, query: np.ndarray, out: np.ndarray) -> None:
    """Overwrite, in ``out``, the rows whose query falls inside the stored steps with the
    degree-7 Hermite interpolant of the step holding it."""
    times_all, values, count = history.buffers()
    h, n, nodes = history.derivative_scale, int(count[0]), history.step_nodes
    times = times_all[:n]
    for i, tq in enumerate(query):
        if n < 4 or not times[0] < tq <= times[n - 1]:
            continue  # before the first sample or past the last: as the cubic reads
        first = int(np.searchsorted(times, tq, side="left")) - 1
        first -= first % nodes
        x = values[first : first + 4, i]
        out[i] = hermite7(times[first : first + 4], x.real, x.imag / h, tq, h)


def hermite7(nodes: np.ndarray, x: np.ndarray, dx: np.ndarray, t: float, h: float) -> np.ndarray:
    """The degree-7 polynomial through values ``x`` (4, w) and derivatives ``dx`` (4, w) at
    a step's four ``nodes``, at time t: its value + i h its derivative (w,).

    Hermite's form on the cubic Lagrange polynomials L_q of the nodes (well conditioned,
    unlike monomials): p = sum_q [x_q (1 - 2 L_q'(t_q) (t - t_q)) + x'_q (t - t_q)] L_q^2."""
    value, slope = np.zeros(x.shape[1:]), np.zeros(x.shape[1:])
    for q in range(4):
        others = [nodes[r] for r in range(4) if r != q]
        den = np.prod([nodes[q] - o for o in others])
        f = [t - o for o in others]
        lag = f[0] * f[1] * f[2] / den
        lag_slope = (f[1] * f[2] + f[0] * f[2] + f[0] * f[1]) / den
        c = sum(1.0 / (nodes[q] - o) for o in others)  # L_q'(t_q)
        d = t - nodes[q]
        a = x[q] * (1 - 2 * c * d) + dx[q] * d
        value += a * lag * lag
        slope += (dx[q] - 2 * c * x[q]) * lag * lag + a * 2 * lag * lag_slope
    return value + 1j * h * slope
