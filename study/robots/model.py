"""The controllers' dynamics model: one Pinocchio model, evaluated once per control step.

`ControlModel.update(q, dq)` runs the Pinocchio passes a Cartesian controller needs and caches the
results for the step in `ModelTerms`; nothing else in the package touches the Pinocchio data.

The control loop's hot path uses `model_pass`, the same rigid-body quantities computed in one
numba call from a table read off the Pinocchio model (`ControlModel.table`): the joint-space
inertia by composite bodies, C(q, dq) dq + g by recursive Newton-Euler, g, the tool Jacobian and
the kinetic-energy gradient d/dq (u^T M(q) u / 2) = C(q, u)^T u, all in spatial vectors at the
world origin (Featherstone's notation: a motion [w; v] with v the velocity of the point at the
origin, a momentum or force [n; f] with n its moment about the origin). The tests check every
term against Pinocchio.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numba import njit
from numpy.typing import NDArray

from study.fp_order import matmul_into
from study.robots.description import RobotDescription, to_pinocchio

FloatArray = NDArray[np.float64]

#: Columns of `ControlModel.table`, one row per joint: joint placement in the parent joint frame
#: (rotation row-major, translation), link mass, centre of mass and rotational inertia about it
#: (row-major) in the joint frame. The last row holds the tool point placement in the last joint
#: frame (rotation, translation) and the gravity vector.
_ROT, _POS, _MASS, _COM, _INERTIA, _GRAVITY = 0, 9, 12, 13, 16, 12
TABLE_COLUMNS = 25


class ModelError(ValueError):
    """The Pinocchio model is not a chain of revolute z joints, which `model_pass` requires."""


@dataclass
class ModelTerms:
    """Model quantities at one (q, dq), all in the base frame, SI units.

    Attributes:
        M: Joint-space inertia matrix, (n, n), symmetric.
        nle: Coriolis, centrifugal and gravity torques C(q, dq) dq + g(q), (n,).
        g: Gravity torques, (n,).
        CT_dq: C(q, dq)^T dq, the term the momentum observer needs, (n,).
        J6: Tool-point Jacobian [linear; angular] in the base-aligned frame, (6, n).
        x: Tool point position, (3,).
        R: Tool frame orientation, (3, 3).
    """

    M: FloatArray
    nle: FloatArray
    g: FloatArray
    CT_dq: FloatArray
    J6: FloatArray
    x: FloatArray
    R: FloatArray

    @property
    def J(self) -> FloatArray:
        """Translational Jacobian of the tool point, (3, n)."""
        return self.J6[:3]


class RawTerms(NamedTuple):
    """Views into the Pinocchio data after `ControlModel.compute` (valid until the next call).

    Attributes:
        M_upper: Joint-space inertia, upper triangle only (Pinocchio's CRBA), (n, n).
        nle: C(q, dq) dq + g(q), (n,).
        C: Coriolis matrix with dM/dt = C + C^T, (n, n).
        J6: Tool-point Jacobian [linear; angular], base-aligned, (6, n).
        x: Tool-point position, (3,).
    """

    M_upper: FloatArray
    nle: FloatArray
    C: FloatArray
    J6: FloatArray
    x: FloatArray


class Bodies(NamedTuple):
    """World-frame kinematics of the links at one q (from `body_kinematics`).

    Attributes:
        S: Joint motion axes [z_i; o_i x z_i] as spatial vectors at the origin, (6, n).
        m: Link masses, (n,).
        h: First moments m_i c_i (c_i the centre of mass), (3, n).
        I: Rotational inertias about the origin, I_c + m (|c|^2 1 - c c^T), (n, 3, 3).
        x: Tool point position, (3,).
        R: Tool frame orientation, (3, 3).
    """

    S: FloatArray
    m: FloatArray
    h: FloatArray
    I: FloatArray  # noqa: E741
    x: FloatArray
    R: FloatArray


class ControlModel:
    """Pinocchio model of a robot description, with the tool point as the controlled frame."""

    def __init__(self, desc: RobotDescription) -> None:
        self.desc = desc
        self.model = to_pinocchio(desc)
        self.data = self.model.createData()
        self.model_no_gravity = pin.Model(self.model)  # a copy (building it again costs ~0.5 ms)
        self.model_no_gravity.gravity = pin.Motion.Zero()
        self.data_no_gravity = self.model_no_gravity.createData()
        self.tool_frame = self.model.getFrameId(desc.tool.name)
        self.n = self.model.nv
        self._zero = np.zeros(self.n)
        self.table = model_table(self.model, self.tool_frame)

    def update(self, q: FloatArray, dq: FloatArray) -> ModelTerms:
        """All terms at (q, dq): one `computeAllTerms` pass plus Coriolis matrix and gravity."""
        model, data = self.model, self.data
        pin.computeAllTerms(model, data, q, dq)
        M = data.M
        M = np.triu(M) + np.triu(M, 1).T
        C = pin.computeCoriolisMatrix(model, data, q, dq)
        g = pin.computeGeneralizedGravity(model, data, q)
        oMf = pin.updateFramePlacement(model, data, self.tool_frame)
        J6 = pin.getFrameJacobian(model, data, self.tool_frame, pin.LOCAL_WORLD_ALIGNED)
        return ModelTerms(
            M=M,
            nle=data.nle.copy(),
            g=g.copy(),
            CT_dq=C.T @ dq,
            J6=J6.copy(),
            x=oMf.translation.copy(),
            R=oMf.rotation.copy(),
        )

    def compute(self, q: FloatArray, dq: FloatArray) -> RawTerms:
        """The Pinocchio passes a control step needs, without copies: CRBA, nle, Coriolis matrix,
        Jacobian (`model_pass` computes the same terms in one numba call).

        The hot-path sibling of `update`; gravity follows as g = nle - C dq.
        """
        model, data = self.model, self.data
        pin.computeAllTerms(model, data, q, dq)
        C = pin.computeCoriolisMatrix(model, data, q, dq)
        oMf = pin.updateFramePlacement(model, data, self.tool_frame)
        J6 = pin.getFrameJacobian(model, data, self.tool_frame, pin.LOCAL_WORLD_ALIGNED)
        return RawTerms(data.M, data.nle, C, J6, oMf.translation)

    def terms(self, q: FloatArray, dq: FloatArray) -> ModelTerms:
        """The terms of `update` from `model_pass` (numba) instead of Pinocchio."""
        M, nle, g, CT_dq, J6, b = model_pass(self.table, q, dq)
        return ModelTerms(M=M, nle=nle, g=g, CT_dq=CT_dq, J6=J6, x=b.x, R=b.R)

    def coriolis_transpose_products(self, q: FloatArray, U: FloatArray) -> FloatArray:
        """C(q, u)^T u for each column u of U, (n, k): the gradient of the kinetic form u^T M u / 2.

        From Lagrange's equations with dM/dt = C + C^T (Pinocchio's Coriolis matrix),
        d/dq (u^T M(q) u / 2) = C(q, u)^T u for a fixed u; computed by `kinetic_energy_gradient`
        in one numba call (`coriolis_transpose_products_pinocchio` is the reference).
        """
        return kinetic_energy_gradient(body_kinematics(self.table, q), np.asarray(U, dtype=np.float64))

    def coriolis_transpose_products_pinocchio(self, q: FloatArray, U: FloatArray) -> FloatArray:
        """`coriolis_transpose_products` by one Pinocchio Coriolis-matrix pass per column."""
        n, k = U.shape
        out = np.empty((n, k))
        for c in range(k):
            u = np.ascontiguousarray(U[:, c])
            C = pin.computeCoriolisMatrix(self.model_no_gravity, self.data_no_gravity, q, u)
            out[:, c] = C.T @ u
        return out

    def inertia_derivative_products(self, q: FloatArray, W: FloatArray) -> FloatArray:
        """dM/dq_i @ W for every joint i, from Pinocchio's RNEA derivatives.

        With zero velocity and gravity, rnea(q, 0, w) = M(q) w, so its derivative with respect to
        q is the matrix whose column i is (dM/dq_i) w.

        Args:
            q: Joint positions, (n,).
            W: Columns to multiply, (n, k).

        Returns:
            dMW with dMW[i] = (dM/dq_i) @ W, shape (n, n, k).
        """
        n, k = W.shape
        out = np.empty((n, n, k))
        for c in range(k):
            dtau_dq, _, _ = pin.computeRNEADerivatives(
                self.model_no_gravity, self.data_no_gravity, q, self._zero, W[:, c]
            )
            out[:, :, c] = dtau_dq.T
        return out

    def apparent_inertia(self, q: FloatArray) -> FloatArray:
        """Lambda(q) = (J M^-1 J^T)^-1 of the tool point, eq. (2) of 000, (3, 3)."""
        terms = self.update(q, self._zero)
        J = terms.J
        return np.linalg.inv(J @ np.linalg.solve(terms.M, J.T))

    def forward(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Tool point position (3,) and orientation (3, 3) at q."""
        pin.framesForwardKinematics(self.model, self.data, q)
        oMf = self.data.oMf[self.tool_frame]
        return oMf.translation.copy(), oMf.rotation.copy()


