"""Cartesian impedance control of a redundant arm, eq. (3), (8)-(10) of 000.

The translational impedance Lambda_d xdd + D_d xd = F_ext, eq. (4), is imposed in joint space by

    tau_imp = -J^T Lambda [Jdot dq + Lambda_d^-1 (D_d xd - F_hat)] + C dq + g - tau_ext_hat   (9)
    tau_c   = tau_imp + (I - J^T Jdyn^T) (u - k_D dq)                                      (10)

with Lambda = (J M^-1 J^T)^-1 (damped near singularities) and Jdyn^T = Lambda J M^-1 the transpose
of the dynamically consistent inverse, eq. (3). The external force comes from the residual r of
the momentum observer (tau_ext_hat = r, F_hat = Jdyn^T r, eq. (8)), from a (noisy) force sensor
or, for verification, from the exact applied force (tau_ext_hat = J^T F_hat). The C dq term
appears explicitly because the corrected observer converges to tau_ext itself rather than to
tau_ext - C dq (see the seed errata for eq. (6)). The null-space input u is the manipulability
gradient, eq. (12), the negative DCI gradient, eq. (18), or zero; its norm is saturated at
``null_space_torque_max_nm`` (the DCI gradient reaches 50-180 per rad away from the optimum).
To it is added, unsaturated, the joint-limit term of `study.control.joint_limits` (the gradient of
a potential that acts only within a margin of each limit, Liegeois 1977), so that near a limit it
outweighs the secondary task; it goes through the same projector and exerts no force at the tool.

The commanded torque accelerates the link-side M(q) plus, on its diagonal, the drive inertia
B / (1 + k_T) of each joint (`study.robots.description.Link.drive_inertia_kgm2`): below the joint
resonances the torque loop leaves that much of the rotor on the link. ``drive_inertia`` says
where the controller accounts for it: ``projector`` (default) builds the null-space projector on
M + drive, so that the null-space torque accelerates no tool coordinate (on M alone it did, on the
seed-matched LWR4 at q_i by up to 2.2 m/s^2 per N m, 0.9 on `gaz2014`: the DCI task drew loops,
docs/robots.md); Lambda of eq. (9) and the DCI keep the link-side M, seed 000's (the KUKA's
link-side model, Gaz, Flacco, De Luca, ICRA 2014). ``all`` builds Lambda, the projector and the
DCI on M + drive (the exact control of the rigid equivalent, `study.robots.plant.TorquePlant`);
``none`` ignores it. The momentum observer always keeps the link-side M: the joint-torque sensor
it integrates sits behind the drive.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numba import njit
from numpy.typing import NDArray

from study.control.controller import Controller, ControlOutput
from study.control.dci import dci, dci_gradient_from_trace, dci_weight_matrix
from study.control.joint_limits import JointLimitAvoidance, joint_limit_torque
from study.control.laws import ImpedanceLaw, evaluate_law_vector, law_vector
from study.control.manipulability import det3, manipulability, manipulability_gradient
from study.control.observer import MomentumObserver, ObserverParams
from study.fp_order import matmul_into, matvec_into, symmetrize
from study.robots.kinematics import jacobian_derivative, jacobian_dot_times_dq
from study.robots.model import ControlModel, inertia_derivative_trace, model_pass
from study.robots.plant import CommandKind, Sensors

FloatArray = NDArray[np.float64]
ForceSource = Literal["residual", "sensor", "ideal"]
NullSpaceTask = Literal["none", "manipulability", "dci"]
DriveInertiaUse = Literal["none", "projector", "all"]
_DRIVE_MODES = {"none": 0.0, "projector": 1.0, "all": 2.0}


@dataclass(frozen=True)
class ImpedanceParams:
    """Parameters of the Cartesian impedance controller.

    Attributes:
        law: Damping and mass laws per axis (Section VI of 000).
        force_source: ``residual`` (eq. (6)-(8)), ``sensor`` (F/T at the flange plus noise) or
            ``ideal`` (the exact applied force).
        observer: Momentum observer gain.
        sensor_noise_n: Standard deviation of the force sensor noise [N].
        null_space: Secondary task: ``none``, ``manipulability`` or ``dci``.
        null_space_gain: k_m of eq. (12) or k_c of eq. (18).
        dci_mu: mu of eq. (17).
        null_space_torque_max_nm: Saturation of the norm of u. With elastic joints part of the
            null-space torque leaks into the task space (the transmission delays it joint by joint
            and the residual, built on the measured joint torque, cannot see it): 5 N m gave
            0.14 m/s RMS of drift on the LWR4 at rest, 2 N m about 0.05 m/s.
        null_space_damping_nms_per_rad: k_D of eq. (10). An explicit joint damping at 1 kHz must
            stay below 2 I_min / dt (I_min the smallest joint inertia, ~0.002 kg m^2 for the
            wrist), i.e. k_D < ~4 N m s/rad on the rigid LWR4, or the null space goes unstable.
        singular_threshold_per_kg: Eigenvalue of J M^-1 J^T below which the inverse is damped.
        joint_limits: Joint-limit avoidance added to the null-space input (on by default: the
            DCI task alone drove the LWR4's joint 6 into its 120 deg limit in the writing task,
            see docs/acceptance.md).
        drive_inertia: Where the joints' drive inertia enters the control model: ``projector``
            (the null-space projector only), ``all`` (Lambda, projector and DCI) or ``none``.
        residual_tare: With ``force_source = residual``, tare the residual at an untouched start
            at rest (`ImpedanceController.reset`): the force estimate is r - r(rest).
    """

    law: ImpedanceLaw = field(default_factory=ImpedanceLaw)
    force_source: ForceSource = "residual"
    observer: ObserverParams = field(default_factory=ObserverParams)
    sensor_noise_n: float = 0.0
    null_space: NullSpaceTask = "dci"
    null_space_damping_nms_per_rad: float = 2.0
    null_space_gain: float = 1.0
    dci_mu: float = 10.0
    null_space_torque_max_nm: float = 2.0
    singular_threshold_per_kg: float = 0.02
    joint_limits: JointLimitAvoidance = field(default_factory=JointLimitAvoidance)
    drive_inertia: DriveInertiaUse = "projector"
    residual_tare: bool = True

    def __post_init__(self) -> None:
        if self.force_source not in ("residual", "sensor", "ideal"):
            raise ValueError(f"force source {self.force_source!r} is not one of: residual, sensor, ideal")
        if self.null_space not in ("none", "manipulability", "dci"):
            raise ValueError(f"null space {self.null_space!r} is not one of: none, manipulability, dci")
        if self.drive_inertia not in _DRIVE_MODES:
            raise ValueError(f"drive inertia use {self.drive_inertia!r} is not one of: none, projector, all")
        if self.dci_mu <= 1.0:
            raise ValueError(f"dci_mu must be > 1 (eq. (17) of 000), got {self.dci_mu}")
        if self.null_space_damping_nms_per_rad < 0 or self.null_space_gain < 0:
            raise ValueError("null-space damping and gain must be >= 0")


@njit(cache=True)
def operational_terms(
    M: FloatArray, J: FloatArray, threshold: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """M^-1 J^T, Lambda (damped near singularities) and Jdyn^T = Lambda J M^-1, eq. (2)-(3) of 000.

    The damping follows the damped-least-squares idea of Nakamura and Hanafusa: the eigenvalues
    s of A = J M^-1 J^T are inverted as s / (s^2 + rho^2), rho^2 = threshold^2 - s_min^2 when the
    smallest one s_min drops below ``threshold`` [1/kg].
    """
    n = M.shape[0]
    Wm = _cholesky_solve(M, J.T)  # M^-1 J^T
    A = np.empty((3, 3))
    matmul_into(J, Wm, A)  # the products in BLAS's order (study.fp_order), without its calls
    symmetrize(A)
    tr = A[0, 0] + A[1, 1] + A[2, 2]
    det = det3(A)
    if tr > 0 and 4.0 * det / (tr * tr) >= threshold:  # lower bound of the smallest eigenvalue
        L = _symmetric_inverse3(A, det)
    else:
        s, V = np.linalg.eigh(A)
        rho2 = 0.0
        if s[0] < threshold:
            rho2 = threshold * threshold - s[0] * s[0]
        inv = s / (s * s + rho2)
        L = np.empty((3, 3))
        matmul_into(V * inv, V.T, L)
    JdynT = np.empty((3, n))
    matmul_into(Wm, L, JdynT.T)
    return Wm, L, JdynT


@njit(cache=True)
def _symmetric_inverse3(A: FloatArray, det: float) -> FloatArray:
    """Inverse of a symmetric (3, 3) matrix of determinant ``det`` by its adjugate."""
    L = np.empty((3, 3))
    L[0, 0] = (A[1, 1] * A[2, 2] - A[1, 2] * A[1, 2]) / det
    L[1, 1] = (A[0, 0] * A[2, 2] - A[0, 2] * A[0, 2]) / det
    L[2, 2] = (A[0, 0] * A[1, 1] - A[0, 1] * A[0, 1]) / det
    L[0, 1] = L[1, 0] = (A[0, 2] * A[1, 2] - A[0, 1] * A[2, 2]) / det
    L[0, 2] = L[2, 0] = (A[0, 1] * A[1, 2] - A[0, 2] * A[1, 1]) / det
    L[1, 2] = L[2, 1] = (A[0, 1] * A[0, 2] - A[0, 0] * A[1, 2]) / det
    return L


@njit(cache=True)
def _cholesky_solve(M: FloatArray, B: FloatArray) -> FloatArray:
    """M^-1 B for a symmetric positive definite M, by Cholesky and two triangular sweeps."""
    n, k = B.shape
    C = np.zeros((n, n))  # lower Cholesky factor (np.linalg.cholesky costs a LAPACK call and copies)
    for j in range(n):
        d = M[j, j]
        for l in range(j):
            d -= C[j, l] * C[j, l]
        if not d > 0.0:
            raise np.linalg.LinAlgError("Matrix is not positive definite.")
        C[j, j] = np.sqrt(d)
        for i in range(j + 1, n):
            s = M[i, j]
            for l in range(j):
                s -= C[i, l] * C[j, l]
            C[i, j] = s / C[j, j]
    X = B.copy()
    for c in range(k):
        for i in range(n):
            s = X[i, c]
            for j in range(i):
                s -= C[i, j] * X[j, c]
            X[i, c] = s / C[i, i]
        for i in range(n - 1, -1, -1):
            s = X[i, c]
            for j in range(i + 1, n):
                s -= C[j, i] * X[j, c]
            X[i, c] = s / C[i, i]
    return X


@njit(cache=True)
def impedance_torque(
    J: FloatArray,
    L: FloatArray,
    JdynT: FloatArray,
    jdot_dq: FloatArray,
    xd: FloatArray,
    f_hat: FloatArray,
    damping: FloatArray,
    mass: FloatArray,
    nle: FloatArray,
    tau_ext_hat: FloatArray,
    u: FloatArray,
    k_d: float,
    dq: FloatArray,
) -> FloatArray:
    """tau_c of eq. (9)-(10) of 000 (see the module docstring), in scalar loops (the products of
    3- and n-vectors cost less than the BLAS calls and temporaries of the matrix form)."""
    n = dq.shape[0]
    acc = np.empty(3)
    for r in range(3):
        acc[r] = jdot_dq[r] + (damping[r] * xd[r] - f_hat[r]) / mass[r]
    La = np.empty(3)  # Lambda acc
    for r in range(3):
        La[r] = L[r, 0] * acc[0] + L[r, 1] * acc[1] + L[r, 2] * acc[2]
    w = np.empty(n)
    Jw = np.zeros(3)  # Jdyn^T w
    for i in range(n):
        w[i] = u[i] - k_d * dq[i]
        for r in range(3):
            Jw[r] += JdynT[r, i] * w[i]
    tau = np.empty(n)
    for i in range(n):
        t = -(J[0, i] * La[0] + J[1, i] * La[1] + J[2, i] * La[2]) + nle[i] - tau_ext_hat[i]
        tau[i] = t + w[i] - (J[0, i] * Jw[0] + J[1, i] * Jw[1] + J[2, i] * Jw[2])
    return tau


@njit(cache=True)
def _observer_and_torque(
    residual: bool,
    M: FloatArray,
    J: FloatArray,
    L: FloatArray,
    JdynT: FloatArray,
    JdynT_ns: FloatArray,
    jdot_dq: FloatArray,
    xd: FloatArray,
    nle: FloatArray,
    g: FloatArray,
    CT_dq: FloatArray,
    tau_meas: FloatArray,
    dq: FloatArray,
    f_meas: FloatArray,
    obs_r: FloatArray,
    obs_integral: FloatArray,
    obs_p0: FloatArray,
    obs_tare: FloatArray,
    obs_gain: float,
    dt: float,
    law: FloatArray,
    damping_scale: float,
    u: FloatArray,
    u_max: float,
    u_jl: FloatArray,
    k_d: float,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Observer, force estimate, laws, null-space saturation and torque of eq. (6)-(10), fused.

    The secondary-task input u is saturated in norm at ``u_max``, then the joint-limit torque
    ``u_jl`` is added (not saturated: near a limit it must win over the secondary task). JdynT
    maps the residual, less its value at rest ``obs_tare``, to the force estimate; the torque
    keeps the whole residual (see `ImpedanceController.reset`). JdynT_ns builds the null-space
    projector."""
    n = dq.shape[0]
    f_hat = np.zeros(3)
    tau_ext_hat = np.empty(n)
    if residual:
        for i in range(n):
            p = 0.0  # (M dq)_i
            for j in range(n):
                p += M[i, j] * dq[j]
            obs_integral[i] += (tau_meas[i] + CT_dq[i] - g[i] + obs_r[i]) * dt
            obs_r[i] = obs_gain * (p - obs_p0[i] - obs_integral[i])
            tau_ext_hat[i] = obs_r[i]
            for r in range(3):
                f_hat[r] += JdynT[r, i] * (obs_r[i] - obs_tare[i])
    else:
        f_hat[:] = f_meas
        for i in range(n):
            tau_ext_hat[i] = J[0, i] * f_hat[0] + J[1, i] * f_hat[1] + J[2, i] * f_hat[2]
    damping, mass = evaluate_law_vector(law, xd, damping_scale)
    w = _null_space_input(u, u_max, u_jl)
    tau = impedance_torque(J, L, JdynT_ns, jdot_dq, xd, f_hat, damping, mass, nle, tau_ext_hat, w, k_d, dq)
    return tau, f_hat, damping, mass


