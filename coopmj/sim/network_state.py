"""The network as the viewer and the figures show it: which links are up, which robots have
dropped out, and how old the information each robot uses is.

The state of one instant comes from a run's series (:func:`recorded`: the network fields of
:class:`coopmj.sim.timeseries.Timeseries`) or from a live snapshot (:func:`live`: the
``link_active``, ``message_age``, ``messages_received`` and ``robot_active`` extras of
:class:`coopmj.plants.base.Snapshot` with ``Setup.links``). A run without a network model
has no state (None), and every consumer then draws the base graph as before.

Pure numpy.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ..scenario.build import Setup
    from .timeseries import Timeseries

__all__ = [
    "NETWORK_EXTRAS",
    "NetworkState",
    "dropout_indices",
    "held_age",
    "live",
    "received_rate",
    "recorded",
]

NETWORK_EXTRAS = ("link_active", "message_age", "messages_received", "robot_active")
"""The keys of ``Snapshot.extras`` a plant with a network model fills every sample."""


@dataclass(frozen=True)
class NetworkState:
    """The network at one instant: ``e`` links of ``m`` robots."""

    links: np.ndarray  # (e, 2) int: robots (i, j), i < j
    link_active: np.ndarray  # (e,) bool: the link is up
    message_age: np.ndarray  # (e, 2) [s]: what i holds of j, what j holds of i; NaN: none yet
    messages_received: np.ndarray  # (m,) cumulative
    robot_active: np.ndarray  # (m,) bool: the robot takes part (False from its fault on)

    @property
    def active_links(self) -> np.ndarray:
        """(k, 2) int: the links that are up."""
        return self.links[self.link_active]

    @property
    def dropped(self) -> np.ndarray:
        """Indices of the robots that have dropped out."""
        return np.flatnonzero(~self.robot_active)

    def held_age(self) -> np.ndarray:
        """(m,) [s]: :func:`held_age` of this instant."""
        return held_age(self.links, self.link_active, self.message_age, len(self.robot_active))


def _links(links) -> np.ndarray:
    return np.asarray(links, dtype=float).reshape(-1, 2).astype(int)


def recorded(ts: Timeseries, k: int) -> NetworkState | None:
    """Sample ``k`` of a run's network series; None when the run has no network model."""
    if ts.links is None or ts.link_active is None:
        return None
    m = ts.pose.shape[1]
    age = ts.message_age
    received = ts.messages_received
    active = ts.robot_active
    e = len(ts.links)
    return NetworkState(
        links=_links(ts.links),
        link_active=ts.link_active[k] > 0.5,
        message_age=np.full((e, 2), np.nan) if age is None else age[k],
        messages_received=np.zeros(m) if received is None else received[k],
        robot_active=np.ones(m, bool) if active is None else active[k] > 0.5,
    )


def live(setup: Setup, extras: Mapping[str, np.ndarray]) -> NetworkState | None:
    """The state a live snapshot reports (its ``extras``, with ``setup.links``); None
    without a network model (no ``links``, or a plant that does not report them)."""
    links = setup.links
    if links is None or "link_active" not in extras:
        return None
    links = _links(links)
    m, e = setup.size, len(links)
    return NetworkState(
        links=links,
        link_active=np.asarray(extras["link_active"]).reshape(e) > 0.5,
        message_age=np.asarray(extras.get("message_age", np.full((e, 2), np.nan)), float),
        messages_received=np.asarray(extras.get("messages_received", np.zeros(m)), float),
        robot_active=np.asarray(extras.get("robot_active", np.ones(m))).reshape(m) > 0.5,
    )


def held_age(
    links: np.ndarray, link_active: np.ndarray, message_age: np.ndarray, m: int
) -> np.ndarray:
    """(..., m) [s]: per robot, the largest age of the messages it holds over its links that
    are up, i.e. the stalest neighbour information its consensus term can be using; NaN
    for a robot with no such link, or none with a message yet.

    ``link_active`` (..., e) and ``message_age`` (..., e, 2) share their leading axes (one
    instant, or n samples). A link that is down is left out: its end robots no longer take
    each other's messages (the graph lacks the edge).
    """
    links = _links(links)
    up = np.asarray(link_active) > 0.5
    age = np.asarray(message_age, dtype=float)
    out = np.full(up.shape[:-1] + (m,), -np.inf)
    if len(links):
        # age[..., k, side] is held by robot links[k, side]: group the 2e ages by holder
        # and take each group's largest (one reduceat, not a pass per robot).
        held = np.where(up[..., None] & np.isfinite(age), age, -np.inf)
        held = held.reshape(up.shape[:-1] + (2 * len(links),))
        holder = links.reshape(-1)
        order = np.argsort(holder, kind="stable")
        robots, starts = np.unique(holder[order], return_index=True)
        out[..., robots] = np.maximum.reduceat(held[..., order], starts, axis=-1)
    return np.where(np.isfinite(out), out, np.nan)


def dropout_indices(robot_active: np.ndarray | None) -> dict[int, int]:
    """Robot -> the first sample at which it no longer takes part, for each robot of an
    (n, m) ``robot_active`` series that drops out (a robot inactive from the first sample
    drops at 0)."""
    if robot_active is None:
        return {}
    off = np.asarray(robot_active) <= 0.5
    return {int(j): int(np.argmax(off[:, j])) for j in np.flatnonzero(off.any(axis=0))}


def received_rate(time: np.ndarray, received: np.ndarray, window: float) -> np.ndarray:
    """(n, m) [1/s]: messages received per second over the last ``window`` seconds (less
    at the start) from the (n, m) cumulative counts: (N(t) - N(t - window)) / window.
    The first sample, with nothing before it, is NaN."""
    t = np.asarray(time, dtype=float)
    n = np.asarray(received, dtype=float)
    lo = np.searchsorted(t, t - window - 1e-12, side="left")
    span = t - t[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        rate = (n - n[lo]) / span[:, None]
    rate[span <= 0] = np.nan
    return rate