def model_table(model: pin.Model, tool_frame: int) -> FloatArray:
    """The numbers `model_pass` needs, read off a Pinocchio chain of revolute z joints.

    Returns:
        Table of `TABLE_COLUMNS` columns and n + 1 rows (see `_ROT` and the other column offsets).
    """
    n = model.njoints - 1
    kinds = [model.joints[i].shortname() for i in range(1, n + 1)]
    if any(k != "JointModelRZ" for k in kinds) or list(model.parents) != [0, *range(n)]:
        raise ModelError(f"model_pass needs a chain of JointModelRZ joints; the model has {kinds}")
    frame = model.frames[tool_frame]
    if frame.parentJoint != n:
        raise ModelError(f"the tool frame must be attached to the last joint ({n}), not {frame.parentJoint}")
    tab = np.zeros((n + 1, TABLE_COLUMNS))
    for i in range(n):
        placement, inertia = model.jointPlacements[i + 1], model.inertias[i + 1]
        tab[i, _ROT : _ROT + 9] = placement.rotation.ravel()
        tab[i, _POS : _POS + 3] = placement.translation
        tab[i, _MASS] = inertia.mass
        tab[i, _COM : _COM + 3] = inertia.lever
        tab[i, _INERTIA : _INERTIA + 9] = inertia.inertia.ravel()
    tab[n, _ROT : _ROT + 9] = frame.placement.rotation.ravel()
    tab[n, _POS : _POS + 3] = frame.placement.translation
    tab[n, _GRAVITY : _GRAVITY + 3] = model.gravity.linear
    return tab


