"""The controller kernels' small-matrix products (`study.fp_order.matmul_into`, `matvec_into`,
`symmetrize`) against numpy's ``@`` and numba's ``@`` (OpenBLAS dgemm / dgemv) bit for bit, on the
shapes and memory layouts the control step meets, and against exact Fraction arithmetic rounded
at each step where that documents the order."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from numba import njit

from study.control.dci import dci_weight_gradient, dci_weight_matrix
from study.control.impedance import operational_terms
from study.control.manipulability import det3, manipulability
from study.fp_order import matmul_into, matvec_into, symmetrize
from study.robots.model import ControlModel, model_pass

FloatArray = np.ndarray
N = 1000


@njit(cache=False)
def _numba_matmul(A: FloatArray, B: FloatArray) -> FloatArray:
    return A @ B


@njit(cache=False)
def _numba_matvec(A: FloatArray, x: FloatArray) -> FloatArray:
    return A @ x


def _random(rng: np.random.Generator, shape: tuple[int, ...]) -> FloatArray:
    """Entries over many magnitudes, 5 % of them +0 or -0 (the Jacobian has exact zeros)."""
    a = rng.normal(size=shape) * np.exp(2.0 * rng.normal(size=shape))
    zero = rng.random(shape) < 0.05
    a[zero] = rng.choice([0.0, -0.0], size=int(zero.sum()))
    return a


def _same_bits(a: FloatArray, b: FloatArray) -> bool:
    return bool(np.array_equal(np.asarray(a).view(np.uint64), np.asarray(b).view(np.uint64)))


def _blas_orders_as_documented() -> bool:
    """Whether this numpy / scipy BLAS build multiplies a (3, 7) by a (7, 3) matrix and a (3, 7)
    matrix by a vector in the orders `study.fp_order` writes out (the builds of 2026-12-25 do).
    Another build may order them otherwise; the kernels keep their order (the exact-arithmetic
    tests below check it) and the comparisons with that build's ``@`` are skipped."""
    rng = np.random.default_rng(99)
    out3, out = np.empty((3, 3)), np.empty(3)
    for _ in range(50):
        A, B, x = rng.normal(size=(3, 7)), rng.normal(size=(7, 3)), rng.normal(size=7)
        matmul_into(A, B, out3)
        matvec_into(A, x, out)
        if not (_same_bits(out3, _numba_matmul(A, B)) and _same_bits(out, _numba_matvec(A, x))):
            return False
    return True


blas_as_documented = pytest.mark.skipif(
    not _blas_orders_as_documented(), reason="this BLAS build orders small products otherwise"
)


def _operand(rng: np.random.Generator, rows: int, cols: int, layout: str) -> FloatArray:
    """A (rows, cols) operand, C-ordered or as the transposed view of a C array (F-ordered)."""
    return _random(rng, (rows, cols)) if layout == "C" else _random(rng, (cols, rows)).T


@blas_as_documented
@pytest.mark.parametrize("shape", [(3, 7, 3), (7, 3, 3), (3, 3, 3), (2, 5, 4)])
@pytest.mark.parametrize("layouts", ["CC", "FC", "CF", "FF"])
def test_matmul_equals_numpy_and_numba_bit_for_bit(shape: tuple[int, int, int], layouts: str) -> None:
    m, k, n = shape
    rng = np.random.default_rng(m * 100 + k * 10 + n)
    out = np.empty((m, n))
    for _ in range(N):
        A, B = _operand(rng, m, k, layouts[0]), _operand(rng, k, n, layouts[1])
        matmul_into(A, B, out)
        assert _same_bits(out, A @ B)
        assert _same_bits(out, _numba_matmul(A, B))


@blas_as_documented
def test_matmul_into_a_transposed_view() -> None:
    """``matmul_into(Wm, L, JdynT.T)`` is ``np.ascontiguousarray((Wm @ L).T)``."""
    rng = np.random.default_rng(1)
    out = np.empty((3, 7))
    for _ in range(N):
        Wm, L = _random(rng, (7, 3)), _random(rng, (3, 3))
        matmul_into(Wm, L, out.T)
        assert _same_bits(out, np.ascontiguousarray((Wm @ L).T))


def _fma_chain(a: FloatArray, b: FloatArray) -> float:
    """fma(a_k, b_k, s) from s = +0 in k order, each step exact and then rounded once."""
    s = 0.0
    for p, q in zip(a, b, strict=True):
        s = float(Fraction(p) * Fraction(q) + Fraction(s))
    return s


