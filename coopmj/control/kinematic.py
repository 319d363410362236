"""Kinematic cooperative law for n = 3: tracking errors (9)-(10), z dynamics (11), laws (13)-(14).

Notation follows the paper and docs/math.md section 3. For robot j with chained state q_j and the
reference q_d, w1, w2 (eq. 8):

    z1 = q1 - q_d1,  z3 = q3 - q_d3,  z2 = q2 - q_d2 + k3 w1 z3      (phi_2 = -k3 w1 z3)
    Delta_j = (k3 w1 z2 + z3) q2                                   (Lemma 3, e_3 = q2)

Robots exchange only s_j = (z1_j + Delta_j, z2_j): those are the neighbour terms of (13)-(14)
and (20)-(21). All functions broadcast over robots and accept complex arrays (complex-step
derivative of the law, see :mod:`coopmj.control.controller`).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from ._arrays import stack_last

__all__ = [
    "KinematicLaw",
    "consensus_state",
    "coupling",
    "kinematic_law",
    "lyapunov_kinematic",
    "tracking_errors",
    "z_dynamics",
]

KinematicLaw = Literal["paper", "corrected"]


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


def lyapunov_kinematic(z: np.ndarray) -> np.ndarray:
    """V = 1/2 sum_i z_ij^2 per robot (proof of Lemma 3); sum over robots for the group's V."""
    return 0.5 * np.sum(z * z, axis=-1)
