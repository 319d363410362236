"""Desired trajectories (x_d, y_d, theta_d) with analytic derivatives, in chained form (eq. 8).

A trajectory is a planar curve whose heading is the direction of its velocity, so
x_d' sin(theta_d) - y_d' cos(theta_d) = 0 holds by construction. From the position's
derivatives up to order four we get everything laws (13)-(14) and their time derivative
need: q_d, w1 = theta_d', w1', w1'', w2 = q_d2' and w2'.

Every function broadcasts over ``t`` (a float or an array of times).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ..kernels.records import CIRCLE, FIGURE8
from ._arrays import stack_last
from .chained import to_chained

__all__ = [
    "Circle",
    "Figure8",
    "Line",
    "ReferenceJet",
    "Trajectory",
    "TrajectoryKind",
    "AssumptionError",
    "check_assumption2",
    "pack_reference",
]


Series = Any
"""A float at a scalar t, an array over an array of times (numpy's arithmetic treats both
alike; a union would make every use site narrow it)."""

TrajectoryKind = Literal["circle", "figure8", "line"]
"""The reference families: :class:`Circle`, :class:`Figure8`, :class:`Line`."""


@dataclass(frozen=True)
class ReferenceJet:
    """The reference at time t and the derivatives the controller needs (eq. 8, n = 3)."""

    pose: np.ndarray  # (..., 3): x_d, y_d, theta_d
    speed: Series  # v_d, signed forward speed
    qd: np.ndarray  # (..., 3) chained reference q_d
    w1: Series  # theta_d'
    w1_dot: Series
    w1_ddot: Series
    w2: Series  # q_d2'
    w2_dot: Series


class Trajectory:
    """A planar curve driven forward along its tangent.

    Subclasses give ``derivatives(t)``: an array (5, 2, ...) of d^k/dt^k (x, y), k = 0..4,
    and ``heading(t)``: a continuous (unwrapped) theta_d.
    """

    period: float | None = None
    """Seconds after which the motion repeats (the heading up to whole turns); None: never."""

    def derivatives(self, t: np.ndarray) -> np.ndarray:  # pragma: no cover - interface
        raise NotImplementedError

    def heading(self, t: np.ndarray) -> np.ndarray:  # pragma: no cover - interface
        raise NotImplementedError

    def jet(self, t: float | np.ndarray) -> ReferenceJet:
        """Reference pose, chained q_d and w1, w1', w1'', w2, w2' at time(s) t (eq. 8)."""
        if np.ndim(t) == 0:
            # The controller and the recorder ask for the same instant: compute it once.
            cached = getattr(self, "_cached", None)
            if cached is not None and cached[0] == t:
                return cached[1]
            jet = self._jet(np.asarray(t, dtype=float))
            self._cached = (t, jet)
            return jet
        return self._jet(np.asarray(t, dtype=float))

    def chained_reference(self, t: float | np.ndarray) -> np.ndarray:
        """(q_d1, q_d2, q_d3, w1, w1', w1'', w2, w2') at time(s) t, stacked on the last axis:
        what the control law reads of the reference (eq. 8)."""
        j = self.jet(t)
        return stack_last(
            j.qd[..., 0], j.qd[..., 1], j.qd[..., 2], j.w1, j.w1_dot, j.w1_ddot, j.w2, j.w2_dot
        ).astype(float)

    def _jet(self, t: np.ndarray) -> ReferenceJet:
        d = self.derivatives(t)
        (x, y), (x1, y1), (x2, y2), (x3, y3), (x4, y4) = d
        theta = self.heading(t)
        # theta' = N / D with N the cross product of velocity and acceleration, D = |velocity|^2.
        # Writing N = f D and differentiating twice gives f' and f'' without atan2.
        den = x1 * x1 + y1 * y1
        num = x1 * y2 - y1 * x2
        num1 = x1 * y3 - y1 * x3
        num2 = x2 * y3 + x1 * y4 - y2 * x3 - y1 * x4
        den1 = 2.0 * (x1 * x2 + y1 * y2)
        den2 = 2.0 * (x2 * x2 + x1 * x3 + y2 * y2 + y1 * y3)
        w1 = num / den
        w1_dot = (num1 - w1 * den1) / den
        w1_ddot = (num2 - 2.0 * w1_dot * den1 - w1 * den2) / den
        # Signed forward speed along theta_d (negative if the curve is driven backwards).
        speed = x1 * np.cos(theta) + y1 * np.sin(theta)
        speed_dot = np.sign(speed) * den1 / (2.0 * np.sqrt(den))
        pose = stack_last(x, y, theta)
        qd = to_chained(pose)
        # q_d2' = v_d - w1 q_d3 (chained inputs), and q_d3' = w1 q_d2 (eq. 8).
        w2 = speed - w1 * qd[..., 2]
        w2_dot = speed_dot - w1_dot * qd[..., 2] - w1 * w1 * qd[..., 1]
        return ReferenceJet(pose, speed, qd, w1, w1_dot, w1_ddot, w2, w2_dot)


def _harmonic(amplitude: float, rate: float, phase: float, t: np.ndarray) -> np.ndarray:
    """d^k/dt^k of amplitude * sin(rate t + phase), k = 0..4, stacked on axis 0."""
    return np.stack(
        [amplitude * rate**k * np.sin(rate * t + phase + k * np.pi / 2) for k in range(5)]
    )


class Circle(Trajectory):
    """x_d = c_x + r sin(w t), y_d = c_y - r cos(w t), theta_d = w t (the paper's section 4 with
    r = 40, w = 2, c = 0); a negative rate drives clockwise, still forward."""

    def __init__(self, radius: float, rate: float, center: tuple[float, float] = (0.0, 0.0)):
        self.radius, self.rate, self.center = float(radius), float(rate), tuple(map(float, center))
        self.period = 2 * np.pi / abs(self.rate)

    def derivatives(self, t: np.ndarray) -> np.ndarray:
        dx = _harmonic(self.radius, self.rate, 0.0, t)
        dy = -_harmonic(self.radius, self.rate, np.pi / 2, t)
        dx[0] += self.center[0]
        dy[0] += self.center[1]
        return np.stack([dx, dy], axis=1)

    def heading(self, t: np.ndarray) -> np.ndarray:
        return self.rate * t + (np.pi if self.rate * self.radius < 0 else 0.0)

    def _closed_form(self, t, lib=np):
        """x_d, y_d, theta_d and the chained q_d2, q_d3 at t: with ``lib`` = math on one float
        (numpy's per-call cost on 0-d arrays is most of a control step for a few robots),
        with numpy on arrays."""
        w, r = self.rate, self.radius
        x = self.center[0] + r * lib.sin(w * t)
        y = self.center[1] - r * lib.cos(w * t)
        theta = self.heading(t)
        c, s = lib.cos(theta), lib.sin(theta)
        return x, y, theta, x * c + y * s, x * s - y * c

    def _jet(self, t: np.ndarray) -> ReferenceJet:
        # Closed form of the generic jet (w1 constant, speed constant): the hot path of
        # every circle scenario. The generic one is checked against it in the tests.
        w, speed = self.rate, abs(self.radius * self.rate)
        if t.ndim == 0:
            x, y, theta, qd2, qd3 = self._closed_form(float(t), math)
            return ReferenceJet(
                np.array([x, y, theta]),
                speed,
                np.array([theta, qd2, qd3]),
                w,
                0.0,
                0.0,
                speed - w * qd3,
                -w * w * qd2,
            )
        x, y, theta, qd2, qd3 = self._closed_form(t)
        zero = 0.0 * t
        return ReferenceJet(
            stack_last(x, y, theta),
            speed + zero,
            stack_last(theta, qd2, qd3),
            w + zero,
            zero,
            zero,
            speed - w * qd3,
            -w * w * qd2,
        )

    def chained_reference(self, t: float | np.ndarray) -> np.ndarray:
        # The closed form without building a jet: the ideal plant asks at every right-hand
        # side evaluation, the MuJoCo loop for blocks of control instants.
        w, speed = self.rate, abs(self.radius * self.rate)
        if np.ndim(t) == 0:
            _, _, theta, qd2, qd3 = self._closed_form(float(t), math)
            return np.array([theta, qd2, qd3, w, 0.0, 0.0, speed - w * qd3, -w * w * qd2])
        t = np.asarray(t, dtype=float)
        _, _, theta, qd2, qd3 = self._closed_form(t)
        zero = np.zeros_like(t)
        return stack_last(theta, qd2, qd3, w + zero, zero, zero, speed - w * qd3, -w * w * qd2)


class Figure8(Trajectory):
    """Lemniscate of Gerono: x_d = c_x + a sin(w t), y_d = c_y + (a/2) sin(2 w t).

    Its heading swings back and forth without completing a turn, so one branch of atan2
    centred on the middle of its range is continuous."""

    def __init__(self, radius: float, rate: float, center: tuple[float, float] = (0.0, 0.0)):
        self.radius, self.rate, self.center = float(radius), float(rate), tuple(map(float, center))
        self.period = 2 * np.pi / abs(self.rate)
        d = self.derivatives(np.linspace(0.0, self.period, 4001))
        swing = np.unwrap(np.arctan2(d[1, 1], d[1, 0]))
        self._mid = 0.5 * (swing.max() + swing.min())

    def derivatives(self, t: np.ndarray) -> np.ndarray:
        dx = _harmonic(self.radius, self.rate, 0.0, t)
        dy = _harmonic(self.radius / 2, 2 * self.rate, 0.0, t)
        dx[0] += self.center[0]
        dy[0] += self.center[1]
        return np.stack([dx, dy], axis=1)

    def heading(self, t: np.ndarray) -> np.ndarray:
        d = self.derivatives(t)
        c, s = np.cos(self._mid), np.sin(self._mid)
        vx, vy = d[1, 0], d[1, 1]
        return self._mid + np.arctan2(c * vy - s * vx, c * vx + s * vy)


class Line(Trajectory):
    """A straight line at constant speed. It violates Assumption 2 (w1 = 0): it exists so that
    scenarios asking for it are refused with the reason."""

    def __init__(self, speed: float, heading: float = 0.0, start: tuple[float, float] = (0.0, 0.0)):
        self.speed, self.angle, self.start = float(speed), float(heading), tuple(map(float, start))

    def derivatives(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        out = np.zeros((5, 2) + t.shape)
        vx, vy = self.speed * np.cos(self.angle), self.speed * np.sin(self.angle)
        out[0, 0], out[0, 1] = self.start[0] + vx * t, self.start[1] + vy * t
        out[1, 0], out[1, 1] = vx, vy
        return out

    def heading(self, t: np.ndarray) -> np.ndarray:
        return np.full(np.shape(t), self.angle)


CHECK_SAMPLES = 200_001
"""Most instants a reference check samples."""


def check_times(trajectory: Trajectory, duration: float, window: float = 10.0) -> np.ndarray:
    """Instants that show all of a reference's motion over [0, duration]: every 5 ms (at
    least 2001 instants) over one period plus ``window`` when it repeats, or over the whole
    duration, at most :data:`CHECK_SAMPLES` instants."""
    horizon = duration if trajectory.period is None else min(duration, trajectory.period + window)
    n = min(CHECK_SAMPLES, max(2001, int(horizon / 0.005) + 1))
    return np.linspace(0.0, horizon, n)


class AssumptionError(ValueError):
    """A reference violates the nonholonomic constraint or the paper's Assumption 2."""


