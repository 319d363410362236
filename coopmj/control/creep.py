"""Adaptive rejection of a lateral wheel creep (beyond the paper; docs/creep.md).

The nonholonomic model behind the chained form (7) has no sideways velocity. A wheel with
a finite cornering stiffness (a real tyre, or MuJoCo's soft friction) drifts sideways at
v_y under a lateral load, and v_y enters the chained form in one place only,

    q3' = u1 q2 + d,   d = -v_y   (q1' and q2' are unchanged),

so a steady creep leaves z1 and z3 at offsets that the law (13)-(14) has no integral
action against. On a curve the creep follows the centripetal load, v_y ~ v w1, so robot j
models it as d_j = w1 theta_j with an unknown constant theta_j [m] and cancels it through
the virtual control of q2: phi_2 = -k3 w1 z3 - theta_hat_j, i.e. z2 gains + theta_hat_j,
and eta2 gains -theta_hat_j'. Then, with theta_tilde = theta - theta_hat,

    z3' = (11) + w1 theta_tilde,    z2' = (11) + k3 w1^2 theta_tilde,

and the gradient law theta_hat' = gamma_c w1 (z3 + k3 w1 z2) cancels the theta_tilde terms
in the derivative of V + sum_j theta_tilde_j^2 / (2 gamma_c), V that of Lemma 3 and
Theorem 1, so V' <= 0 still holds for a constant theta (docs/math.md section 12).
Projection onto [-limit, limit] (:func:`.adaptive.project_rate`, the same operator as for
a_hat) keeps that while the true theta lies inside.

Every function broadcasts over robots and accepts the complex lift of the controller.
"""

from __future__ import annotations

import numpy as np

__all__ = ["creep_rate"]


def creep_rate(z: np.ndarray, w1, k3: float, gain: float) -> np.ndarray:
    """theta_hat_j' = gamma_c w1 (z3 + k3 w1 z2), the gradient of V along the creep."""
    return gain * w1 * (z[..., 2] + k3 * w1 * z[..., 1])