@njit(cache=True)
def body_kinematics(tab: FloatArray, q: FloatArray) -> Bodies:
    """Forward kinematics of the chain: joint axes, link inertias about the origin, tool pose."""
    n = q.shape[0]
    R = np.eye(3)
    p = np.zeros(3)
    S = np.empty((6, n))
    m = np.empty(n)
    h = np.empty((3, n))
    inertia = np.empty((n, 3, 3))
    A = np.empty((3, 3))
    RI = np.empty((3, 3))
    com = np.empty(3)
    for i in range(n):
        row = tab[i]
        for r in range(3):  # p += R t, A = R Rp (placement of joint i), then R = A Rz(q_i)
            p_r = p[r]
            for c in range(3):
                p_r += R[r, c] * row[_POS + c]
                A[r, c] = R[r, 0] * row[_ROT + c] + R[r, 1] * row[_ROT + 3 + c] + R[r, 2] * row[_ROT + 6 + c]
            p[r] = p_r
        cq, sq = np.cos(q[i]), np.sin(q[i])
        for r in range(3):
            R[r, 0] = cq * A[r, 0] + sq * A[r, 1]
            R[r, 1] = cq * A[r, 1] - sq * A[r, 0]
            R[r, 2] = A[r, 2]
        z0, z1, z2 = R[0, 2], R[1, 2], R[2, 2]
        S[0, i], S[1, i], S[2, i] = z0, z1, z2
        S[3, i] = p[1] * z2 - p[2] * z1
        S[4, i] = p[2] * z0 - p[0] * z2
        S[5, i] = p[0] * z1 - p[1] * z0
        mi = row[_MASS]
        m[i] = mi
        cc = 0.0
        for r in range(3):
            c_r = p[r] + R[r, 0] * row[_COM] + R[r, 1] * row[_COM + 1] + R[r, 2] * row[_COM + 2]
            com[r] = c_r
            h[r, i] = mi * c_r
            cc += c_r * c_r
            for c in range(3):  # R I_body
                RI[r, c] = (
                    R[r, 0] * row[_INERTIA + c]
                    + R[r, 1] * row[_INERTIA + 3 + c]
                    + R[r, 2] * row[_INERTIA + 6 + c]
                )
        for r in range(3):  # R I_body R^T + m (|c|^2 1 - c c^T)
            for c in range(3):
                val = RI[r, 0] * R[c, 0] + RI[r, 1] * R[c, 1] + RI[r, 2] * R[c, 2] - mi * com[r] * com[c]
                inertia[i, r, c] = val + (mi * cc if r == c else 0.0)
    tool = tab[n]
    x = p.copy()
    R_tool = np.empty((3, 3))
    for r in range(3):
        for c in range(3):
            x[r] += R[r, c] * tool[_POS + c]
            R_tool[r, c] = (
                R[r, 0] * tool[_ROT + c] + R[r, 1] * tool[_ROT + 3 + c] + R[r, 2] * tool[_ROT + 6 + c]
            )
    return Bodies(S, m, h, inertia, x, R_tool)


