"""Compiled twin of :meth:`CooperativeController.evaluate` (numba), for the control loop.

The numpy modules (:mod:`.kinematic`, :mod:`.adaptive`, ...) are the readable reference
implementation of laws (13)-(14), (18)-(19), (20)-(21); this file computes exactly the same
thing robot by robot in two compiled passes, because with a few robots the per-call cost
of ~100 small numpy operations (about 150 us) dwarfs MuJoCo's physics step. The tests check
both paths agree to rounding at random states for every law option.

Pass 1 (:func:`local_terms`) is what robot j computes from its own state: z_j, Delta_j and
its broadcast s_j, all lifted to complex numbers x + i h x' (see :mod:`.controller`).
Pass 2 (:func:`cooperative_law`) combines the broadcasts as received with the own terms.

The constants travel packed (:class:`LawConstants`, built by :func:`pack_law`), because a
call's cost grows with its number of arguments (about 0.15 us each) and the loop makes one
call per control step.

numba's on-disk cache keys a kernel on the contents of its own file only, so the kernels
here are cached only while :data:`SOURCES_SHA256` matches the files in :data:`SOURCES`
(the output layout and the command knee they fold in); see :func:`cache_while_current`.
"""

from __future__ import annotations

import cmath
import hashlib
import math
import re
import warnings
from collections.abc import Iterable
from pathlib import Path
from typing import NamedTuple

import numba
import numpy as np

from . import command, layout
from .command import KNEE
from .layout import A_HAT_DOT, DELTA, E_NU, ETA, ETA_DOT, FORCE, NU_D, NU_D_DOT, TAU, Z_DOT, Z

REHASH = "python -m coopmj.plants._compiled --rehash"
"""The command that records the current hashes in kernel modules (the law's and the plants')."""


def sources_sha256(paths: Iterable[Path]) -> str:
    """SHA-256 over the files' contents, in order (line endings normalised, so that a
    checkout with CRLF endings hashes the same)."""
    digest = hashlib.sha256()
    for path in paths:
        digest.update(Path(path).read_bytes().replace(b"\r\n", b"\n"))
        digest.update(b"\0")
    return digest.hexdigest()


def cache_while_current(module: str, sources: Iterable[Path], recorded: str) -> bool:
    """Whether ``module``'s kernels may use numba's on-disk cache: only while ``recorded``
    (the module's ``SOURCES_SHA256``) is the hash of the other files its kernels compile in.

    numba checks a cached kernel against its own file only. A kernel that calls a kernel or
    folds a constant from another file would otherwise keep running the old code after that
    file is edited. Recording the hash in the module's own file closes the gap: updating it
    (:data:`REHASH`) changes the file, and so invalidates its cache entries; until then the
    kernels compile afresh in every process (correct, only slower), with a warning."""
    sources = tuple(sources)
    if sources_sha256(sources) == recorded:
        return True
    names = ", ".join(f"{Path(p).parent.name}/{Path(p).name}" for p in sources)
    warnings.warn(
        f"{module}: {names} changed since its SOURCES_SHA256 was recorded, so its kernels "
        f"compile without numba's cache (correct, but slower); run `{REHASH}`",
        RuntimeWarning,
        stacklevel=2,
    )
    return False


def record_sha256(path: Path, sources: Iterable[Path]) -> bool:
    """Write the current hash of ``sources`` into the ``SOURCES_SHA256 = "..."`` line of
    the module at ``path``; returns whether it changed."""
    path = Path(path)
    text = path.read_text()
    line = f'SOURCES_SHA256 = "{sources_sha256(sources)}"'
    new, n = re.subn(r'^SOURCES_SHA256 = "[0-9a-f]*"$', line, text, flags=re.MULTILINE)
    if n != 1:
        raise ValueError(f"{path}: expected one SOURCES_SHA256 line, found {n}")
    if new != text:
        path.write_text(new)
    return new != text


SOURCES = (Path(layout.__file__), Path(command.__file__))
"""The files other than this one whose contents the kernels compile in (the layout, KNEE)."""
SOURCES_SHA256 = "04a099ab414e853f81787d31983690deafdfa3bb60d7fa21a177f7e3aca1bef4"
"""Their :func:`sources_sha256` when this file was last updated (:data:`REHASH`)."""

_JIT = dict(
    cache=cache_while_current(__name__, SOURCES, SOURCES_SHA256), nogil=True, fastmath=False
)


