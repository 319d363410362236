"""Parameter convergence: how far the estimates of (19) are from the effective values, and
how much the run excites them (persistent excitation).

Theorem 1 promises bounded estimates and convergent tracking errors, not convergent
estimates: a_hat_j tends to a_j only when the regressor of (18)-(19) is persistently
exciting. In body velocities (docs/math.md section 4) that regressor is
Y_j = diag(v_d', omega_d') (the update is a_hat' = -Gamma Y^T e_nu, kernels/law.py),
so the two functions here are the two halves of the question "did the estimates converge,
and could they have?".
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "EXCITATION_WINDOW",
    "estimate_error",
    "estimate_error_unweighted",
    "excitation",
    "settling_time",
]

EXCITATION_WINDOW = 10.0
"""Length T [s] of the sliding window of :func:`excitation`."""


def estimate_error(estimates: np.ndarray, params_true: np.ndarray) -> np.ndarray:
    """The relative estimate error ||(a_hat - a) / a|| (componentwise relative, then the
    Euclidean norm) per sample and robot, (n, m) from (n, m, 2) arrays of (m [kg], I [kg m^2]).

    Componentwise because the two parameters differ by about 50x in magnitude (4 kg against
    0.08 kg m^2) and in units: the issue's ||a_hat - a|| / ||a|| (:func:`estimate_error_
    unweighted`) is in effect the mass error alone and would call a run with the inertia
    estimate off by 100 % converged. This one is below 0.1 only if both are within 10 %.
    ``params_true`` are the effective values the plant reports (on MuJoCo they include the
    wheels' spin inertia), which is what (19) can converge to.
    """
    return np.linalg.norm((estimates - params_true) / params_true, axis=-1)


def estimate_error_unweighted(estimates: np.ndarray, params_true: np.ndarray) -> np.ndarray:
    """||a_hat - a|| / ||a|| per sample and robot, (n, m), as the issue writes it: dominated
    by the mass (see :func:`estimate_error`)."""
    return np.linalg.norm(estimates - params_true, axis=-1) / np.linalg.norm(params_true, axis=-1)


def excitation(
    time: np.ndarray, nu_d_dot: np.ndarray, window: float = EXCITATION_WINDOW
) -> np.ndarray:
    """lambda_min of int_{t-T}^{t} Y_j^T Y_j dtau per sample and robot, (n, m), with the
    regressor Y_j = diag(v_d', omega_d') of (18)-(19) from ``nu_d_dot`` (n, m, 2).

    Why this measures excitation: with a_tilde = a - a_hat, (19) reads
    a_tilde' = Gamma Y^T e_nu, and e_nu is driven by Y a_tilde through (18). Standard
    adaptive-control theory (persistent excitation, e.g. Ioannou & Sun, Robust Adaptive
    Control, section 4.3) makes a_tilde tend to zero, exponentially, when there are
    T, alpha > 0 with int_{t-T}^{t} Y^T Y >= alpha I for all t: every direction of the
    parameter space is excited in every window. lambda_min of that integral is the largest
    such alpha for the window ending at t; while it stays bounded away from zero the
    estimates converge, where it tends to zero (a steady circle: v_d' and omega_d' vanish
    once the formation has converged) they stop wherever they are, which (18)-(19) allow.

    Y is diagonal, so the integral is diag(int v_d'^2, int omega_d'^2) and lambda_min is the
    smaller of the two (SI units: m^2/s^3 for the mass' channel, rad^2/s^3 for the
    inertia's; the series is recorded in those units, unscaled). Over the first T seconds
    the window is [0, t]. The integral is the trapezoid rule over the recorded samples
    (nu_d' is smooth between them: it is the derivative of the kinematic law's output).
    """
    n = len(time)
    y2 = np.asarray(nu_d_dot, float) ** 2  # the diagonal of Y^T Y
    if n < 2:
        return np.zeros(y2.shape[:2])
    steps = 0.5 * (y2[1:] + y2[:-1]) * np.diff(time)[:, None, None]
    cumulative = np.concatenate([np.zeros((1,) + y2.shape[1:]), np.cumsum(steps, axis=0)])
    start = np.maximum(time - window, time[0])
    k = np.clip(np.searchsorted(time, start, side="right") - 1, 0, n - 2)
    w = ((start - time[k]) / (time[k + 1] - time[k]))[:, None, None]
    at_start = cumulative[k] + w * (cumulative[k + 1] - cumulative[k])
    return (cumulative - at_start).min(axis=-1)


def settling_time(
    time_s: np.ndarray, error: np.ndarray, threshold: float | None, complete: bool = True
) -> float:
    """The first recorded time after which ``error`` stays below ``threshold`` to the end of
    the run: ``t_k`` with ``error[j] < threshold`` for all ``j >= k`` (the time the error
    last enters the bound, at the resolution of the recorded samples; strictly below, as
    ``expect`` checks it). NaN if the last sample is not below it, if there is no
    threshold, or if the run did not complete (what it would have done later is unknown).

    ``run``'s ``settling_time_s`` (the formation error, eq. (22), against
    ``expect.formation_error_below``) and the sweep's convergence times are this.
    """
    if threshold is None or not complete or len(error) == 0:
        return math.nan
    above = np.flatnonzero(~(np.asarray(error) < threshold))  # NaN counts as above
    if len(above) == 0:
        return float(time_s[0])
    last = above[-1]
    return math.nan if last == len(error) - 1 else float(time_s[last + 1])
