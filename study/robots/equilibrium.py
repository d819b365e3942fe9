"""The static equilibrium a simulated arm starts from: at rest, every body holding its weight.

A robot reset to a posture q0 is at rest only if (a) each passive bending hinge of a flexible link
(`study.robots.description.Link.bending_stiffness_nm_per_rad`) sits at its static deflection,
where the spring balances gravity,

    k_b phi + g_phi(q0, phi) = 0,

and (b) the joints deliver the gravity torques g_q(q0, phi) of the deflected arm. MuJoCo's sensors
(the flange F/T sensor) are computed by ``mj_forward`` from the forces in place, so the state
must be forwarded with those joint torques applied: forwarded without them, the arm is in free
fall and the F/T sensor reads the tool's weight as if it were an external force.
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


def passive_hinges(model: mujoco.MjModel, arm_dofs: IntArray) -> tuple[IntArray, IntArray, FloatArray]:
    """The spring hinges that are not arm joints: (qpos addresses, dof addresses, stiffness)."""
    arm = set(int(i) for i in arm_dofs)
    joints = [
        j
        for j in range(model.njnt)
        if int(model.jnt_dofadr[j]) not in arm
        and model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
        and model.jnt_stiffness[j] > 0.0
    ]
    qadr = np.array([model.jnt_qposadr[j] for j in joints], dtype=np.int64)
    vadr = np.array([model.jnt_dofadr[j] for j in joints], dtype=np.int64)
    stiffness = np.array([model.jnt_stiffness[j] for j in joints], dtype=float)
    return qadr, vadr, stiffness


def settle_at_rest(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    arm_dofs: IntArray,
    tol_rad: float = 1e-13,
    max_iter: int = 50,
) -> FloatArray:
    """Deflect the passive hinges statically, hold the arm with its gravity torques, forward.

    The arm's joint positions must already be in ``data.qpos``; velocities are set to zero. The
    hinge deflection solves k_b phi = -g_phi(q0, phi) by fixed-point iteration (it contracts
    by |d g_phi / d phi| / k_b, about 1e-4 for the Smart Six forearm). On return
    ``data.qfrc_applied`` holds the holding torques on the arm joints (zero elsewhere) and
    ``data`` is forwarded: accelerations are zero and the sensors read the robot at rest.

    Args:
        model, data: The MuJoCo model and its data.
        arm_dofs: Dof addresses of the arm's actuated joints, (n,).
        tol_rad: Convergence threshold on the hinge angles [rad].
        max_iter: Iteration limit.

    Returns:
        The holding torques g_q of the arm joints [N m], (n,).

    Raises:
        RuntimeError: The hinge deflection does not converge (a hinge too soft to hold its link).
    """
    data.qvel[:] = 0.0
    data.qfrc_applied[:] = 0.0
    qadr, vadr, stiffness = passive_hinges(model, arm_dofs)
    springref = model.qpos_spring[qadr]
    for _ in range(max_iter):
        mujoco.mj_forward(model, data)
        phi = springref - data.qfrc_bias[vadr] / stiffness
        step = float(np.abs(phi - data.qpos[qadr]).max(initial=0.0))
        data.qpos[qadr] = phi
        if step <= tol_rad:
            break
    else:
        raise RuntimeError(f"static deflection of the bending hinges did not converge ({step:.3g} rad)")
    mujoco.mj_forward(model, data)
    gravity = data.qfrc_bias[arm_dofs].copy()
    data.qfrc_applied[arm_dofs] = gravity
    mujoco.mj_forward(model, data)
    return np.asarray(gravity)