class LawConstants(NamedTuple):
    """The law's constants, packed in the order the kernels take them (see :func:`pack_law`)."""

    gains: np.ndarray
    """(9,) k3, K_1, K_2, Gamma_1, Gamma_2, h (the complex-step size), the command limits
    on nu_d (speed [m/s], rate [rad/s]; inf: off, see :mod:`.command`), and the torque
    limit at which (19) stops (inf: none)."""
    flags: np.ndarray
    """(6,) int: corrected law, chained gain frame, kinematic dynamics, adapt, projection
    of (19) onto ``bounds`` (each 0/1), and (19) at the torque limit: :data:`ADAPT_AT_LIMIT`,
    :data:`STOP_AT_LIMIT` or :data:`DIRECTIONAL_AT_LIMIT`."""
    bounds: np.ndarray
    """(2, 2) the projection box, rows (mass, inertia) of [lo, hi] (infinite: none)."""
    robot: np.ndarray
    """(m, 6) per robot: offset x, offset y, mu_j, R_j, L_j, weighted degree."""
    indptr: np.ndarray
    """(m + 1,) int: the weighted adjacency as CSR (row pointers) ..."""
    cols: np.ndarray
    """... its column indices ..."""
    weights: np.ndarray
    """... and its weights."""


ADAPT_AT_LIMIT, STOP_AT_LIMIT, DIRECTIONAL_AT_LIMIT = 0, 1, 2
"""(19) at the torque limit: unchanged (the paper), stopped for the robot (conditional
integration) or stopped only in the components that drive a saturated wheel further into
its limit (directional; :func:`.adaptive.stop_saturating`)."""


def pack_law(
    *,
    k3: float,
    K: np.ndarray,
    Gamma: np.ndarray,
    h: float,
    corrected: bool,
    chained_gain: bool,
    kinematic: bool,
    adapt: bool,
    bounds: np.ndarray,
    freeze_limit: float | None,
    offsets: np.ndarray,
    mu: np.ndarray,
    R: np.ndarray,
    L: np.ndarray,
    degree: np.ndarray,
    adjacency,
    command_speed: float = math.inf,
    command_rate: float = math.inf,
    directional: bool = False,
) -> LawConstants:
    """The constants of laws (13)-(14) / (20)-(21) and (18)-(19) for m robots, packed;
    ``bounds`` (2, 2) the projection box of (19) (infinite: none), ``freeze_limit`` the
    torque limit at which (19) stops (None: never), ``adjacency`` the graph's weighted
    adjacency in CSR layout (:class:`.graph.Csr`, or a scipy CSR matrix); ``command_speed``, ``command_rate`` the soft limits on
    nu_d (inf: off, the paper's law); ``directional``: at ``freeze_limit`` stop only the
    components of (19) that push a saturated wheel further into the limit."""
    bounds = np.ascontiguousarray(bounds, dtype=float).reshape(2, 2)
    project = bool(np.any(np.isfinite(bounds)))
    if freeze_limit is None:
        freeze = ADAPT_AT_LIMIT
    else:
        freeze = DIRECTIONAL_AT_LIMIT if directional else STOP_AT_LIMIT
    limit = np.inf if freeze_limit is None else float(freeze_limit)
    return LawConstants(
        gains=np.array([k3, *K, *Gamma, h, command_speed, command_rate, limit], dtype=float),
        flags=np.array(
            [corrected, chained_gain, kinematic, adapt, project, freeze], dtype=np.int64
        ),
        bounds=bounds,
        robot=np.column_stack([offsets, mu, R, L, degree]).astype(float),
        indptr=adjacency.indptr.astype(np.int64),
        cols=adjacency.indices.astype(np.int64),
        weights=adjacency.data.astype(float),
    )


@numba.njit(**_JIT)
def soft_limit(x, limit):
    """:func:`.command.soft_limit` on one complex-lifted value (identity when limit is inf)."""
    a = KNEE * limit
    if abs(x.real) <= a:
        return x
    sign = 1.0 if x.real > 0 else -1.0
    span = limit - a
    return sign * (a + span * cmath.tanh((sign * x - a) / span))


