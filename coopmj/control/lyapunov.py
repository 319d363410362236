"""The Lyapunov functions of Lemma 3 and Theorem 1, for the recorder and the analysis.

Only an evaluator calls :func:`lyapunov_dynamic`: it needs the true (or effective)
parameters, which no controller knows.
"""

from __future__ import annotations

import numpy as np

__all__ = ["lyapunov_dynamic", "lyapunov_kinematic"]


def lyapunov_kinematic(z: np.ndarray) -> np.ndarray:
    """V = 1/2 sum_i z_ij^2 per robot (proof of Lemma 3); sum over robots for the group's V."""
    return 0.5 * np.sum(z * z, axis=-1)


def lyapunov_dynamic(
    z: np.ndarray, e_nu: np.ndarray, a_tilde: np.ndarray, inertia: np.ndarray, Gamma: np.ndarray
) -> np.ndarray:
    """Per-robot terms of V in the proof of Theorem 1:
    1/2 (|z|^2 + e_nu^T Mbar e_nu + a_tilde^T Gamma^-1 a_tilde); ``inertia`` (m, 2) = (m, I)
    are the true (or effective) parameters, which only an evaluator may know."""
    return 0.5 * (
        np.sum(z * z, -1)
        + np.sum(inertia * e_nu * e_nu, -1)
        + np.sum(a_tilde * a_tilde / Gamma, -1)
    )