@njit(cache=True, inline="always")
def _momentum(
    b: Bodies, i: int, w0: float, w1: float, w2: float, v0: float, v1: float, v2: float,
    out: FloatArray, j: int,
) -> None:  # fmt: skip
    """out[:, j] = momentum [n; f] of link i moving with the spatial velocity [w; v]:
    n = I w + h x v, f = m v + w x h."""
    I, h, m = b.I[i], b.h, b.m[i]  # noqa: E741
    h0, h1, h2 = h[0, i], h[1, i], h[2, i]
    out[0, j] = I[0, 0] * w0 + I[0, 1] * w1 + I[0, 2] * w2 + h1 * v2 - h2 * v1
    out[1, j] = I[1, 0] * w0 + I[1, 1] * w1 + I[1, 2] * w2 + h2 * v0 - h0 * v2
    out[2, j] = I[2, 0] * w0 + I[2, 1] * w1 + I[2, 2] * w2 + h0 * v1 - h1 * v0
    out[3, j] = m * v0 + w1 * h2 - w2 * h1
    out[4, j] = m * v1 + w2 * h0 - w0 * h2
    out[5, j] = m * v2 + w0 * h1 - w1 * h0


@njit(cache=True, inline="always")
def _dot6(S: FloatArray, i: int, F: FloatArray) -> float:
    """S[:, i] . F (a motion axis against a force or momentum)."""
    return S[0, i] * F[0] + S[1, i] * F[1] + S[2, i] * F[2] + S[3, i] * F[3] + S[4, i] * F[4] + S[5, i] * F[5]


