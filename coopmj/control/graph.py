"""Communication graphs (Assumption 1) and their Laplacian, kept sparse.

The graph is undirected with weights b_ji = b_ij > 0. Laws (13)-(14) and (20)-(21) only ever
need sum_i b_ji (s_j - s_i) over robot j's neighbours, computed here as deg * s - A s with a
sparse adjacency A, so the cost per step is linear in the number of edges.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Literal

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

__all__ = ["Graph", "GraphError", "Topology", "make_graph", "unreachable"]


def unreachable(m: int, links: np.ndarray, robots: np.ndarray | None = None) -> list[int]:
    """The robots (of ``robots``, default all m) that the undirected ``links`` (k, 2)
    between them do not connect to the first of them."""
    keep = np.arange(m) if robots is None else np.asarray(robots)
    links = np.asarray(links, dtype=np.int64).reshape(-1, 2)
    ij = links[np.isin(links[:, 0], keep) & np.isin(links[:, 1], keep)]
    adj = sp.csr_array((np.ones(len(ij)), (ij[:, 0], ij[:, 1])), shape=(m, m))
    _, labels = connected_components(adj, directed=False)
    return [int(j) for j in keep if labels[j] != labels[keep[0]]]


class GraphError(ValueError):
    """The graph violates Assumption 1 (or the damping condition sum(mu) > 0)."""


@dataclass(frozen=True)
class Graph:
    """An undirected weighted graph on ``size`` robots: edge k joins ``edges[k]`` with weight
    ``weights[k]`` (each edge listed once)."""

    size: int
    edges: np.ndarray  # (E, 2) int, i < j
    weights: np.ndarray  # (E,) float

    @cached_property
    def adjacency(self) -> sp.csr_array:
        """Symmetric weighted adjacency B = [b_ji], sparse."""
        i, j = self.edges[:, 0], self.edges[:, 1]
        rows, cols = np.concatenate([i, j]), np.concatenate([j, i])
        data = np.concatenate([self.weights, self.weights])
        return sp.csr_array((data, (rows, cols)), shape=(self.size, self.size))

    @cached_property
    def degree(self) -> np.ndarray:
        return np.asarray(self.adjacency.sum(axis=1)).ravel()

    def laplacian(self) -> sp.csr_array:
        """L = diag(B 1) - B, the Laplacian in the proofs of Lemma 3 and Theorem 1."""
        return sp.diags_array(self.degree) - self.adjacency

    def algebraic_connectivity(self) -> float:
        """lambda_2(L): positive iff the graph is connected; larger means faster consensus."""
        return float(_smallest_eigenvalues(self.laplacian(), 2)[1]) if self.size > 1 else 0.0

    def damped_min_eigenvalue(self, mu: np.ndarray) -> float:
        """lambda_min(L + diag(mu)): the paper's law (14) keeps V' <= 0 only when it exceeds
        1 / (4 k3) (the Lemma 3 erratum in docs/math.md section 3)."""
        return float(_smallest_eigenvalues(self.laplacian() + sp.diags_array(mu), 1)[0])

    def validate(self, mu: np.ndarray) -> None:
        """Assumption 1: symmetric (by construction), positive weights, no self-loops,
        connected; and sum(mu) > 0 with mu >= 0 (Lemma 3)."""
        if len(self.edges) and (self.edges.min() < 0 or self.edges.max() >= self.size):
            raise GraphError(f"edge endpoints must be robot indices 0..{self.size - 1}")
        if np.any(self.edges[:, 0] == self.edges[:, 1]):
            k = int(np.flatnonzero(self.edges[:, 0] == self.edges[:, 1])[0])
            raise GraphError(
                f"edge {k} is a self-loop on robot {self.edges[k, 0]}; Assumption 1 allows none"
            )
        if np.any(~np.isfinite(self.weights)) or np.any(self.weights <= 0):
            k = int(np.flatnonzero(~(self.weights > 0))[0])
            raise GraphError(f"edge {k} has weight {self.weights[k]:g}; weights must be > 0")
        apart = unreachable(self.size, self.edges)
        if apart:
            raise GraphError(
                f"the graph is not connected (Assumption 1): robots {apart} "
                f"cannot be reached from robot 0"
            )
        if np.any(mu < 0) or not mu.sum() > 0:
            raise GraphError("mu must be >= 0 for every robot with sum(mu) > 0 (Lemma 3)")

    def disagreement(self, s_own: np.ndarray, s_received: np.ndarray | None = None) -> np.ndarray:
        """sum_i b_ji (s_j - s_i) for every robot j, with s_i as received (eqs. 13-14, 20-21).

        ``s_own`` (m, ...) is each robot's current value; ``s_received`` the neighbours'
        values as they arrive (delayed, eqs. 20-21), or None for the current ones."""
        if s_received is None:
            s_received = s_own
        deg = self.degree.reshape((-1,) + (1,) * (s_own.ndim - 1))
        return deg * s_own - self._neighbour_sum(s_received)

    @cached_property
    def _csr(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Row starts, columns and weights of B; None if a robot has no neighbour (reduceat
        cannot express an empty row)."""
        a = self.adjacency
        if len(a.indices) == 0 or np.any(np.diff(a.indptr) == 0):
            return None
        return a.indptr[:-1].copy(), a.indices.copy(), a.data.copy()

    def _neighbour_sum(self, s: np.ndarray) -> np.ndarray:
        """sum_i b_ji s_i per robot j: a CSR product by reduceat, linear in the edges and
        without scipy.sparse's per-call overhead (which dominates for a few robots)."""
        if self._csr is None:
            return self.adjacency @ s
        starts, cols, weights = self._csr
        terms = s[cols] * weights.reshape((-1,) + (1,) * (s.ndim - 1))
        return np.add.reduceat(terms, starts, axis=0)


