"""The reference (8) and its derivatives (numba), for the compiled loops, which ask for it
at every control period (MuJoCo) or Runge-Kutta stage (the ideal plant).

:mod:`coopmj.control.reference` is the readable definition (eq. 8); this file computes the same
(q_d1, q_d2, q_d3, w1, w1', w1'', w2, w2') for the two admissible families, the circle (its
closed form) and the figure eight (the generic jet from the position's derivatives), at
one time, from the parameters :func:`coopmj.control.reference.pack_reference` packs. The
tests check both agree to rounding.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import kernel
from .records import CIRCLE


@kernel
def _harmonic(amplitude, rate, t, k):
    """d^k/dt^k of amplitude sin(rate t) (:func:`coopmj.control.reference._harmonic`, phase 0)."""
    return amplitude * rate**k * math.sin(rate * t + 0.0 + k * np.pi / 2)


@kernel
def chained_reference(params, t, out):
    """(q_d1, q_d2, q_d3, w1, w1', w1'', w2, w2') at time t into ``out`` (8,) (eq. 8)."""
    r, w, cx, cy, const = params[1], params[2], params[3], params[4], params[5]
    if params[0] == CIRCLE:
        # Circle._closed_form: w1 and the speed are constant.
        speed = abs(r * w)
        x = cx + r * math.sin(w * t)
        y = cy - r * math.cos(w * t)
        theta = w * t + const
        c, s = math.cos(theta), math.sin(theta)
        qd2, qd3 = x * c + y * s, x * s - y * c
        out[0], out[1], out[2] = theta, qd2, qd3
        out[3], out[4], out[5] = w, 0.0, 0.0
        out[6], out[7] = speed - w * qd3, -w * w * qd2
        return
    # Figure8.derivatives and Trajectory._jet.
    d = np.empty((5, 2))
    for k in range(5):
        d[k, 0] = _harmonic(r, w, t, k)
        d[k, 1] = _harmonic(r / 2, 2 * w, t, k)
    d[0, 0] += cx
    d[0, 1] += cy
    x, y = d[0, 0], d[0, 1]
    x1, y1, x2, y2 = d[1, 0], d[1, 1], d[2, 0], d[2, 1]
    x3, y3, x4, y4 = d[3, 0], d[3, 1], d[4, 0], d[4, 1]
    cm, sm = math.cos(const), math.sin(const)
    theta = const + math.atan2(cm * y1 - sm * x1, cm * x1 + sm * y1)
    den = x1 * x1 + y1 * y1
    num = x1 * y2 - y1 * x2
    num1 = x1 * y3 - y1 * x3
    num2 = x2 * y3 + x1 * y4 - y2 * x3 - y1 * x4
    den1 = 2.0 * (x1 * x2 + y1 * y2)
    den2 = 2.0 * (x2 * x2 + x1 * x3 + y2 * y2 + y1 * y3)
    w1 = num / den
    w1_dot = (num1 - w1 * den1) / den
    w1_ddot = (num2 - 2.0 * w1_dot * den1 - w1 * den2) / den
    c, s = math.cos(theta), math.sin(theta)
    speed = x1 * c + y1 * s
    sign = 1.0 if speed > 0 else (-1.0 if speed < 0 else 0.0)
    speed_dot = sign * den1 / (2.0 * math.sqrt(den))
    qd2, qd3 = x * c + y * s, x * s - y * c
    out[0], out[1], out[2] = theta, qd2, qd3
    out[3], out[4], out[5] = w1, w1_dot, w1_ddot
    out[6] = speed - w1 * qd3
    out[7] = speed_dot - w1_dot * qd3 - w1 * w1 * qd2
