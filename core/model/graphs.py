"""In-group communication graphs G_i: builders for the named graphs, connectivity, Laplacian."""

from __future__ import annotations

from typing import Literal

import numpy as np
import numpy.typing as npt
import scipy.sparse
import scipy.spatial

GraphKind = Literal["mesh", "path", "ring", "complete", "delaunay"]
GRAPH_KINDS: tuple[str, ...] = ("mesh", "path", "ring", "complete", "delaunay")
DEFAULT_GRAPH = "mesh"
"""The graph of a group whose file does not name one."""
MESH_LONG_EDGE = 1.5
"""``mesh`` keeps a Delaunay edge no longer than this times the nearest-neighbour distance of either end."""
UNION_FIND_NODES = 1024
"""``component_labels`` joins the components of graphs of at most this many nodes itself (a Python loop over
the edges, tens of microseconds for a group); larger graphs go to scipy's ``connected_components``, whose
package (``scipy.sparse.csgraph``, with ``scipy.sparse.linalg`` and ``scipy.linalg`` under it) is imported
only then: a command on small programs never pays its import (a quarter of a second)."""
MESH_MAX_DEGREE = 8
"""``mesh`` gives a robot at most this many neighbours (its largest Laplacian eigenvalue is then at most
16, under the ZOH stability bound of Table 1's gains at 10 Hz: see ``core.checks.stiffness``)."""


