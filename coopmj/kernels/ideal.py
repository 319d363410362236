"""Compiled kernels of the ideal plant (numba): the closed loop's right-hand side and
scipy's DOP853 around it, so that a whole record interval runs in one call.

The right-hand side (:func:`rhs`) is :meth:`coopmj.plants.ideal.IdealPlant`'s reduced model (6) with
the law (:mod:`.law`: laws (13)-(14) / (20)-(21) under
(18)-(19), command limits, projection, freeze) evaluated on the estimates clipped to the
projection box, the reference (:mod:`.reference`) and, with delays, the broadcasts read
from the stored history (:mod:`.history`).

The integrator (:func:`advance`) is scipy's ``DOP853`` step for step: the same tableau
(passed in from ``scipy.integrate.DOP853``, :class:`Tableau`), initial step selection,
error norm (the 5th/3rd-order blend of Hairer's DOP853), step-size controller (safety 0.9,
factors 0.2 to 10, no growth right after a rejection), minimum step and ``max_step``. Only
the order of floating-point sums differs (loops here, BLAS there). Where scipy builds the
dense output after every step, this builds it only for a step that holds the requested
time, and evaluates it there alone.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from . import layout
from .history import push, received
from .jit import kernel
from .law import evaluate_current, finish_law, local_terms
from .records import Law
from .reference import chained_reference

# error_model="numpy": a division by zero gives inf or NaN, as in scipy's numpy arithmetic,
# so a diverging run ends in the same non-finite state or too small step, not an exception.
_JIT = dict(error_model="numpy")

# scipy.integrate._ivp.rk: the step-size controller's constants.
SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0
N_STAGES = 12
ERROR_EXPONENT = -1.0 / 8.0  # -1 / (error estimator order 7 + 1)

# The solver's scalar state (a float array, kept between calls).
T, H_ABS, T_OLD, H_PREV, DENSE, NFEV, T_BOUND, RTOL, ATOL, MAX_STEP = range(10)
SOLVER_WIDTH = 10

# advance()'s outcomes.
OK, TOO_SMALL_STEP, NOT_FINITE, FINISHED, HISTORY_FULL = range(5)
TOO_SMALL_MESSAGE = "Required step size is less than spacing between numbers."
"""scipy's message for a step that would be below the spacing of floats."""


class IdealLoop(NamedTuple):
    """The closed loop the integrator's kernels evaluate (:func:`rhs`)."""

    model: np.ndarray
    """(m, 4) the true mass and inertia, the wheels' R and L."""
    clip: bool
    """Clip the estimates to the law's projection box before the law sees them."""
    reference: np.ndarray
    """The packed reference (:func:`coopmj.control.reference.pack_reference`)."""
    history: tuple
    """(times, values, count, delays, h, step_nodes): the broadcast history
    (:class:`coopmj.control.delay.MessageHistory`); ``count`` of -1: no delays, every
    broadcast received at once."""
    law: Law
    """The law's constants."""


class Tableau(NamedTuple):
    """DOP853's coefficients as scipy holds them (``scipy.integrate.DOP853``)."""

    A: np.ndarray
    """(16, 16) stage coefficients: the 12 stages, the final one (B) and the 3 extra
    stages of the dense output."""
    B: np.ndarray
    """(12,) weights of the 8th-order solution."""
    C: np.ndarray
    """(16,) stage times."""
    E3: np.ndarray
    """(13,) 3rd-order error estimator."""
    E5: np.ndarray
    """(13,) 5th-order error estimator."""
    D: np.ndarray
    """(4, 16) dense output's higher coefficients."""


def dop853_tableau() -> Tableau:
    """scipy's DOP853 tableau, packed for the kernels."""
    from scipy.integrate import DOP853

    n = DOP853.n_stages
    assert n == N_STAGES and DOP853.error_estimator_order == 7
    A = np.zeros((16, 16))
    A[:n, :n] = DOP853.A
    A[n + 1 :] = DOP853.A_EXTRA
    C = np.zeros(16)
    C[:n] = DOP853.C
    C[n + 1 :] = DOP853.C_EXTRA
    return Tableau(
        *(
            np.ascontiguousarray(a, dtype=float)
            for a in (A, DOP853.B, C, DOP853.E3, DOP853.E5, DOP853.D)
        )
    )


