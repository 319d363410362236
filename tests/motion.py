"""States and motions shared by the law tests: robots near their slots, exact unicycle arcs."""

from __future__ import annotations

import numpy as np


def random_state(ctrl, rng, t: float = 0.7, spread: float = 0.5):
    """Poses around ``ctrl``'s formation slots at time t (``spread`` [m] per axis, 0.3
    ``spread`` [rad]) and body velocities near the reference's."""
    m = ctrl.size
    ref = ctrl.trajectory.jet(t)
    pose = np.column_stack(
        [
            ref.pose[0] + ctrl.offsets[:, 0],
            ref.pose[1] + ctrl.offsets[:, 1],
            np.full(m, ref.pose[2]),
        ]
    )
    pose += rng.uniform(-spread, spread, (m, 3)) * [1, 1, 0.3]
    nu = np.column_stack(
        [ref.speed + rng.uniform(-0.5, 0.5, m), ref.w1 + rng.uniform(-0.3, 0.3, m)]
    )
    return pose, nu


def arc(pose, nu, h: float):
    """Exact unicycle motion for time h at constant body velocity."""
    th = pose[:, 2] + nu[:, 1] * h
    x = pose[:, 0] + nu[:, 0] / nu[:, 1] * (np.sin(th) - np.sin(pose[:, 2]))
    y = pose[:, 1] - nu[:, 0] / nu[:, 1] * (np.cos(th) - np.cos(pose[:, 2]))
    return np.column_stack([x, y, th])