@njit(cache=True)
def _null_space_input(u: FloatArray, u_max: float, u_jl: FloatArray) -> FloatArray:
    """u saturated in norm at ``u_max``, plus the joint-limit torque ``u_jl`` (one array; the
    norm's sum of squares in the sequential order of numba's ``np.sum(u * u)``)."""
    n = u.shape[0]
    s = 0.0
    for i in range(n):
        s += u[i] * u[i]
    norm = np.sqrt(s)
    out = np.empty(n)
    if norm > u_max:
        k = u_max / norm
        for i in range(n):
            out[i] = u[i] * k + u_jl[i]
    else:
        for i in range(n):
            out[i] = u[i] + u_jl[i]
    return out


# Layout of the controller's parameter vector and of the output buffer of `_control_step`.
(_THRESHOLD, _OBS_GAIN, _DT, _DAMPING_SCALE, _U_MAX, _K_D, _MU, _GAIN, _NULL_MODE, _RESIDUAL, _JL_K,
 _DRIVE) = range(12)  # fmt: skip
_NULL_MODES = {"none": 0.0, "manipulability": 1.0, "dci": 2.0}
_OUT_EXTRA = 14  # f_hat, damping, mass (3 each), omega, m, reference (3, nan)


@njit(cache=True)
def _control_step(
    tab: FloatArray, par: FloatArray, law: FloatArray, q: FloatArray, dq: FloatArray,
    tau_meas: FloatArray, f_meas: FloatArray, obs_r: FloatArray, obs_integral: FloatArray,
    obs_p0: FloatArray, obs_tare: FloatArray, jl_bounds: FloatArray, drive: FloatArray,
    out: FloatArray,
) -> None:  # fmt: skip
    """One control step in one call: model pass, operational terms, null-space input (secondary
    task and joint-limit term), observer and torque of eq. (6)-(18). Writes [tau (n), f_hat,
    damping, mass (3 each), omega, m, reference (3, left nan)] into ``out``; the observer state
    is updated in place. ``drive`` (n,) is added to the diagonal of M for the projector
    (``par[_DRIVE]`` 1) or for Lambda, projector and DCI (2); the observer keeps M."""
    n = q.shape[0]
    M, nle, g, CT_dq, J6, bodies = model_pass(tab, q, dq)
    J = J6[:3].copy()
    Ma = M.copy()  # the inertia the commanded torque accelerates
    for i in range(n):
        Ma[i, i] += drive[i]
    if par[_DRIVE] == 2.0:  # Lambda, projector and DCI on M + drive
        Wm, L, JdynT = operational_terms(Ma, J, par[_THRESHOLD])
        JdynT_ns = JdynT
    else:
        Wm, L, JdynT = operational_terms(M, J, par[_THRESHOLD])
        JdynT_ns = operational_terms(Ma, J, par[_THRESHOLD])[2] if par[_DRIVE] == 1.0 else JdynT
    H = jacobian_derivative(J6)
    xd = np.empty(3)
    matvec_into(J, dq, xd)
    jdot_dq = jacobian_dot_times_dq(H, dq)
    mode = par[_NULL_MODE]
    if mode == 2.0:  # DCI, eq. (18)
        omega, P = dci_weight_matrix(L, par[_MU])
        grad = dci_gradient_from_trace(P, Wm, H, inertia_derivative_trace(bodies, Wm, P))
        u = -par[_GAIN] * grad
        m = manipulability(J)
    elif mode == 1.0:  # manipulability, eq. (12)
        m, grad = manipulability_gradient(J, H)
        u = par[_GAIN] * grad
        omega = dci(L, par[_MU])
    else:
        u = np.zeros(n)
        omega = dci(L, par[_MU])
        m = manipulability(J)
    u_jl = joint_limit_torque(q, jl_bounds, par[_JL_K]) if par[_JL_K] > 0.0 else np.zeros(n)
    tau, f_hat, damping, mass = _observer_and_torque(
        par[_RESIDUAL] > 0.0, M, J, L, JdynT, JdynT_ns, jdot_dq, xd, nle, g, CT_dq, tau_meas, dq, f_meas,
        obs_r, obs_integral, obs_p0, obs_tare, par[_OBS_GAIN], par[_DT], law, par[_DAMPING_SCALE], u,
        par[_U_MAX], u_jl, par[_K_D],
    )  # fmt: skip
    out[:n] = tau
    out[n : n + 3] = f_hat
    out[n + 3 : n + 6] = damping
    out[n + 6 : n + 9] = mass
    out[n + 9] = omega
    out[n + 10] = m


