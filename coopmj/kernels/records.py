"""The law's constants packed as the kernels take them, and the codes they fold in (no
numba here).

The law (:mod:`.law`) and the plants' compiled loops take the constants of laws
(13)-(14) / (20)-(21) and (18)-(19) as a few arrays (:class:`LawConstants`), because a
call's cost grows with its number of arguments (about 0.15 us each) and the loop makes one
call per control period. Packing them is plain numpy, so a run whose kernels were compiled
ahead of time (:mod:`coopmj.aot`) never imports numba.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

__all__ = [
    "ADAPT_AT_LIMIT",
    "Channels",
    "Delivered",
    "Mailbox",
    "CIRCLE",
    "FIGURE8",
    "KNEE",
    "DIRECTIONAL_AT_LIMIT",
    "STOP_AT_LIMIT",
    "LawConstants",
    "pack_law",
]


KNEE = 0.8
"""The command limit sat_L (docs/command_limits.md) is the identity for |x| <= KNEE L."""

CIRCLE, FIGURE8 = 0.0, 1.0
"""The reference families, as the first entry of the packed reference
(:func:`coopmj.control.reference.pack_reference`, read by :mod:`.reference`)."""


class LawConstants(NamedTuple):
    """The law's constants, packed in the order the kernels take them (see :func:`pack_law`)."""

    gains: np.ndarray
    """(11,) k3, K_1, K_2, Gamma_1, Gamma_2, h (the complex-step size), the command limits
    on nu_d (speed [m/s], rate [rad/s]; inf: off, docs/command_limits.md), the torque
    limit at which (19) stops (inf: none), and the creep estimate's gain gamma_c and
    limit [m] (docs/creep.md; 0 and inf without it)."""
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
its limit (directional; docs/robust_adaptation.md)."""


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
    adjacency in CSR layout (:class:`coopmj.control.graph.Csr`, or a scipy CSR matrix); ``command_speed``, ``command_rate`` the soft limits on
    nu_d (inf: off, the paper's law); ``directional``: at ``freeze_limit`` stop only the
    components of (19) that push a saturated wheel further into the limit; ``creep_gain``,
    ``creep_limit`` the creep estimate's gamma_c and limit (docs/creep.md; None: no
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


# The network model's delivery (:func:`.network.deliver`).


class Channels(NamedTuple):
    """The network's fixed layout: one channel per directed link (sender -> receiver), and
    the law's CSR entries (row j: the channels robot j receives on)."""

    sender: np.ndarray
    """(c,) int: each channel's sending robot."""
    receiver: np.ndarray
    """(c,) int: its receiving robot."""
    entry_channel: np.ndarray
    """(nnz,) int: the channel of each CSR entry."""
    entry_row: np.ndarray
    """(nnz,) int: the receiving robot of each CSR entry."""
    entry_weight: np.ndarray
    """(nnz,) the graph's weight a_ij of each entry."""
    tol: float
    """Time tolerance of a due message [s]."""
    max_age: float
    """A held message older than this is not used [s] (<= 0: none is too old)."""


class Mailbox(NamedTuple):
    """What is in flight (one slot per control instant a message can stay in the air) and
    what each channel holds; updated in place."""

    slot_sent: np.ndarray
    """(q, c) send times."""
    slot_arrive: np.ndarray
    """(q, c) arrival times."""
    slot_value: np.ndarray
    """(q, c, width) complex: the broadcasts in flight."""
    slot_live: np.ndarray
    """(q, c) bool: still in flight."""
    held_sent: np.ndarray
    """(c,) send time of the message each channel holds (-inf: none yet)."""
    held_value: np.ndarray
    """(c, width) complex: that message."""
    received: np.ndarray
    """(m,) messages received by each robot so far."""
    stats: np.ndarray
    """(3,) sum, count and max of the ages of the channels the law combined."""


class Delivered(NamedTuple):
    """What the law (20)-(21) combines at one instant, written by :func:`deliver`."""

    held: np.ndarray
    """(nnz, width) complex: the held value of each CSR entry."""
    weights: np.ndarray
    """(nnz,) its weight (0 where the link contributes nothing)."""
    degree: np.ndarray
    """(m,) each robot's weighted degree over the contributing links."""
    age: np.ndarray
    """(c,) the held message's age per channel (inf: none yet)."""