@numba.njit(**_JIT)
def local_terms(pose, nu, ref, gains, robot, q3_out, z_out, delta_out, s_out):
    """Chained state (7), errors (9)-(10), Delta_j and s_j = (z1 + Delta, z2), complex-lifted.

    ``ref`` = (q_d1, q_d2, q_d3, w1, w1', w1'', w2, w2')."""
    k3, h = gains[0], gains[5]
    qd1 = ref[0] + 1j * h * ref[3]
    qd2 = ref[1] + 1j * h * ref[6]
    qd3 = ref[2] + 1j * h * ref[3] * ref[1]
    w1 = ref[3] + 1j * h * ref[4]
    for j in range(pose.shape[0]):
        X = pose[j, 0] - robot[j, 0]
        Y = pose[j, 1] - robot[j, 1]
        c, s = math.cos(pose[j, 2]), math.sin(pose[j, 2])
        q2r = X * c + Y * s
        q3r = X * s - Y * c
        v, w = nu[j, 0], nu[j, 1]
        q1 = pose[j, 2] + 1j * h * w
        q2 = q2r + 1j * h * (v - w * q3r)
        q3 = q3r + 1j * h * w * q2r
        z1 = q1 - qd1
        z3 = q3 - qd3
        z2 = q2 - qd2 + k3 * w1 * z3
        delta = (k3 * w1 * z2 + z3) * q2
        q3_out[j] = q3
        z_out[j, 0], z_out[j, 1], z_out[j, 2] = z1, z2, z3
        delta_out[j] = delta
        s_out[j, 0], s_out[j, 1] = z1 + delta, z2


@numba.njit(**_JIT)
def cooperative_law(
    nu,
    a_hat,
    ref,
    gains,
    flags,
    bounds,
    robot,
    indptr,
    cols,
    weights,
    q3,
    z,
    s,
    received,
    eta_out,
    nu_d_out,
    force_out,
    tau_out,
    a_hat_dot_out,
):
    """Laws (13)-(14) / (20)-(21) with ``received`` neighbour broadcasts, then (18)-(19),
    optionally projected onto ``bounds`` and stopped (wholly or directionally) at the torque
    limit (beyond the paper: :func:`.adaptive.project_rate`, :func:`.adaptive.freeze_saturated`,
    :func:`.adaptive.stop_saturating`)."""
    k3, K1, K2, G1, G2, h = gains[0], gains[1], gains[2], gains[3], gains[4], gains[5]
    limit = gains[8]
    corrected, chained_gain, kinematic, adapt = flags[0], flags[1], flags[2], flags[3]
    project, freeze = flags[4], flags[5]
    w1 = ref[3] + 1j * h * ref[4]
    w1_dot = ref[4] + 1j * h * ref[5]
    w2 = ref[6] + 1j * h * ref[7]
    for j in range(nu.shape[0]):
        mu, R, L, degree = robot[j, 2], robot[j, 3], robot[j, 4], robot[j, 5]
        acc1 = 0j
        acc2 = 0j
        for k in range(indptr[j], indptr[j + 1]):
            acc1 += weights[k] * received[cols[k], 0]
            acc2 += weights[k] * received[cols[k], 1]
        dis1 = degree * s[j, 0] - acc1
        dis2 = degree * s[j, 1] - acc2
        z2, z3 = z[j, 1], z[j, 2]
        eta1 = -dis1 - mu * s[j, 0] + w1
        eta2 = (
            -dis2 - mu * s[j, 1] - k3 * z3 * w1_dot - k3 * w1 * (-k3 * w1 * w1 * z3 + w1 * z2) + w2
        )
        if corrected:
            eta2 = eta2 - w1 * z3
        nu_d_v = soft_limit(eta2 + eta1 * q3[j], gains[6])
        nu_d_w = soft_limit(eta1, gains[7])
        eta_out[j, 0], eta_out[j, 1] = eta1, eta2
        nu_d_out[j, 0], nu_d_out[j, 1] = nu_d_v, nu_d_w
        ndv_dot, ndw_dot = nu_d_v.imag / h, nu_d_w.imag / h
        e_v = nu[j, 0] - nu_d_v.real
        e_w = nu[j, 1] - nu_d_w.real
        q3r = q3[j].real
        if kinematic:
            fv, fw = -K1 * e_v, -K2 * e_w
            a_hat_dot_out[j, 0], a_hat_dot_out[j, 1] = 0.0, 0.0
        else:
            if chained_gain:
                ke1, ke2 = K1 * e_w, K2 * (e_v - q3r * e_w)
                kv, kw = ke2, ke1 - q3r * ke2
            else:
                kv, kw = K1 * e_v, K2 * e_w
            lam1, lam2 = s[j, 0].real, s[j, 1].real
            fv = -kv + ndv_dot * a_hat[j, 0] - lam2
            fw = -kw + ndw_dot * a_hat[j, 1] - (lam1 - q3r * lam2)
            if adapt:
                a_hat_dot_out[j, 0] = -G1 * ndv_dot * e_v
                a_hat_dot_out[j, 1] = -G2 * ndw_dot * e_w
            else:
                a_hat_dot_out[j, 0], a_hat_dot_out[j, 1] = 0.0, 0.0
        force_out[j, 0], force_out[j, 1] = fv, fw
        tau_r = R * (0.5 * fv + fw / (2.0 * L))
        tau_l = R * (0.5 * fv - fw / (2.0 * L))
        tau_out[j, 0], tau_out[j, 1] = tau_r, tau_l
        if project:
            for i in range(2):
                rate, a = a_hat_dot_out[j, i], a_hat[j, i]
                if (a <= bounds[i, 0] and rate < 0.0) or (a >= bounds[i, 1] and rate > 0.0):
                    a_hat_dot_out[j, i] = 0.0
        if freeze == STOP_AT_LIMIT and (abs(tau_r) >= limit or abs(tau_l) >= limit):
            a_hat_dot_out[j, 0], a_hat_dot_out[j, 1] = 0.0, 0.0
        elif freeze == DIRECTIONAL_AT_LIMIT:
            # d tau / d a_hat = Bbar^-1 diag(nu_d'): a component of the rate is stopped if
            # it raises |tau| of a wheel at the limit (right wheel: +yaw, left: -yaw).
            cv, cw = 0.5 * R * ndv_dot, R * ndw_dot / (2.0 * L)
            for tau_k, side in ((tau_r, 1.0), (tau_l, -1.0)):
                if abs(tau_k) >= limit:
                    sign = 1.0 if tau_k > 0.0 else -1.0
                    if sign * cv * a_hat_dot_out[j, 0] > 0.0:
                        a_hat_dot_out[j, 0] = 0.0
                    if sign * side * cw * a_hat_dot_out[j, 1] > 0.0:
                        a_hat_dot_out[j, 1] = 0.0


