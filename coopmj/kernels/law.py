"""Laws (13)-(14) / (20)-(21) under (18)-(19), with every option, compiled (numba).

This is the law every run evaluates: the MuJoCo loop (:mod:`.mujoco_loop`), the ideal
plant (:mod:`.ideal`) and :meth:`coopmj.control.controller.CooperativeController.evaluate`
all call these kernels. It works robot by robot in two passes:

- pass 1 (:func:`local_terms`) is what robot j computes from its own state: the chained
  state (7), the errors (9)-(10), Delta_j and its broadcast s_j;
- pass 2 (:func:`cooperative_law`) combines the broadcasts as received with the own terms:
  (13)-(14) or (20)-(21), then (18)-(19) and the options beyond the paper.

Every time-varying input is lifted to a complex number x + i h x', x' its known time
derivative, so one evaluation in complex arithmetic gives each output and, from the
imaginary part over h, its exact time derivative (eta', nu_d' for (18)-(19)); see
docs/math.md.

With the creep estimate (``law.creep``, beyond the paper: docs/creep.md) both passes take
``creep`` (m, 2): column 0 each robot's theta_hat_j, which the caller integrates between
evaluations, and column 1, into which pass 1 writes its rate theta_hat_j' (projected onto
[-limit, limit]), computed from z's real part before theta_hat is lifted to
theta_hat + i h theta_hat'. Without it ``creep`` is not read or written.

The constants travel as one named record, :class:`.records.Law`.
"""

from __future__ import annotations

import cmath
import math

import numpy as np

from .jit import kernel
from .layout import A_HAT_DOT, DELTA, E_NU, ETA, ETA_DOT, FORCE, NU_D, NU_D_DOT, TAU, Z_DOT, Z
from .records import DIRECTIONAL_AT_LIMIT, KNEE, STOP_AT_LIMIT

_JIT = dict(fastmath=False)


@kernel(**_JIT)
def soft_limit(x, limit):
    """The command limit sat_L (docs/command_limits.md) on one complex-lifted value (the
    identity when ``limit`` is inf)."""
    a = KNEE * limit
    if abs(x.real) <= a:
        return x
    sign = 1.0 if x.real > 0 else -1.0
    span = limit - a
    return sign * (a + span * cmath.tanh((sign * x - a) / span))


@kernel(**_JIT)
def local_terms(pose, nu, creep, ref, law, q3_out, z_out, delta_out, s_out):
    """Chained state (7), errors (9)-(10), Delta_j and s_j = (z1 + Delta, z2), complex-lifted;
    with the creep estimate, z2 gains theta_hat_j and its rate goes into ``creep[:, 1]``.

    ``ref`` = (q_d1, q_d2, q_d3, w1, w1', w1'', w2, w2'); ``law`` a :class:`.records.Law`."""
    k3, h = law.k3, law.h
    creep_on, creep_gain, creep_limit = law.creep, law.creep_gain, law.creep_limit
    qd1 = ref[0] + 1j * h * ref[3]
    qd2 = ref[1] + 1j * h * ref[6]
    qd3 = ref[2] + 1j * h * ref[3] * ref[1]
    w1 = ref[3] + 1j * h * ref[4]
    for j in range(pose.shape[0]):
        X = pose[j, 0] - law.offsets[j, 0]
        Y = pose[j, 1] - law.offsets[j, 1]
        c, s = math.cos(pose[j, 2]), math.sin(pose[j, 2])
        q2r = X * c + Y * s
        q3r = X * s - Y * c
        v, w = nu[j, 0], nu[j, 1]
        q1 = pose[j, 2] + 1j * h * w
        q2 = q2r + 1j * h * (v - w * q3r)
        q3 = q3r + 1j * h * w * q2r
        z1 = q1 - qd1
        z3 = q3 - qd3
        z2 = q2 - qd2 + k3 * w1 * z3
        if creep_on:
            # theta_hat enters z2, so its lift needs its rate, which needs z: z's real part
            # first (it does not depend on the lifts), then theta_hat + i h theta_hat'.
            theta = creep[j, 0]
            z3r = q3r - ref[2]
            z2r = q2r - ref[1] + k3 * ref[3] * z3r + theta
            rate = creep_gain * ref[3] * (z3r + k3 * ref[3] * z2r)
            if (theta <= -creep_limit and rate < 0.0) or (theta >= creep_limit and rate > 0.0):
                rate = 0.0
            creep[j, 1] = rate
            z2 = z2 + (theta + 1j * h * rate)
        delta = (k3 * w1 * z2 + z3) * q2
        q3_out[j] = q3
        z_out[j, 0], z_out[j, 1], z_out[j, 2] = z1, z2, z3
        delta_out[j] = delta
        s_out[j, 0], s_out[j, 1] = z1 + delta, z2


