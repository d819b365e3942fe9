"""Kinematic manipulability index and its gradient, eq. (11)-(13) of 000."""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from study.fp_order import matmul_into

FloatArray = NDArray[np.float64]


@njit(cache=True)
def det3(A: FloatArray) -> float:
    """Determinant of a (3, 3) matrix by cofactors (LAPACK's LU costs more for this size)."""
    return (
        A[0, 0] * (A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1])
        - A[0, 1] * (A[1, 0] * A[2, 2] - A[1, 2] * A[2, 0])
        + A[0, 2] * (A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0])
    )


@njit(cache=True)
def manipulability(J: FloatArray) -> float:
    """m(q) = sqrt(det(J J^T)), eq. (11) of 000, for the (3, n) translational Jacobian."""
    JJt = np.empty((3, 3))
    matmul_into(J, J.T, JJt)  # J @ J.T in BLAS's order (study.fp_order)
    return float(np.sqrt(max(det3(JJt), 0.0)))


@njit(cache=True)
def manipulability_gradient(J: FloatArray, H: FloatArray) -> tuple[float, FloatArray]:
    """m(q) and dm/dq, eq. (13) of 000: dm/dq_i = m trace(dJ/dq_i J^+).

    Here J^+ = J^T (J J^T)^-1 is the Moore-Penrose pseudo-inverse (d log det(J J^T) / dq_i =
    2 trace(dJ/dq_i J^T (J J^T)^-1)); the dynamically consistent inverse of eq. (3), which the seed
    writes with the same symbol, would give a different, wrong gradient.

    Args:
        J: Translational Jacobian, (3, n).
        H: Its derivative, H[i] = dJ/dq_i, (n, 3, n).
    """
    n = J.shape[1]
    JJt = np.empty((3, 3))
    matmul_into(J, J.T, JJt)  # the products in BLAS's order (study.fp_order); det, inv LAPACK's
    m = float(np.sqrt(max(np.linalg.det(JJt), 0.0)))
    Jpinv = np.empty((n, 3))
    matmul_into(J.T, np.asarray(np.linalg.inv(JJt), dtype=np.float64), Jpinv)
    HJ = np.empty((3, 3))
    grad = np.empty(n)
    for i in range(n):
        matmul_into(H[i], Jpinv, HJ)
        grad[i] = m * np.trace(HJ)
    return m, grad
