"""The ``graph:`` keys of the network model and ``faults:`` (docs/network.md): whether a
scenario asks for the model, their checks, and the :class:`.NetworkSpec` built from them.

The network model is the MuJoCo plant's: it sends discrete messages at control instants,
which the ideal plant (continuous time, Theorem 2's constant per-sender delays) does not
have.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..control.graph import Graph
from ..control.network import NetworkSpec
from ..control.network_events import Fault, GilbertElliott, RandomFailures
from .errors import ScenarioError, check_timed_robot, shown
from .schema import GilbertElliottCfg, LinkFailureCfg, Scenario

__all__ = ["network_keys", "network_spec", "per_link_delays", "union_links", "validate_network"]


def per_link_delays(s: Scenario) -> bool:
    """``graph.delays`` given per link, [[i, j, delay], ...]."""
    d = s.graph.delays
    return isinstance(d, list) and bool(d) and isinstance(d[0], list)


def network_keys(s: Scenario) -> list[str]:
    """The keys of ``s`` that ask for the network model (empty: the paper's communication)."""
    g = s.graph
    given = {
        "graph.delays": per_link_delays(s),
        "graph.jitter": g.jitter > 0,
        "graph.packet_loss": isinstance(g.packet_loss, GilbertElliottCfg) or g.packet_loss > 0,
        "graph.switching": g.switching is not None,
        "graph.max_age": g.max_age is not None,
        "faults": bool(s.faults),
    }
    return [k for k, v in given.items() if v]


def _pair(row, m: int, path: str) -> tuple[int, int]:
    for end in row[:2]:
        if end != int(end) or not 0 <= end < m:
            raise ScenarioError(path, f"robot index {end:g}; allowed: integers 0..{m - 1}")
    i, j = int(row[0]), int(row[1])
    if i == j:
        raise ScenarioError(path, f"joins robot {i} to itself; allowed: two different robots")
    return min(i, j), max(i, j)


def union_links(s: Scenario, graph: Graph) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(links (e, 2) sorted, weights (e,), base (e,) bool): the union of the base graph and
    every switching entry's links (those new to the base graph weigh ``graph.weight``)."""
    weight = {
        (int(i), int(j)): float(w) for (i, j), w in zip(graph.edges, graph.weights, strict=True)
    }
    base = set(weight)
    sw = s.graph.switching
    if isinstance(sw, list):
        for k, entry in enumerate(sw):
            for n, row in enumerate(entry.edges):
                pair = _pair(row, s.robots.count, f"graph.switching[{k}].edges[{n}]")
                weight.setdefault(pair, float(s.graph.weight))
    links = sorted(weight)
    return (
        np.array(links, dtype=np.int64).reshape(-1, 2),
        np.array([weight[p] for p in links], dtype=float),
        np.array([p in base for p in links], dtype=bool),
    )


def validate_network(s: Scenario, graph: Graph) -> None:
    """Refuse, naming the key, what the network model cannot honour."""
    keys = network_keys(s)
    if not keys:
        return
    if s.plant != "mujoco":
        raise ScenarioError(
            keys[0],
            "belongs to the network model of the MuJoCo plant (discrete messages); "
            "allowed with plant: ideal: constant per-sender graph.delays only",
        )
    m = s.robots.count
    sw = s.graph.switching
    if isinstance(sw, list):
        if not sw:
            raise ScenarioError("graph.switching", "is empty; allowed: [{at, edges}, ...]")
        for k, entry in enumerate(sw):
            if k and entry.at <= sw[k - 1].at:
                raise ScenarioError(
                    f"graph.switching[{k}].at",
                    f"got {entry.at:g}; allowed: after the previous entry's ({sw[k - 1].at:g})",
                )
            if entry.at >= s.duration:
                raise ScenarioError(
                    f"graph.switching[{k}].at",
                    f"got {entry.at:g}; allowed: < duration ({s.duration:g})",
                )
            for n, row in enumerate(entry.edges):
                if len(row) != 2:
                    raise ScenarioError(
                        f"graph.switching[{k}].edges[{n}]", f"got {shown(row)}; allowed: [i, j]"
                    )
    links, _, _ = union_links(s, graph)  # after the schedule's rows are checked
    known = {(int(i), int(j)) for i, j in links}
    if per_link_delays(s):
        given: list[Any] = list(s.graph.delays)  # type: ignore[arg-type]  # per link: rows
        for k, row in enumerate(given):
            path = f"graph.delays[{k}]"
            if not isinstance(row, list) or len(row) != 3:
                raise ScenarioError(path, f"got {shown(row)}; allowed: [i, j, delay]")
            pair = _pair(row, m, path)
            if pair not in known:
                raise ScenarioError(
                    path,
                    f"link {pair} is in no graph of the run; allowed: links of graph "
                    "or graph.switching",
                )
            if not 0 <= row[2] < s.duration:
                raise ScenarioError(
                    path, f"delay {row[2]:g}; allowed: >= 0 and < duration ({s.duration:g})"
                )
    if s.graph.jitter >= s.duration:
        raise ScenarioError(
            "graph.jitter", f"got {s.graph.jitter:g}; allowed: < duration ({s.duration:g})"
        )
    for k, f in enumerate(s.faults):
        check_timed_robot(f"faults[{k}]", f.robot, f.at, m, s.duration)
    if len({f.robot for f in s.faults}) == m:
        raise ScenarioError("faults", f"every robot fails; allowed: faults on at most {m - 1}")


def _period(t: float, dt: float) -> int:
    return max(0, int(np.ceil(t / dt - 1e-9)))


def network_spec(s: Scenario, graph: Graph) -> NetworkSpec | None:
    """The network of a validated scenario, None without network keys."""
    if not network_keys(s):
        return None
    dt, m = s.control_dt, s.robots.count
    links, weights, base = union_links(s, graph)
    index = {(int(i), int(j)): k for k, (i, j) in enumerate(links)}
    delays = np.zeros((len(links), 2))
    if per_link_delays(s):
        rows: list = s.graph.delays  # type: ignore[assignment]  # per link: a list of rows
        for row in rows:
            i, j = sorted((int(row[0]), int(row[1])))
            delays[index[(i, j)]] = float(row[2])
    else:  # per sender: column 0 carries j's messages, column 1 i's
        sender = np.broadcast_to(np.asarray(s.graph.delays, dtype=float), (m,))
        delays[:, 0], delays[:, 1] = sender[links[:, 1]], sender[links[:, 0]]
    loss = s.graph.packet_loss
    sw = s.graph.switching
    schedule: tuple[tuple[int, np.ndarray], ...] = ()
    failures = None
    if isinstance(sw, list):
        entries = []
        for entry in sw:
            up = np.zeros(len(links), dtype=bool)
            for row in entry.edges:
                up[index[(min(int(row[0]), int(row[1])), max(int(row[0]), int(row[1])))]] = True
            entries.append((_period(entry.at, dt), up))
        schedule = tuple(entries)
    elif isinstance(sw, LinkFailureCfg):
        failures = RandomFailures(sw.link_failure_rate, max(1, int(round(sw.dwell / dt))))
    return NetworkSpec(
        size=m,
        links=links,
        weights=weights,
        base=base,
        delays=delays,
        control_dt=dt,
        jitter=s.graph.jitter,
        loss=GilbertElliott(loss.p_good_to_bad, loss.p_bad_to_good, loss.loss_in_bad)
        if isinstance(loss, GilbertElliottCfg)
        else float(loss),
        schedule=schedule,
        failures=failures,
        max_age=s.graph.max_age,
        faults=tuple(Fault(f.robot, _period(f.at, dt), f.kind) for f in s.faults),
        seed=s.seed,
    )
