"""Rendered impedance: the tool obeys Lambda_d xdd + D_d xd = F, eq. (4) and (19) of 000."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import Q_OTHER, Q_WRITE, run_impedance
from numba import njit

from study.control.impedance import ImpedanceParams, _null_space_input
from study.control.laws import ImpedanceLaw
from study.control.observer import ObserverParams
from study.robots.description import RobotDescription
from study.sim.sources import ConstantForce

MASS, DAMPING, FORCE, START = 1.5, 25.0, 4.0, 0.05


def _analytic_velocity(t: np.ndarray, observer_tau: float = 0.0) -> np.ndarray:
    """Step response of V = F / (D (1 + sT)) (eq. (19)), optionally behind a first-order lag."""
    T = MASS / DAMPING
    s = np.clip(t - START, 0.0, None)
    if observer_tau == 0.0:
        return FORCE / DAMPING * (1 - np.exp(-s / T))
    a = observer_tau
    return FORCE / DAMPING * (1 - (T * np.exp(-s / T) - a * np.exp(-s / a)) / (T - a))


def _params(force_source: str) -> ImpedanceParams:
    law = ImpedanceLaw(damping_ns_per_m=(DAMPING,) * 3, mass_kg=(MASS,) * 3)
    # the rigid plant carries the drive inertia (MuJoCo armature): control it exactly ("all")
    return ImpedanceParams(law=law, force_source=force_source, null_space="dci", drive_inertia="all")  # type: ignore[arg-type]


@pytest.mark.parametrize("q0", [Q_WRITE, Q_OTHER], ids=["q_write", "q_other"])
@pytest.mark.parametrize("axis", [0, 1, 2], ids=["x", "y", "z"])
def test_step_response_matches_mass_damper(lwr4_desc: RobotDescription, q0: np.ndarray, axis: int) -> None:
    force = np.zeros(3)
    force[axis] = FORCE
    res, rec = run_impedance(lwr4_desc, q0, ConstantForce(force, START), 0.4, _params("ideal"))
    assert res.status == "completed", res.reason
    t = rec.column("t_s")
    v = rec.column(["vx_m_s", "vy_m_s", "vz_m_s"][axis])
    expected = _analytic_velocity(t + 0.001)  # the force acts during the period after t
    steady = FORCE / DAMPING
    assert np.abs(v - expected).max() < 0.03 * steady
    assert abs(v[-1] - steady) < 0.01 * steady
    off = [a for a in range(3) if a != axis]
    for a in off:
        assert np.abs(rec.column(["vx_m_s", "vy_m_s", "vz_m_s"][a])).max() < 0.02 * steady


def _closed_loop_reference(t: np.ndarray, force: np.ndarray, L_nat: np.ndarray, gain: float) -> np.ndarray:
    """Velocity of the ideal closed loop with the residual, integrated by scipy.

    With F_hat = F (1 - exp(-K_I t)) (the observer) the controller renders
    Lambda_d^-1 (F_hat - D xd) while the not-yet-estimated part F - F_hat acts on the robot's own
    apparent inertia: xdd = Lambda_d^-1 (F_hat - D xd) + Lambda^-1 (F - F_hat).
    """
    from scipy.integrate import solve_ivp

    L_inv = np.linalg.inv(L_nat)

    def rhs(s: float, v: np.ndarray) -> np.ndarray:
        f_hat = force * (1 - np.exp(-gain * s))
        return (f_hat - DAMPING * v) / MASS + L_inv @ (force - f_hat)

    s = np.clip(t - START, 0.0, None)
    sol = solve_ivp(rhs, (0.0, s.max()), np.zeros(3), dense_output=True, rtol=1e-9, atol=1e-12)
    return np.where(s[:, None] > 0, sol.sol(s).T, 0.0)


def test_residual_force_estimate_renders_impedance_behind_observer(
    lwr4_desc: RobotDescription,
) -> None:
    """With the residual, the response is that of the closed loop with the observer's pole 1/K_I."""
    import mujoco

    from study.robots.description import to_mjcf

    gain = 80.0
    force = np.array([0.0, FORCE, 0.0])
    params = ImpedanceParams(
        law=ImpedanceLaw(damping_ns_per_m=(DAMPING,) * 3, mass_kg=(MASS,) * 3),
        force_source="residual",
        observer=ObserverParams(gain_per_s=gain),
        drive_inertia="all",  # the exact control of the rigid plant with its drive inertia
    )
    res, rec = run_impedance(lwr4_desc, Q_WRITE, ConstantForce(force, START), 0.5, params)
    assert res.status == "completed", res.reason
    # the robot's own apparent inertia from MuJoCo (the other engine), with the drive inertia
    # the rigid plant carries on each joint (MuJoCo armature)
    m = mujoco.MjModel.from_xml_string(to_mjcf(lwr4_desc))
    m.dof_armature[:] = lwr4_desc.drive_inertia
    d = mujoco.MjData(m)
    d.qpos[:] = Q_WRITE
    mujoco.mj_forward(m, d)
    M = np.zeros((7, 7))
    mujoco.mj_fullM(m, d, M)
    jac = np.zeros((3, 7))
    mujoco.mj_jacSite(m, d, jac, None, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "pen_tip"))
    L_nat = np.linalg.inv(jac @ np.linalg.solve(M, jac.T))
    t = rec.column("t_s")
    v = np.column_stack([rec.column(c) for c in ("vx_m_s", "vy_m_s", "vz_m_s")])
    # the velocity logged at t is the state before the period's force acts (v(START) = 0, and
    # v(START + dt) = F dt / Lambda_y, measured): the reference at t, not one period ahead (that
    # showed once the matched arm's light Lambda made the first period's jump 0.0033 m/s)
    expected = _closed_loop_reference(t, force, L_nat, gain)
    lagless = _analytic_velocity(t)
    steady = FORCE / DAMPING
    err = np.abs(v - expected).max()
    print(f"max error {err:.2e} m/s; y-axis lagless-model error {np.abs(v[:, 1] - lagless).max():.2e}")
    assert err < 0.05 * steady
    # the observer's effect is real and the reference explains it
    assert np.abs(v[:, 1] - expected[:, 1]).max() < 0.5 * np.abs(v[:, 1] - lagless).max()
    assert abs(v[-1, 1] - steady) < 0.01 * steady


