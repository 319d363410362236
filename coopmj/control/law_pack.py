"""The law's constants packed as the compiled kernels take them (no numba here).

The compiled twin of the controller (:mod:`._compiled`) and the plants' compiled loops take
the constants of laws (13)-(14) / (20)-(21) and (18)-(19) as a few arrays
(:class:`LawConstants`), because a call's cost grows with its number of arguments (about
0.15 us each) and the loop makes one call per control period. Packing them is plain numpy,
so a run whose kernels were compiled ahead of time (:mod:`coopmj.aot`) never imports
numba; the kernels read the ``*_AT_LIMIT`` codes below, so this file is in their fence
(``_compiled.SOURCES``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

__all__ = [
    "ADAPT_AT_LIMIT",
    "DIRECTIONAL_AT_LIMIT",
    "STOP_AT_LIMIT",
    "LawConstants",
    "pack_law",
]


class LawConstants(NamedTuple):
    """The law's constants, packed in the order the kernels take them (see :func:`pack_law`)."""

    gains: np.ndarray
    """(11,) k3, K_1, K_2, Gamma_1, Gamma_2, h (the complex-step size), the command limits
    on nu_d (speed [m/s], rate [rad/s]; inf: off, see :mod:`.command`), the torque
    limit at which (19) stops (inf: none), and the creep estimate's gain gamma_c and
    limit [m] (:mod:`.creep`; 0 and inf without it)."""
    flags: np.ndarray
    """(7,) int: corrected law, chained gain frame, kinematic dynamics, adapt, projection
    of (19) onto ``bounds`` (each 0/1), (19) at the torque limit: :data:`ADAPT_AT_LIMIT`,
    :data:`STOP_AT_LIMIT` or :data:`DIRECTIONAL_AT_LIMIT`, and the creep estimate (0/1)."""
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
    creep_gain: float | None = None,
    creep_limit: float = math.inf,
) -> LawConstants:
    """The constants of laws (13)-(14) / (20)-(21) and (18)-(19) for m robots, packed;
    ``bounds`` (2, 2) the projection box of (19) (infinite: none), ``freeze_limit`` the
    torque limit at which (19) stops (None: never), ``adjacency`` the graph's weighted
    adjacency in CSR layout (:class:`.graph.Csr`, or a scipy CSR matrix); ``command_speed``, ``command_rate`` the soft limits on
    nu_d (inf: off, the paper's law); ``directional``: at ``freeze_limit`` stop only the
    components of (19) that push a saturated wheel further into the limit; ``creep_gain``,
    ``creep_limit`` the creep estimate's gamma_c and limit (:mod:`.creep`; None: no
    estimate, the paper's law)."""
    bounds = np.ascontiguousarray(bounds, dtype=float).reshape(2, 2)
    project = bool(np.any(np.isfinite(bounds)))
    if freeze_limit is None:
        freeze = ADAPT_AT_LIMIT
    else:
        freeze = DIRECTIONAL_AT_LIMIT if directional else STOP_AT_LIMIT
    limit = np.inf if freeze_limit is None else float(freeze_limit)
    return LawConstants(
        gains=np.array(
            [
                *(k3, *K, *Gamma, h, command_speed, command_rate, limit),
                *((0.0, math.inf) if creep_gain is None else (creep_gain, creep_limit)),
            ],
            dtype=float,
        ),
        flags=np.array(
            [corrected, chained_gain, kinematic, adapt, project, freeze, creep_gain is not None],
            dtype=np.int64,
        ),
        bounds=bounds,
        robot=np.column_stack([offsets, mu, R, L, degree]).astype(float),
        indptr=adjacency.indptr.astype(np.int64),
        cols=adjacency.indices.astype(np.int64),
        weights=adjacency.data.astype(float),
    )
