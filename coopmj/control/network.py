"""The network model (beyond the paper, issue 14; docs/network.md): discrete messages on
the links of the communication graph, each with its own delay, jitter, loss, and links
that switch or fail.

Every control instant t_k each robot i broadcasts its lifted s_i (value + i h derivative,
as :class:`.controller.ControlOutput.broadcast`). On every directed link i -> j that is up
and whose sender still broadcasts, the message is lost (:class:`.network_events.LossProcess`)
or arrives at t_k + delay_ij + U(0, jitter); arrivals are checked at control instants, and
a receiver keeps the newest message by send time (a late, older one never replaces it).
Robot j's law (20)-(21) then sums b_ji (s_j - s_i) over its neighbours i with the value it
holds of each: a link contributes only while it is up, once a first message has arrived,
and (with ``max_age``) while that message is younger than ``max_age``. With zero delays,
no jitter, loss or switching, this is law (13)-(14) exactly.

The received values are laid out per entry of the CSR adjacency of the union of every
graph the run uses (:attr:`Network.indptr`): entry k of row j is what robot j holds of
its k-th neighbour, so the compiled law's kernel takes them unchanged (``cols = arange``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TypedDict

import numpy as np

from ..kernels.loop_layout import Net
from ..kernels.records import Channels, Delivered, Law, Mailbox
from .network_events import (
    Fault,
    FaultTable,
    GilbertElliott,
    LinkProcess,
    LossProcess,
    RandomFailures,
)

__all__ = ["Network", "NetworkMetrics", "NetworkSpec", "neighbour_sum"]


class NetworkMetrics(TypedDict, total=False):
    """The network model's keys of ``metrics.json``, declared again, in this order, at the
    end of :class:`coopmj.plants.base.PlantMetrics` (the MuJoCo plant adds them)."""

    network_messages_sent: float  # messages put on directed links (not counting lost links)
    network_message_loss_fraction: float  # of those sent
    network_message_age_mean: float  # [s] of the messages the law combines, per instant and link
    network_message_age_max: float  # [s]
    network_link_uptime_fraction: float  # mean over links of the fraction of periods up
    robots_active_final: float  # robots without a fault at the end


@dataclass(frozen=True)
class NetworkSpec:
    """A run's network, in control periods (built by :func:`coopmj.scenario.build.build`)."""

    size: int
    links: np.ndarray
    """(e, 2) int, i < j: the union of every graph the run uses, sorted."""
    weights: np.ndarray
    """(e,) b_ij of each link while it is up."""
    base: np.ndarray
    """(e,) bool: the links of the base graph (up from t = 0 unless switching says else)."""
    delays: np.ndarray
    """(e, 2) [s]: [k, 0] of messages from j to i (held by i), [k, 1] from i to j."""
    control_dt: float
    jitter: float = 0.0
    loss: float | GilbertElliott = 0.0
    schedule: tuple[tuple[int, np.ndarray], ...] = ()
    """(period, (e,) bool links up from then on), in increasing period."""
    failures: RandomFailures | None = None
    max_age: float | None = None
    faults: tuple[Fault, ...] = ()
    seed: int = 0


def neighbour_sum(indptr: np.ndarray, weights: np.ndarray, received: np.ndarray) -> np.ndarray:
    """sum_k weights[k] received[k] over each CSR row: (m, w) from (nnz,) and (nnz, w)."""
    m = len(indptr) - 1
    rows = np.repeat(np.arange(m), np.diff(indptr))
    terms = weights[:, None] * received
    out = np.zeros((m, received.shape[1]), dtype=received.dtype)
    np.add.at(out, rows, terms)
    return out


