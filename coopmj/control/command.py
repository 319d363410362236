"""Actuator-aware commands (beyond the paper): a smooth bound on the desired body velocity.

Law (18) turns nu_d = P^-1 eta of (13)-(14) into forces through nu_d' and K (nu - nu_d).
Far from the formation eta is large, nu_d asks for speeds and turn rates that the wheels
cannot reach at their torque limit, the velocity loop saturates and the estimates wind up
(issue 9). ``controller.command_limits`` bounds each component of nu_d with

    sat_L(x) = x                                             for |x| <= a,
    sat_L(x) = sign(x) (a + (L - a) tanh((|x| - a) / (L - a)))  for |x| >  a,   a = KNEE L,

which is the identity below the knee (so the law is exactly (18) near the formation and
on any reference that stays inside it), C1 at the knee and strictly below L beyond it.
Each branch is analytic, so evaluated on the complex lift x + i h x' (the side chosen by
the real part) it returns sat(x) + i h sat'(x) x': the complex-step derivative nu_d' that
(18) and (19) use stays exact (docs/command_limits.md).
"""

from __future__ import annotations

import numpy as np

from ..kernels.records import KNEE

__all__ = ["KNEE", "limit_command", "soft_limit"]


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
