"""Null-space tasks: gradients of m(q) and omega(q), eq. (11)-(18) of 000, and their effect."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import run_impedance

from study.control.dci import dci, dci_gradient
from study.control.impedance import ImpedanceParams
from study.control.laws import ImpedanceLaw
from study.control.manipulability import manipulability, manipulability_gradient
from study.robots.description import RobotDescription
from study.robots.kinematics import jacobian_derivative
from study.robots.model import ControlModel
from study.sim.sources import ConstantForce

MU = 10.0


def _omega_numeric(model: ControlModel, q: np.ndarray) -> float:
    """omega(q) straight from the definition (14)-(17), Lambda by numpy from Pinocchio's M, J."""
    L = model.apparent_inertia(q)
    s = np.trace(L) / 3
    E = np.array([L[0, 0] - s, L[1, 1] - s, L[2, 2] - s, L[0, 1], L[0, 2], L[1, 2]])
    return float(0.5 * E @ np.diag([1, 1, 1, MU, MU, MU]) @ E)


def _m_numeric(model: ControlModel, q: np.ndarray) -> float:
    J = model.update(q, np.zeros(7)).J
    return float(np.sqrt(np.linalg.det(J @ J.T)))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_gradients_match_central_differences(lwr4_model: ControlModel, seed: int) -> None:
    rng = np.random.default_rng(seed)
    q = rng.uniform(-1.2, 1.2, 7)
    q[3] = -1.2  # keep the elbow bent, away from singularities
    terms = lwr4_model.update(q, np.zeros(7))
    J, M = terms.J, terms.M
    H = jacobian_derivative(terms.J6)
    L = np.linalg.inv(J @ np.linalg.solve(M, J.T))
    Wm = np.linalg.solve(M, J.T)
    omega, g_omega = dci_gradient(L, Wm, H, lwr4_model.inertia_derivative_products(q, Wm), MU)
    m, g_m = manipulability_gradient(J, H)
    assert omega == pytest.approx(_omega_numeric(lwr4_model, q), rel=1e-9)
    assert omega == pytest.approx(dci(L, MU), rel=1e-12)
    assert m == pytest.approx(manipulability(J), rel=1e-12)
    eps = 1e-6
    num_omega, num_m = np.zeros(7), np.zeros(7)
    for i in range(7):
        e = np.zeros(7)
        e[i] = eps
        num_omega[i] = (_omega_numeric(lwr4_model, q + e) - _omega_numeric(lwr4_model, q - e)) / (2 * eps)
        num_m[i] = (_m_numeric(lwr4_model, q + e) - _m_numeric(lwr4_model, q - e)) / (2 * eps)
    np.testing.assert_allclose(g_omega, num_omega, rtol=1e-5, atol=1e-6 * np.abs(num_omega).max())
    np.testing.assert_allclose(g_m, num_m, rtol=1e-5, atol=1e-7)


@pytest.mark.parametrize("task", ["dci", "manipulability"])
def test_null_space_task_improves_its_index_and_keeps_the_tool(
    lwr4_desc: RobotDescription, task: str
) -> None:
    q0 = np.deg2rad([30.0, 50.0, 40.0, -70.0, -30.0, 50.0, 20.0])  # deliberately off-optimum
    params = ImpedanceParams(
        law=ImpedanceLaw(damping_ns_per_m=(60.0,) * 3, mass_kg=(2.0,) * 3),
        force_source="ideal",
        null_space=task,  # type: ignore[arg-type]
        null_space_gain=1.0 if task == "dci" else 20.0,
        null_space_damping_nms_per_rad=2.0,
        drive_inertia="all",  # exact on the rigid plant, which carries the drive inertia
    )
    res, rec = run_impedance(lwr4_desc, q0, ConstantForce(np.zeros(3)), 2.0, params)
    assert res.status == "completed", res.reason
    x = np.column_stack([rec.column(c) for c in ("x_m", "y_m", "z_m")])
    drift = np.linalg.norm(x - x[0], axis=1).max()
    assert drift < 1e-3
    if task == "dci":
        omega = rec.column("dci")
        assert omega[-1] < 0.8 * omega[0]
    else:
        m = rec.column("manipulability")
        assert m[-1] > 1.05 * m[0]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_trace_form_dci_gradient_matches_rnea_path(lwr4_model: ControlModel, seed: int) -> None:
    """The controller's DCI gradient (trace form, no dM/dq) = the RNEA-derivative gradient."""
    from study.control.dci import dci_gradient_from_trace, dci_weight_matrix
    from study.robots.model import body_kinematics, inertia_derivative_trace

    rng = np.random.default_rng(seed)
    q = rng.uniform(-1.2, 1.2, 7)
    q[3] = -1.2
    terms = lwr4_model.update(q, np.zeros(7))
    H = jacobian_derivative(terms.J6)
    Wm = np.linalg.solve(terms.M, terms.J.T)
    L = np.linalg.inv(terms.J @ Wm)
    omega, expected = dci_gradient(L, Wm, H, lwr4_model.inertia_derivative_products(q, Wm), MU)
    omega_fast, P = dci_weight_matrix(L, MU)
    grad = dci_gradient_from_trace(
        P, Wm, H, inertia_derivative_trace(body_kinematics(lwr4_model.table, q), Wm, P)
    )
    assert omega_fast == pytest.approx(omega, rel=1e-12)
    np.testing.assert_allclose(grad, expected, atol=1e-10 * np.abs(expected).max())
