"""Physical events during a MuJoCo run, beyond the paper: pushes and payload changes.

Both act on the engine only; the controller is never told. They take effect at control
period boundaries (a period's torques are held, and so is its external wrench), which is
what lets the compiled block loop run unchanged between events: the plant cuts its blocks
at :meth:`EventSchedule.next_period` and calls :meth:`EventSchedule.apply` there.

- A push sets ``xfrc_applied`` of the robot's chassis (a world-frame force and torque at
  its centre of mass, here the axle midpoint) to the sum of the pushes active in the
  period, so overlapping pushes add up and each ends exactly when it should.
- A payload change adds mass and yaw inertia to the chassis body in the compiled model;
  MuJoCo's ``mj_setConst`` then re-derives what depends on them (subtree masses, the
  constant parts of the inertia matrix), on a scratch MjData because it overwrites the
  state it is given. The truth the metrics compare the estimates with (the effective
  parameters) is read back from the model afterwards.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

__all__ = ["EventSchedule", "Payload", "Push", "period_of"]


def period_of(t: float, dt: float) -> int:
    """The first control period that starts at or after ``t`` (its index k, at k dt)."""
    return max(0, math.ceil(t / dt - 1e-9))


@dataclass(frozen=True)
class Push:
    """A constant wrench on robot ``robot`` over control periods ``start <= k < stop``."""

    robot: int
    start: int
    stop: int
    force: tuple[float, float]
    """World-frame [fx, fy] [N]."""
    torque: float
    """Yaw torque [N m]."""


@dataclass(frozen=True)
class Payload:
    """``mass`` [kg] and yaw ``inertia`` [kg m^2] added to robot ``robot`` at period ``at``."""

    robot: int
    at: int
    mass: float
    inertia: float


class EventSchedule:
    """The pushes and payload changes of one run, by control period.

    Parameters
    ----------
    pushes, payloads
        The events, in control periods (:func:`period_of`).
    chassis
        (m,) body id of each robot's chassis in the compiled model.
    """

    def __init__(self, pushes: tuple[Push, ...], payloads: tuple[Payload, ...], chassis):
        self.pushes, self.payloads = pushes, payloads
        self.chassis = np.asarray(chassis, dtype=int)
        marks = {p.start for p in pushes} | {p.stop for p in pushes} | {p.at for p in payloads}
        self._marks = sorted(marks)
        self._i = 0  # marks already applied
        self._scratch: mujoco.MjData | None = None

    def next_period(self) -> float:
        """The next period at which something changes (inf when nothing is left)."""
        return self._marks[self._i] if self._i < len(self._marks) else math.inf

    def apply(self, k: int, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        """Bring the engine to what period ``k`` needs, if an event falls at or before it;
        True if masses or inertias changed (the caller then re-reads the truth)."""
        if self.next_period() > k:
            return False
        while self._i < len(self._marks) and self._marks[self._i] <= k:
            self._i += 1
        wrench = np.zeros((len(self.chassis), 6))
        for p in self.pushes:
            if p.start <= k < p.stop:
                wrench[p.robot, :2] += p.force
                wrench[p.robot, 5] += p.torque
        data.xfrc_applied[self.chassis] = wrench
        changed = False
        for load in self.payloads:
            if load.at == k:
                body = self.chassis[load.robot]
                model.body_mass[body] += load.mass
                inertia = model.body_inertia[body]
                inertia[2] += load.inertia
                # MuJoCo checks ixx + iyy >= izz; roll and pitch are outside the planar model.
                inertia[:2] = np.maximum(inertia[:2], 0.5 * inertia[2])
                changed = True
        if changed:
            if self._scratch is None:
                self._scratch = mujoco.MjData(model)
            mujoco.mj_setConst(model, self._scratch)
        return changed
