"""Real-time pacing of the viewer: which simulated time to show at a wall-clock instant.

The simulated time due is ``t0 + speed * (now - wall0)`` from an anchor set when playing
starts, the speed changes, or the state jumps (reset, seek). A source advances in whole
steps up to that time and never past it, so the error does not accumulate: after any
number of ticks the shown time lags the due time by less than one step. (Advancing by
``speed x tick`` from wherever the last tick ended overshoots by up to a step per tick:
with 10 ms control periods and 60 Hz ticks, that ran at 1.2x real time.)

A plant slower than real time falls behind; beyond ``max_lag`` wall seconds the anchor
moves to where the plant is, so that it runs as fast as it can instead of racing to
catch up later. The rate shown is measured, over the last seconds of playing.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable

__all__ = ["Pacer"]


class Pacer:
    """Simulated time due now, anchored at (wall time, simulated time, speed).

    ``clock`` is a seconds counter (``time.perf_counter`` by default; tests pass a fake)."""

    def __init__(
        self,
        clock: Callable[[], float] = time.perf_counter,
        *,
        max_lag: float = 0.25,
        window: float = 2.0,
    ):
        self.clock, self.max_lag, self.window = clock, max_lag, window
        self.speed = 1.0
        self.anchor(0.0)

    def anchor(self, sim_t: float, speed: float | None = None) -> None:
        """From now on, time ``sim_t`` advancing at ``speed`` (unchanged if None); the
        measured rate starts over (a jump in time is no speed)."""
        if speed is not None:
            self.speed = float(speed)
        self._wall0, self._sim0 = self.clock(), float(sim_t)
        self._samples: deque[tuple[float, float]] = deque([(self._wall0, self._sim0)])

    def due(self, sim_t: float) -> float:
        """The simulated time to reach now, given the source stands at ``sim_t``; when the
        source is more than ``max_lag`` wall seconds behind, the anchor moves to it first."""
        now = self.clock()
        target = self._sim0 + self.speed * (now - self._wall0)
        if target - sim_t > self.speed * self.max_lag:
            # Keep the measured samples: they show the real (slower) rate.
            self._wall0, self._sim0 = now, float(sim_t)
            target = float(sim_t)
        return target

    def record(self, sim_t: float) -> None:
        """Note where the source stands now, for :meth:`rate`."""
        now = self.clock()
        self._samples.append((now, float(sim_t)))
        while len(self._samples) > 2 and now - self._samples[1][0] >= self.window:
            self._samples.popleft()

    def rate(self) -> float | None:
        """Simulated seconds per wall second over the last ``window`` seconds of playing;
        None until a tenth of a second has been measured."""
        (w0, s0), (w1, s1) = self._samples[0], self._samples[-1]
        if w1 - w0 < 0.1:
            return None
        return (s1 - s0) / (w1 - w0)
