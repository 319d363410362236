"""Chained-form transformation of unicycles with formation offsets (paper eqs. 5, 7, 8).

Robot j's pose (x, y, theta) is first shifted by its formation offset p_j, X = x - p_x,
Y = y - p_y, and then mapped to chained coordinates

    q1 = theta,  q2 = X cos(theta) + Y sin(theta),  q3 = X sin(theta) - Y cos(theta),

with inputs u1 = omega, u2 = v - omega q3, so that q1' = u1, q2' = u2, q3' = u1 q2
(eq. 7 with n = 3). Every function broadcasts over leading axes (one row per robot) and
accepts complex arrays, which the complex-step derivative of the controller relies on.
"""

from __future__ import annotations

import numpy as np

from ._arrays import stack_last

__all__ = [
    "body_to_chained_inputs",
    "chained_rates",
    "chained_to_body",
    "from_chained",
    "to_chained",
]


def to_chained(pose: np.ndarray, offsets: np.ndarray | None = None) -> np.ndarray:
    """Poses (..., 3) = (x, y, theta) to chained coordinates q (..., 3) (eq. 7's state).

    ``offsets`` (..., 2) are the formation offsets p_j; None means no shift (the reference).
    """
    x, y, theta = pose[..., 0], pose[..., 1], pose[..., 2]
    if offsets is not None:
        x = x - offsets[..., 0]
        y = y - offsets[..., 1]
    c, s = np.cos(theta), np.sin(theta)
    return stack_last(theta, x * c + y * s, x * s - y * c)


def from_chained(q: np.ndarray, offsets: np.ndarray | None = None) -> np.ndarray:
    """Inverse of :func:`to_chained`: chained q (..., 3) back to poses (x, y, theta)."""
    theta = q[..., 0]
    c, s = np.cos(theta), np.sin(theta)
    # The map (X, Y) -> (q2, q3) is a reflection, hence its own inverse.
    x = q[..., 1] * c + q[..., 2] * s
    y = q[..., 1] * s - q[..., 2] * c
    if offsets is not None:
        x = x + offsets[..., 0]
        y = y + offsets[..., 1]
    return stack_last(x, y, theta)


def body_to_chained_inputs(q: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Body velocities nu = (v, omega) to chained inputs u = P(q) nu = (omega, v - omega q3)."""
    v, omega = nu[..., 0], nu[..., 1]
    return stack_last(omega, v - omega * q[..., 2])


def chained_to_body(q: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Chained inputs u to body velocities nu = P(q)^-1 u = (u2 + u1 q3, u1)."""
    return stack_last(u[..., 1] + u[..., 0] * q[..., 2], u[..., 0])


def chained_rates(q: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Right-hand side of the chained form (7), n = 3: q' = (u1, u2, u1 q2)."""
    return stack_last(u[..., 0], u[..., 1], u[..., 0] * q[..., 1])