class ImpedanceController(Controller):
    """Translational Cartesian impedance with inertia reshaping and a null-space task.

    One step is one numba call (`_control_step`): the model pass of `study.robots.model`
    (M, C dq + g, g, C^T dq, the tool Jacobian), the operational terms, the null-space input (the
    DCI gradient contracts dM/dq through the kinetic-energy gradient, see `study.control.dci`),
    the observer and the torque.
    """

    command_kind: CommandKind = "torque"

    def __init__(
        self, model: ControlModel, params: ImpedanceParams, dt_s: float, rng: np.random.Generator
    ) -> None:
        self.model = model
        self.params = params
        self.dt_s = dt_s
        self.rng = rng
        self.observer = MomentumObserver(params.observer, model.n, dt_s)
        self.damping_scale = 1.0
        self.name = f"impedance[{params.law.name}, {params.null_space}, {params.force_source}]"
        self._law = law_vector(params.law)
        self._no_force = np.zeros(3)
        n = model.n
        jl = params.joint_limits
        self._out = np.full(n + _OUT_EXTRA, np.nan)
        self._output = ControlOutput(
            command=self._out[:n], force_estimate_n=self._out[n : n + 3],
            damping_ns_per_m=self._out[n + 3 : n + 6], mass_kg=self._out[n + 6 : n + 9],
            reference_m=self._out[n + 11 :],
        )  # fmt: skip
        self._par = np.array(
            [params.singular_threshold_per_kg, self.observer.K, dt_s, 1.0,
             params.null_space_torque_max_nm, params.null_space_damping_nms_per_rad, params.dci_mu,
             params.null_space_gain, _NULL_MODES[params.null_space],
             1.0 if params.force_source == "residual" else 0.0,
             jl.stiffness_nm_per_rad if jl.enabled else 0.0, _DRIVE_MODES[params.drive_inertia]],
            dtype=np.float64,
        )  # fmt: skip
        self._jl_bounds = jl.bounds(model.desc.q_min, model.desc.q_max)
        self._drive = model.desc.drive_inertia

    def reset(self, sensors: Sensors) -> None:
        """Start from the first reading. At rest and untouched (a trial's start) the residual is
        tared: its value there, g(q0) - tau_J, is the control model's gravity error (the plant's
        links differ from the model by `HardwareEffects.inertia_error_rel`), which the force
        estimate of eq. (8) would otherwise report as an external force and the impedance of
        eq. (4) obey (on the writing task a 2.6 N upward push, the robot rising at 0.13 m/s
        under lconst untouched); the torque of eq. (9) keeps subtracting the whole residual, so
        the gravity error stays compensated."""
        terms = self.model.update(sensors.q, sensors.dq)
        tared = self.params.residual_tare and self.params.force_source == "residual"
        at_rest = tared and not np.any(sensors.dq)
        tare = terms.g - sensors.tau_meas if at_rest else None
        self.observer.reset(terms.M @ sensors.dq, tare=tare)
        self.damping_scale = 1.0

    def raise_damping(self, factor: float) -> None:
        self.damping_scale *= factor

    def step(self, sensors: Sensors) -> ControlOutput:
        """The command and logged quantities of this period.

        The returned `ControlOutput` and its arrays are the controller's own buffers, overwritten
        by the next step (as MuJoCo's MjData is): copy what must outlive the period.
        """
        p = self.params
        source = p.force_source
        if source == "residual":
            f_meas = self._no_force
        elif source == "ideal":
            f_meas = sensors.f_applied
        else:
            f_meas = sensors.wrench_ft[:3]
            if p.sensor_noise_n > 0:
                f_meas = f_meas + self.rng.normal(0.0, p.sensor_noise_n, 3)
        par, obs, out, output = self._par, self.observer, self._out, self._output
        par[_DAMPING_SCALE] = self.damping_scale
        _control_step(
            self.model.table, par, self._law, sensors.q, sensors.dq, sensors.tau_meas, f_meas,
            obs.r, obs.integral, obs.p0, obs.tare, self._jl_bounds, self._drive, out,
        )  # fmt: skip
        output.dci, output.manipulability = out[-5:-3].tolist()
        return output


def desired_mass_from_alpha(model: ControlModel, q_ref: FloatArray, alpha: float) -> float:
    """lambda = alpha * largest eigenvalue of Lambda(q_ref), Section V of 000 (0 < alpha <= 1)."""
    if not 0.0 < alpha <= 1.0:
        raise ValueError(f"mass_scale_alpha must be in (0, 1], got {alpha}")
    return float(alpha * np.linalg.eigvalsh(model.apparent_inertia(q_ref))[-1])
