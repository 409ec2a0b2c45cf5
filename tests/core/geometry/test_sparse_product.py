"""core.geometry.sparse_product: a CSR matrix times columns, scipy's own kernel without its dispatch,
so its numbers are scipy's to the last bit (the bit-identical timelines of every preset rest on it)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse
from hypothesis import given, settings
from hypothesis import strategies as st

from core.geometry import sparse_product
from core.model import graphs


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(1, 60),
    columns=st.integers(2, 12),
    density=st.floats(0.0, 1.0),
    seed=st.integers(0, 2**32 - 1),
)
def test_the_product_is_scipys_bit_for_bit(n, columns, density, seed):
    rng = np.random.default_rng(seed)
    # Rows of many entries (a complete graph's 60) as well as few: the sum order matters past 8 entries.
    matrix = scipy.sparse.random(n, n, density=density, format="csr", random_state=rng) * 1e3
    matrix.data -= 500.0
    x = rng.normal(scale=rng.choice([1e-6, 1.0, 1e6]), size=(n, columns))
    got = sparse_product.matmul(matrix, x)
    want = np.asarray(matrix @ x)
    assert got.dtype == want.dtype and got.shape == want.shape
    assert got.tobytes() == want.tobytes()


def test_a_laplacian_times_sliced_columns_and_every_fallback():
    edges = np.array([(i, j) for i in range(12) for j in range(i + 1, 12)] + [(12, 13), (13, 14)])
    lap = graphs.laplacian(15, edges)
    x = np.random.default_rng(1).normal(size=(15, 4))
    for operand in (x, x[:, :2], x[:, 2:], x[::1, ::2]):  # views: not contiguous
        assert sparse_product.matmul(lap, operand).tobytes() == np.asarray(lap @ operand).tobytes()
    # Not the fast path, still the product: a dense matrix, a CSC one, one column, integers.
    dense = lap.toarray()
    for matrix, operand in ((dense, x), (lap.tocsc(), x), (lap, x[:, :1]), (lap, np.ones((15, 2), np.int64))):
        np.testing.assert_array_equal(sparse_product.matmul(matrix, operand), np.asarray(matrix @ operand))
    with pytest.raises(ValueError):
        sparse_product.matmul(lap, x[:7])  # a shape mismatch is scipy's error, not a wrong product