def build_edges(kind: str, offsets: npt.NDArray[np.float64]) -> npt.NDArray[np.int64]:
    """Edges of a named graph over a group's robots.

    Args:
        kind: one of ``mesh`` (the default: the Delaunay triangulation's short edges, see
            ``mesh_edges``), ``path`` (robots linked in list order), ``ring``, ``complete``,
            ``delaunay`` (Delaunay triangulation of the offsets; a path in list order of the points
            sorted along their line where they are collinear).
        offsets: (m, 2) formation offsets sigma_ij, m.

    Returns:
        (E, 2) int array of undirected edges (a < b), sorted, without duplicates. Its cost is
        bounded by ``edge_count(kind, m)``, which the loader checks first.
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
    elif kind == "mesh":
        return mesh_edges(offsets)  # normalized already
    else:
        raise ValueError(f"unknown graph {kind!r}; expected one of {GRAPH_KINDS} or an edge list")
    return normalize_edges(edges)


def edge_count(kind: str, m: int) -> int:
    """How many edges ``build_edges(kind, ...)`` makes on m robots (for ``delaunay`` an upper bound,
    3m - 6), from the count alone: a cost is refused before it is paid (``complete`` on 50,000
    robots would be 1.25e9 edges; ``triu_indices`` alone asked for 9.3 GiB)."""
    if m < 2:
        return 0
    if kind == "path":
        return m - 1
    if kind == "ring":
        return m if m > 2 else 1
    if kind == "complete":
        return m * (m - 1) // 2
    if kind in ("delaunay", "mesh"):  # a mesh is a subset of the Delaunay edges
        return max(3 * m - 6, m - 1)
    raise ValueError(f"unknown graph {kind!r}; expected one of {GRAPH_KINDS} or an edge list")


COLLINEAR_TOL = 1e-9
"""Points whose second singular value (centred) is at most this, m, count as collinear for ``delaunay``."""


def _delaunay_edges(offsets: npt.NDArray[np.float64]) -> npt.NDArray[np.int64]:
    m = offsets.shape[0]
    centred = offsets - offsets.mean(axis=0)
    # The thin SVD of the (m, 2) centred points: O(m) memory (the full one asks for an m x m U:
    # 18.6 GiB at 50,000 robots). Rank < 2 means collinear (or coincident): Delaunay is undefined.
    _, s, vt = np.linalg.svd(centred, full_matrices=False)
    if m < 3 or s[1] <= COLLINEAR_TOL:
        return _path_along(centred, vt[0] if s[0] > COLLINEAR_TOL else np.array([1.0, 0.0]))
    try:
        tri = scipy.spatial.Delaunay(offsets)
    except scipy.spatial.QhullError:
        try:  # Qhull fails on extreme magnitudes (1e300); Delaunay is invariant under shift and scale
            tri = scipy.spatial.Delaunay(centred / np.abs(centred).max())
        except scipy.spatial.QhullError:  # nearly collinear beyond Qhull's precision
            return _path_along(centred, vt[0])
    simplices = tri.simplices
    edges = np.concatenate([simplices[:, [0, 1]], simplices[:, [1, 2]], simplices[:, [0, 2]]])
    return edges


def mesh_edges(offsets: npt.NDArray[np.float64]) -> npt.NDArray[np.int64]:
    """A graph for any shape that keeps the formation on its own: short edges, bounded degree, connected.

    Delaunay alone fails on common shapes: on points of one circle (every point co-circular, the
    triangulation degenerate) Qhull returns a fan, one robot joined to all others (degree m - 1), and
    the formation's velocity term c1v L v then makes the sampled loop unstable (``core.checks.stiffness``:
    a 40-robot circle stops at a formation barrier within 3 s at 10 Hz). Here the Delaunay edges
    are kept only where short (at most MESH_LONG_EDGE times the nearest-neighbour distance of both
    ends: a sliver's long side, a chord across a circle or a letter go), at most MESH_MAX_DEGREE per
    robot (the shortest first), and the Euclidean minimum spanning tree (a subgraph of Delaunay,
    degree at most 6) is kept whole, so the graph stays connected. Collinear points: a path along
    their line, as ``delaunay``.

    Args:
        offsets: (m, 2) the group's first shape, m.

    Returns:
        (E, 2) edges (a < b), sorted, E <= 3m - 6.
    """
    edges = normalize_edges(_delaunay_edges(offsets)) if offsets.shape[0] >= 2 else np.zeros((0, 2), np.int64)
    m = offsets.shape[0]
    if m < 3 or len(edges) < m:  # a path (collinear) or a tree: nothing to prune
        return edges
    gap = offsets[edges[:, 1]] - offsets[edges[:, 0]]
    length = np.hypot(gap[:, 0], gap[:, 1])
    # Every point's nearest neighbour is one of its Delaunay neighbours.
    nearest = np.full(m, np.inf)
    np.minimum.at(nearest, edges[:, 0], length)
    np.minimum.at(nearest, edges[:, 1], length)
    import scipy.sparse.csgraph  # not at the top: see UNION_FIND_NODES

    tree = scipy.sparse.csgraph.minimum_spanning_tree(
        scipy.sparse.coo_matrix((length + 1e-300, (edges[:, 0], edges[:, 1])), shape=(m, m))
    ).tocoo()
    key = edges[:, 0] * m + edges[:, 1]
    keep = np.isin(key, np.minimum(tree.row, tree.col).astype(np.int64) * m + np.maximum(tree.row, tree.col))
    degree = np.bincount(edges[keep].ravel(), minlength=m)  # the tree first: it keeps the graph connected
    short = length <= MESH_LONG_EDGE * np.minimum(nearest[edges[:, 0]], nearest[edges[:, 1]])
    candidates = np.flatnonzero(short & ~keep)
    for e in candidates[np.argsort(length[candidates], kind="stable")].tolist():  # shortest first
        a, b = int(edges[e, 0]), int(edges[e, 1])
        if degree[a] < MESH_MAX_DEGREE and degree[b] < MESH_MAX_DEGREE:
            keep[e] = True
            degree[a] += 1
            degree[b] += 1
    return edges[keep]


def _path_along(centred: npt.NDArray[np.float64], direction: npt.NDArray[np.float64]) -> npt.NDArray[np.int64]:
    """A path through the points in the order of their projection on a direction (ties in list order)."""
    if direction[int(np.argmax(np.abs(direction)))] < 0:  # one sign, whatever LAPACK returned
        direction = -direction
    order = np.argsort(centred @ direction, kind="stable")
    return np.stack([order[:-1], order[1:]], axis=1)


def normalize_edges(edges: npt.ArrayLike) -> npt.NDArray[np.int64]:
    """Sort each edge as (a, b) with a < b, then sort and deduplicate the list."""
    arr = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    arr = np.sort(arr, axis=1)
    if arr.size == 0:
        return arr
    return np.unique(arr, axis=0)


def component_count(m: int, edges: npt.NDArray[np.int64]) -> int:
    """Number of connected components of the graph with m nodes and the given edges."""
    return len(np.unique(component_labels(m, edges)))


def parts_per_group(sizes: list[int], edges_of: list[npt.NDArray[np.int64]]) -> npt.NDArray[np.int64]:
    """Connected parts of each group's graph, with one pass over all robots (not one per group).

    Args:
        sizes: robots of each group.
        edges_of: each group's (E_i, 2) edges over its own robot indices.

    Returns:
        (G,) number of parts of each group's graph (0 for an empty group).
    """
    starts = np.concatenate([[0], np.cumsum(sizes, dtype=np.int64)]).astype(np.int64)
    blocks = [np.asarray(e, dtype=np.int64).reshape(-1, 2) + starts[i] for i, e in enumerate(edges_of)]
    edges = np.concatenate(blocks) if blocks else np.zeros((0, 2), dtype=np.int64)
    labels = component_labels(int(starts[-1]), edges)
    _, first = np.unique(labels, return_index=True)  # components never cross groups: no edge does
    group_of = np.searchsorted(starts, first, side="right") - 1
    return np.bincount(group_of, minlength=len(sizes)).astype(np.int64)


def component_labels(m: int, edges: npt.NDArray[np.int64]) -> npt.NDArray[np.int32]:
    """(m,) connected-component label of each node of the graph with m nodes and the given edges.

    The labels are scipy's (``scipy.sparse.csgraph.connected_components``, undirected): the components
    numbered 0, 1, ... in the order of their lowest node, whichever way they are found (up to
    ``UNION_FIND_NODES`` nodes by a union-find here, beyond by scipy).
    """
    if m == 0:
        return np.zeros(0, dtype=np.int32)
    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    if m > UNION_FIND_NODES:
        import scipy.sparse.csgraph  # not at the top: see UNION_FIND_NODES

        adjacency = scipy.sparse.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(m, m))
        _, labels = scipy.sparse.csgraph.connected_components(adjacency, directed=False)
        return labels
    if len(edges) and (edges.min() < 0 or edges.max() >= m):
        raise ValueError(f"component_labels: an edge names a node outside 0..{m - 1}")
    parent = list(range(m))

    def root(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]  # path halving
            x = parent[x]
        return x

    for a, b in edges.tolist():
        ra, rb = root(a), root(b)
        if ra != rb:  # the lower root stays: each root is its component's lowest node
            if ra < rb:
                parent[rb] = ra
            else:
                parent[ra] = rb
    roots = np.array([root(x) for x in range(m)], dtype=np.int64)
    rank = np.cumsum(roots == np.arange(m)) - 1  # the components in the order of their lowest node
    return rank[roots].astype(np.int32)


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
