"""Compiled twin of :func:`coopmj.sim.errors.formation_error` over a whole run (numba), for the
recorder's formation-error series of many robots.

:func:`coopmj.sim.errors.formation_error` compares only the convex hull's vertices (scipy's Qhull)
beyond 64 robots; called once per sample from Python, that took 78 ms for a 10 s run of
100 robots, 2.6 % of the run's loop. Here every pair is compared in one compiled pass
(O(n m^2), about a nanosecond a pair), which gives the same maximum exactly.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import kernel

__all__ = ["formation_errors"]


@kernel
def formation_errors(pose: np.ndarray, offsets: np.ndarray, active: np.ndarray) -> np.ndarray:
    """(n,) eq. (22) of every sample of ``pose`` (n, m, 3) with ``offsets`` (m, 2): the
    largest distance between two of the points e_j = (x_j, y_j) - p_j. ``active`` (n, m)
    0/1 (faults) compares only the robots at 1 in each sample (none or one: 0); an empty
    (0, 0) array compares every robot."""
    n, m = pose.shape[0], pose.shape[1]
    every = active.shape[0] == 0
    out = np.zeros(n)
    ex, ey = np.empty(m), np.empty(m)
    for k in range(n):
        finite = True
        count = 0
        for j in range(m):
            if every or active[k, j] > 0.5:
                ex[count] = pose[k, j, 0] - offsets[j, 0]
                ey[count] = pose[k, j, 1] - offsets[j, 1]
                finite = finite and math.isfinite(ex[count]) and math.isfinite(ey[count])
                count += 1
        if not finite:  # a diverged sample: NaN, as numpy's max over it gives
            out[k] = math.nan
            continue
        best = 0.0
        for j in range(count):
            for i in range(j + 1, count):
                dx, dy = ex[i] - ex[j], ey[i] - ey[j]
                d = dx * dx + dy * dy
                if d > best:
                    best = d
        out[k] = math.sqrt(best)
    return out
