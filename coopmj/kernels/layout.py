"""Column layout of the controller's output buffer, shared by Python and the kernels.

One evaluation for m robots fills one (m, :data:`WIDTH`) float array
(:class:`coopmj.control.controller.ControlOutput` names its views); the law
(:mod:`.law`) and the plants' loops write and read it by these first columns. They are
plain module-level ints, so numba folds them into the kernels as compile-time constants.
"""

from __future__ import annotations

TAU = 0
"""(2) wheel torques (right, left) [N m]"""
A_HAT_DOT = 2
"""(2) update law (19)"""
FORCE = 4
"""(2) Bbar tau = (forward force [N], yaw torque [N m])"""
Z = 6
"""(3) tracking errors (9)"""
Z_DOT = 9
"""(3) their exact time derivative"""
DELTA = 12
"""(1) Delta_j"""
ETA = 13
"""(2) kinematic law (13)-(14) / (20)-(21)"""
ETA_DOT = 15
"""(2) its exact time derivative"""
NU_D = 17
"""(2) desired body velocity P^-1 eta"""
NU_D_DOT = 19
"""(2) its exact time derivative"""
E_NU = 21
"""(2) velocity error nu - nu_d"""
WIDTH = 23

COLUMNS: dict[str, tuple[int, int]] = {
    "tau": (TAU, TAU + 2),
    "a_hat_dot": (A_HAT_DOT, A_HAT_DOT + 2),
    "force": (FORCE, FORCE + 2),
    "z": (Z, Z + 3),
    "z_dot": (Z_DOT, Z_DOT + 3),
    "delta": (DELTA, DELTA + 1),
    "eta": (ETA, ETA + 2),
    "eta_dot": (ETA_DOT, ETA_DOT + 2),
    "nu_d": (NU_D, NU_D + 2),
    "nu_d_dot": (NU_D_DOT, NU_D_DOT + 2),
    "e_nu": (E_NU, E_NU + 2),
}
"""Field name -> (first, end) column of the output buffer, in column order."""
