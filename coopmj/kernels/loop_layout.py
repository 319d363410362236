"""The MuJoCo plant's compiled loop: its buffers' layout and its arguments (no numba here).

The kernels of :mod:`.mujoco_loop` (numba's, or the same kernels compiled ahead of time
by :mod:`coopmj.aot`) and the plant that binds their arguments
(:mod:`coopmj.plants.mujoco_plant`) share these column indices, codes and argument orders;
the plant imports them from here, so a run whose loop was compiled ahead of time never
imports numba.

Packed arguments (bound once by :class:`coopmj.plants.mujoco_plant.MujocoPlant` as :class:`LoopArgs`):

- ``robot_adr`` (m, 6) int: columns :data:`ADR_QPOS`, :data:`ADR_QVEL`,
  :data:`ADR_WHEEL_QVEL` (2) and :data:`ADR_CTRL` (2), wheels (right, left);
- ``geom_info`` (ngeom, 3) int: columns :data:`GEOM_ROLE` (``ROLE_*``), :data:`GEOM_ROBOT`,
  :data:`GEOM_JOINT`;
- ``state`` (m, :data:`STATE_WIDTH`) float, columns :data:`STATE_COLUMNS`.
"""

from __future__ import annotations

from typing import Annotated, NamedTuple

import numpy as np

from .records import (
    B1_2,
    C16_2,
    C16_3,
    F8_1,
    F8_2,
    F8_3,
    I8_1,
    I8_2,
    Array,
    Channels,
    Delivered,
    Law,
    Mailbox,
)

I4_1 = Annotated[np.ndarray, Array("int32", 1)]
I4_1A = Annotated[np.ndarray, Array("int32", 1, "A")]  # a strided view of MjData's structs
I4_2A = Annotated[np.ndarray, Array("int32", 2, "A")]
F8_2A = Annotated[np.ndarray, Array("float64", 2, "A")]
F8_2R = Annotated[np.ndarray, Array("float64", 2, readonly=True)]

# The plant's per-robot state buffer: first columns of pose (x, y, continuous heading),
# body velocity, wheel slip, heading as last read (before unwrapping), estimates, applied
# torques, wheels at the torque limit (0/1), floor contact since the last snapshot (0/1),
# the creep estimate theta_hat and its rate held over the period (controller.creep_adaptation;
# zero without it).
POSE, NU, SLIP, RAW_HEADING, A_HAT, TORQUE, SATURATED, CONTACT = 0, 3, 5, 7, 8, 10, 12, 14
CREEP = 15
STATE_WIDTH = 17
STATE_COLUMNS = {
    "pose": (POSE, POSE + 3),
    "nu": (NU, NU + 2),
    "slip": (SLIP, SLIP + 2),
    "raw_heading": (RAW_HEADING, RAW_HEADING + 1),
    "a_hat": (A_HAT, A_HAT + 2),
    "tau": (TORQUE, TORQUE + 2),
    "saturated": (SATURATED, SATURATED + 2),
    "contact": (CONTACT, CONTACT + 1),
    "creep": (CREEP, CREEP + 2),
}
"""Field name -> (first, end) column of the state buffer."""

# robot_adr's columns: free joint's qpos and qvel addresses, wheel hinges' qvel addresses
# and motors' ctrl indices (right, left).
ADR_QPOS, ADR_QVEL, ADR_WHEEL_QVEL, ADR_CTRL = 0, 1, 2, 4
# geom_info's columns: role, owning robot, body's first joint; the roles of scene.ROLE_*.
GEOM_ROLE, GEOM_ROBOT, GEOM_JOINT = 0, 1, 2
ROLE_CHASSIS, ROLE_WHEEL = 1, 2

# [control periods with a wheel at the limit, wheel-periods at it, peak wheel slip, periods
#  with a slip above the threshold, any floor contact so far (0/1)]
COUNTERS = 5


class LoopArgs(NamedTuple):
    """The plant's record of :func:`.mujoco_loop.control_period` (after :data:`PER_CALL`,
    before the law's :class:`.records.Law`), bound once: views of MjData's arrays, the
    scene's indices and the loop's own buffers."""

    warnings: I4_1A
    """MjData's warning counters (``data.warning.number``)."""
    qpos: F8_1
    qvel: F8_1
    xaxis: F8_2
    xanchor: F8_2
    ctrl: F8_1
    robot_adr: I8_2
    wheel_y: F8_2R
    """(m, 2) lateral offsets of the wheels' contact lines."""
    geom_info: I8_2
    R: float
    """Wheel radius."""
    tread: float
    """Half width of the wheels' tread."""
    floor: int
    """The floor's geom id."""
    slip_threshold: float
    warnings0: I4_1
    """The warning counters at the start: any rise stops the run."""
    back_emf: float
    """The motors' back-EMF constant limit / no-load speed [N m s] (0: no speed limit)."""
    dt: float
    """Control period."""
    state: F8_2
    counters: F8_1
    out: F8_2
    """(m, layout.WIDTH) the law's outputs."""
    s: C16_2
    """(m, 2) complex: the broadcasts."""


PER_CALL = ("ncon", "contact_geom", "contact_pos", "ref", "k", "noise")
""":func:`.mujoco_loop.control_period`'s first arguments, which change every period: the
contacts, the reference, the instant k (t = k dt) and the period's sensor noise."""


