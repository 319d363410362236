"""History of broadcast values for the delayed-communication law (20)-(21), Theorem 2.

Each robot i broadcasts s_i = (z1_i + Delta_i, z2_i) (with its time derivative carried as
the imaginary part, see :mod:`coopmj.control.controller`); its neighbours use it delta_i
seconds later. The buffer keeps just enough past to cover the largest delay and
interpolates between stored samples with cubic Hermite polynomials built from the values
and their time derivatives, so the delayed signal stays smooth (an adaptive ODE solver
then keeps long steps) and its derivative is that of the interpolant. Before t = delta_i the earliest value is used
(docs/math.md section 5).
"""

from __future__ import annotations

import numpy as np

__all__ = ["MessageHistory"]


class MessageHistory:
    """Past broadcasts of m robots, each received ``delays[i]`` seconds late."""

    def __init__(
        self, delays: np.ndarray, derivative_scale: float, width: int = 2, capacity: int = 1024
    ):
        """``derivative_scale`` h: a stored value x + i h x' carries its derivative x'."""
        self.delays = np.asarray(delays, dtype=float)
        self._h = float(derivative_scale)
        self._horizon = float(self.delays.max())
        self._times = np.empty(capacity)
        self._values = np.empty((capacity, len(self.delays), width), dtype=complex)
        self._count = np.zeros(1, dtype=np.int64)  # an array: the compiled twin updates it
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
        """(times, values, fill count (1,)): the storage the compiled twin
        (:mod:`._compiled_delay`) reads and appends to in place. Valid until the next
        :meth:`make_room` or :meth:`push` that has to make room."""
        return self._times, self._values, self._count

    def make_room(self, t: float) -> None:
        """Make room for a sample at time t if the buffers are full (as :meth:`push` does)."""
        if self._n == len(self._times):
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
        # Keep one sample older than t - horizon so interpolation at the edge stays exact.
        keep_from = max(0, int(np.searchsorted(self._times[: self._n], t - self._horizon)) - 1)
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
        return value + 1j * self._h * rate
