"""Is the network connected while it switches, fails and loses robots? Assumption 1 and its
time-varying extensions (joint connectivity over windows), said before the run.

Lines, not refusals: a scenario may disconnect its graph on purpose (to watch the formation
drift apart, or to show that a jointly connected schedule still converges). ``validate``
and ``run`` print them on stderr, one each, and keep their exit status:

- a switching schedule: each graph from its ``at`` to the next switch, whether it is
  connected and, if not, over which window of consecutive graphs the union is (jointly
  connected), or that no later union is;
- random link failures: the instantaneous graph may disconnect, but every link is up at
  least once in any window longer than ``dwell`` plus a control period, so the union over
  such a window is the base graph;
- faults: whether the robots that remain (no fault of any kind) are connected among
  themselves, in the graph in use after the last fault.
"""

from __future__ import annotations

import numpy as np

from ..control.graph import make_graph, unreachable
from .network import union_links
from .schema import LinkFailureCfg, Scenario

__all__ = ["connectivity_notes"]


def connectivity_notes(s: Scenario) -> list[str]:
    """One line each (no prefix) on the connectivity of ``s``'s network; lines that report
    a graph that stays disconnected start with ``warning:``."""
    m = s.robots.count
    graph = make_graph(s.graph.topology, m, s.graph.weight, s.graph.edges)
    links, _, base = union_links(s, graph)
    notes: list[str] = []
    sw = s.graph.switching
    phases: list[tuple[float, np.ndarray, str]] = []  # (start, links up, name)
    if isinstance(sw, list) and sw:
        if sw[0].at > 0:
            phases.append((0.0, links[base], "the base graph"))
        for k, entry in enumerate(sw):
            pairs = np.array([sorted((int(i), int(j))) for i, j in entry.edges], dtype=np.int64)
            phases.append((entry.at, pairs.reshape(-1, 2), f"graph.switching[{k}]"))
        ends = [p[0] for p in phases[1:]] + [s.duration]
        for k, (start, up, name) in enumerate(phases):
            span = f"t = {start:g}-{ends[k]:g} s"
            apart = unreachable(m, up)
            if not apart:
                notes.append(f"{name} ({span}): connected")
                continue
            joint = None
            for last in range(k + 1, len(phases)):
                union = np.concatenate([p[1] for p in phases[k : last + 1]])
                if not unreachable(m, union):
                    joint = last
                    break
            if joint is None:
                notes.append(
                    f"warning: {name} ({span}): not connected (robots {apart} cannot be "
                    f"reached from robot 0), nor is its union with the graphs after it: "
                    f"consensus cannot be reached from t = {start:g} s on"
                )
            else:
                notes.append(
                    f"{name} ({span}): not connected (robots {apart} cannot be reached from "
                    f"robot 0); jointly connected: the union of the graphs over t = "
                    f"{start:g}-{ends[joint]:g} s is connected"
                )
    elif isinstance(sw, LinkFailureCfg):
        p_down = sw.link_failure_rate * sw.dwell / (1 + sw.link_failure_rate * sw.dwell)
        notes.append(
            f"graph.switching: random link failures (rate {sw.link_failure_rate:g}/s, dwell "
            f"{sw.dwell:g} s): a link is down {p_down:.0%} of the time, so the graph may "
            f"disconnect at times; every link is up at least once in any window longer than "
            f"dwell + control_dt ({sw.dwell + s.control_dt:g} s), so the union over such a "
            f"window is the base graph (connected)"
        )
    if s.faults:
        settled = max(f.at for f in s.faults)  # the last fault
        up = links[base]
        for start, pairs, _ in phases:
            if start <= settled:
                up = pairs
        remaining = np.array(sorted(set(range(m)) - {f.robot for f in s.faults}))
        apart = unreachable(m, up, remaining)
        who = f"the {len(remaining)} robots without a fault ({remaining.tolist()})"
        if apart:
            notes.append(
                f"warning: faults: {who} are not connected among themselves after t = "
                f"{settled:g} s (robots {apart} cannot be reached from robot {remaining[0]}): "
                f"they cannot keep one formation"
            )
        else:
            notes.append(f"faults: {who} stay connected among themselves after t = {settled:g} s")
    return notes
