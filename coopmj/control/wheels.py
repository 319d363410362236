"""The robots' input matrix and a model-free velocity loop (eq. (6): Mbar nu' = Bbar tau).

For a differential-drive robot with wheel radius R and half axle L, Bbar = (1/R) [[1, 1],
[L, -L]] maps the wheel torques (right, left) to the body's forward force and yaw torque.
The law computes forces and turns them into torques with Bbar^-1 (in
:mod:`coopmj.kernels.law`); the plants and the analysis use the same maps here.
"""

from __future__ import annotations

import numpy as np

from ._arrays import stack_last

__all__ = ["body_forces", "velocity_loop", "wheel_torques"]


def wheel_torques(F: np.ndarray, R: np.ndarray, L: np.ndarray) -> np.ndarray:
    """tau = Bbar^-1 F, columns (right, left): tau_r,l = R (F_v / 2 +- F_w / (2 L))."""
    fv, fw = F[..., 0], F[..., 1]
    return stack_last(R * (0.5 * fv + fw / (2 * L)), R * (0.5 * fv - fw / (2 * L)))


def body_forces(tau: np.ndarray, R: np.ndarray | float, L: np.ndarray | float) -> np.ndarray:
    """F = Bbar tau: forward force (tau_r + tau_l) / R and yaw torque L (tau_r - tau_l) / R."""
    return stack_last((tau[..., 0] + tau[..., 1]) / R, L * (tau[..., 0] - tau[..., 1]) / R)


def velocity_loop(nu: np.ndarray, nu_d: np.ndarray, K: np.ndarray) -> np.ndarray:
    """F = -K (nu - nu_d): a fixed-gain velocity loop without a model (not in the paper; the
    plant brakes a removed robot with it, docs/network.md)."""
    return -K * (nu - nu_d)
