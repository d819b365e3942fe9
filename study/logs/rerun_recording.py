"""A trial log as a Rerun recording: the robot in 3-D, the paths, the forces and their time series.

Rerun's own MCAP loader shows the topics but cannot move a robot: it knows nothing of the links.
`log_to_rerun` rebuilds the link frames from the joint states with the controllers' Pinocchio
model of the robot description (`study.robots.model.ControlModel`) and draws each link as the
capsule of the MuJoCo model (`study.robots.description.to_mjcf`), on the trial's simulated
time line ``sim_time``.

Entities:
    world/robot/pedestal            static cylinder under DH frame 0
    world/robot/<joint>             the link's frame (Transform3D over time)
    world/robot/<joint>/shape       its capsule (static, in the link frame)
    world/robot/<last joint>/tool   the tool on the flange (static)
    world/reference_path            the task's reference points (static strip)
    world/drawn_path                the tool path while the pen is down (static strips)
    world/tool                      the tool point over time
    world/tool/force/{applied,estimated}   force arrows at the tool (1 cm per N)
    plots/<quantity>/<series>       time series: force, velocity, damping, mass, dci, manipulability
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
import rerun as rr
from numpy.typing import NDArray

from study.logs.exceptions import LogFormatError
from study.logs.reader import held, read_trial_log
from study.robots.description import Link, RobotDescription, dh_transform
from study.robots.model import ControlModel

FloatArray = NDArray[np.float64]
TIMELINE = "sim_time"
ARROW_M_PER_N = 0.01
_LINK_RGB = (255, 140, 25)
_TOOL_RGB = (50, 50, 200)


def robot_description(name: str) -> RobotDescription:
    """The description a log names (``lwr4``, ``smartsix``, ``point``)."""
    from study.robots import lwr4, point, smartsix

    builders: dict[str, Callable[[], RobotDescription]] = {
        "lwr4": lwr4.description,
        "smartsix": smartsix.description,
        "point": point.description,
    }
    if name not in builders:
        raise LogFormatError(f"unknown robot {name!r}; known: {sorted(builders)}")
    return builders[name]()


def _link_transform(link: Link) -> FloatArray:
    """Next joint frame in this link's (joint) frame: Rz(offset) Tz(d) Tx(a) Rx(alpha), (4, 4)."""
    c, s = np.cos(link.q_offset_rad), np.sin(link.q_offset_rad)
    Rz = np.array([[c, -s, 0.0, 0.0], [s, c, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
    return Rz @ dh_transform(link.d_m, link.a_m, link.alpha_rad)


def _z_to(v: FloatArray) -> FloatArray:
    """Quaternion (x, y, z, w) of the shortest rotation taking +z onto the direction of v."""
    n = np.linalg.norm(v)
    if n < 1e-12:
        return np.array([0.0, 0.0, 0.0, 1.0])
    u = v / n
    axis = np.cross([0.0, 0.0, 1.0], u)
    c = float(u[2])
    if np.linalg.norm(axis) < 1e-12:
        return np.array([1.0, 0.0, 0.0, 0.0]) if c < 0 else np.array([0.0, 0.0, 0.0, 1.0])
    q = np.array([*axis, 1.0 + c])
    return q / np.linalg.norm(q)


def link_poses(desc: RobotDescription, q: FloatArray) -> tuple[FloatArray, FloatArray]:
    """World pose of every joint frame at each row of q (N, n): positions (N, n, 3), rotations
    (N, n, 3, 3), from the Pinocchio model's forward kinematics."""
    import pinocchio as pin

    model = ControlModel(desc)
    N, n = q.shape
    pos, rot = np.empty((N, n, 3)), np.empty((N, n, 3, 3))
    for k in range(N):
        pin.forwardKinematics(model.model, model.data, np.nan_to_num(q[k]))
        for i in range(n):
            oMi = model.data.oMi[i + 1]
            pos[k, i], rot[k, i] = oMi.translation, oMi.rotation
    return pos, rot


def _log_robot(rec: rr.RecordingStream, desc: RobotDescription, t: FloatArray, q: FloatArray) -> None:
    if desc.base_z_m > 0:
        rec.log(
            "world/robot/pedestal",
            rr.Cylinders3D(
                lengths=[desc.base_z_m],
                radii=[0.08],
                centers=[[0.0, 0.0, desc.base_z_m / 2]],
                colors=[(100, 100, 100)],
            ),
            static=True,
        )
    pos, rot = link_poses(desc, q)
    time = [rr.TimeColumn(TIMELINE, duration=t)]
    for i, link in enumerate(desc.links):
        path = f"world/robot/{link.name}"
        rec.send_columns(
            path, indexes=time, columns=rr.Transform3D.columns(translation=pos[:, i], mat3x3=rot[:, i])
        )
        end = _link_transform(link)[:3, 3]
        rec.log(f"{path}/shape", rr.Transform3D(quaternion=rr.Quaternion(xyzw=_z_to(end))), static=True)
        rec.log(
            f"{path}/shape",
            rr.Capsules3D(lengths=[float(np.linalg.norm(end))], radii=[link.radius_m], colors=[_LINK_RGB]),
            static=True,
        )
    last = desc.links[-1]
    T_flange = _link_transform(last) @ dh_transform(desc.tool.flange_m, 0.0, 0.0)
    point = np.asarray(desc.tool.point_m, dtype=float)
    tool = f"world/robot/{last.name}/tool"
    rec.log(tool, rr.Transform3D(translation=T_flange[:3, 3], mat3x3=T_flange[:3, :3]), static=True)
    rec.log(f"{tool}/shape", rr.Transform3D(quaternion=rr.Quaternion(xyzw=_z_to(point))), static=True)
    rec.log(
        f"{tool}/shape",
        rr.Capsules3D(lengths=[float(np.linalg.norm(point))], radii=[desc.tool.radius_m], colors=[_TOOL_RGB]),
        static=True,
    )


def _pen_segments(tool: FloatArray, t: FloatArray, events: pd.DataFrame) -> list[FloatArray]:
    """The tool path split into its pen-down strokes (the whole path without pen events)."""
    if events.empty or not events["name"].isin(["pen_down", "pen_up"]).any():
        return [tool]
    down = np.zeros(len(t), dtype=bool)
    state, k = False, 0
    pen = events[events["name"].isin(["pen_down", "pen_up"])].sort_values("t_s")
    for t_ev, name in zip(pen["t_s"], pen["name"], strict=True):
        j = int(np.searchsorted(t, t_ev))
        down[k:j] = state
        state, k = name == "pen_down", j
    down[k:] = state
    edges = np.flatnonzero(np.diff(np.concatenate([[0], down.astype(int), [0]])))
    return [tool[a:b] for a, b in zip(edges[::2], edges[1::2], strict=True) if b - a > 1]


def _series(rec: rr.RecordingStream, path: str, t: FloatArray, values: FloatArray, names: list[str]) -> None:
    time = [rr.TimeColumn(TIMELINE, duration=t)]
    for j, name in enumerate(names):
        rec.log(f"{path}/{name}", rr.SeriesLines(names=[name]), static=True)
        rec.send_columns(f"{path}/{name}", indexes=time, columns=rr.Scalars.columns(scalars=values[:, j]))


def log_to_rerun(
    topics: dict[str, pd.DataFrame],
    out_rrd: str | Path | None,
    robot_description: RobotDescription,
    recording_id: str = "trial",
    spawn: bool = False,
) -> Path | None:
    """Write the Rerun recording of a trial log's topics (from `read_trial_log`).

    Args:
        topics: DataFrames per topic, as `read_trial_log` returns them.
        out_rrd: Destination ``.rrd`` (None: stream to a spawned viewer, ``spawn`` True).
        robot_description: The robot to draw (its joints must match ``/joint_states``).
        recording_id: Rerun recording id (the trial id).
        spawn: Open a viewer and stream to it.

    Returns:
        ``out_rrd`` as a Path, or None when streaming to a viewer.
    """
    rec = rr.RecordingStream("phri-study", recording_id=recording_id)
    if out_rrd is not None:
        rec.save(str(out_rrd))
    elif spawn:
        rec.spawn()
    else:
        raise ValueError("give out_rrd or spawn=True")
    pose, twist = topics["/tool/pose"], topics["/tool/twist"]
    t = pose["t_s"].to_numpy(dtype=float)
    x = pose[["pose.position.x", "pose.position.y", "pose.position.z"]].to_numpy(dtype=float)
    time = [rr.TimeColumn(TIMELINE, duration=t)]
    joints = topics.get("/joint_states")
    if joints is not None and len(joints) and robot_description.name != "point":
        cols = [f"position.{name}" for name in robot_description.joint_names]
        missing = [c for c in cols if c not in joints]
        if missing:
            raise LogFormatError(f"/joint_states lacks {missing} of robot {robot_description.name!r}")
        _log_robot(
            rec, robot_description, joints["t_s"].to_numpy(dtype=float), joints[cols].to_numpy(dtype=float)
        )
    rec.send_columns(
        "world/tool", indexes=time, columns=rr.Points3D.columns(positions=x, radii=np.full(len(t), 0.008))
    )
    for name, color in (("applied", (220, 30, 30)), ("estimated", (30, 160, 30))):
        wrench = topics[f"/tool/wrench/{name}"]
        xyz = ["wrench.force.x", "wrench.force.y", "wrench.force.z"]
        f = held(wrench, t)[xyz].to_numpy(dtype=float)  # at the pose's times (a slow topic held)
        rec.log(f"world/tool/force/{name}", rr.Arrows3D.from_fields(colors=[color]), static=True)
        rec.send_columns(
            f"world/tool/force/{name}",
            indexes=time,
            columns=rr.Arrows3D.columns(origins=x, vectors=np.nan_to_num(f) * ARROW_M_PER_N),
        )
        t_f = wrench["t_s"].to_numpy(dtype=float)
        _series(rec, f"plots/force_{name}_n", t_f, wrench[xyz].to_numpy(dtype=float), ["x", "y", "z"])
    ref = topics.get("/task/reference")
    if ref is not None and len(ref):
        points = ref[["point.x", "point.y", "point.z"]].to_numpy(dtype=float)
        points = points[np.isfinite(points).all(axis=1)]
        if len(points) > 1:
            rec.log(
                "world/reference_path",
                rr.LineStrips3D([points], colors=[(120, 120, 120)], radii=0.002),
                static=True,
            )
    events = topics.get("/task/events", pd.DataFrame(columns=["t_s", "name", "detail"]))
    strokes = _pen_segments(x, t, events)
    if strokes:
        rec.log(
            "world/drawn_path", rr.LineStrips3D(strokes, colors=[(20, 20, 160)], radii=0.0015), static=True
        )
    v = twist[["twist.linear.x", "twist.linear.y", "twist.linear.z"]].to_numpy(dtype=float)
    _series(rec, "plots/velocity_m_s", twist["t_s"].to_numpy(dtype=float), v, ["x", "y", "z"])
    ctrl = topics["/controller/state"]
    tc = ctrl["t_s"].to_numpy(dtype=float)
    _series(
        rec,
        "plots/damping_ns_per_m",
        tc,
        ctrl[["damping[0]", "damping[1]", "damping[2]"]].to_numpy(dtype=float),
        ["x", "y", "z"],
    )
    _series(
        rec,
        "plots/mass_kg",
        tc,
        ctrl[["mass[0]", "mass[1]", "mass[2]"]].to_numpy(dtype=float),
        ["x", "y", "z"],
    )
    _series(
        rec, "plots", tc, ctrl[["dci", "manipulability"]].to_numpy(dtype=float), ["dci", "manipulability"]
    )
    for _, ev in events.iterrows():
        rec.set_time(TIMELINE, duration=float(ev["t_s"]))
        rec.log("events", rr.TextLog(f"{ev['name']} {ev['detail']}".strip()))
    rec.flush()
    rec.disconnect()
    return None if out_rrd is None else Path(out_rrd)


def replay(mcap_path: str | Path, save: str | Path | None = None) -> Path | None:
    """Turn a trial log into a Rerun recording: saved to ``save``, else shown in a spawned viewer.

    The robot comes from the log's ``trial`` metadata (``robot``).

    Raises:
        LogFormatError: The log has no ``trial`` record or names an unknown robot.
    """
    log = read_trial_log(mcap_path)
    if log.metadata is None:
        raise LogFormatError(f"{mcap_path} has no 'trial' metadata record naming its robot")
    desc = robot_description(log.metadata.robot)
    return log_to_rerun(log.topics, save, desc, recording_id=log.metadata.trial_id, spawn=save is None)