@numba.njit(**_JIT)
def finish_law(
    nu,
    a_hat,
    ref,
    gains,
    flags,
    bounds,
    robot,
    indptr,
    cols,
    weights,
    q3,
    z,
    delta,
    s,
    received,
    out,
):
    """:func:`cooperative_law` on the received broadcasts, everything written into ``out``
    (columns :mod:`.layout`): values from the real parts, time derivatives from the
    imaginary ones."""
    m, h = nu.shape[0], gains[5]
    eta = np.empty((m, 2), np.complex128)
    nu_d = np.empty((m, 2), np.complex128)
    cooperative_law(
        nu,
        a_hat,
        ref,
        gains,
        flags,
        bounds,
        robot,
        indptr,
        cols,
        weights,
        q3,
        z,
        s,
        received,
        eta,
        nu_d,
        out[:, FORCE : FORCE + 2],
        out[:, TAU : TAU + 2],
        out[:, A_HAT_DOT : A_HAT_DOT + 2],
    )
    for j in range(m):
        for i in range(3):
            out[j, Z + i] = z[j, i].real
            out[j, Z_DOT + i] = z[j, i].imag / h
        out[j, DELTA] = delta[j].real
        for i in range(2):
            out[j, ETA + i] = eta[j, i].real
            out[j, ETA_DOT + i] = eta[j, i].imag / h
            out[j, NU_D + i] = nu_d[j, i].real
            out[j, NU_D_DOT + i] = nu_d[j, i].imag / h
            out[j, E_NU + i] = nu[j, i] - nu_d[j, i].real


@numba.njit(**_JIT)
def evaluate_current(
    pose, nu, a_hat, ref, gains, flags, bounds, robot, indptr, cols, weights, out, s
):
    """Both passes in one call when every broadcast is received at once (Theorem 1)."""
    m = pose.shape[0]
    q3 = np.empty(m, np.complex128)
    z = np.empty((m, 3), np.complex128)
    delta = np.empty(m, np.complex128)
    local_terms(pose, nu, ref, gains, robot, q3, z, delta, s)
    finish_law(
        nu, a_hat, ref, gains, flags, bounds, robot, indptr, cols, weights, q3, z, delta, s, s, out
    )