@njit(cache=True)
def mass_matrix(b: Bodies) -> FloatArray:
    """M(q) by composite rigid bodies: M_ij = S_i . (I^c_j S_j), I^c_j the links j..n, (n, n)."""
    n = b.m.shape[0]
    M = np.empty((n, n))
    Ic = np.zeros((n, 3, 3))  # the composite bodies as links of `Bodies` (m, h, I summed)
    hc = np.zeros((3, n))
    mc = np.zeros(n)
    for j in range(n - 1, -1, -1):
        mc[j] = b.m[j] + (mc[j + 1] if j + 1 < n else 0.0)
        for r in range(3):
            hc[r, j] = b.h[r, j] + (hc[r, j + 1] if j + 1 < n else 0.0)
            for c in range(3):
                Ic[j, r, c] = b.I[j, r, c] + (Ic[j + 1, r, c] if j + 1 < n else 0.0)
    composite = Bodies(b.S, mc, hc, Ic, b.x, b.R)
    F = np.empty((6, 1))
    S = b.S
    for j in range(n):
        _momentum(composite, j, S[0, j], S[1, j], S[2, j], S[3, j], S[4, j], S[5, j], F, 0)
        for i in range(j + 1):
            M[i, j] = _dot6(S, i, F[:, 0])
            M[j, i] = M[i, j]
    return M


@njit(cache=True)
def gravity_torques(b: Bodies, gravity: FloatArray) -> FloatArray:
    """g(q) = -S_i . (wrench of gravity on the links i..n), (n,)."""
    n = b.m.shape[0]
    g = np.empty(n)
    mc = 0.0
    h0 = h1 = h2 = 0.0
    g0, g1, g2 = gravity[0], gravity[1], gravity[2]
    S = b.S
    for i in range(n - 1, -1, -1):
        mc += b.m[i]
        h0 += b.h[0, i]
        h1 += b.h[1, i]
        h2 += b.h[2, i]
        moment = S[0, i] * (h1 * g2 - h2 * g1) + S[1, i] * (h2 * g0 - h0 * g2) + S[2, i] * (h0 * g1 - h1 * g0)
        g[i] = -moment - mc * (S[3, i] * g0 + S[4, i] * g1 + S[5, i] * g2)
    return g


@njit(cache=True)
def bias_torques(b: Bodies, dq: FloatArray, gravity: FloatArray) -> FloatArray:
    """C(q, dq) dq + g(q) by recursive Newton-Euler with zero joint acceleration, (n,).

    V_i = V_{i-1} + S_i dq_i, A_i = A_{i-1} + (V_i x S_i) dq_i from A_0 = [0; -gravity], link
    force I_i A_i + V_i x* (I_i V_i), joint torque S_i . (sum of the forces of links i..n).
    """
    n = b.m.shape[0]
    S = b.S
    w0 = w1 = w2 = v0 = v1 = v2 = 0.0
    a0, a1, a2 = 0.0, 0.0, 0.0
    b0, b1, b2 = -gravity[0], -gravity[1], -gravity[2]
    F = np.empty((6, n))
    Ia = np.empty((6, 1))
    IV = np.empty((6, 1))
    for i in range(n):
        d = dq[i]
        s0, s1, s2, s3, s4, s5 = S[0, i], S[1, i], S[2, i], S[3, i], S[4, i], S[5, i]
        w0, w1, w2 = w0 + s0 * d, w1 + s1 * d, w2 + s2 * d
        v0, v1, v2 = v0 + s3 * d, v1 + s4 * d, v2 + s5 * d
        a0 += (w1 * s2 - w2 * s1) * d  # V x S: [w x s_w; w x s_v + v x s_w]
        a1 += (w2 * s0 - w0 * s2) * d
        a2 += (w0 * s1 - w1 * s0) * d
        b0 += (w1 * s5 - w2 * s4 + v1 * s2 - v2 * s1) * d
        b1 += (w2 * s3 - w0 * s5 + v2 * s0 - v0 * s2) * d
        b2 += (w0 * s4 - w1 * s3 + v0 * s1 - v1 * s0) * d
        _momentum(b, i, a0, a1, a2, b0, b1, b2, Ia, 0)
        _momentum(b, i, w0, w1, w2, v0, v1, v2, IV, 0)
        n0, n1, n2, f0, f1, f2 = IV[0, 0], IV[1, 0], IV[2, 0], IV[3, 0], IV[4, 0], IV[5, 0]
        F[0, i] = Ia[0, 0] + w1 * n2 - w2 * n1 + v1 * f2 - v2 * f1  # V x* h = [w x n + v x f; w x f]
        F[1, i] = Ia[1, 0] + w2 * n0 - w0 * n2 + v2 * f0 - v0 * f2
        F[2, i] = Ia[2, 0] + w0 * n1 - w1 * n0 + v0 * f1 - v1 * f0
        F[3, i] = Ia[3, 0] + w1 * f2 - w2 * f1
        F[4, i] = Ia[4, 0] + w2 * f0 - w0 * f2
        F[5, i] = Ia[5, 0] + w0 * f1 - w1 * f0
    tau = np.empty(n)
    for i in range(n - 1, -1, -1):
        if i + 1 < n:
            for r in range(6):
                F[r, i] += F[r, i + 1]
        tau[i] = _dot6(S, i, F[:, i])
    return tau