@kernel(**_JIT)
def cooperative_law(nu, a_hat, creep, ref, law, q3, z, s, received, eta_out, nu_d_out, out):
    """Laws (13)-(14) / (20)-(21) with ``received`` neighbour broadcasts, then (18)-(19),
    optionally projected onto ``law.bounds`` and stopped (wholly or directionally) at the
    torque limit (beyond the paper: docs/robust_adaptation.md); with the creep estimate
    eta2 gains -theta_hat_j', complex-lifted (its imaginary part carries h theta_hat_j'').
    eta and nu_d (complex-lifted) go into ``eta_out`` and ``nu_d_out``; Bbar tau, tau and
    (19) into their columns of ``out`` (:mod:`.layout`)."""
    k3, K1, K2, G1, G2, h = law.k3, law.K1, law.K2, law.Gamma1, law.Gamma2, law.h
    limit, freeze, bounds = law.torque_limit, law.at_limit, law.bounds
    creep_on, creep_gain, creep_limit = law.creep, law.creep_gain, law.creep_limit
    indptr, cols, weights = law.indptr, law.cols, law.weights
    a_hat_dot_out = out[:, A_HAT_DOT : A_HAT_DOT + 2]
    w1 = ref[3] + 1j * h * ref[4]
    w1_dot = ref[4] + 1j * h * ref[5]
    w2 = ref[6] + 1j * h * ref[7]
    for j in range(nu.shape[0]):
        mu, R, L, degree = law.mu[j], law.R[j], law.L[j], law.degree[j]
        acc1 = 0j
        acc2 = 0j
        for k in range(indptr[j], indptr[j + 1]):
            acc1 += weights[k] * received[cols[k], 0]
            acc2 += weights[k] * received[cols[k], 1]
        dis1 = degree * s[j, 0] - acc1
        dis2 = degree * s[j, 1] - acc2
        z2, z3 = z[j, 1], z[j, 2]
        eta1 = -dis1 - mu * s[j, 0] + w1
        eta2 = (
            -dis2 - mu * s[j, 1] - k3 * z3 * w1_dot - k3 * w1 * (-k3 * w1 * w1 * z3 + w1 * z2) + w2
        )
        if creep_on:
            theta, theta_dot = creep[j, 0], creep_gain * w1 * (z3 + k3 * w1 * z2)
            if (theta <= -creep_limit and theta_dot.real < 0.0) or (
                theta >= creep_limit and theta_dot.real > 0.0
            ):
                theta_dot = 0j
            eta2 = eta2 - theta_dot
        if law.corrected:
            eta2 = eta2 - w1 * z3
        nu_d_v = soft_limit(eta2 + eta1 * q3[j], law.speed_limit)
        nu_d_w = soft_limit(eta1, law.rate_limit)
        eta_out[j, 0], eta_out[j, 1] = eta1, eta2
        nu_d_out[j, 0], nu_d_out[j, 1] = nu_d_v, nu_d_w
        ndv_dot, ndw_dot = nu_d_v.imag / h, nu_d_w.imag / h
        e_v = nu[j, 0] - nu_d_v.real
        e_w = nu[j, 1] - nu_d_w.real
        q3r = q3[j].real
        if law.kinematic:
            fv, fw = -K1 * e_v, -K2 * e_w
            a_hat_dot_out[j, 0], a_hat_dot_out[j, 1] = 0.0, 0.0
        else:
            if law.chained_gain:
                ke1, ke2 = K1 * e_w, K2 * (e_v - q3r * e_w)
                kv, kw = ke2, ke1 - q3r * ke2
            else:
                kv, kw = K1 * e_v, K2 * e_w
            lam1, lam2 = s[j, 0].real, s[j, 1].real
            fv = -kv + ndv_dot * a_hat[j, 0] - lam2
            fw = -kw + ndw_dot * a_hat[j, 1] - (lam1 - q3r * lam2)
            if law.adapt:
                a_hat_dot_out[j, 0] = -G1 * ndv_dot * e_v
                a_hat_dot_out[j, 1] = -G2 * ndw_dot * e_w
            else:
                a_hat_dot_out[j, 0], a_hat_dot_out[j, 1] = 0.0, 0.0
        out[j, FORCE], out[j, FORCE + 1] = fv, fw
        tau_r = R * (0.5 * fv + fw / (2.0 * L))
        tau_l = R * (0.5 * fv - fw / (2.0 * L))
        out[j, TAU], out[j, TAU + 1] = tau_r, tau_l
        if law.project:
            for i in range(2):
                rate, a = a_hat_dot_out[j, i], a_hat[j, i]
                if (a <= bounds[i, 0] and rate < 0.0) or (a >= bounds[i, 1] and rate > 0.0):
                    a_hat_dot_out[j, i] = 0.0
        if freeze == STOP_AT_LIMIT and (abs(tau_r) >= limit or abs(tau_l) >= limit):
            a_hat_dot_out[j, 0], a_hat_dot_out[j, 1] = 0.0, 0.0
        elif freeze == DIRECTIONAL_AT_LIMIT:
            # d tau / d a_hat = Bbar^-1 diag(nu_d'): a component of the rate is stopped if
            # it raises |tau| of a wheel at the limit (right wheel: +yaw, left: -yaw).
            cv, cw = 0.5 * R * ndv_dot, R * ndw_dot / (2.0 * L)
            for tau_k, side in ((tau_r, 1.0), (tau_l, -1.0)):
                if abs(tau_k) >= limit:
                    sign = 1.0 if tau_k > 0.0 else -1.0
                    if sign * cv * a_hat_dot_out[j, 0] > 0.0:
                        a_hat_dot_out[j, 0] = 0.0
                    if sign * side * cw * a_hat_dot_out[j, 1] > 0.0:
                        a_hat_dot_out[j, 1] = 0.0


