"""History of broadcast values for the delayed-communication law (20)-(21), Theorem 2.

Each robot i broadcasts s_i = (z1_i + Delta_i, z2_i) (with its time derivative carried as
the imaginary part, see :mod:`coopmj.control.controller`); its neighbours use it delta_i
seconds later. The buffer keeps just enough past to cover the largest delay and
interpolates the stored samples with Hermite polynomials built from the values and their
time derivatives; the delayed derivative is that of the interpolant. Before t = delta_i
the earliest value is used (docs/math.md section 5).

How it interpolates depends on how the samples come (``step_nodes``):

- 1, one sample per control period (the MuJoCo plant): a cubic between consecutive samples.
- 3, three samples per step of the ideal plant's solver (two inside the step, from its
  dense output, and its end): a degree-7 polynomial over the step's four nodes, as
  accurate as the solver's own dense output. A cubic's error there (its second
  derivative jumps at every sample) reached the right-hand side delta_i later as a kink
  in every step, and the solver cut its steps to resolve each one.
"""

from __future__ import annotations

import numpy as np

__all__ = ["SOLVER_STEP_NODES", "MessageHistory", "hermite7"]

SOLVER_STEP_NODES = 3
"""Samples a solver step stores (``step_nodes`` of the ideal plant's history): with the
sample ending the step before, the four nodes of its degree-7 polynomial."""


