"""core.model.graphs: the union-find's component labels against scipy's connected_components."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse
import scipy.sparse.csgraph

from core.model import graphs


def scipy_labels(m: int, edges: np.ndarray) -> np.ndarray:
    adjacency = scipy.sparse.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(m, m))
    return scipy.sparse.csgraph.connected_components(adjacency, directed=False)[1]


@pytest.mark.parametrize("seed", range(40))
def test_component_labels_are_scipys(seed):
    """Random graphs of 1 to 300 nodes, sparse to dense, edges either way round, repeated and self-loops:
    the same labels as scipy, to the element (the components numbered by their lowest node)."""
    rng = np.random.default_rng(seed)
    m = int(rng.integers(1, 300))
    edges = rng.integers(0, m, size=(int(rng.integers(0, 2 * m)), 2))
    labels = graphs.component_labels(m, edges)
    assert labels.dtype == np.int32
    np.testing.assert_array_equal(labels, scipy_labels(m, edges))


def test_component_labels_beyond_the_union_find_are_scipys():
    """A path longer than UNION_FIND_NODES split in three (scipy's own labels) and a small path reversed."""
    m = graphs.UNION_FIND_NODES + 10
    edges = np.array([(i, i + 1) for i in range(m - 1) if i not in (5, 700)])
    np.testing.assert_array_equal(graphs.component_labels(m, edges), scipy_labels(m, edges))
    assert graphs.component_count(m, edges) == 3
    small = np.array([(i + 1, i) for i in range(9)])[::-1]
    assert graphs.component_labels(12, small).tolist() == [0] * 10 + [1, 2]


def test_component_labels_refuse_an_edge_outside_the_nodes():
    with pytest.raises(ValueError, match="outside 0..3"):
        graphs.component_labels(4, np.array([[0, 4]]))