# run_periods' status: every period run, MuJoCo warned or the state or torques are not
# finite (as control_period's False), the contacts are not where the layout says.
BLOCK_DONE, BLOCK_DIVERGED, BLOCK_LAYOUT = 0, 1, 2

PER_BLOCK = ("n", "refs", "first", "k", "noise", "taken")
""":func:`.mujoco_loop.run_periods`' first arguments, which change every call."""

NOISE_WIDTH = 5
"""Columns of a period's sensor noise (m, NOISE_WIDTH): added to (x, y, theta, v, omega)
as the law measures them."""


class Taken(NamedTuple):
    """Where :func:`.mujoco_loop.run_periods` copies the samples of a block."""

    marks: I8_1
    """(k,) int: the period (counted from 1 in the block) after which each sample is taken."""
    state: F8_3
    """(k, m, STATE_WIDTH) the state buffer at each sample."""
    out: F8_3
    """(k, m, layout.WIDTH) the law's outputs."""
    s: C16_3
    """(k, m, 2) complex: the broadcasts."""
    net: F8_2
    """(k, :func:`net_record_width`) the network model's per-sample record, packed: links
    up (e), message ages (e, 2; NaN: none yet), messages received (m), robots active (m);
    (0, 0) without a network model."""


class History(NamedTuple):
    """The delayed broadcasts of laws (20)-(21) as :func:`.mujoco_loop.control_period`
    reads and stores them (:mod:`.history`): the buffers of
    :meth:`coopmj.control.delay.MessageHistory.buffers` and its constants. Without delays,
    empty arrays (``delays`` of length 0): every broadcast is received at once."""

    times: F8_1
    """(capacity,) the stored samples' times."""
    values: C16_3
    """(capacity, m, 2) complex: the stored broadcasts."""
    fill: I8_1
    """(1,) int: how many are stored (updated in place; ``count`` of the history's
    buffers)."""
    delays: F8_1
    """(m,) each sender's delay [s]; (0,): no delays."""
    h: float
    """The complex-step size the broadcasts carry their derivatives with."""
    step_nodes: int
    """Samples stored per step (1: one per control period)."""


class MjViews(NamedTuple):
    """MuJoCo's C side as :func:`.mujoco_loop.run_periods` reads it (built by
    :func:`coopmj.plants.mujoco_c.data_views`)."""

    step: I8_1
    """(4,) int: mj_step's address, the MjModel's and the MjData's, physics steps per period."""
    ncon: I4_1
    """(1,) int32: a view of ``d->ncon``."""
    contact: I8_1
    """(1,) int: a view of the pointer ``d->contact``."""
    arena: I8_1
    """(1,) int: a view of the pointer ``d->arena``."""
    arena_i32: I4_1
    """The arena as int32 words."""
    arena_f64: F8_1
    """The arena as float64 words."""
    arena_layout: I8_1
    """(5,) int: the arena's address and size, sizeof(mjContact), and the byte offsets of
    its ``geom`` and ``pos``."""


def net_record_width(links: int, robots: int) -> int:
    """Columns of a sample's packed network record (:attr:`Taken.net`)."""
    return 3 * links + 2 * robots


class Net(NamedTuple):
    """The network model (:mod:`coopmj.control.network`) as :func:`.mujoco_loop.control_period`
    runs it: the delivery's records (:func:`.network.deliver`), the law with the network's
    CSR, and the inputs of the periods ahead, drawn before the block in Python (every random
    process of the network and the fault schedule is independent of the robots' state):
    row ``k - first[0]`` is instant k's. Without a network model, ``on`` is False and the
    arrays are empty."""

    on: bool
    channels: Channels
    box: Mailbox
    out: Delivered
    law: Law
    """The law whose degree and weights are ``out``'s (updated in place by the delivery),
    with the CSR of the network's entries (``cols`` = arange)."""
    first: I8_1
    """(1,) int: the instant of row 0."""
    last: I8_1
    """(1,) int: the last instant delivered (updated in place)."""
    live: B1_2
    """(rows, c) bool: messages sent and not lost, per channel."""
    arrive: F8_2
    """(rows, c) their arrival times."""
    channel_up: B1_2
    """(rows, c) bool: the channels' links up."""
    link_up: F8_2
    """(rows, e) the links up (0/1), as recorded."""
    halted: B1_2
    """(rows, m) bool: robots without torque or adaptation (stop_moving, remove)."""
    parked: B1_2
    """(rows, m) bool: robots braked to rest (remove)."""
    active: F8_2
    """(rows, m) robots without a fault (0/1), as recorded."""


def no_net(law: Law) -> Net:
    """The :class:`Net` record of a run without a network model (``on`` False)."""
    i8, f8, b1 = np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 0), dtype=bool)
    f8_2 = np.zeros((0, 0))
    channels = Channels(i8, i8, i8, i8, f8, 0.0, 0.0)
    box = Mailbox(
        f8_2, f8_2, np.zeros((0, 0, 0), complex), b1, f8, np.zeros((0, 0), complex), f8, f8
    )
    out = Delivered(np.zeros((0, 0), complex), f8, f8, f8)
    one = np.zeros(1, np.int64)
    return Net(False, channels, box, out, law, one, one.copy(), b1, f8_2, b1, f8_2, b1, b1, f8_2)
