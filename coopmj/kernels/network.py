"""Compiled delivery of the network model (numba): what happens to the messages at one
control instant once its random draws are made (:meth:`coopmj.control.network.Network`
draws them, a block of periods ahead in the MuJoCo loop, :func:`.mujoco_loop.control_period`
delivers them). Its records are :class:`.records.Channels`, :class:`.records.Mailbox` and
:class:`.records.Delivered`.
"""

from __future__ import annotations

import math

from .jit import kernel

__all__ = ["deliver"]


@kernel
def deliver(t, slot, live_now, arrive, s, channel_up, channels, box, out):
    """Put the messages of instant t in ``slot`` of ``box`` (``live_now``: sent and not
    lost; ``arrive`` their arrival times; ``s`` the broadcasts), deliver every message due
    by t (each channel keeps its newest by send time), and write into ``out`` per CSR entry
    the held value and its weight (0 unless the channel is up, holds a message and, with
    ``max_age`` > 0, that message is at most ``max_age`` old), each robot's weighted degree,
    and the held ages per channel. ``box.stats`` gains the sum, count and max of the ages of
    the contributing channels."""
    sender, receiver = channels.sender, channels.receiver
    entry_channel, entry_row = channels.entry_channel, channels.entry_row
    entry_weight, tol, max_age = channels.entry_weight, channels.tol, channels.max_age
    slot_sent, slot_arrive, slot_value = box.slot_sent, box.slot_arrive, box.slot_value
    slot_live, held_sent, held_value = box.slot_live, box.held_sent, box.held_value
    received, stats = box.received, box.stats
    held_out, weights_out, degree_out, age_out = out.held, out.weights, out.degree, out.age
    width = s.shape[1]
    for c in range(len(sender)):
        slot_sent[slot, c] = t
        slot_arrive[slot, c] = arrive[c]
        for w in range(width):
            slot_value[slot, c, w] = s[sender[c], w]
        slot_live[slot, c] = live_now[c]
    for c in range(len(sender)):
        best, best_q = -math.inf, -1
        for q in range(slot_sent.shape[0]):
            if slot_live[q, c] and slot_arrive[q, c] <= t + tol:
                slot_live[q, c] = False
                received[receiver[c]] += 1.0
                if slot_sent[q, c] > best:
                    best, best_q = slot_sent[q, c], q
        if best_q >= 0 and best > held_sent[c]:
            held_sent[c] = best
            for w in range(width):
                held_value[c, w] = slot_value[best_q, c, w]
        age_out[c] = t - held_sent[c]
    for j in range(len(degree_out)):
        degree_out[j] = 0.0
    for e in range(len(entry_channel)):
        c = entry_channel[e]
        age = age_out[c]
        usable = channel_up[c] and age < math.inf and (max_age <= 0.0 or age <= max_age + tol)
        weight = entry_weight[e] if usable else 0.0
        weights_out[e] = weight
        degree_out[entry_row[e]] += weight
        for w in range(width):
            held_out[e, w] = held_value[c, w]
    for c in range(len(sender)):
        age = age_out[c]
        if channel_up[c] and age < math.inf and (max_age <= 0.0 or age <= max_age + tol):
            stats[0] += age
            stats[1] += 1.0
            if age > stats[2]:
                stats[2] = age