@njit(cache=True)
def kinetic_energy_gradient(b: Bodies, U: FloatArray) -> FloatArray:
    """d/dq (u^T M(q) u / 2) = C(q, u)^T u for each column u of U, (n, k).

    Turning joint i turns the links i..n about S_i, so with V_i = sum_{j<=i} S_j u_j and
    h_j = I_j V_j the momentum of link j: dK/dq_i = -(S_i x V_{i-1}) . sum_{j>=i} h_j, the change
    of the links' velocities (S_i x (V_j - V_{i-1})) plus that of their inertias (-(S_i x V_j))
    contracted with the momenta.
    """
    n, k = U.shape
    S = b.S
    out = np.empty((n, k))
    X = np.empty((6, n))  # S_i x V_{i-1}
    H = np.empty((6, n))  # momenta, then their sums over i..n
    for c in range(k):
        w0 = w1 = w2 = v0 = v1 = v2 = 0.0
        for i in range(n):
            s0, s1, s2, s3, s4, s5 = S[0, i], S[1, i], S[2, i], S[3, i], S[4, i], S[5, i]
            _motion_cross(S, i, w0, w1, w2, v0, v1, v2, X)
            u = U[i, c]
            w0, w1, w2 = w0 + s0 * u, w1 + s1 * u, w2 + s2 * u
            v0, v1, v2 = v0 + s3 * u, v1 + s4 * u, v2 + s5 * u
            _momentum(b, i, w0, w1, w2, v0, v1, v2, H, i)
        for i in range(n - 1, -1, -1):
            if i + 1 < n:
                for r in range(6):
                    H[r, i] += H[r, i + 1]
            s = 0.0
            for r in range(6):
                s += X[r, i] * H[r, i]
            out[i, c] = -s
    return out


@njit(cache=True)
def _motion_cross(
    S: FloatArray, i: int, w0: float, w1: float, w2: float, v0: float, v1: float, v2: float, X: FloatArray
) -> None:
    """X[:, i] = S_i x (w, v): the spatial motion cross product of joint axis i with a twist."""
    s0, s1, s2, s3, s4, s5 = S[0, i], S[1, i], S[2, i], S[3, i], S[4, i], S[5, i]
    X[0, i] = s1 * w2 - s2 * w1
    X[1, i] = s2 * w0 - s0 * w2
    X[2, i] = s0 * w1 - s1 * w0
    X[3, i] = s1 * v2 - s2 * v1 + s4 * w2 - s5 * w1
    X[4, i] = s2 * v0 - s0 * v2 + s5 * w0 - s3 * w2
    X[5, i] = s0 * v1 - s1 * v0 + s3 * w1 - s4 * w0