def check_assumption2(
    trajectory: Trajectory,
    duration: float,
    window: float = 10.0,
    excitation: float = 1e-6,
    q2_bound: float = 1e4,
) -> None:
    """Check numerically, over [0, duration], that the reference is admissible.

    - speed stays away from zero (the heading is defined) and the nonholonomic constraint
      x_d' sin(theta_d) - y_d' cos(theta_d) = 0 holds;
    - Assumption 2: w1 is persistently exciting, the integral of w1^2 over every window of
      ``window`` seconds (or the whole run if shorter) is at least ``excitation``;
    - q_d2 stays bounded (|q_d2| <= q2_bound).

    A periodic reference is checked over one period plus a window (what follows repeats
    it), so the cost does not grow with the duration; an aperiodic one over at most
    :data:`CHECK_SAMPLES` instants.

    Raises :class:`AssumptionError` saying which condition fails and by how much.
    """
    t = check_times(trajectory, duration, window)
    jet = trajectory.jet(t)
    d = trajectory.derivatives(t)
    speed = np.hypot(d[1, 0], d[1, 1])
    if speed.min() < 1e-6:
        raise AssumptionError(
            f"the reference stops (speed {speed.min():.2g} m/s at "
            f"t = {t[speed.argmin()]:.3g} s): its heading is undefined there"
        )
    theta = jet.pose[:, 2]
    residual = np.abs(d[1, 0] * np.sin(theta) - d[1, 1] * np.cos(theta))
    if residual.max() > 1e-8 * max(1.0, speed.max()):
        raise AssumptionError(
            f"the reference violates the nonholonomic constraint "
            f"(side speed {residual.max():.3g} m/s)"
        )
    span = min(window, duration)
    dt = t[1] - t[0]
    cumulative = np.concatenate([[0.0], np.cumsum(0.5 * (jet.w1[1:] ** 2 + jet.w1[:-1] ** 2) * dt)])
    k = max(1, int(round(span / dt)))
    worst = float(np.min(cumulative[k:] - cumulative[:-k]))
    if worst < excitation:
        raise AssumptionError(
            f"violates Assumption 2: w1 = theta_d' is not persistently exciting (the integral "
            f"of w1^2 over a {span:g} s window falls to {worst:.3g}, needs >= {excitation:g}); "
            f"a reference that does not turn, such as a straight line, cannot be tracked by "
            f"this chained-form law"
        )
    q2 = np.abs(jet.qd[:, 1]).max()
    if q2 > q2_bound:
        raise AssumptionError(
            f"violates Assumption 2: q_d2 is unbounded (reaches {q2:.3g} m, allowed {q2_bound:g})"
        )


def pack_reference(trajectory: Trajectory) -> np.ndarray:
    """The parameters the compiled reference (:mod:`coopmj.kernels.reference`) reads: (7,)
    kind, radius, rate, centre x, centre y, heading constant (circle: theta_d at t = 0;
    figure eight: the middle of its heading's swing). Raises ValueError for a reference
    without a compiled form."""
    if isinstance(trajectory, Circle):
        kind, const = CIRCLE, float(trajectory.heading(np.zeros(())))
    elif isinstance(trajectory, Figure8):
        kind, const = FIGURE8, float(trajectory._mid)
    else:
        raise ValueError(f"no compiled form of the reference {type(trajectory).__name__}")
    r, w, (cx, cy) = trajectory.radius, trajectory.rate, trajectory.center
    return np.array([kind, r, w, cx, cy, const, 0.0])
