"""Communication graphs (Assumption 1) and their Laplacian, kept sparse.

The graph is undirected with weights b_ji = b_ij > 0. Laws (13)-(14) and (20)-(21) only ever
need sum_i b_ji (s_j - s_i) over robot j's neighbours, computed here as deg * s - A s with a
sparse adjacency A, so the cost per step is linear in the number of edges.

The adjacency is built here in numpy, in scipy's CSR layout (:class:`Csr`): importing
scipy.sparse costs a quarter of a second, more than a short MuJoCo run's whole loop, so it
is imported only where a scipy matrix is asked for (:attr:`Graph.adjacency`,
:meth:`Graph.laplacian`) or an eigenvalue problem is too large for dense numpy.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Literal, NamedTuple

import numpy as np

if TYPE_CHECKING:
    import scipy.sparse as sp

__all__ = ["Csr", "Graph", "GraphError", "Topology", "make_graph", "unreachable"]


class Csr(NamedTuple):
    """A sparse matrix's arrays in scipy's CSR layout (and names): row j's column indices
    and values are ``indices`` and ``data`` [indptr[j]:indptr[j + 1]], sorted by column."""

    indptr: np.ndarray
    indices: np.ndarray
    data: np.ndarray

    def rows(self) -> np.ndarray:
        """The row index of every entry (what a COO matrix calls ``row``)."""
        return np.repeat(np.arange(len(self.indptr) - 1), np.diff(self.indptr))


def symmetric_csr(size: int, pairs: np.ndarray, weights: np.ndarray) -> Csr:
    """The symmetric matrix with ``weights`` at (i, j) and (j, i) for each of ``pairs``
    (k, 2), as scipy's ``csr_array((data, (rows, cols)))`` lays it out."""
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    rows = np.concatenate([pairs[:, 0], pairs[:, 1]])
    cols = np.concatenate([pairs[:, 1], pairs[:, 0]])
    data = np.concatenate([weights, weights]).astype(float)
    order = np.lexsort((cols, rows))
    indptr = np.zeros(size + 1, dtype=np.int64)
    np.cumsum(np.bincount(rows, minlength=size), out=indptr[1:])
    return Csr(indptr, cols[order].astype(np.int32), data[order])


def unreachable(m: int, links: np.ndarray, robots: np.ndarray | None = None) -> list[int]:
    """The robots (of ``robots``, default all m) that the undirected ``links`` (k, 2)
    between them do not connect to the first of them (breadth-first search)."""
    keep = np.arange(m) if robots is None else np.asarray(robots)
    links = np.asarray(links, dtype=np.int64).reshape(-1, 2)
    ij = links[np.isin(links[:, 0], keep) & np.isin(links[:, 1], keep)]
    csr = symmetric_csr(m, ij, np.ones(len(ij)))
    indptr, indices = csr.indptr.tolist(), csr.indices.tolist()
    seen = np.zeros(m, dtype=bool)
    seen[keep[0]] = True
    frontier = [int(keep[0])]
    while frontier:
        nxt = []
        for j in frontier:
            for i in indices[indptr[j] : indptr[j + 1]]:
                if not seen[i]:
                    seen[i] = True
                    nxt.append(i)
        frontier = nxt
    return [int(j) for j in keep if not seen[j]]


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
    def csr(self) -> Csr:
        """Symmetric weighted adjacency B = [b_ji], as CSR arrays (what the kernels read)."""
        return symmetric_csr(self.size, self.edges, self.weights)

    @cached_property
    def adjacency(self) -> sp.csr_array:
        """B as a scipy sparse matrix (imports scipy.sparse)."""
        import scipy.sparse as sp

        return sp.csr_array(tuple(self.csr)[::-1], shape=(self.size, self.size))

    @cached_property
    def degree(self) -> np.ndarray:
        """sum_i b_ji per robot j (summed in row order, as scipy's row sums are)."""
        return np.bincount(self.csr.rows(), weights=self.csr.data, minlength=self.size)

    def laplacian(self) -> sp.csr_array:
        """L = diag(B 1) - B, the Laplacian in the proofs of Lemma 3 and Theorem 1 (scipy)."""
        import scipy.sparse as sp

        return sp.diags_array(self.degree) - self.adjacency

    def algebraic_connectivity(self) -> float:
        """lambda_2(L): positive iff the graph is connected; larger means faster consensus."""
        return (
            float(self._smallest_eigenvalues(np.zeros(self.size), 2)[1]) if self.size > 1 else 0.0
        )

    def damped_min_eigenvalue(self, mu: np.ndarray) -> float:
        """lambda_min(L + diag(mu)): the paper's law (14) keeps V' <= 0 only when it exceeds
        1 / (4 k3) (the Lemma 3 erratum in docs/math.md section 3)."""
        return float(self._smallest_eigenvalues(np.asarray(mu, dtype=float), 1)[0])

    def _smallest_eigenvalues(self, shift: np.ndarray, k: int) -> np.ndarray:
        """The k smallest eigenvalues of L + diag(shift): dense numpy up to 2000 robots."""
        if self.size > 2000:
            import scipy.sparse as sp
            from scipy.sparse.linalg import eigsh

            matrix = (self.laplacian() + sp.diags_array(shift)).tocsc()
            return np.sort(eigsh(matrix, k=k, sigma=-1e-6, which="LM", return_eigenvectors=False))
        dense = np.zeros((self.size, self.size))
        dense[self.csr.rows(), self.csr.indices] = -self.csr.data
        dense[np.diag_indices(self.size)] += self.degree + shift
        return np.linalg.eigvalsh(dense)[:k]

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
    def _every_robot_linked(self) -> bool:
        """Whether every row of B has an entry: reduceat cannot express an empty row."""
        return bool(len(self.csr.indices) and np.all(np.diff(self.csr.indptr) > 0))

    def _neighbour_sum(self, s: np.ndarray) -> np.ndarray:
        """sum_i b_ji s_i per robot j: a CSR product by reduceat, linear in the edges and
        without scipy.sparse's per-call overhead (which dominates for a few robots)."""
        if not self._every_robot_linked:
            return self.adjacency @ s
        indptr, cols, weights = self.csr
        terms = s[cols] * weights.reshape((-1,) + (1,) * (s.ndim - 1))
        return np.add.reduceat(terms, indptr[:-1], axis=0)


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