@njit(cache=True)
def inertia_derivative_trace(b: Bodies, W: FloatArray, P: FloatArray) -> FloatArray:
    """tr((dM/dq_i) W P W^T) for every joint i, P symmetric (k, k), W (n, k): (n,).

    The polarised form of `kinetic_energy_gradient`: with X_i(u) = S_i x V_{i-1}(u) and
    Y_i(u) = sum_{j>=i} I_j V_j(u), u^T (dM/dq_i) u = -2 X_i(u) . Y_i(u), so the trace is
    -2 sum_r X_i(w_r) . Y_i((W P)[:, r]) with w_r the columns of W. No eigen-decomposition of P.
    """
    n, k = W.shape
    S = b.S
    out = np.zeros(n)
    Q = np.empty((n, k))
    matmul_into(W, P, Q)  # W @ P in BLAS's order (study.fp_order)
    X = np.empty((6, n))
    H = np.empty((6, n))
    for c in range(k):
        w0 = w1 = w2 = v0 = v1 = v2 = 0.0  # velocities of w_c (for X)
        a0 = a1 = a2 = b0 = b1 = b2 = 0.0  # velocities of Q[:, c] (for the momenta)
        for i in range(n):
            s0, s1, s2, s3, s4, s5 = S[0, i], S[1, i], S[2, i], S[3, i], S[4, i], S[5, i]
            _motion_cross(S, i, w0, w1, w2, v0, v1, v2, X)
            u, z = W[i, c], Q[i, c]
            w0, w1, w2 = w0 + s0 * u, w1 + s1 * u, w2 + s2 * u
            v0, v1, v2 = v0 + s3 * u, v1 + s4 * u, v2 + s5 * u
            a0, a1, a2 = a0 + s0 * z, a1 + s1 * z, a2 + s2 * z
            b0, b1, b2 = b0 + s3 * z, b1 + s4 * z, b2 + s5 * z
            _momentum(b, i, a0, a1, a2, b0, b1, b2, H, i)
        for i in range(n - 1, -1, -1):
            if i + 1 < n:
                for r in range(6):
                    H[r, i] += H[r, i + 1]
            s = 0.0
            for r in range(6):
                s += X[r, i] * H[r, i]
            out[i] -= 2.0 * s
    return out


@njit(cache=True)
def tool_jacobian(b: Bodies) -> FloatArray:
    """Tool-point Jacobian [linear; angular] in the base-aligned frame: [z_j x (x - o_j); z_j]."""
    n = b.m.shape[0]
    J6 = np.empty((6, n))
    x = b.x
    for j in range(n):
        z0, z1, z2 = b.S[0, j], b.S[1, j], b.S[2, j]
        J6[0, j] = b.S[3, j] + z1 * x[2] - z2 * x[1]
        J6[1, j] = b.S[4, j] + z2 * x[0] - z0 * x[2]
        J6[2, j] = b.S[5, j] + z0 * x[1] - z1 * x[0]
        J6[3, j], J6[4, j], J6[5, j] = z0, z1, z2
    return J6


@njit(cache=True)
def model_pass(
    tab: FloatArray, q: FloatArray, dq: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, Bodies]:
    """M, nle = C dq + g, g, C^T dq, the tool Jacobian J6 (6, n) and the link kinematics at (q, dq)."""
    n = q.shape[0]
    gravity = tab[n, _GRAVITY : _GRAVITY + 3].copy()
    b = body_kinematics(tab, q)
    M = mass_matrix(b)
    nle = bias_torques(b, dq, gravity)
    g = gravity_torques(b, gravity)
    CT_dq = kinetic_energy_gradient(b, dq.copy().reshape(n, 1))[:, 0].copy()
    return M, nle, g, CT_dq, tool_jacobian(b), b
