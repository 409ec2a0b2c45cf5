"""In-group communication graphs G_i: builders for the named graphs, connectivity, Laplacian."""

from __future__ import annotations

from typing import Literal

import numpy as np
import numpy.typing as npt
import scipy.sparse
import scipy.sparse.csgraph
import scipy.spatial

GraphKind = Literal["path", "ring", "complete", "delaunay"]
GRAPH_KINDS: tuple[str, ...] = ("path", "ring", "complete", "delaunay")


def build_edges(kind: str, offsets: npt.NDArray[np.float64]) -> npt.NDArray[np.int64]:
    """Edges of a named graph over a group's robots.

    Args:
        kind: one of ``path`` (robots linked in list order), ``ring``, ``complete``, ``delaunay``
            (Delaunay triangulation of the offsets; a path in list order of the points sorted along
            their line where they are collinear).
        offsets: (m, 2) formation offsets sigma_ij, m.

    Returns:
        (E, 2) int array of undirected edges (a < b), sorted, without duplicates.
    """
    m = offsets.shape[0]
    if m < 2:
        return np.zeros((0, 2), dtype=np.int64)
    idx = np.arange(m)
    if kind == "path":
        edges = np.stack([idx[:-1], idx[1:]], axis=1)
    elif kind == "ring":
        edges = np.stack([idx, np.roll(idx, -1)], axis=1) if m > 2 else np.array([[0, 1]])
    elif kind == "complete":
        a, b = np.triu_indices(m, k=1)
        edges = np.stack([a, b], axis=1)
    elif kind == "delaunay":
        edges = _delaunay_edges(offsets)
    else:
        raise ValueError(f"unknown graph {kind!r}; expected one of {GRAPH_KINDS} or an edge list")
    return normalize_edges(edges)


def _delaunay_edges(offsets: npt.NDArray[np.float64]) -> npt.NDArray[np.int64]:
    centred = offsets - offsets.mean(axis=0)
    # Rank < 2 means the points are collinear (or coincide): Delaunay is undefined there.
    if offsets.shape[0] < 3 or np.linalg.matrix_rank(centred, tol=1e-9) < 2:
        direction = np.linalg.svd(centred)[2][0] if offsets.shape[0] > 1 else np.array([1.0, 0.0])
        order = np.argsort(centred @ direction, kind="stable")
        return np.stack([order[:-1], order[1:]], axis=1)
    tri = scipy.spatial.Delaunay(offsets)
    simplices = tri.simplices
    edges = np.concatenate([simplices[:, [0, 1]], simplices[:, [1, 2]], simplices[:, [0, 2]]])
    return edges


def normalize_edges(edges: npt.ArrayLike) -> npt.NDArray[np.int64]:
    """Sort each edge as (a, b) with a < b, then sort and deduplicate the list."""
    arr = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    arr = np.sort(arr, axis=1)
    if arr.size == 0:
        return arr
    return np.unique(arr, axis=0)


def component_count(m: int, edges: npt.NDArray[np.int64]) -> int:
    """Number of connected components of the graph with m nodes and the given edges."""
    if m == 0:
        return 0
    adjacency = scipy.sparse.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(m, m))
    count, _ = scipy.sparse.csgraph.connected_components(adjacency, directed=False)
    return int(count)


def laplacian(n_robots: int, edges: npt.NDArray[np.int64]) -> scipy.sparse.csr_matrix:
    """Graph Laplacian L' of eq. (5) over all robots (block diagonal over groups), as a sparse matrix.

    Args:
        n_robots: total number of robots.
        edges: (E, 2) global robot indices of the in-group edges.

    Returns:
        (n_robots, n_robots) CSR matrix; (L' x)_ij = sum_{l in N_ij} (x_ij - x_il).
    """
    a, b = edges[:, 0], edges[:, 1]
    ones = np.ones(len(edges))
    adjacency = scipy.sparse.coo_matrix(
        (np.concatenate([ones, ones]), (np.concatenate([a, b]), np.concatenate([b, a]))),
        shape=(n_robots, n_robots),
    ).tocsr()
    degree = scipy.sparse.diags(np.asarray(adjacency.sum(axis=1)).ravel())
    return (degree - adjacency).tocsr()
