"""History of broadcast values for the delayed-communication law (20)-(21), Theorem 2.

Each robot i broadcasts s_i = (z1_i + Delta_i, z2_i) (with its time derivative carried as
the imaginary part, see :mod:`coopmj.control.controller`); its neighbours use it delta_i
seconds later. The buffer keeps just enough past to cover the largest delay and
interpolates the stored samples with Hermite polynomials built from the values and their
time derivatives; the delayed derivative is that of the interpolant. Before t = delta_i
the earliest value is used (docs/math.md section 5). The read-out is compiled
(:func:`coopmj.kernels.history.received`); ``tests/oracle.py`` writes it a second time in
numpy, as the tests' check.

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

__all__ = ["SOLVER_STEP_NODES", "MessageHistory"]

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
