"""One robot description, the single source of truth for the MuJoCo plant and the Pinocchio model.

A serial arm of revolute joints is described by standard Denavit-Hartenberg rows, one rigid body
per joint with its inertial parameters expressed in the DH frame of that link, and a tool rigidly
attached to the last link. `to_mjcf` writes the MuJoCo model and `to_pinocchio` builds the
Pinocchio model from the same numbers, so the two engines cannot drift apart.

Frames: the base frame is the world frame (z up, gravity -z). Joint i rotates about the z axis of
DH frame i-1; the body moved by joint i carries DH frame i = frame i-1 * Rz(q_i) Tz(d_i) Tx(a_i)
Rx(alpha_i).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Link:
    """One revolute joint and the rigid body it moves.

    Attributes:
        name: Joint name (the body is named ``<name>_link``).
        d_m, a_m, alpha_rad: Standard DH parameters of the link.
        mass_kg: Link mass.
        com_m: Centre of mass in DH frame i, shape (3,).
        inertia_kgm2: Inertia about the centre of mass in DH frame i as (xx, yy, zz, xy, xz, yz).
        q_min_rad, q_max_rad: Joint limits.
        torque_max_nm: Actuator torque limit.
        velocity_max_rad_s: Joint speed limit.
        q_offset_rad: DH angle offset (theta = q + offset).
        radius_m: Radius of the capsule drawn for the link (visual only).
        bending_stiffness_nm_per_rad: Distributed link compliance lumped into two passive hinges
            (about x and y of the joint frame, at the link root) in the MuJoCo plant only; 0 means
            a rigid link. For a cantilever of length L, 3 E I / L gives the tip deflection of the
            Euler-Bernoulli beam under a tip force (seed 001, Section 4).
        bending_damping_nms_per_rad: Structural damping of those hinges.
        drive_inertia_kgm2: Rotor inertia of the joint's drive as the link feels it below the
            transmission's resonance: the reflected rotor inertia B = N^2 J_m divided by
            1 + k_T when a joint-torque loop of gain k_T drives the motor (Albu-Schaeffer, Ott,
            Hirzinger, IJRR 2007). Not part of the link-side M(q) (what the KUKA's FRI model
            and seed 000's Lambda describe, Gaz et al. ICRA 2014), but accelerated by every
            commanded joint torque; the impedance controller's null-space projector includes it.
    """

    name: str
    d_m: float
    a_m: float
    alpha_rad: float
    mass_kg: float
    com_m: tuple[float, float, float]
    inertia_kgm2: tuple[float, float, float, float, float, float]
    q_min_rad: float
    q_max_rad: float
    torque_max_nm: float
    velocity_max_rad_s: float
    q_offset_rad: float = 0.0
    radius_m: float = 0.06
    bending_stiffness_nm_per_rad: float = 0.0
    bending_damping_nms_per_rad: float = 0.0
    drive_inertia_kgm2: float = 0.0

    def inertia_matrix(self) -> FloatArray:
        xx, yy, zz, xy, xz, yz = self.inertia_kgm2
        return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]], dtype=float)


@dataclass(frozen=True)
class Tool:
    """A rigid tool on the flange: a pen for the LWR4, a handle with F/T sensor for the Smart Six.

    Attributes:
        name: Frame name of the tool point (the point where the operator's force acts).
        flange_m: Offset from the last DH frame to the flange along its z axis.
        point_m: Tool point in the flange frame (z along the last joint axis), shape (3,).
        mass_kg: Tool mass.
        com_m: Tool centre of mass in the flange frame.
        inertia_kgm2: Tool inertia about its centre of mass (xx, yy, zz, xy, xz, yz), flange frame.
        radius_m: Radius of the drawn cylinder (visual only).
    """

    name: str
    flange_m: float
    point_m: tuple[float, float, float]
    mass_kg: float
    com_m: tuple[float, float, float]
    inertia_kgm2: tuple[float, float, float, float, float, float]
    radius_m: float = 0.015


@dataclass(frozen=True)
class RobotDescription:
    """A serial revolute arm: base height, links (DH + inertia), tool.

    Attributes:
        name: Robot name used on the command line (``lwr4``, ``smartsix``).
        base_z_m: Height of DH frame 0 above the world origin.
        links: One entry per joint, base to tip.
        tool: Tool on the flange.
        source: Citation of the numbers.
    """

    name: str
    base_z_m: float
    links: tuple[Link, ...]
    tool: Tool
    source: str = ""
    gravity_m_s2: float = 9.81
    extra: dict[str, float] = field(default_factory=dict)

    @property
    def nq(self) -> int:
        return len(self.links)

    @property
    def q_min(self) -> FloatArray:
        return np.array([link.q_min_rad for link in self.links])

    @property
    def q_max(self) -> FloatArray:
        return np.array([link.q_max_rad for link in self.links])

    @property
    def torque_max(self) -> FloatArray:
        return np.array([link.torque_max_nm for link in self.links])

    @property
    def velocity_max(self) -> FloatArray:
        return np.array([link.velocity_max_rad_s for link in self.links])

    @property
    def drive_inertia(self) -> FloatArray:
        """`Link.drive_inertia_kgm2` of every joint, (n,)."""
        return np.array([link.drive_inertia_kgm2 for link in self.links])

    @property
    def joint_names(self) -> list[str]:
        return [link.name for link in self.links]

    def perturbed(self, rng: np.random.Generator, rel_error: float) -> RobotDescription:
        """A copy with masses, centres of mass and inertias off by about ``rel_error``.

        Models the error between the real robot and the controller's model: each link's mass and
        inertia are scaled by an independent factor 1 + N(0, rel_error) (clipped to stay positive),
        and its centre of mass moved by N(0, rel_error * 0.05 m) per axis.
        """
        if rel_error < 0:
            raise ValueError(f"rel_error must be >= 0, got {rel_error}")
        links = []
        for link in self.links:
            scale = float(np.clip(1.0 + rng.normal(0.0, rel_error), 0.5, 1.5))
            shift = rng.normal(0.0, rel_error * 0.05, size=3)
            com = tuple(float(c + s) for c, s in zip(link.com_m, shift, strict=True))
            inertia = tuple(float(v * scale) for v in link.inertia_kgm2)
            links.append(
                replace(link, mass_kg=link.mass_kg * scale, com_m=com, inertia_kgm2=inertia)  # type: ignore[arg-type]
            )
        return replace(self, links=tuple(links))


def dh_transform(d: float, a: float, alpha: float) -> FloatArray:
    """Homogeneous transform Tz(d) Tx(a) Rx(alpha) (the constant part of a standard DH row)."""
    ca, sa = np.cos(alpha), np.sin(alpha)
    return np.array([[1.0, 0.0, 0.0, a], [0.0, ca, -sa, 0.0], [0.0, sa, ca, d], [0.0, 0.0, 0.0, 1.0]])


def _rz(theta: float) -> FloatArray:
    c, s = np.cos(theta), np.sin(theta)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


def _link_body_inertia(link: Link) -> tuple[FloatArray, FloatArray]:
    """Centre of mass and inertia of a link expressed in its joint (body) frame."""
    T = _rz(link.q_offset_rad) @ dh_transform(link.d_m, link.a_m, link.alpha_rad)
    R = T[:3, :3]
    com = T[:3, :3] @ np.asarray(link.com_m) + T[:3, 3]
    inertia = R @ link.inertia_matrix() @ R.T
    return com, inertia


def _tool_inertia_in_flange(tool: Tool) -> tuple[FloatArray, FloatArray]:
    xx, yy, zz, xy, xz, yz = tool.inertia_kgm2
    inertia = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    return np.asarray(tool.com_m, dtype=float), inertia


def to_pinocchio(desc: RobotDescription) -> pin.Model:
    """Build the Pinocchio model of ``desc`` (joint i = ``desc.links[i].name``; tool as a frame)."""
    model = pin.Model()
    model.name = desc.name
    model.gravity = pin.Motion(np.array([0, 0, -desc.gravity_m_s2, 0, 0, 0]))
    parent = 0
    placement = pin.SE3(np.eye(3), np.array([0.0, 0.0, desc.base_z_m]))
    for link in desc.links:
        jid = model.addJoint(
            parent,
            pin.JointModelRZ(),
            placement,
            link.name,
            np.array([link.torque_max_nm]),
            np.array([link.velocity_max_rad_s]),
            np.array([link.q_min_rad]),
            np.array([link.q_max_rad]),
        )
        com, inertia = _link_body_inertia(link)
        model.appendBodyToJoint(jid, pin.Inertia(link.mass_kg, com, inertia), pin.SE3.Identity())
        model.addFrame(pin.Frame(f"{link.name}_link", jid, pin.SE3.Identity(), pin.FrameType.BODY))
        T = _rz(link.q_offset_rad) @ dh_transform(link.d_m, link.a_m, link.alpha_rad)
        placement = pin.SE3(T[:3, :3].copy(), T[:3, 3].copy())
        parent = jid
    # `placement` is now DH frame n in the last joint's frame; the flange is along its z axis.
    T_flange = placement.homogeneous @ dh_transform(desc.tool.flange_m, 0.0, 0.0)
    T_flange_se3 = pin.SE3(T_flange[:3, :3].copy(), T_flange[:3, 3].copy())
    com, inertia = _tool_inertia_in_flange(desc.tool)
    model.appendBodyToJoint(parent, pin.Inertia(desc.tool.mass_kg, com, inertia), T_flange_se3)
    model.addFrame(pin.Frame("flange", parent, T_flange_se3, pin.FrameType.OP_FRAME))
    T_point = T_flange_se3 * pin.SE3(np.eye(3), np.asarray(desc.tool.point_m, dtype=float))
    model.addFrame(pin.Frame(desc.tool.name, parent, T_point, pin.FrameType.OP_FRAME))
    return model


def _fmt(values: FloatArray | tuple[float, ...] | list[float]) -> str:
    return " ".join(f"{float(v):.10g}" for v in np.ravel(values))


def _mat_to_quat(R: FloatArray) -> FloatArray:
    q = pin.Quaternion(R)
    return np.array([q.w, q.x, q.y, q.z])


def _full_inertia(inertia: FloatArray) -> str:
    return _fmt([inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2]])


def to_mjcf(desc: RobotDescription, timestep_s: float = 0.001, flexible_links: bool = True) -> str:
    """MJCF text of ``desc`` for MuJoCo: one hinge per link, the tool welded to the last body.

    Contacts are disabled (the arm moves in free space; the operator's force is applied to the
    tool point). Joint damping, friction loss and armature are left at zero here: the plant sets
    them from its hardware-effect configuration at run time. Capsules are visual only.
    """
    lines = [
        f'<mujoco model="{desc.name}">',
        '  <compiler angle="radian" autolimits="true"/>',
        f'  <option timestep="{timestep_s:.10g}" gravity="0 0 {-desc.gravity_m_s2:.10g}" '
        'integrator="implicitfast">',
        '    <flag contact="disable"/>',
        "  </option>",
        "  <worldbody>",
    ]
    indent = "    "
    pos = np.array([0.0, 0.0, desc.base_z_m])
    quat = np.array([1.0, 0.0, 0.0, 0.0])
    lines.append(
        f'{indent}<geom name="pedestal" type="cylinder" size="0.08 {max(desc.base_z_m / 2, 0.01):.6g}" '
        f'pos="0 0 {desc.base_z_m / 2:.6g}" contype="0" conaffinity="0" rgba="0.4 0.4 0.4 1"/>'
    )
    depth = 0
    for link in desc.links:
        lines.append(f'{indent}<body name="{link.name}_link" pos="{_fmt(pos)}" quat="{_fmt(quat)}">')
        indent += "  "
        depth += 1
        com, inertia = _link_body_inertia(link)
        lines.append(
            f'{indent}<inertial pos="{_fmt(com)}" mass="{link.mass_kg:.10g}" '
            f'fullinertia="{_full_inertia(inertia)}"/>'
        )
        lines.append(
            f'{indent}<joint name="{link.name}" type="hinge" axis="0 0 1" '
            f'range="{link.q_min_rad:.10g} {link.q_max_rad:.10g}" limited="false"/>'
        )
        if flexible_links and link.bending_stiffness_nm_per_rad > 0:
            for axis, label in (("1 0 0", "x"), ("0 1 0", "y")):
                lines.append(
                    f'{indent}<joint name="{link.name}_bend_{label}" type="hinge" axis="{axis}" '
                    f'stiffness="{link.bending_stiffness_nm_per_rad:.10g}" '
                    f'damping="{link.bending_damping_nms_per_rad:.10g}"/>'
                )
        T = _rz(link.q_offset_rad) @ dh_transform(link.d_m, link.a_m, link.alpha_rad)
        end = T[:3, 3]
        if np.linalg.norm(end) > 1e-9:
            lines.append(
                f'{indent}<geom type="capsule" fromto="0 0 0 {_fmt(end)}" size="{link.radius_m:.4g}" '
                'contype="0" conaffinity="0" mass="0" rgba="1 0.55 0.1 1"/>'
            )
        else:
            lines.append(
                f'{indent}<geom type="sphere" size="{link.radius_m:.4g}" contype="0" '
                'conaffinity="0" mass="0" rgba="1 0.55 0.1 1"/>'
            )
        pos = T[:3, 3]
        quat = _mat_to_quat(T[:3, :3])
    # Tool body fixed to the last link, in DH frame n offset by the flange distance.
    T_last = dh_transform(desc.tool.flange_m, 0.0, 0.0)
    T_flange = np.eye(4)
    T_flange[:3, :3] = pin.Quaternion(quat[0], quat[1], quat[2], quat[3]).matrix()
    T_flange[:3, 3] = pos
    T_flange = T_flange @ T_last
    com, inertia = _tool_inertia_in_flange(desc.tool)
    point = np.asarray(desc.tool.point_m, dtype=float)
    lines.append(
        f'{indent}<body name="tool" pos="{_fmt(T_flange[:3, 3])}" '
        f'quat="{_fmt(_mat_to_quat(T_flange[:3, :3]))}">'
    )
    lines.append(
        f'{indent}  <inertial pos="{_fmt(com)}" mass="{desc.tool.mass_kg:.10g}" '
        f'fullinertia="{_full_inertia(inertia)}"/>'
    )
    lines.append(
        f'{indent}  <geom type="capsule" fromto="0 0 0 {_fmt(point)}" size="{desc.tool.radius_m:.4g}" '
        'contype="0" conaffinity="0" mass="0" rgba="0.2 0.2 0.8 1"/>'
    )
    lines.append(f'{indent}  <site name="flange" pos="0 0 0"/>')
    lines.append(f'{indent}  <site name="{desc.tool.name}" pos="{_fmt(point)}" size="0.005"/>')
    lines.append(f"{indent}</body>")
    for _ in range(depth):
        indent = indent[:-2]
        lines.append(f"{indent}</body>")
    lines.append("  </worldbody>")
    lines.append("  <sensor>")
    lines.append('    <force name="ft_force" site="flange"/>')
    lines.append('    <torque name="ft_torque" site="flange"/>')
    lines.append("  </sensor>")
    lines.append("</mujoco>")
    return "\n".join(lines) + "\n"
