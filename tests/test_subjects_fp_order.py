"""The subject kernels' small-vector arithmetic against exact arithmetic in the order the numpy /
CPython calls the subject model was first written with computed it (OpenBLAS Haswell kernels,
CPython 3.11; numpy 2.4.6's wheel sums plainly, so numpy itself is no longer the reference)."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from numba import njit

from study.fp_order import dot3, fma, hypot, matTvec3, matvec3, scaled_gram3

N = 3000


@njit(cache=False)
def _fma(a: float, b: float, c: float) -> float:
    return fma(a, b, c)


def _vectors(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(N, 3, 3)) * rng.uniform(1.0, 500.0, (N, 1, 1))
    x = rng.normal(size=(N, 3)) * 1e-2
    k = rng.uniform(1.0, 500.0, (N, 3))
    return A, x, k


def test_fma_rounds_once() -> None:
    """fma(a, b, c) is the exact a b + c rounded once (Fraction arithmetic), which a * b + c
    in two roundings is not."""
    rng = np.random.default_rng(0)
    a, b, c = rng.normal(size=(3, 500))
    got = [_fma(float(p), float(q), float(r)) for p, q, r in zip(a, b, c, strict=True)]
    exact = [float(Fraction(p) * Fraction(q) + Fraction(r)) for p, q, r in zip(a, b, c, strict=True)]
    assert got == exact
    assert any(float(p * q + r) != e for p, q, r, e in zip(a, b, c, exact, strict=True))


def _chain(pairs: list[tuple[float, float]]) -> float:
    """p0 q0, then fma(p_j, q_j, previous) for the later pairs: each step the exact value
    rounded once (Fraction arithmetic; ``float`` of a Fraction rounds to nearest)."""
    (p0, q0), *rest = pairs
    acc = float(Fraction(p0) * Fraction(q0))
    for p, q in rest:
        acc = float(Fraction(p) * Fraction(q) + Fraction(acc))
    return acc


def test_products_follow_their_documented_order() -> None:
    """Each product in the order its docstring gives, rounded as exact arithmetic rounds it.
    That order is the one numpy's OpenBLAS (Haswell kernels) used when the subject model was
    written in numpy; later numpy wheels (2.4.6: plain sums) differ, and the kernels keep it
    (the model's numbers do not depend on the BLAS build)."""
    A, x, k = _vectors(1)
    out, M = np.empty(3), np.empty((3, 3))
    for i in range(300):
        a, v, w = A[i].tolist(), x[i].tolist(), k[i].tolist()
        assert dot3(A[i, 0], x[i]) == _chain([(a[0][0], v[0]), (a[0][1], v[1]), (a[0][2], v[2])])
        matvec3(A[i], x[i], out)
        assert out.tolist() == [_chain([(r[1], v[1]), (r[0], v[0]), (r[2], v[2])]) for r in a]
        matTvec3(A[i], x[i], out)
        assert out.tolist() == [_chain([(a[0][j], v[0]), (a[1][j], v[1]), (a[2][j], v[2])]) for j in range(3)]
        scaled_gram3(A[i], k[i], M)
        scaled = [[float(Fraction(r[j]) * Fraction(w[j])) for j in range(3)] for r in a]
        expected = [[_chain([(s[j], a[c][j]) for j in range(3)]) for c in range(3)] for s in scaled]
        assert M.tolist() == expected


def test_products_differ_from_the_plain_sums() -> None:
    """The order matters: the plain left-to-right sums without fused multiply-adds differ from
    the kernels' products in many cases (so the test above could fail)."""
    A, x, _ = _vectors(2)
    plain = sum(
        (A[i, 0, 0] * x[i, 0] + A[i, 0, 1] * x[i, 1]) + A[i, 0, 2] * x[i, 2] != dot3(A[i, 0], x[i])
        for i in range(N)
    )
    assert plain > N // 10


@pytest.mark.parametrize("scale", [1e-12, 1e-3, 1.0, 1e6])
def test_hypot_equals_cpython(scale: float) -> None:
    rng = np.random.default_rng(3)
    a = rng.normal(size=20000) * scale
    b = rng.normal(size=20000) * scale * rng.uniform(0.0, 3.0, 20000)
    assert all(hypot(float(p), float(q)) == math.hypot(p, q) for p, q in zip(a, b, strict=True))


def test_hypot_special_values() -> None:
    assert hypot(0.0, 0.0) == 0.0 and hypot(-3.0, 4.0) == 5.0
    assert hypot(math.inf, math.nan) == math.inf and math.isnan(hypot(math.nan, 1.0))