class MessageHistory:
    """Past broadcasts of m robots, each received ``delays[i]`` seconds late."""

    def __init__(
        self,
        delays: np.ndarray,
        derivative_scale: float,
        width: int = 2,
        capacity: int = 1024,
        step_nodes: int = 1,
    ):
        """``derivative_scale`` h: a stored value x + i h x' carries its derivative x'.
        ``step_nodes``: samples pushed per step, 1 or 3 (see the module docstring); with
        3 the first sample stands alone and every step then pushes exactly three."""
        if step_nodes not in (1, SOLVER_STEP_NODES):
            raise ValueError(f"step_nodes: got {step_nodes}; allowed: 1 or {SOLVER_STEP_NODES}")
        self.step_nodes = step_nodes
        self.delays = np.asarray(delays, dtype=float)
        self._h = float(derivative_scale)
        self._horizon = float(self.delays.max())
        self._times = np.empty(capacity)
        self._values = np.empty((capacity, len(self.delays), width), dtype=complex)
        self._count = np.zeros(1, dtype=np.int64)  # an array: the kernels update it
        self._senders = np.arange(len(self.delays))

    @property
    def _n(self) -> int:
        return int(self._count[0])

    @_n.setter
    def _n(self, n: int) -> None:
        self._count[0] = n

    def __len__(self) -> int:
        return self._n

    @property
    def derivative_scale(self) -> float:
        """h: a stored value x + i h x' carries its derivative x'."""
        return self._h

    def buffers(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(times, values, fill count (1,)): the storage the kernels
        (:mod:`coopmj.kernels.history`) reads and appends to in place. Valid until the next
        :meth:`make_room` or :meth:`push` that has to make room."""
        return self._times, self._values, self._count

    def make_room(self, t: float) -> None:
        """Make room for a step's samples from time t on if the buffers cannot hold them
        (as :meth:`push` does for one)."""
        if self._n + self.step_nodes > len(self._times):
            self._compact(t)

    def push(self, t: float, values: np.ndarray) -> None:
        """Store the broadcasts made at time t (times must not decrease)."""
        if self._n and t <= self._times[self._n - 1]:
            # A repeated time (e.g. a solver restart) replaces the last sample.
            self._n -= 1
        if self._n == len(self._times):
            self._compact(t)
        self._times[self._n] = t
        self._values[self._n] = values
        self._n += 1

    def _compact(self, t: float) -> None:
        # Keep one sample older than t - horizon so interpolation at the edge stays exact
        # (with steps of three: the whole step holding that sample).
        keep_from = max(0, int(np.searchsorted(self._times[: self._n], t - self._horizon)) - 1)
        keep_from -= keep_from % self.step_nodes
        kept = self._n - keep_from
        if kept > len(self._times) // 2:
            grow = len(self._times) * 2
            times, values = np.empty(grow), np.empty((grow,) + self._values.shape[1:], complex)
            times[:kept], values[:kept] = (
                self._times[keep_from : self._n],
                self._values[keep_from : self._n],
            )
            self._times, self._values = times, values
        else:
            self._times[:kept] = self._times[keep_from : self._n]
            self._values[:kept] = self._values[keep_from : self._n]
        self._n = kept

    def received(self, t: float, current: np.ndarray) -> np.ndarray:
        """What each sender's neighbours hold at time t: s_i(t - delta_i), shape like ``current``.

        ``current`` (m, width) are the values at t itself, not yet stored; they close the
        interpolation interval for delays shorter than the last stored step."""
        query = t - self.delays
        n = self._n
        if n == 0:
            return current.copy()
        times = self._times[:n]
        # Append (t, current) virtually as the newest sample.
        idx = np.searchsorted(times, query, side="right")  # first stored sample after query
        past = idx < n
        lo = np.clip(idx - 1, 0, n - 1)
        hi = np.minimum(idx, n - 1)
        t_lo, t_hi = times[lo], np.where(past, times[hi], t)
        v_lo = self._values[lo, self._senders]
        v_hi = np.where(past[:, None], self._values[hi, self._senders], current)
        span = t_hi - t_lo
        safe = np.where(span > 0, span, 1.0)
        u = np.clip(np.where(span > 0, (query - t_lo) / safe, 1.0), 0.0, 1.0)[:, None]
        dt = span[:, None]
        x0, x1 = v_lo.real, v_hi.real
        d0, d1 = v_lo.imag / self._h * dt, v_hi.imag / self._h * dt  # derivatives in u
        u2, u3 = u * u, u * u * u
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
        rate = np.where(dt > 0, slope / safe[:, None], v_hi.imag / self._h)
        out = value + 1j * self._h * rate
        if self.step_nodes == SOLVER_STEP_NODES:
            self._inside_steps(query, out)
        return out

    def _inside_steps(self, query: np.ndarray, values: np.ndarray) -> None:
        """Overwrite, in ``values``, the rows whose query falls inside the stored steps
        with the degree-7 Hermite interpolant of the step holding it."""
        n = self._n
        times = self._times[:n]
        for i, tq in enumerate(query):
            if n < 4 or not times[0] < tq <= times[n - 1]:
                continue  # before the first sample or past the last: as the cubic reads
            first = int(np.searchsorted(times, tq, side="left")) - 1
            first -= first % self.step_nodes
            x = self._values[first : first + 4, i]
            values[i] = hermite7(times[first : first + 4], x.real, x.imag / self._h, tq, self._h)


def hermite7(nodes: np.ndarray, x: np.ndarray, dx: np.ndarray, t: float, h: float) -> np.ndarray:
    """The degree-7 polynomial through values ``x`` (4, w) and derivatives ``dx`` (4, w) at
    a step's four ``nodes``, at time t: its value + i h its derivative (w,).

    Hermite's form on the cubic Lagrange polynomials L_q of the nodes (well conditioned,
    unlike monomials): p = sum_q [x_q (1 - 2 L_q'(t_q) (t - t_q)) + x'_q (t - t_q)] L_q^2."""
    value, slope = np.zeros(x.shape[1:]), np.zeros(x.shape[1:])
    for q in range(4):
        others = [nodes[r] for r in range(4) if r != q]
        den = np.prod([nodes[q] - o for o in others])
        f = [t - o for o in others]
        lag = f[0] * f[1] * f[2] / den
        lag_slope = (f[1] * f[2] + f[0] * f[2] + f[0] * f[1]) / den
        c = sum(1.0 / (nodes[q] - o) for o in others)  # L_q'(t_q)
        d = t - nodes[q]
        a = x[q] * (1 - 2 * c * d) + dx[q] * d
        value += a * lag * lag
        slope += (dx[q] - 2 * c * x[q]) * lag * lag + a * 2 * lag * lag_slope
    return value + 1j * h * slope
