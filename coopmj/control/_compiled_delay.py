"""Compiled twin of :class:`.delay.MessageHistory`'s storage and read-out (numba), for the
ideal plant's compiled integrator, which stores a broadcast after every accepted step and
reads the delayed ones at every Runge-Kutta stage (laws (20)-(21), Theorem 2).

The kernels work on the history's own buffers (:meth:`.delay.MessageHistory.buffers`), so
the Python object and the kernels see one history; :mod:`.delay` is the readable
definition (cubic Hermite interpolation from values and derivatives) and the tests check
both read the same values to rounding.

Its kernels compile in nothing from other files, so numba's own cache (keyed on this
file) is enough: no fence (see :func:`._compiled.cache_while_current`).
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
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


@numba.njit(cache=True, nogil=True)
def received(times, values, count, delays, h, t, current, out):
    """:meth:`.delay.MessageHistory.received`: what each sender's neighbours hold at time t,
    s_i(t - delta_i) with its derivative as the imaginary part over ``h``, into ``out``;
    ``current`` are the values at t itself (not stored), which close the interval after
    the last stored sample."""
    n = count[0]
    if n == 0:
        out[:, :] = current
        return
    stored = times[:n]
    for i in range(delays.shape[0]):
        query = t - delays[i]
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
