"""The product of a sparse (CSR) matrix and a block of columns, without scipy's dispatch on every call.

``laplacian @ x`` on a small swarm spends most of its time in scipy.sparse's Python layers (shape and
type checks, the choice of kernel), not in the product: at 100 robots about 8 microseconds of the 9.
``matmul`` calls the kernel scipy itself calls for a CSR matrix times an (N, k) array,
``csr_matvecs``, with the same arguments and a zeroed result, so its numbers are scipy's to the
last bit; anything else (another format or dtype, a 1-D operand) goes through ``@``.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import scipy.sparse

try:  # scipy's compiled kernels: private, so a missing one only costs the fast path
    from scipy.sparse._sparsetools import csr_matvecs as _csr_matvecs
except ImportError:  # pragma: no cover - depends on the scipy build
    _csr_matvecs = None

Array = npt.NDArray[np.float64]


def matmul(matrix: scipy.sparse.csr_matrix, x: Array) -> Array:
    """``np.asarray(matrix @ x)``, the same numbers, for a float64 CSR matrix (M, N) and x (N, k), k >= 2.

    Args:
        matrix: (M, N) matrix (a Laplacian L'): CSR takes the fast path, anything else (a dense array) ``@``.
        x: (N, k) float64 array.

    Returns:
        (M, k) float64 array.
    """
    if (
        _csr_matvecs is None
        or getattr(matrix, "format", None) != "csr"
        or x.ndim != 2
        or x.shape[1] < 2
        or x.dtype != np.float64
        or matrix.dtype != np.float64
        or x.shape[0] != matrix.shape[1]
    ):
        return np.asarray(matrix @ x)
    m, n = matrix.shape
    k = x.shape[1]
    result = np.zeros((m, k))
    _csr_matvecs(m, n, k, matrix.indptr, matrix.indices, matrix.data, x.ravel(), result.ravel())
    return result