class Network:
    """The message buffers of one run: what is in flight on every directed link, what
    each receiver holds, and the counts the metrics report."""

    def __init__(self, spec: NetworkSpec, width: int = 2):
        self.spec = spec
        m, links, dt = spec.size, spec.links, spec.control_dt
        e = len(links)
        self.size = m
        # Channel c = 2 k + end of link k = (i, j): end 0 carries j -> i (held by i),
        # end 1 carries i -> j (held by j), the order of message_age's last axis.
        self.receiver = np.stack([links[:, 0], links[:, 1]], axis=1).ravel().astype(np.int64)
        self.sender = np.stack([links[:, 1], links[:, 0]], axis=1).ravel().astype(np.int64)
        self._link_of = np.repeat(np.arange(e), 2)
        self._delay = np.asarray(spec.delays, float).reshape(e * 2)
        # CSR of the union graph: row j lists the channels robot j receives on, by sender.
        order = np.lexsort((self.sender, self.receiver))
        self.entry_channel = order
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(self.receiver, minlength=m))])
        self.entry_row = self.receiver[order]
        # The law reads the held values entry by entry, in order (see law_on_links).
        self.entry_cols = np.arange(len(order), dtype=np.int64)
        # In flight: one slot per control instant a message can stay in the air.
        horizon = float(self._delay.max(initial=0.0)) + spec.jitter
        q = int(math.ceil(horizon / dt + 1e-9)) + 2
        c = 2 * e
        seeds = np.random.SeedSequence([spec.seed, 14]).spawn(3)  # issue 14's streams
        self._jitter_rng = np.random.default_rng(seeds[0])
        self._loss = LossProcess(c, spec.loss, np.random.default_rng(seeds[1]))
        self._links = LinkProcess(
            spec.base, spec.schedule, spec.failures, dt, np.random.default_rng(seeds[2])
        )
        self.faults = FaultTable(m, spec.faults)
        # The state of the last instant stepped (what a snapshot records).
        self.link_active = np.zeros(e)
        self.message_age = np.full((e, 2), np.nan)
        self.messages_received = np.zeros(m)
        self.robot_active = np.ones(m)
        self.halted = np.zeros(m, dtype=bool)  # stop_moving or remove: the plant's torque
        self.parked = np.zeros(m, dtype=bool)  # remove: braked to rest
        nnz = len(self.entry_channel)
        # The compiled delivery's records (coopmj.kernels.network).
        self._channels = Channels(
            sender=self.sender,
            receiver=self.receiver,
            entry_channel=self.entry_channel,
            entry_row=self.entry_row,
            entry_weight=np.ascontiguousarray(spec.weights[self._link_of[order]], dtype=float),
            tol=1e-9 * spec.control_dt,
            max_age=-1.0 if spec.max_age is None else float(spec.max_age),
        )
        self._mailbox = Mailbox(
            slot_sent=np.full((q, c), -np.inf),
            slot_arrive=np.full((q, c), np.inf),
            slot_value=np.zeros((q, c, width), complex),
            slot_live=np.zeros((q, c), dtype=bool),
            # Held: the newest message by send time each receiver has of each sender.
            held_sent=np.full(c, -np.inf),
            held_value=np.zeros((c, width), complex),
            received=self.messages_received,
            stats=np.zeros(3),
        )
        self._out = Delivered(
            np.zeros((nnz, width), complex), np.zeros(nnz), np.zeros(m), np.zeros(c)
        )
        # Totals for the metrics.
        self._sent = 0
        self._lost = 0
        self._up_periods = np.zeros(e)
        self._periods = 0
        self._k = -1

    @property
    def links(self) -> np.ndarray:
        return self.spec.links

    @property
    def extra_shapes(self) -> dict[str, tuple[int, ...]]:
        """The per-sample record (docs/timeseries.md, kind ``network``)."""
        e, m = len(self.spec.links), self.size
        return {
            "link_active": (e,),
            "message_age": (e, 2),
            "messages_received": (m,),
            "robot_active": (m,),
        }

    def record(self) -> dict[str, np.ndarray]:
        """Copies of the per-sample record at the last instant stepped."""
        return {
            "link_active": self.link_active.copy(),
            "message_age": self.message_age.copy(),
            "messages_received": self.messages_received.copy(),
            "robot_active": self.robot_active.copy(),
        }

    def _draw(self, k: int, t: float):
        """The random draws and the faults of instant k (t = k control_dt): the links up
        (e,) bool, the robots removed (None without faults), the channels up, the messages
        sent, those lost and their arrival times (c,). Independent of the robots' state,
        so a block's worth can be drawn ahead (:meth:`plan`), in this order."""
        spec, faults = self.spec, self.faults
        up = self._links.active(k)
        removed = faults.removed(k) if spec.faults else None
        if removed is not None:
            if removed.any():
                up &= ~(removed[spec.links[:, 0]] | removed[spec.links[:, 1]])
        ch_up = up[self._link_of]
        sending = ch_up & faults.broadcasting(k)[self.sender] if spec.faults else ch_up
        lost = self._loss.lost(sending)
        arrive = t + self._delay
        if spec.jitter > 0:
            arrive = arrive + spec.jitter * self._jitter_rng.random(len(arrive))
        return up, removed, ch_up, sending, lost, arrive

    def exchange(self, t: float, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Send the broadcasts ``s`` (m, width) of instant t, deliver what has arrived by t,
        and return what the law (20)-(21) combines: per CSR entry the held value (nnz,
        width) and the weight (nnz,) (0 where the link contributes nothing), and each
        robot's weighted degree (m,) over the contributing links. Called once per control
        instant, in order."""
        spec = self.spec
        k = int(round(t / spec.control_dt))
        if k <= self._k:
            raise ValueError(f"network stepped at period {k} after period {self._k}")
        self._k = k
        faults = self.faults
        up, removed, ch_up, sending, lost, arrive = self._draw(k, t)
        self._sent += int(sending.sum())
        self._lost += int(lost.sum())
        # Store, deliver (newest by send time wins) and weigh, compiled (kernels.network;
        # imported here: a run without a network model never imports numba for it).
        from ..kernels.network import deliver

        deliver(
            t,
            k % len(self._mailbox.slot_sent),
            sending & ~lost,
            arrive,
            np.ascontiguousarray(s, dtype=complex),
            ch_up,
            self._channels,
            self._mailbox,
            self._out,
        )
        held, weights, degree, age = self._out
        self.link_active = up.astype(float)
        self.message_age = np.where(np.isfinite(age), age, np.nan).reshape(-1, 2)
        if removed is not None:  # faults (without: all active, as initialised)
            self.robot_active = faults.active(k).astype(float)
            self.halted = faults.halted(k)
            self.parked = removed
        self._periods += 1
        self._up_periods += up
        return held.copy(), weights.copy(), degree.copy()

    def law_on_links(self, law: Law, weights: np.ndarray, degree: np.ndarray) -> Law:
        """``law`` combining the values each robot holds, per CSR entry (entry k of row j:
        what j holds of its k-th neighbour, read in order) with the contributing
        ``weights`` and the weighted ``degree`` over the links that contribute now."""
        return law._replace(
            degree=degree, indptr=self.indptr, cols=self.entry_cols, weights=weights
        )

    def block_record(self, law: Law, rows: int) -> Net:
        """The network as the MuJoCo plant's compiled loop runs it
        (:class:`coopmj.kernels.loop_layout.Net`): this network's delivery records, ``law``
        with its CSR, and room for the inputs of ``rows`` instants, which :meth:`plan`
        fills and :meth:`settle` accounts for."""
        m, c, e = self.size, len(self.sender), len(self.spec.links)
        self._net = Net(
            on=True,
            channels=self._channels,
            box=self._mailbox,
            out=self._out,
            law=self.law_on_links(law, self._out.weights, self._out.degree),
            first=np.zeros(1, dtype=np.int64),
            last=np.full(1, -1, dtype=np.int64),
            live=np.zeros((rows, c), dtype=bool),
            arrive=np.zeros((rows, c)),
            channel_up=np.zeros((rows, c), dtype=bool),
            link_up=np.zeros((rows, e)),
            halted=np.zeros((rows, m), dtype=bool),
            parked=np.zeros((rows, m), dtype=bool),
            active=np.ones((rows, m)),
        )
        self._planned = np.zeros((rows, 2), dtype=np.int64)  # sent, lost per row
        return self._net

    def plan(self, k0: int, n: int, dt: float) -> None:
        """Draw the inputs of instants k0 .. k0 + n - 1 (t = k dt) into the rows of the block
        record (:meth:`block_record`), exactly as :meth:`exchange` would draw them one
        instant at a time."""
        net = self._net
        if k0 <= self._k:
            raise ValueError(f"network stepped at period {k0} after period {self._k}")
        if n > len(net.live):
            raise ValueError(f"{n} periods planned, room for {len(net.live)}")
        net.first[0] = k0
        for i in range(n):
            k = k0 + i
            up, removed, ch_up, sending, lost, arrive = self._draw(k, k * dt)
            net.live[i] = sending & ~lost
            net.arrive[i] = arrive
            net.channel_up[i] = ch_up
            net.link_up[i] = up
            if removed is not None:
                net.halted[i] = self.faults.halted(k)
                net.parked[i] = removed
                net.active[i] = self.faults.active(k)
            self._planned[i] = int(sending.sum()), int(lost.sum())

    def settle(self) -> None:
        """Account for the instants the compiled loop delivered since :meth:`plan` (up to
        its ``last``): the totals and the state of the last one, as :meth:`exchange` leaves
        them."""
        net = self._net
        done = int(net.last[0]) - int(net.first[0]) + 1
        if done <= 0 or int(net.last[0]) <= self._k:
            return
        self._k = int(net.last[0])
        self._sent += int(self._planned[:done, 0].sum())
        self._lost += int(self._planned[:done, 1].sum())
        self._periods += done
        self._up_periods += net.link_up[:done].sum(axis=0)
        row = done - 1
        age = self._out.age
        self.link_active = net.link_up[row].copy()
        self.message_age = np.where(np.isfinite(age), age, np.nan).reshape(-1, 2)
        if self.spec.faults:
            self.robot_active = net.active[row].copy()
            self.halted = net.halted[row].copy()
            self.parked = net.parked[row].copy()

    def metrics(self) -> NetworkMetrics:
        """Totals over the run: messages sent and the fraction lost, the age of the
        messages the law combines (mean and max over control instants and the directed
        links that contribute: up, holding a message, younger than max_age), the links'
        mean uptime and the robots still active."""
        periods = max(self._periods, 1)
        age_sum, count, age_max = self._mailbox.stats
        return {
            "network_messages_sent": float(self._sent),
            "network_message_loss_fraction": self._lost / self._sent if self._sent else 0.0,
            "network_message_age_mean": age_sum / count if count else float("nan"),
            "network_message_age_max": float(age_max) if count else float("nan"),
            "network_link_uptime_fraction": float(self._up_periods.mean() / periods)
            if len(self._up_periods)
            else float("nan"),
            "robots_active_final": float(self.robot_active.sum()),
        }