def _reference_step(model: object, params: ImpedanceParams, q: np.ndarray, dq: np.ndarray,
                    tau_meas: np.ndarray, f_meas: np.ndarray, r: np.ndarray, integral: np.ndarray,
                    p0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Eq. (6)-(18) of 000 written out in numpy on Pinocchio's terms (the controller's numba
    kernel computes them itself); returns tau and f_hat and updates r, integral in place."""
    from study.control.dci import dci_gradient
    from study.control.manipulability import manipulability_gradient
    from study.robots.kinematics import jacobian_derivative, jacobian_dot_times_dq

    t = model.update(q, dq)  # type: ignore[attr-defined]
    M, J, H = t.M, t.J, jacobian_derivative(t.J6)
    # the inertia the torque accelerates: link side + drive (the observer keeps M)
    Ma = M + np.diag(model.desc.drive_inertia)  # type: ignore[attr-defined]
    Wm = np.linalg.solve(Ma if params.drive_inertia == "all" else M, J.T)
    L = np.linalg.inv(J @ Wm)  # away from singularities: no damping
    JdynT = (Wm @ L).T
    Wa = np.linalg.solve(M if params.drive_inertia == "none" else Ma, J.T)
    JdynT_ns = (Wa @ np.linalg.inv(J @ Wa)).T  # the null-space projector's
    xd = J @ dq
    if params.null_space == "dci":
        dMW = model.inertia_derivative_products(q, Wm)  # type: ignore[attr-defined]
        u = -params.null_space_gain * dci_gradient(L, Wm, H, dMW, params.dci_mu)[1]
    elif params.null_space == "manipulability":
        u = params.null_space_gain * manipulability_gradient(J, H)[1]
    else:
        u = np.zeros(7)
    norm = np.linalg.norm(u)
    if norm > params.null_space_torque_max_nm:
        u = u * params.null_space_torque_max_nm / norm
    jl = params.joint_limits
    if jl.enabled:  # -dV/dq of the joint-limit potential, zones of width rho inside each limit
        q_hi = model.desc.q_max - jl.margin_rad  # type: ignore[attr-defined]
        q_lo = model.desc.q_min + jl.margin_rad  # type: ignore[attr-defined]
        k = jl.stiffness_nm_per_rad
        u = u - k * np.maximum(q - q_hi, 0.0) + k * np.maximum(q_lo - q, 0.0)
    if params.force_source == "residual":
        integral += (tau_meas + t.CT_dq - t.g + r) * 0.001
        r[:] = params.observer.gain_per_s * (M @ dq - p0 - integral)
        f_hat, tau_ext = JdynT @ r, r.copy()
    else:
        f_hat, tau_ext = f_meas, J.T @ f_meas
    damping, mass = params.law.evaluate(xd)
    acc = jacobian_dot_times_dq(H, dq) + (damping * xd - f_hat) / mass
    w = u - params.null_space_damping_nms_per_rad * dq
    tau = -J.T @ (L @ acc) + t.nle - tau_ext + w - J.T @ (JdynT_ns @ w)
    return tau, f_hat


# Q_OTHER, and a posture with joint 2 and joint 6 inside the joint-limit zones (15 deg wide)
Q_NEAR_LIMITS = np.deg2rad([20.0, -112.0, -15.0, -75.0, 10.0, 113.0, 5.0])


@pytest.mark.parametrize("posture", ["other", "near-limits"])
@pytest.mark.parametrize("null_space", ["dci", "manipulability", "none"])
@pytest.mark.parametrize("force_source", ["residual", "ideal"])
def test_fused_step_matches_numpy_pinocchio_reference(
    lwr4_desc: RobotDescription, null_space: str, force_source: str, posture: str
) -> None:
    """A few steps of the one-call numba controller = the control law in numpy on Pinocchio
    (with the joint-limit term, which acts only at the second posture)."""
    from study.control.impedance import ImpedanceController
    from study.robots.model import ControlModel
    from study.robots.plant import Sensors

    law = ImpedanceLaw(damping_ns_per_m=(DAMPING,) * 3, mass_kg=(MASS,) * 3)
    params = ImpedanceParams(law=law, force_source=force_source, null_space=null_space)  # type: ignore[arg-type]
    model = ControlModel(lwr4_desc)
    ctrl = ImpedanceController(model, params, 0.001, np.random.default_rng(0))
    rng = np.random.default_rng(1)
    q, dq = (Q_OTHER if posture == "other" else Q_NEAR_LIMITS).copy(), rng.normal(0.0, 0.3, 7)
    ctrl.reset(Sensors(0.0, q, dq, np.zeros(7), np.zeros(6), np.zeros(3)))
    r, integral, p0 = np.zeros(7), np.zeros(7), ctrl.observer.p0.copy()
    for k in range(3):
        q = q + 0.001 * dq
        tau_meas, f = rng.normal(0.0, 5.0, 7), rng.normal(0.0, 3.0, 3)
        out = ctrl.step(Sensors(0.001 * k, q, dq, tau_meas, np.zeros(6), f))
        tau, f_hat = _reference_step(model, params, q, dq, tau_meas, f, r, integral, p0)
        np.testing.assert_allclose(out.command, tau, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(out.force_estimate_n, f_hat, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(ctrl.observer.r, r, rtol=1e-9, atol=1e-10)


@pytest.mark.parametrize("inertial_set", ["gaz2014", "ficuciello2015"])
def test_projector_with_drive_inertia_keeps_null_space_torque_off_the_tool(inertial_set: str) -> None:
    """With the projector on the drive inertia the null-space torque accelerates no tool coordinate of an
    arm whose joints carry M(q) + diag(B / (1 + k_T)) (the drive inertia below the joint
    resonances, docs/robots.md); the link-side projector does (the pen's loops on the matched arm)."""
    from study.control.impedance import ImpedanceController
    from study.robots import lwr4
    from study.robots.model import ControlModel
    from study.robots.plant import Sensors

    desc = lwr4.description(inertial_set=inertial_set)
    model = ControlModel(desc)
    q = np.deg2rad(lwr4.QI_DEG)
    z = np.zeros(7)
    hw = lwr4.default_hardware()
    drive = np.asarray(hw.motor_inertia_kgm2) / (1.0 + hw.torque_loop_gain)  # from the hardware
    np.testing.assert_allclose(desc.drive_inertia, drive, rtol=1e-12)
    terms = model.update(q, z)
    Ma = terms.M + np.diag(drive)

    def null_torque(on: bool) -> np.ndarray:
        out = []
        for task in ("dci", "none"):
            law = ImpedanceLaw(damping_ns_per_m=(DAMPING,) * 3, mass_kg=(MASS,) * 3)
            params = ImpedanceParams(law=law, force_source="ideal", null_space=task,  # type: ignore[arg-type]
                                     drive_inertia="projector" if on else "none")  # fmt: skip
            ctrl = ImpedanceController(model, params, 0.001, np.random.default_rng(0))
            sensors = Sensors(0.0, q, z, z, np.zeros(6), np.zeros(3))
            ctrl.reset(sensors)
            out.append(np.array(ctrl.step(sensors).command))
        return out[0] - out[1]  # the DCI's (saturated, 2 N m) null-space torque

    for on in (True, False):
        dtau = null_torque(on)
        assert np.linalg.norm(dtau) > 1.0
        acc = terms.J @ np.linalg.solve(Ma, dtau)
        if on:
            assert np.linalg.norm(acc) < 1e-9 * np.linalg.norm(np.linalg.solve(Ma, dtau))
        else:  # the link-side projector: no tool acceleration on M alone, some on M + drive
            link_acc = terms.J @ np.linalg.solve(terms.M, dtau)
            assert np.linalg.norm(link_acc) < 1e-9 * np.linalg.norm(np.linalg.solve(terms.M, dtau))
            assert np.linalg.norm(acc) > 0.1  # m/s^2
            print(inertial_set, "link-side projector: tool acceleration", np.linalg.norm(acc), "m/s^2")


@pytest.mark.parametrize("use", ["none", "projector", "all"])
def test_fused_step_with_drive_inertia_matches_reference(lwr4_desc: RobotDescription, use: str) -> None:
    """The numba step with each use of the drive inertia = the numpy/Pinocchio control law."""
    from study.control.impedance import ImpedanceController
    from study.robots.model import ControlModel
    from study.robots.plant import Sensors

    law = ImpedanceLaw(damping_ns_per_m=(DAMPING,) * 3, mass_kg=(MASS,) * 3)
    params = ImpedanceParams(law=law, force_source="residual", null_space="dci", drive_inertia=use)  # type: ignore[arg-type]
    model = ControlModel(lwr4_desc)
    ctrl = ImpedanceController(model, params, 0.001, np.random.default_rng(0))
    rng = np.random.default_rng(1)
    q, dq = Q_OTHER.copy(), rng.normal(0.0, 0.3, 7)
    ctrl.reset(Sensors(0.0, q, dq, np.zeros(7), np.zeros(6), np.zeros(3)))
    r, integral, p0 = np.zeros(7), np.zeros(7), ctrl.observer.p0.copy()
    for k in range(3):
        q = q + 0.001 * dq
        tau_meas, f = rng.normal(0.0, 5.0, 7), rng.normal(0.0, 3.0, 3)
        out = ctrl.step(Sensors(0.001 * k, q, dq, tau_meas, np.zeros(6), f))
        tau, f_hat = _reference_step(model, params, q, dq, tau_meas, f, r, integral, p0)
        np.testing.assert_allclose(out.command, tau, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(out.force_estimate_n, f_hat, rtol=1e-9, atol=1e-9)


@njit(cache=False)
def _numba_sum_of_squares(u: np.ndarray) -> float:
    return np.sum(u * u)


def test_null_space_input_equals_the_expression_it_replaced() -> None:
    """The saturated null-space input plus the joint-limit torque, in one loop, equals the
    kernel's former ``u * (u_max / np.sqrt(np.sum(u * u))) + u_jl`` bit for bit (saturated and
    not), for 7 and 12 joints: numba's ``np.sum`` adds in sequence (numpy's own sum would not
    from 8 elements on: it sums pairwise)."""
    rng = np.random.default_rng(8)
    saturated = 0
    for k in range(2000):
        n = 7 if k % 2 else 12
        u = rng.normal(size=n) * np.exp(rng.normal(size=n) * 2)
        u_jl = np.where(rng.random(n) < 0.7, 0.0, rng.normal(size=n))
        u_max = float(rng.uniform(0.1, 20.0))
        squares = 0.0
        for v in u * u:
            squares += float(v)
        assert _numba_sum_of_squares(u) == squares
        ref, norm = u.copy(), np.sqrt(squares)
        if norm > u_max:
            ref = ref * (u_max / norm)
            saturated += 1
        ref = ref + u_jl
        assert np.array_equal(_null_space_input(u, u_max, u_jl).view(np.uint64), ref.view(np.uint64))
    assert 200 < saturated < 1800
