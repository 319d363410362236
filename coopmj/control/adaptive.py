"""Adaptive dynamic law (18)-(19) written in body velocities (docs/math.md section 4).

Robot j's reduced dynamics (6) are Mbar nu' = Bbar tau with nu = (v, omega),
Mbar = diag(m, I), Bbar = (1/R) [[1, 1], [L, -L]] (columns: right, left wheel) and the
unknown parameters a = (m, I). With P(q) = [[0, 1], [1, -q3]] mapping nu to chained inputs
u = P nu, law (18)-(19) is exactly

    nu_d = P^-1 eta,  e_nu = nu - nu_d,
    F    = -P^T K P e_nu + diag(nu_d') a_hat - P^T Lambda,     tau = Bbar^-1 F
    a_hat' = -Gamma diag(nu_d') e_nu

With ``gain_frame="chained"`` the damping is -P^T K P e_nu, K acting on the chained velocity
error u - eta = P e_nu exactly as printed. On the paper's 40 m circle (q3 = 40) P^T K P is
badly conditioned: for K = (20, 2) its eigenvalues are about 3220 and 0.012, so one velocity
error direction decays on a time scale of minutes while the other makes the loop stiff.
``gain_frame="body"`` (the default) uses -K e_nu instead; the proof of Theorem 1 goes
through unchanged, with e_nu^T K e_nu in place of (u - eta)^T K (u - eta) in V'
(docs/math.md section 4).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from ._arrays import stack_last
from .chained import body_to_chained_inputs, chained_to_body

GainFrame = Literal["body", "chained"]

__all__ = [
    "GainFrame",
    "adaptive_law",
    "body_forces",
    "desired_velocity",
    "freeze_saturated",
    "lyapunov_dynamic",
    "project_rate",
    "stop_saturating",
    "velocity_loop",
    "wheel_torques",
]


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


def velocity_loop(nu: np.ndarray, nu_d: np.ndarray, K: np.ndarray) -> np.ndarray:
    """F = -K (nu - nu_d): a fixed-gain inner loop that makes the robots follow the kinematic
    law's nu_d without a model (not in the paper: the ablation that shows what (18)-(19)
    add)."""
    return -K * (nu - nu_d)


def _pt(q: np.ndarray, x: np.ndarray) -> np.ndarray:
    """P(q)^T x = (x2, x1 - q3 x2) (P is symmetric)."""
    return stack_last(x[..., 1], x[..., 0] - q[..., 2] * x[..., 1])


def wheel_torques(F: np.ndarray, R: np.ndarray, L: np.ndarray) -> np.ndarray:
    """tau = Bbar^-1 F, columns (right, left): tau_r,l = R (F_v / 2 +- F_w / (2 L))."""
    fv, fw = F[..., 0], F[..., 1]
    return stack_last(R * (0.5 * fv + fw / (2 * L)), R * (0.5 * fv - fw / (2 * L)))


def body_forces(tau: np.ndarray, R: np.ndarray, L: np.ndarray) -> np.ndarray:
    """F = Bbar tau: forward force (tau_r + tau_l) / R and yaw torque L (tau_r - tau_l) / R."""
    return stack_last((tau[..., 0] + tau[..., 1]) / R, L * (tau[..., 0] - tau[..., 1]) / R)


def lyapunov_dynamic(
    z: np.ndarray, e_nu: np.ndarray, a_tilde: np.ndarray, inertia: np.ndarray, Gamma: np.ndarray
) -> np.ndarray:
    """Per-robot terms of V in the proof of Theorem 1:
    1/2 (|z|^2 + e_nu^T Mbar e_nu + a_tilde^T Gamma^-1 a_tilde); ``inertia`` (m, 2) = (m, I)
    are the true (or effective) parameters, which only an evaluator may know."""
    return 0.5 * (
        np.sum(z * z, -1)
        + np.sum(inertia * e_nu * e_nu, -1)
        + np.sum(a_tilde * a_tilde / Gamma, -1)
    )
