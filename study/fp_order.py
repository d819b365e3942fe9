"""Small-vector arithmetic for the subject's compiled kernels, in a fixed floating-point order.

The subject model was first written with numpy on 3-vectors, where ``a @ b`` goes through
OpenBLAS (``ddot``, ``dgemv``, ``dgemm``) and ``math.hypot`` through CPython's own algorithm.
Their roundings are part of the model's numbers: a reordered sum changes the last bit, and the
closed loop of a trial carries such a bit into visible differences seconds later. These kernels
compute the same results as those calls did on this project's machines (OpenBLAS 0.3 Haswell
kernels, CPython 3.11), bit for bit, with the fused multiply-add (``llvm.fma``, always correctly
rounded, in hardware or in software) where the BLAS kernels use one:

* `dot3` (``ddot``): ``fma(a2, b2, fma(a1, b1, a0 b0))``;
* `matvec3` (``dgemv``, ``A @ x`` with a C-ordered A): ``fma(a2, x2, fma(a0, x0, a1 x1))`` per row;
* `matTvec3` (``A.T @ x``) and `scaled_gram3` (``(R * k) @ R.T``, ``dgemm``): the `dot3` chain;
* `hypot` (CPython's ``math.hypot`` of two numbers: exact squares and sum, one correction step).

The controller's kernels multiply small matrices (3 x n by n x 3, n x 3 by 3 x 3, 3 x 3 by 3 x 3),
where numba's ``A @ B`` calls ``dgemm`` and ``A @ x`` ``dgemv`` through scipy's BLAS, with an
allocation each (~0.3 us per product on 3 x 7 matrices). Their orders, written out here:

* `matmul_into` (``dgemm``, any layout of A, B): each entry a sequential fma chain in k order
  from +0, ``s = fma(a_k, b_k, s)`` for k = 0, 1, ... (the Haswell/Zen micro-kernel's
  accumulators);
* `matvec_into` (``dgemv`` on a C-ordered (r, m) A, r = 2 or 3, which BLAS sees transposed): per row,
  the columns below m - m % 4 summed in two SSE lanes of rounded products, then the last m % 4
  columns by the compiler's contraction of ``a0 x0 + a1 x1 + a2 x2`` (for m = 3 this is the
  `matvec3` order);
* `symmetrize` (``0.5 * (A + A.T)``, elementwise, so any order).


From now on the order is the model's, independent of the BLAS build a later numpy ships with
(tests/test_subjects_fp_order.py checks it against exact arithmetic rounded in that order, and
`hypot` against ``math.hypot``). That independence was needed: numpy 2.4.6's wheel computes
these small products as plain sums, so numpy no longer reproduces the model's numbers.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import cast

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core.extending import intrinsic
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def _fma_intrinsic(typingctx, a, b, c):  # type: ignore[no-untyped-def]  # noqa: ARG001
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]  # noqa: ARG001
        d = ir.DoubleType()
        fn = builder.module.declare_intrinsic("llvm.fma", [d], ir.FunctionType(d, [d, d, d]))
        return builder.call(fn, args)

    return sig, codegen


fma = cast(Callable[[float, float, float], float], intrinsic(_fma_intrinsic))
"""a * b + c with one rounding (LLVM's ``llvm.fma.f64``), in compiled code only."""


@njit(cache=True)
def dot3(a: FloatArray, b: FloatArray) -> float:
    """a . b of two 3-vectors (numpy's ``a @ b``)."""
    return fma(a[2], b[2], fma(a[1], b[1], a[0] * b[0]))


@njit(cache=True)
def dot3s(a0: float, a1: float, a2: float, b0: float, b1: float, b2: float) -> float:
    """`dot3` of two 3-vectors given by their components."""
    return fma(a2, b2, fma(a1, b1, a0 * b0))


@njit(cache=True)
def matvec3(A: FloatArray, x: FloatArray, out: FloatArray) -> None:
    """out = A x for a C-ordered (3, 3) A (numpy's ``A @ x``)."""
    for i in range(3):
        out[i] = fma(A[i, 2], x[2], fma(A[i, 0], x[0], A[i, 1] * x[1]))


@njit(cache=True)
def matTvec3(A: FloatArray, x: FloatArray, out: FloatArray) -> None:
    """out = A^T x for a C-ordered (3, 3) A (numpy's ``A.T @ x``)."""
    for i in range(3):
        out[i] = fma(A[2, i], x[2], fma(A[1, i], x[1], A[0, i] * x[0]))


@njit(cache=True)
def scaled_gram3(R: FloatArray, k: FloatArray, out: FloatArray) -> None:
    """out = R diag(k) R^T (numpy's ``(R * k) @ R.T``)."""
    for i in range(3):
        a0, a1, a2 = R[i, 0] * k[0], R[i, 1] * k[1], R[i, 2] * k[2]
        for j in range(3):
            out[i, j] = fma(a2, R[j, 2], fma(a1, R[j, 1], a0 * R[j, 0]))


@njit(cache=True)
def _two_sum(csum: float, x: float) -> tuple[float, float]:
    """(hi, lo) with hi + lo = csum + x exactly (|csum| >= |x|)."""
    hi = csum + x
    return hi, (csum - hi) + x


@njit(cache=True)
def hypot(a: float, b: float) -> float:
    """sqrt(a^2 + b^2) as CPython's ``math.hypot(a, b)`` computes it (its ``vector_norm``):
    scaled by a power of two, the squares and their sum exact as double-doubles, the square root
    refined by one differential correction."""
    a, b = abs(a), abs(b)
    if math.isnan(a) or math.isnan(b):
        return math.inf if math.isinf(a) or math.isinf(b) else math.nan
    mx = max(a, b)
    if math.isinf(mx) or mx == 0.0:
        return mx
    _, e = math.frexp(mx)
    scale = math.ldexp(1.0, -e)
    csum, frac1, frac2 = 1.0, 0.0, 0.0
    for x in (a * scale, b * scale):
        sq = x * x
        csum, lo = _two_sum(csum, sq)
        frac1 += fma(x, x, -sq)
        frac2 += lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    sq = -h * h
    csum, lo = _two_sum(csum, sq)
    frac1 += fma(-h, h, -sq)
    frac2 += lo
    x = csum - 1.0 + (frac1 + frac2)
    h += x / (2.0 * h)
    return h / scale


@njit(cache=True)
def matmul_into(A: FloatArray, B: FloatArray, out: FloatArray) -> None:
    """out = A B (numpy's and numba's ``A @ B`` on small matrices of any layout): each entry an
    fma chain in k order from +0. ``out`` may be a transposed view (``out.T`` of a C array)."""
    m, k = A.shape
    n = B.shape[1]
    for i in range(m):
        for j in range(n):
            s = 0.0
            for l in range(k):
                s = fma(A[i, l], B[l, j], s)
            out[i, j] = s


@njit(cache=True)
def _lanes_sum(A: FloatArray, x: FloatArray, i: int, nb: int, split: bool) -> float:
    """The first nb (a multiple of 4) terms of row i of A x as dgemv_t's SSE kernels add them:
    two lanes of rounded products; with ``split`` (its one-column kernel) a second pair of lanes
    takes the upper half of every group of four, added to the first pair at the end."""
    l0 = l1 = h0 = h1 = 0.0
    for c in range(0, nb, 4):
        p0, p1 = A[i, c] * x[c], A[i, c + 1] * x[c + 1]
        p2, p3 = A[i, c + 2] * x[c + 2], A[i, c + 3] * x[c + 3]
        if split:
            l0, l1, h0, h1 = l0 + p0, l1 + p1, h0 + p2, h1 + p3
        else:
            l0, l1 = (l0 + p0) + p2, (l1 + p1) + p3
    if split:
        l0, l1 = l0 + h0, l1 + h1
    return l0 + l1


@njit(cache=True)
def matvec_into(A: FloatArray, x: FloatArray, out: FloatArray) -> None:
    """out = A x for a C-ordered (r, m) A with r = 2 or 3 (numpy's and numba's ``A @ x``, which is
    OpenBLAS's dgemv_t on the transposed array): the first m - m % 4 columns by `_lanes_sum`
    (its two-column kernel for the rows of a pair, the one-column kernel for an odd last row),
    the remaining columns contracted into fmas as the compiled C tail of dgemv_t does."""
    r, m = A.shape
    if not 2 <= r <= 3:  # one row goes another way through OpenBLAS, more rows to its FMA kernel
        raise ValueError("matvec_into: dgemv_t's order is written out for 2 or 3 rows")
    nb = m - m % 4
    t = m - nb
    for i in range(r):
        s = 0.0
        if nb > 0:
            s = s + _lanes_sum(A, x, i, nb, i == r - 1 and r % 2 == 1)
        if t == 3:
            s = s + fma(A[i, nb + 2], x[nb + 2], fma(A[i, nb], x[nb], A[i, nb + 1] * x[nb + 1]))
        elif t == 2:
            s = s + fma(A[i, nb], x[nb], A[i, nb + 1] * x[nb + 1])
        elif t == 1:
            s = fma(A[i, nb], x[nb], s)
        out[i] = s


@njit(cache=True)
def symmetrize(A: FloatArray) -> None:
    """A = 0.5 (A + A^T) in place (numpy's ``0.5 * (A + A.T)``: elementwise, the sum commutes)."""
    n = A.shape[0]
    for i in range(n):
        for j in range(i, n):
            v = 0.5 * (A[i, j] + A[j, i])
            A[i, j] = v
            A[j, i] = v
