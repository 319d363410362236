"""The random and scheduled processes of the network model (beyond the paper, issue 14):
packet loss, which links are up, and which robots have dropped out.

Each process is stepped once per control instant k (time k control_dt) by
:class:`.network.Network` and draws from its own generator, spawned from the scenario's
seed, so that a run repeats bit for bit and adding jitter does not change the losses drawn.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

__all__ = [
    "FAULT_KINDS",
    "Fault",
    "FaultTable",
    "GilbertElliott",
    "LinkProcess",
    "LossProcess",
    "RandomFailures",
]

FaultKind = Literal["stop_broadcasting", "stop_moving", "remove"]
FAULT_KINDS: tuple[FaultKind, ...] = ("stop_broadcasting", "stop_moving", "remove")


@dataclass(frozen=True)
class GilbertElliott:
    """A two-state (good/bad) loss chain per directed link: no loss in the good state,
    ``loss_in_bad`` in the bad one; the chain steps once per message sent."""

    p_good_to_bad: float
    p_bad_to_good: float
    loss_in_bad: float


@dataclass(frozen=True)
class RandomFailures:
    """An up link fails at rate ``rate`` [1/s] and stays down ``dwell_periods`` control
    periods, both directions at once."""

    rate: float
    dwell_periods: int


@dataclass(frozen=True)
class Fault:
    """Robot ``robot`` fails at control period ``period`` in the way ``kind`` says."""

    robot: int
    period: int
    kind: FaultKind


class LossProcess:
    """Which messages are lost: i.i.d. with probability p, or Gilbert-Elliott bursts."""

    def __init__(self, channels: int, loss: float | GilbertElliott, rng: np.random.Generator):
        self._loss, self._rng = loss, rng
        self._bad = np.zeros(channels, dtype=bool)  # every chain starts in the good state

    def lost(self, sending: np.ndarray) -> np.ndarray:
        """(C,) bool: the messages lost among those ``sending`` (C,) bool sends now."""
        loss, rng = self._loss, self._rng
        if isinstance(loss, GilbertElliott):
            u_step, u_loss = rng.random(len(sending)), rng.random(len(sending))
            flip = np.where(self._bad, u_step < loss.p_bad_to_good, u_step < loss.p_good_to_bad)
            # Only a channel that sends a message steps its chain.
            self._bad ^= flip & sending
            return sending & self._bad & (u_loss < loss.loss_in_bad)
        if loss <= 0:
            return np.zeros(len(sending), dtype=bool)
        return sending & (rng.random(len(sending)) < loss)


class LinkProcess:
    """Which links are up at control period k: the base graph, replaced from each switching
    time on by that entry's links, or the base graph with random failures; a removed robot's
    links are down from its fault on."""

    def __init__(
        self,
        base: np.ndarray,
        schedule: tuple[tuple[int, np.ndarray], ...],
        failures: RandomFailures | None,
        dt: float,
        rng: np.random.Generator,
    ):
        """``base`` (e,) bool: the base graph's links among all; ``schedule``: (period, (e,)
        bool) in increasing period."""
        self._base = base.copy()
        self._schedule = schedule
        self._failures = failures
        self._rng = rng
        self._down_until = np.zeros(len(base), dtype=np.int64)  # failed links: up again then
        self._p_fail = 0.0 if failures is None else -math.expm1(-failures.rate * dt)

    def active(self, k: int) -> np.ndarray:
        """(e,) bool: the links up during period k (call once per period, in order)."""
        active = self._base
        for period, links in self._schedule:
            if period <= k:
                active = links
        f = self._failures
        if f is None:
            return active.copy()
        # A link may fail from the period after it came up (or after t = 0) on: each up
        # period then ends with probability 1 - exp(-rate dt).
        up = self._down_until < k
        fail = up & (self._rng.random(len(up)) < self._p_fail)
        self._down_until[fail] = k + f.dwell_periods
        return active & (self._down_until <= k)


class FaultTable:
    """When each robot stops broadcasting, stops moving, leaves the graph, drops out."""

    def __init__(self, m: int, faults: tuple[Fault, ...]):
        never = np.iinfo(np.int64).max
        self.silent_from = np.full(m, never)  # stop_broadcasting or remove
        self.halted_from = np.full(m, never)  # stop_moving or remove: zero torque
        self.removed_from = np.full(m, never)  # remove: its links down
        self.inactive_from = np.full(m, never)  # any fault
        for f in faults:
            j, k = f.robot, f.period
            self.inactive_from[j] = min(self.inactive_from[j], k)
            if f.kind in ("stop_broadcasting", "remove"):
                self.silent_from[j] = min(self.silent_from[j], k)
            if f.kind in ("stop_moving", "remove"):
                self.halted_from[j] = min(self.halted_from[j], k)
            if f.kind == "remove":
                self.removed_from[j] = min(self.removed_from[j], k)

    def broadcasting(self, k: int) -> np.ndarray:
        return self.silent_from > k

    def halted(self, k: int) -> np.ndarray:
        return self.halted_from <= k

    def removed(self, k: int) -> np.ndarray:
        return self.removed_from <= k

    def active(self, k: int) -> np.ndarray:
        return self.inactive_from > k
