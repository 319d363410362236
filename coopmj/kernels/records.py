"""The records the kernels take, and the codes they fold in (no numba here).

A kernel takes a few named records (NamedTuples of arrays and scalars, which numba passes
as typed tuples) instead of dozens of positional arguments: the law's constants
(:class:`Law`) and the network's delivery here, the MuJoCo loop's in :mod:`.loop_layout`.
They are plain numpy, so a run whose kernels were compiled ahead of time
(:mod:`coopmj.aot`) never imports numba.
"""

from __future__ import annotations

from typing import Annotated, NamedTuple

import numpy as np

__all__ = [
    "Array",
    "ADAPT_AT_LIMIT",
    "CIRCLE",
    "DIRECTIONAL_AT_LIMIT",
    "FIGURE8",
    "KNEE",
    "STOP_AT_LIMIT",
    "Channels",
    "Delivered",
    "Law",
    "Mailbox",
]


class Array(NamedTuple):
    """An array field's type, for the kernels compiled ahead of time (:mod:`coopmj.aot`):
    its dtype, rank, layout ("C": contiguous, "A": any strides) and whether it is read-only.
    Annotated on a record's field (``Annotated[np.ndarray, Array(...)]``), it is the one
    statement of that type: the compiler's signature and the loader's checks are derived
    from it."""

    dtype: str
    ndim: int
    layout: str = "C"
    readonly: bool = False


F8_1 = Annotated[np.ndarray, Array("float64", 1)]
F8_2 = Annotated[np.ndarray, Array("float64", 2)]
F8_3 = Annotated[np.ndarray, Array("float64", 3)]
I8_1 = Annotated[np.ndarray, Array("int64", 1)]
I8_2 = Annotated[np.ndarray, Array("int64", 2)]
C16_2 = Annotated[np.ndarray, Array("complex128", 2)]
C16_3 = Annotated[np.ndarray, Array("complex128", 3)]
B1_1 = Annotated[np.ndarray, Array("bool", 1)]
B1_2 = Annotated[np.ndarray, Array("bool", 2)]


KNEE = 0.8
"""The command limit sat_L (docs/command_limits.md) is the identity for |x| <= KNEE L."""

CIRCLE, FIGURE8 = 0.0, 1.0
"""The reference families, as the first entry of the packed reference
(:func:`coopmj.control.reference.pack_reference`, read by :mod:`.reference`)."""

ADAPT_AT_LIMIT, STOP_AT_LIMIT, DIRECTIONAL_AT_LIMIT = 0, 1, 2
"""(19) at the torque limit: unchanged (the paper), stopped for the robot (conditional
integration) or stopped only in the components that drive a saturated wheel further into
its limit (directional; docs/robust_adaptation.md)."""


class Law(NamedTuple):
    """The constants of laws (13)-(14) / (20)-(21) and (18)-(19) for m robots, by name, as
    the kernels of :mod:`.law` take them (built by
    :class:`coopmj.control.controller.CooperativeController`)."""

    k3: float
    """The gain k of the errors (10)."""
    K1: float
    """K = diag(K1, K2) of (18)."""
    K2: float
    Gamma1: float
    """Gamma = diag(Gamma1, Gamma2) of (19)."""
    Gamma2: float
    h: float
    """The complex-step size of the lifted derivatives."""
    speed_limit: float
    """The command limit on v_d [m/s] (inf: off; docs/command_limits.md)."""
    rate_limit: float
    """The command limit on omega_d [rad/s] (inf: off)."""
    torque_limit: float
    """The wheels' torque limit [N m] the law knows (inf: none), where ``at_limit``
    applies."""
    at_limit: int
    """(19) at the torque limit: :data:`ADAPT_AT_LIMIT`, :data:`STOP_AT_LIMIT` or
    :data:`DIRECTIONAL_AT_LIMIT`."""
    corrected: bool
    """eta2 with the backstepping term -w1 z3 (docs/math.md); False: the printed law."""
    chained_gain: bool
    """K acts on the chained-frame error (the printed (18)); False: on the body frame."""
    kinematic: bool
    """The velocity loop -K (nu - nu_d) instead of (18)-(19)."""
    adapt: bool
    """Integrate (19); False: the estimates stay fixed."""
    project: bool
    """Project (19) onto ``bounds`` (docs/robust_adaptation.md)."""
    creep: bool
    """The creep estimate theta_hat (docs/creep.md)."""
    creep_gain: float
    """Its gain gamma_c (0 without it)."""
    creep_limit: float
    """Its projection limit [m] (inf without it)."""
    bounds: F8_2
    """(2, 2) the projection box, rows (mass, inertia) of [lo, hi] (infinite: none)."""
    offsets: F8_2
    """(m, 2) the formation offsets p_j [m]."""
    mu: F8_1
    """(m,) mu_j of (13)-(14)."""
    R: F8_1
    """(m,) the wheel radii the robots know [m]."""
    L: F8_1
    """(m,) their half axles [m]."""
    degree: F8_1
    """(m,) each robot's weighted degree sum_i a_ji."""
    indptr: I8_1
    """(m + 1,) int: the weighted adjacency as CSR (row pointers) ..."""
    cols: I8_1
    """... its column indices ..."""
    weights: F8_1
    """... and its weights a_ji."""


# The network model's delivery (:func:`.network.deliver`).


class Channels(NamedTuple):
    """The network's fixed layout: one channel per directed link (sender -> receiver), and
    the law's CSR entries (row j: the channels robot j receives on)."""

    sender: I8_1
    """(c,) int: each channel's sending robot."""
    receiver: I8_1
    """(c,) int: its receiving robot."""
    entry_channel: I8_1
    """(nnz,) int: the channel of each CSR entry."""
    entry_row: I8_1
    """(nnz,) int: the receiving robot of each CSR entry."""
    entry_weight: F8_1
    """(nnz,) the graph's weight a_ij of each entry."""
    tol: float
    """Time tolerance of a due message [s]."""
    max_age: float
    """A held message older than this is not used [s] (<= 0: none is too old)."""


class Mailbox(NamedTuple):
    """What is in flight (one slot per control instant a message can stay in the air) and
    what each channel holds; updated in place."""

    slot_sent: F8_2
    """(q, c) send times."""
    slot_arrive: F8_2
    """(q, c) arrival times."""
    slot_value: C16_3
    """(q, c, width) complex: the broadcasts in flight."""
    slot_live: B1_2
    """(q, c) bool: still in flight."""
    held_sent: F8_1
    """(c,) send time of the message each channel holds (-inf: none yet)."""
    held_value: C16_2
    """(c, width) complex: that message."""
    received: F8_1
    """(m,) messages received by each robot so far."""
    stats: F8_1
    """(3,) sum, count and max of the ages of the channels the law combined."""


class Delivered(NamedTuple):
    """What the law (20)-(21) combines at one instant, written by :func:`deliver`."""

    held: C16_2
    """(nnz, width) complex: the held value of each CSR entry."""
    weights: F8_1
    """(nnz,) its weight (0 where the link contributes nothing)."""
    degree: F8_1
    """(m,) each robot's weighted degree over the contributing links."""
    age: F8_1
    """(c,) the held message's age per channel (inf: none yet)."""