@kernel(**_JIT)
def work_arrays(m):
    """Scratch arrays of one right-hand side evaluation for m robots: pose, nu, a_hat,
    the reference, the law's outputs, its broadcasts s and those received, q3, z, Delta,
    and the law's creep buffer (theta_hat zero: the ideal plant has no creep to estimate,
    and nothing here integrates it)."""
    return (
        np.empty((m, 3)),
        np.empty((m, 2)),
        np.empty((m, 2)),
        np.empty(8),
        np.empty((m, layout.WIDTH)),
        np.empty((m, 2), np.complex128),
        np.empty((m, 2), np.complex128),
        np.empty(m, np.complex128),
        np.empty((m, 3), np.complex128),
        np.empty(m, np.complex128),
        np.zeros((m, 2)),
    )


@kernel(**_JIT)
def split(y, bounds, clip, pose, nu, a_hat):
    """The state y = (poses, body velocities, estimates) into its parts, the estimates
    clipped to the projection box ``bounds`` when ``clip`` (:meth:`.ideal.IdealPlant`)."""
    m = pose.shape[0]
    for j in range(m):
        for i in range(3):
            pose[j, i] = y[3 * j + i]
        for i in range(2):
            nu[j, i] = y[3 * m + 2 * j + i]
            a = y[5 * m + 2 * j + i]
            if clip:
                a = min(max(a, bounds[i, 0]), bounds[i, 1])
            a_hat[j, i] = a


@kernel(**_JIT)
def rhs(t, y, loop, w, dydt):
    """y' of the closed loop at (t, y) into ``dydt``: (6) driven by the law's torques,
    x' = v cos(theta), y' = v sin(theta), theta' = omega, m_j v' = (tau_r + tau_l) / R,
    I_j omega' = L (tau_r - tau_l) / R, and the update (19) of the estimates.

    ``loop``: the closed loop (:class:`IdealLoop`); ``w`` the work arrays
    (:func:`work_arrays`)."""
    model, clip, refp, law = loop.model, loop.clip, loop.reference, loop.law
    times, values, count, delays, h, step_nodes = loop.history
    pose, nu, a_hat, ref, out, s, got, q3, z, delta, creep = w
    m = pose.shape[0]
    split(y, law.bounds, clip, pose, nu, a_hat)
    chained_reference(refp, t, ref)
    if count[0] < 0:
        evaluate_current(pose, nu, a_hat, creep, ref, law, out, s)
    else:
        local_terms(pose, nu, creep, ref, law, q3, z, delta, s)
        received(times, values, count, delays, h, step_nodes, t, s, got)
        finish_law(nu, a_hat, creep, ref, law, q3, z, delta, s, got, out)
    for j in range(m):
        v, theta = nu[j, 0], pose[j, 2]
        dydt[3 * j] = v * math.cos(theta)
        dydt[3 * j + 1] = v * math.sin(theta)
        dydt[3 * j + 2] = nu[j, 1]
        tau_r, tau_l = out[j, layout.TAU], out[j, layout.TAU + 1]
        R, L = model[j, 2], model[j, 3]
        dydt[3 * m + 2 * j] = (tau_r + tau_l) / R / model[j, 0]
        dydt[3 * m + 2 * j + 1] = L * (tau_r - tau_l) / R / model[j, 1]
        dydt[5 * m + 2 * j] = out[j, layout.A_HAT_DOT]
        dydt[5 * m + 2 * j + 1] = out[j, layout.A_HAT_DOT + 1]


@kernel(**_JIT)
def _rms(x, scale):
    """scipy's ``norm(x / scale)``: the root mean square."""
    total = 0.0
    for i in range(x.shape[0]):
        r = x[i] / scale[i]
        total += r * r
    return math.sqrt(total) / math.sqrt(x.shape[0])