def test_matmul_is_a_sequential_fma_chain() -> None:
    rng = np.random.default_rng(2)
    out = np.empty((3, 3))
    for _ in range(200):
        A, B = rng.normal(size=(3, 7)), rng.normal(size=(7, 3))
        matmul_into(A, B, out)
        assert all(out[i, j] == _fma_chain(A[i], B[:, j]) for i in range(3) for j in range(3))


def test_matmul_order_matters() -> None:
    """Plain left-to-right sums of rounded products differ from the fma chain in many cases (so
    the tests above could fail)."""
    rng = np.random.default_rng(3)
    differ = 0
    out = np.empty((3, 3))
    for _ in range(N):
        A, B = rng.normal(size=(3, 7)), rng.normal(size=(7, 3))
        plain = np.array([[sum(A[i, k] * B[k, j] for k in range(7)) for j in range(3)] for i in range(3)])
        matmul_into(A, B, out)
        differ += not np.array_equal(plain, out)
    assert differ > N // 10


@blas_as_documented
@pytest.mark.parametrize("rows", [2, 3])
@pytest.mark.parametrize("cols", list(range(1, 14)))
def test_matvec_equals_numpy_and_numba_bit_for_bit(rows: int, cols: int) -> None:
    rng = np.random.default_rng(rows * 100 + cols)
    out = np.empty(rows)
    for _ in range(300):
        A, x = _random(rng, (rows, cols)), _random(rng, (cols,))
        matvec_into(A, x, out)
        assert _same_bits(out, A @ x)
        assert _same_bits(out, _numba_matvec(A, x))


def test_matvec_order_of_seven_columns() -> None:
    """Row i of the (3, 7) J @ dq: ((p0 + p2) + (p1 + p3)) + fma(a6, x6, fma(a4, x4, a5 x5)) with
    p_k the rounded products; not the fma chain of `matmul_into` (which differs in many cases)."""
    rng = np.random.default_rng(4)
    out = np.empty(3)
    chain_differs = 0
    for _ in range(300):
        A, x = rng.normal(size=(3, 7)), rng.normal(size=7)
        matvec_into(A, x, out)
        for i in range(3):
            p = A[i] * x
            head = (p[0] + p[2]) + (p[1] + p[3])
            inner = float(Fraction(A[i, 4]) * Fraction(x[4]) + Fraction(p[5]))
            tail = float(Fraction(A[i, 6]) * Fraction(x[6]) + Fraction(inner))
            assert out[i] == head + tail
            chain_differs += out[i] != _fma_chain(A[i], x)
    assert chain_differs > 90


@pytest.mark.parametrize("rows", [1, 4])
def test_matvec_refuses_rows_whose_order_is_not_written_out(rows: int) -> None:
    with pytest.raises(ValueError, match="2 or 3 rows"):
        matvec_into(np.ones((rows, 7)), np.ones(7), np.empty(rows))


def test_symmetrize_equals_numpy() -> None:
    rng = np.random.default_rng(5)
    for _ in range(N):
        A = _random(rng, (3, 3))
        S = A.copy()
        symmetrize(S)
        assert _same_bits(S, 0.5 * (A + A.T))


@blas_as_documented
def test_kernels_equal_their_numpy_formulas(lwr4_model: ControlModel) -> None:
    """operational_terms, dci_weight_matrix and manipulability give what their former numpy
    expressions give on their own intermediate results, at random postures of the LWR4."""
    rng = np.random.default_rng(6)
    for k in range(300):
        q = rng.normal(0.0, 0.05 if k % 3 == 0 else 1.0, 7)  # every third near the straight arm
        M, _, _, _, J6, _ = model_pass(lwr4_model.table, q, np.zeros(7))
        J = J6[:3].copy()
        Wm, L, JdynT = operational_terms(M, J, 0.02)
        assert _same_bits(JdynT, np.ascontiguousarray((Wm @ L).T))
        _, G = dci_weight_gradient(L, 10.0)
        _, P = dci_weight_matrix(L, 10.0)
        P_np = L @ G @ L
        assert _same_bits(P, 0.5 * (P_np + P_np.T))
        assert manipulability(J) == float(np.sqrt(max(det3(J @ J.T), 0.0)))
