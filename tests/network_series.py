"""A made-up network record for a real run of four robots, to test the consumers of the
network series (figures, viewer) before and apart from the network model itself.

Links: the ring's four and a chord (0, 2) that a switching graph would add. Over the run's
span T: link (1, 2) is down from 0.3 T to 0.6 T, the chord is up only from 0.5 T, and robot
3 drops out at 0.7 T, taking its links (2, 3) and (0, 3) down. Message ages are a sawtooth
while a link is up and grow while it is down; each robot receives one message per sample
from each neighbour over a link that is up.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from coopmj.sim.timeseries import Timeseries

LINKS = np.array([[0, 1], [1, 2], [2, 3], [0, 3], [0, 2]])
DROPPED, DROP_AT = 3, 0.7  # robot, fraction of the span
DOWN = (1, 0.3, 0.6)  # link index, from, to (fractions of the span)
CHORD_FROM = 0.5


def drop_index(ts: Timeseries) -> int:
    """The first sample at which robot DROPPED is out."""
    frac = (ts.time - ts.time[0]) / (ts.time[-1] - ts.time[0])
    return int(np.argmax(frac >= DROP_AT))


def with_network(ts: Timeseries) -> Timeseries:
    """``ts`` (four robots) with the network fields above."""
    assert ts.pose.shape[1] == 4
    t = ts.time
    frac = (t - t[0]) / (t[-1] - t[0])
    n, e = len(t), len(LINKS)
    active = np.ones((n, 4))
    active[frac >= DROP_AT, DROPPED] = 0.0
    up = np.ones((n, e))
    link, lo, hi = DOWN
    up[(frac >= lo) & (frac < hi), link] = 0.0
    up[frac < CHORD_FROM, 4] = 0.0
    for k, (i, j) in enumerate(LINKS):
        up[:, k] *= active[:, i] * active[:, j]
    age = np.full((n, e, 2), np.nan)
    period = 0.1
    for k in range(e):
        last = np.nan  # receive time of the newest message
        for s in range(n):
            if up[s, k]:
                last = t[s] - 0.02 - 0.03 * (s % 3)  # sent 20-80 ms before
            age[s, k, 0] = t[s] - last
            age[s, k, 1] = t[s] - last + period * (k % 2)
    got = np.zeros((n, 4))
    for k, (i, j) in enumerate(LINKS):
        got[:, i] += up[:, k]
        got[:, j] += up[:, k]
    return dataclasses.replace(
        ts,
        links=LINKS.astype(float),
        link_active=up,
        message_age=age,
        messages_received=np.cumsum(got, axis=0),
        robot_active=active,
    )