@kernel(**_JIT)
def start(solver, y, f, K, loop):
    """scipy's ``RungeKutta.__init__``: f = y'(t0, y0), then ``select_initial_step``
    (Hairer, Norsett & Wanner, Sec. II.4) for the error estimator's order 7."""
    w = work_arrays(y.shape[0] // 7)
    t0, rtol, atol = solver[T], solver[RTOL], solver[ATOL]
    rhs(t0, y, loop, w, f)
    n = y.shape[0]
    interval = abs(solver[T_BOUND] - t0)
    scale = np.empty(n)
    for i in range(n):
        scale[i] = atol + abs(y[i]) * rtol
    d0, d1 = _rms(y, scale), _rms(f, scale)
    h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
    h0 = min(h0, interval)
    y1 = K[0]
    for i in range(n):
        y1[i] = y[i] + h0 * f[i]
    f1 = K[1]
    rhs(t0 + h0, y1, loop, w, f1)
    for i in range(n):
        f1[i] -= f[i]
    d2 = _rms(f1, scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 8.0)
    solver[H_ABS] = min(100 * h0, h1, interval, solver[MAX_STEP])
    solver[NFEV] += 2


@kernel(**_JIT)
def _stage_state(y, K, A, s, h, out):
    """out = y + h sum_{j < s} A[s, j] K[j] (the state at which stage s is evaluated)."""
    for i in range(y.shape[0]):
        acc = 0.0
        for j in range(s):
            acc += K[j, i] * A[s, j]
        out[i] = y[i] + acc * h


@kernel(**_JIT)
def step(solver, y, f, y_old, K, tab, loop, w, ytmp):
    """One accepted step of scipy's ``RungeKutta._step_impl`` with DOP853's error norm:
    y, f advanced in place (the previous y into ``y_old``, the stages in ``K``). Returns
    False if the step would have to be below ten times the spacing of floats at t."""
    A, B, C, E3, E5, _ = tab
    t, rtol, atol, t_bound = solver[T], solver[RTOL], solver[ATOL], solver[T_BOUND]
    n = y.shape[0]
    min_step = 10 * abs(np.nextafter(t, np.inf) - t)
    h_abs = solver[H_ABS]
    if h_abs > solver[MAX_STEP]:
        h_abs = solver[MAX_STEP]
    elif h_abs < min_step:
        h_abs = min_step
    rejected = False
    y_new = y_old  # y_old's storage holds the candidate until the step is accepted
    while True:
        if h_abs < min_step:
            return False
        t_new = t + h_abs
        if t_new - t_bound > 0:
            t_new = t_bound
        h = t_new - t
        h_abs = abs(h)
        # rk_step: stages 1..11, the 8th-order solution and f_new = y'(t + h, y_new).
        for i in range(n):  # not K[0, :] = f: see the end of advance
            K[0, i] = f[i]
        for s in range(1, N_STAGES):
            _stage_state(y, K, A, s, h, ytmp)
            rhs(t + C[s] * h, ytmp, loop, w, K[s])
        for i in range(n):
            acc = 0.0
            for j in range(N_STAGES):
                acc += K[j, i] * B[j]
            y_new[i] = y[i] + h * acc
        rhs(t + h, y_new, loop, w, K[N_STAGES])
        solver[NFEV] += N_STAGES
        # DOP853._estimate_error_norm
        err5, err3 = 0.0, 0.0
        for i in range(n):
            scale = atol + max(abs(y[i]), abs(y_new[i])) * rtol
            e5, e3 = 0.0, 0.0
            for j in range(N_STAGES + 1):
                e5 += K[j, i] * E5[j]
                e3 += K[j, i] * E3[j]
            e5, e3 = e5 / scale, e3 / scale
            err5 += e5 * e5
            err3 += e3 * e3
        err5 = math.sqrt(err5) ** 2
        err3 = math.sqrt(err3) ** 2
        if err5 == 0 and err3 == 0:
            error_norm = 0.0
        else:
            error_norm = abs(h) * err5 / math.sqrt((err5 + 0.01 * err3) * n)
        if error_norm < 1:
            if error_norm == 0:
                factor = MAX_FACTOR
            else:
                factor = SAFETY * error_norm**ERROR_EXPONENT
                factor = factor if factor < MAX_FACTOR else MAX_FACTOR  # Python's min
            if rejected:
                factor = factor if factor < 1 else 1.0
            h_abs *= factor
            break
        shrink = SAFETY * error_norm**ERROR_EXPONENT
        h_abs *= shrink if shrink > MIN_FACTOR else MIN_FACTOR  # Python's max (NaN: 0.2)
        rejected = True
    # Accept: swap y and the candidate (y_old gets the step's start).
    for i in range(n):
        y[i], y_old[i] = y_new[i], y[i]
        f[i] = K[N_STAGES, i]
    solver[H_PREV] = h
    solver[T_OLD] = t
    solver[T] = t_new
    solver[H_ABS] = h_abs
    return True


@kernel(**_JIT)
def dense_coefficients(solver, y, f, y_old, K, F, tab, loop, w, ytmp):
    """scipy's ``DOP853._dense_output_impl`` for the last step: its 3 extra stages into K,
    the interpolant's coefficients into F (7, n)."""
    A, _, C, _, _, D = tab
    h, t_old = solver[H_PREV], solver[T_OLD]
    n = y.shape[0]
    for s in range(N_STAGES + 1, 16):
        _stage_state(y_old, K, A, s, h, ytmp)
        rhs(t_old + C[s] * h, ytmp, loop, w, K[s])
    solver[NFEV] += 3
    for i in range(n):
        dy = y[i] - y_old[i]
        F[0, i] = dy
        F[1, i] = h * K[0, i] - dy
        F[2, i] = 2 * dy - h * (f[i] + K[0, i])
        for r in range(4):
            acc = 0.0
            for j in range(16):
                acc += D[r, j] * K[j, i]
            F[3 + r, i] = h * acc
    solver[DENSE] = 1.0


@kernel(**_JIT)
def dense_value(solver, y_old, F, t, out):
    """scipy's ``Dop853DenseOutput`` at t, in the last step, into ``out``."""
    x = (t - solver[T_OLD]) / (solver[T] - solver[T_OLD])
    for i in range(y_old.shape[0]):
        v = 0.0
        for k in range(7):
            v += F[6 - k, i]
            v *= x if k % 2 == 0 else 1 - x
        out[i] = v + y_old[i]


@kernel(**_JIT)
def commit(t, y, loop, w):
    """Store the broadcasts at an accepted step's (t, y) in the history (delays only):
    :meth:`.ideal.IdealPlant`'s commit. Returns False if the history is full."""
    times, values, count, _, _, _ = loop.history
    pose, nu, a_hat, ref, _, s, _, q3, z, delta, creep = w
    split(y, loop.law.bounds, False, pose, nu, a_hat)  # s_j does not depend on the estimates
    chained_reference(loop.reference, t, ref)
    local_terms(pose, nu, creep, ref, loop.law, q3, z, delta, s)
    return push(times, values, count, t, s)


@kernel(**_JIT)
def advance(t_end, solver, y, f, y_old, K, F, tab, loop, y_out):
    """:meth:`.ideal.IdealPlant.advance`: step until t >= t_end (less 1e-12), storing the
    broadcasts of each accepted step (at a third and two thirds of it, from its dense
    output, and at its end), then the state at t_end into ``y_out`` (the dense output if
    t_end falls inside the last step). Returns :data:`OK`, or why it stopped:
    :data:`TOO_SMALL_STEP`, :data:`NOT_FINITE` (the state after a step), :data:`FINISHED`
    (t_bound reached before t_end), :data:`HISTORY_FULL` (make room, then call again)."""
    hist = loop.history
    delayed, nodes = hist[2][0] >= 0, hist[5]  # nodes: broadcasts stored per step
    w = work_arrays(y.shape[0] // 7)
    ytmp = np.empty(y.shape[0])
    while solver[T] < t_end - 1e-12:
        if solver[T] >= solver[T_BOUND]:
            return FINISHED
        if delayed and hist[2][0] + nodes > hist[0].shape[0]:
            return HISTORY_FULL
        if not step(solver, y, f, y_old, K, tab, loop, w, ytmp):
            return TOO_SMALL_STEP
        for i in range(y.shape[0]):
            if not math.isfinite(y[i]):
                return NOT_FINITE
        solver[DENSE] = 0.0
        if delayed or t_end < solver[T]:  # before the commit, as scipy's path builds it
            dense_coefficients(solver, y, f, y_old, K, F, tab, loop, w, ytmp)
        if delayed:
            for k in range(1, nodes):
                t_node = solver[T_OLD] + solver[H_PREV] * k / nodes
                dense_value(solver, y_old, F, t_node, ytmp)
                commit(t_node, ytmp, loop, w)
            commit(solver[T], y, loop, w)
    if solver[DENSE] and t_end < solver[T]:
        dense_value(solver, y_old, F, t_end, y_out)
    else:
        # Element by element: an array-to-slice assignment compiles numba's formatted
        # shape-mismatch error, seconds of string code on a first run (numba's compile
        # events); here the shapes are equal by construction.
        for i in range(y.shape[0]):
            y_out[i] = y[i]
    return OK