@kernel(**_JIT)
def finish_law(nu, a_hat, creep, ref, law, q3, z, delta, s, received, out):
    """:func:`cooperative_law` on the received broadcasts, everything written into ``out``
    (columns :mod:`.layout`): values from the real parts, time derivatives from the
    imaginary ones."""
    m, h = nu.shape[0], law.h
    eta = np.empty((m, 2), np.complex128)
    nu_d = np.empty((m, 2), np.complex128)
    cooperative_law(nu, a_hat, creep, ref, law, q3, z, s, received, eta, nu_d, out)
    for j in range(m):
        for i in range(3):
            out[j, Z + i] = z[j, i].real
            out[j, Z_DOT + i] = z[j, i].imag / h
        out[j, DELTA] = delta[j].real
        for i in range(2):
            out[j, ETA + i] = eta[j, i].real
            out[j, ETA_DOT + i] = eta[j, i].imag / h
            out[j, NU_D + i] = nu_d[j, i].real
            out[j, NU_D_DOT + i] = nu_d[j, i].imag / h
            out[j, E_NU + i] = nu[j, i] - nu_d[j, i].real


@kernel(**_JIT)
def evaluate_current(pose, nu, a_hat, creep, ref, law, out, s):
    """Both passes in one call when every broadcast is received at once (Theorem 1)."""
    m = pose.shape[0]
    q3 = np.empty(m, np.complex128)
    z = np.empty((m, 3), np.complex128)
    delta = np.empty(m, np.complex128)
    local_terms(pose, nu, creep, ref, law, q3, z, delta, s)
    finish_law(nu, a_hat, creep, ref, law, q3, z, delta, s, s, out)