def _smallest_eigenvalues(matrix: sp.sparray, k: int) -> np.ndarray:
    if matrix.shape[0] <= 2000:
        return np.linalg.eigvalsh(matrix.toarray())[:k]
    from scipy.sparse.linalg import eigsh

    return np.sort(eigsh(matrix.tocsc(), k=k, sigma=-1e-6, which="LM", return_eigenvectors=False))


Topology = Literal["ring", "line", "star", "complete", "custom"]
"""The graphs :func:`make_graph` builds: named ones with one weight on every edge, or custom."""


def make_graph(
    topology: Topology,
    size: int,
    weight: float = 1.0,
    edges: Sequence[Sequence[float]] | None = None,
) -> Graph:
    """``ring``, ``line``, ``star`` (hub robot 0), ``complete``, or ``custom`` edges (i, j, w).

    A custom edge list may name each undirected edge once or in both directions; both
    directions must then carry the same weight (b_ij = b_ji)."""
    if topology == "custom":
        if not edges:
            raise GraphError("a custom graph needs edges: [[i, j, weight], ...]")
        seen: dict[tuple[int, int], float] = {}
        for i, j, w in edges:
            key = (min(int(i), int(j)), max(int(i), int(j)))
            if key in seen and seen[key] != float(w):
                raise GraphError(
                    f"edge {key} is listed with weights {seen[key]:g} and {w:g}; "
                    f"allowed: equal weights both ways (Assumption 1, b_ij = b_ji)"
                )
            seen[key] = float(w)
        pairs = np.array(list(seen), dtype=int).reshape(-1, 2)
        return Graph(size, pairs, np.array(list(seen.values()), dtype=float))
    idx = np.arange(size)
    if topology == "ring":
        pairs = np.stack([idx, (idx + 1) % size], axis=1) if size > 2 else np.array([[0, 1]])
    elif topology == "line":
        pairs = np.stack([idx[:-1], idx[1:]], axis=1)
    elif topology == "star":
        pairs = np.stack([np.zeros(size - 1, int), idx[1:]], axis=1)
    elif topology == "complete":
        pairs = np.array(np.triu_indices(size, 1)).T
    else:
        raise GraphError(f"unknown topology {topology!r}")
    pairs = np.sort(pairs, axis=1)
    return Graph(size, pairs.astype(int), np.full(len(pairs), float(weight)))
