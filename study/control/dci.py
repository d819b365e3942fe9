"""Dynamic conditioning index (DCI) of the apparent inertia and its gradient, eq. (14)-(18) of 000.

omega(q) = 1/2 E^T W E with E = [L11 - s, L22 - s, L33 - s, L12, L13, L23], s = trace(Lambda)/3,
W = diag(1, 1, 1, mu, mu, mu), Lambda = (J M^-1 J^T)^-1. The gradient is analytic:

    dA/dq_i = dJ_i Wm + (dJ_i Wm)^T - Wm^T (dM/dq_i) Wm,    Wm = M^-1 J^T,  A = J M^-1 J^T,
    dLambda/dq_i = -Lambda (dA/dq_i) Lambda,
    domega/dq_i = E^T W dE/dq_i,

with dJ_i from `study.robots.kinematics.jacobian_derivative` and (dM/dq_i) Wm from Pinocchio's
RNEA derivatives (`ControlModel.inertia_derivative_products`, `dci_gradient`). The controller
uses the contracted form of `dci_gradient_from_trace`: with G = d omega / d Lambda and
P = Lambda G Lambda, d omega / dq_i = -tr(P dA_i) = -2 tr(P dJ_i Wm) + tr(dM_i Wm P Wm^T), whose
inertia term `study.robots.model.inertia_derivative_trace` evaluates without forming dM/dq.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from study.fp_order import matmul_into, symmetrize

FloatArray = NDArray[np.float64]


@njit(cache=True)
def dci_error(L: FloatArray) -> FloatArray:
    """Error vector E(q) of eq. (15)-(16) of 000 for the (3, 3) apparent inertia."""
    s = (L[0, 0] + L[1, 1] + L[2, 2]) / 3.0
    E = np.empty(6)
    E[0] = L[0, 0] - s
    E[1] = L[1, 1] - s
    E[2] = L[2, 2] - s
    E[3] = L[0, 1]
    E[4] = L[0, 2]
    E[5] = L[1, 2]
    return E


@njit(cache=True)
def dci(L: FloatArray, mu: float) -> float:
    """omega(q) = 1/2 E^T W E, eq. (14) with W = diag(I3, mu I3), eq. (17) of 000."""
    E = dci_error(L)
    return 0.5 * (E[0] ** 2 + E[1] ** 2 + E[2] ** 2 + mu * (E[3] ** 2 + E[4] ** 2 + E[5] ** 2))


@njit(cache=True)
def dci_gradient(
    L: FloatArray, Wm: FloatArray, H: FloatArray, dMW: FloatArray, mu: float
) -> tuple[float, FloatArray]:
    """omega(q) and d omega / dq (n,), the gradient used by eq. (18) of 000.

    Args:
        L: Apparent inertia Lambda, (3, 3).
        Wm: M^-1 J^T, (n, 3).
        H: dJ/dq, H[i] = dJ/dq_i, (n, 3, n).
        dMW: (dM/dq_i) Wm for each i, (n, n, 3).
        mu: Weight of the off-diagonal terms (> 1).
    """
    n = Wm.shape[0]
    E = dci_error(L)
    w = np.array([1.0, 1.0, 1.0, mu, mu, mu])
    omega = 0.5 * np.sum(w * E * E)
    grad = np.empty(n)
    for i in range(n):
        B = H[i] @ Wm
        dA = B + B.T - Wm.T @ dMW[i]
        dL = -(L @ dA @ L)
        dE = dci_error(dL)
        grad[i] = np.sum(w * E * dE)
    return omega, grad


@njit(cache=True)
def dci_weight_gradient(L: FloatArray, mu: float) -> tuple[float, FloatArray]:
    """omega(Lambda) and G = d omega / d Lambda as a symmetric (3, 3) matrix (d omega = tr(G dL))."""
    E = dci_error(L)
    omega = 0.5 * (E[0] ** 2 + E[1] ** 2 + E[2] ** 2 + mu * (E[3] ** 2 + E[4] ** 2 + E[5] ** 2))
    G = np.empty((3, 3))
    G[0, 0], G[1, 1], G[2, 2] = E[0], E[1], E[2]  # sum(E[:3]) = 0 removes the trace term
    G[0, 1] = G[1, 0] = 0.5 * mu * E[3]
    G[0, 2] = G[2, 0] = 0.5 * mu * E[4]
    G[1, 2] = G[2, 1] = 0.5 * mu * E[5]
    return omega, G


@njit(cache=True)
def dci_directions(
    L: FloatArray, Wm: FloatArray, mu: float
) -> tuple[float, FloatArray, FloatArray, FloatArray]:
    """First half of the fast DCI gradient: omega, P = Lambda G Lambda, its eigenvalues p (3,)
    and the joint-space directions U = Wm V (n, 3) along which dM/dq must be contracted."""
    omega, G = dci_weight_gradient(L, mu)
    P = L @ G @ L
    p, V = np.linalg.eigh(0.5 * (P + P.T))
    return omega, P, p, Wm @ V


@njit(cache=True)
def dci_gradient_from_directions(
    P: FloatArray, p: FloatArray, Wm: FloatArray, H: FloatArray, CTU: FloatArray
) -> FloatArray:
    """Second half: d omega / dq_i = -2 tr(P dJ_i Wm) + 2 sum_k p_k [C(q, u_k)^T u_k]_i.

    With dLambda_i = -Lambda dA_i Lambda and dA_i = dJ_i Wm + (dJ_i Wm)^T - Wm^T dM_i Wm,
    d omega/dq_i = tr(G dLambda_i) = -tr(P dA_i); the inertia term is
    tr(dM_i Wm P Wm^T) = sum_k p_k u_k^T dM_i u_k with u_k = Wm v_k (P = V diag(p) V^T), and
    u^T dM_i u = 2 [C(q, u)^T u]_i (see `ControlModel.coriolis_transpose_products`).
    """
    return dci_gradient_from_trace(P, Wm, H, 2.0 * (CTU @ p))


@njit(cache=True)
def dci_weight_matrix(L: FloatArray, mu: float) -> tuple[float, FloatArray]:
    """omega and P = Lambda G Lambda (G = d omega / d Lambda), the matrix that contracts dA/dq."""
    omega, G = dci_weight_gradient(L, mu)
    LG, P = np.empty((3, 3)), np.empty((3, 3))
    matmul_into(L, G, LG)  # (L G) L in BLAS's order (study.fp_order), without its calls
    matmul_into(LG, L, P)
    symmetrize(P)
    return omega, P


@njit(cache=True)
def dci_gradient_from_trace(P: FloatArray, Wm: FloatArray, H: FloatArray, T: FloatArray) -> FloatArray:
    """d omega / dq_i = -2 tr(P dJ_i Wm) + T_i with T_i = tr(dM_i Wm P Wm^T) (n,).

    T comes from `study.robots.model.inertia_derivative_trace(bodies, Wm, P)`; equal to
    `dci_gradient_from_directions` with 2 sum_k p_k C(q, u_k)^T u_k = T.
    """
    n = Wm.shape[0]
    Q = np.empty((n, 3))
    matmul_into(Wm, P, Q)
    grad = np.empty(n)
    for i in range(n):
        s = 0.0
        for r in range(3):
            for c in range(n):
                s += H[i, r, c] * Q[c, r]
        grad[i] = -2.0 * s + T[i]
    return grad
