"""The delayed broadcasts of laws (20)-(21): storage and read-out (numba), for every
delayed run: the MuJoCo loop stores a broadcast every control period, the ideal plant's
compiled integrator after every accepted step, and both read the delayed ones where the
law needs them (Theorem 2).

The kernels work on the history's own buffers
(:meth:`coopmj.control.delay.MessageHistory.buffers`), so the Python object and the
kernels see one history. The read-out interpolates with Hermite polynomials from values
and derivatives (:mod:`coopmj.control.delay`: a cubic between samples, or degree 7 over a
solver step's four nodes); ``tests/oracle.py`` writes it a second time in numpy, and the
tests check both read the same values to rounding.
"""

from __future__ import annotations

import numpy as np

from .jit import kernel


@kernel
def push(times, values, count, t, s):
    """:meth:`.delay.MessageHistory.push` of the broadcasts ``s`` made at time t, into the
    buffers (``count`` (1,) their fill, updated). Returns False, storing nothing, when they
    are full: the caller then makes room (:meth:`.delay.MessageHistory.make_room`)."""
    n = count[0]
    if n and t <= times[n - 1]:
        n -= 1  # a repeated time replaces the last sample
    if n == times.shape[0]:
        return False
    times[n] = t
    for i in range(s.shape[0]):
        for k in range(s.shape[1]):
            values[n, i, k] = s[i, k]
    count[0] = n + 1
    return True


@kernel
def received(times, values, count, delays, h, step_nodes, t, current, out):
    """:meth:`.delay.MessageHistory.received`: what each sender's neighbours hold at time t,
    s_i(t - delta_i) with its derivative as the imaginary part over ``h``, into ``out``;
    ``current`` are the values at t itself (not stored), which close the interval after
    the last stored sample; ``step_nodes`` the history's (1 or 3)."""
    n = count[0]
    if n == 0:
        # Element by element: an array-to-slice assignment would compile numba's formatted
        # shape-mismatch error, seconds of string code on a first run.
        for i in range(out.shape[0]):
            for k in range(out.shape[1]):
                out[i, k] = current[i, k]
        return
    stored = times[:n]
    lag = np.empty((4, 4))
    for i in range(delays.shape[0]):
        query = t - delays[i]
        if step_nodes != 1 and n >= 4 and stored[0] < query <= stored[n - 1]:
            first = np.searchsorted(stored, query, side="left") - 1
            first -= first % step_nodes
            _lagrange(stored, first, query, lag)
            for k in range(out.shape[1]):
                value, slope = 0.0, 0.0
                for q in range(4):
                    v = values[first + q, i, k]
                    x, dx = v.real, v.imag / h
                    L, dL, c, d = lag[q, 0], lag[q, 1], lag[q, 2], lag[q, 3]
                    a = x * (1 - 2 * c * d) + dx * d
                    value += a * L * L
                    slope += (dx - 2 * c * x) * L * L + a * 2 * L * dL
                out[i, k] = value + 1j * h * slope
            continue
        idx = np.searchsorted(stored, query, side="right")
        past = idx < n
        lo = min(max(idx - 1, 0), n - 1)
        hi = min(idx, n - 1)
        t_lo = stored[lo]
        t_hi = stored[hi] if past else t
        span = t_hi - t_lo
        safe = span if span > 0 else 1.0
        u = (query - t_lo) / safe if span > 0 else 1.0
        u = min(max(u, 0.0), 1.0)
        u2, u3 = u * u, u * u * u
        for k in range(out.shape[1]):
            v_lo = values[lo, i, k]
            v_hi = values[hi, i, k] if past else current[i, k]
            x0, x1 = v_lo.real, v_hi.real
            d0, d1 = v_lo.imag / h * span, v_hi.imag / h * span  # derivatives in u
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
            rate = slope / safe if span > 0 else v_hi.imag / h
            out[i, k] = value + 1j * h * rate


@kernel
def _lagrange(times, first, t, out):
    """For the degree-7 Hermite interpolant on the step whose nodes start at sample ``first``: row q
    of ``out`` (4, 4) gets L_q(t), L_q'(t), L_q'(t_q) and t - t_q."""
    for q in range(4):
        tq = times[first + q]
        den, c = 1.0, 0.0
        f0 = f1 = f2 = 0.0
        slot = 0
        for r in range(4):
            if r == q:
                continue
            tr = times[first + r]
            den *= tq - tr
            c += 1.0 / (tq - tr)
            if slot == 0:
                f0 = t - tr
            elif slot == 1:
                f1 = t - tr
            else:
                f2 = t - tr
            slot += 1
        out[q, 0] = f0 * f1 * f2 / den
        out[q, 1] = (f1 * f2 + f0 * f2 + f0 * f1) / den
        out[q, 2] = c
        out[q, 3] = t - tq
