"""Compiled twin of :func:`.errors.formation_error` over a whole run (numba), for the
recorder's formation-error series of many robots.

:func:`.errors.formation_error` compares only the convex hull's vertices (scipy's Qhull)
beyond 64 robots; called once per sample from Python, that took 78 ms for a 10 s run of
100 robots, 2.6 % of the run's loop. Here every pair is compared in one compiled pass
(O(n m^2), about a nanosecond a pair), which gives the same maximum exactly.

Its kernels compile in nothing from other files, so numba's own cache (keyed on this
file) is enough.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["formation_errors"]


@numba.njit(cache=True, nogil=True)
def formation_errors(pose: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """(n,) eq. (22) of every sample of ``pose`` (n, m, 3) with ``offsets`` (m, 2): the
    largest distance between two of the points e_j = (x_j, y_j) - p_j."""
    n, m = pose.shape[0], pose.shape[1]
    out = np.zeros(n)
    ex, ey = np.empty(m), np.empty(m)
    for k in range(n):
        finite = True
        for j in range(m):
            ex[j] = pose[k, j, 0] - offsets[j, 0]
            ey[j] = pose[k, j, 1] - offsets[j, 1]
            finite = finite and math.isfinite(ex[j]) and math.isfinite(ey[j])
        if not finite:  # a diverged sample: NaN, as numpy's max over it gives
            out[k] = math.nan
            continue
        best = 0.0
        for j in range(m):
            for i in range(j + 1, m):
                dx, dy = ex[i] - ex[j], ey[i] - ey[j]
                d = dx * dx + dy * dy
                if d > best:
                    best = d
        out[k] = math.sqrt(best)
    return out
