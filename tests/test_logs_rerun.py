"""`replay` / `log_to_rerun`: the recording read back through Rerun's own API."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import rerun as rr

from study.logs import TrialLogMetadata, TrialLogWriter, replay
from study.logs.rerun_recording import _pen_segments, link_poses
from study.logs.writer import SLOW_DECIMATION as D
from study.robots import lwr4
from study.robots.description import RobotDescription
from study.robots.model import ControlModel

N = 400


def _cell(value: object) -> np.ndarray:
    """One cell of a Rerun dataframe column (a batch of one) as a flat float array."""
    return np.ravel(np.stack(list(value))).astype(float)  # type: ignore[call-overload]


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, np.ndarray]:
    desc = lwr4.description()
    model = ControlModel(desc)
    folder = tmp_path_factory.mktemp("rerun")
    meta = TrialLogMetadata("S01-var-1", "writing-task", "var", "S01", 7, "lwr4")
    q0 = np.deg2rad([0.0, 30.0, 0.0, -60.0, 0.0, 90.0, 0.0])
    qs = np.array([q0 + 0.2 * np.sin(3e-3 * k) for k in range(N)])
    with TrialLogWriter(folder / "t.mcap", meta, desc.joint_names, law="impedance") as w:
        w.event(0.0, "start")
        for k in range(N):
            x, R = model.forward(qs[k])
            if k == 100:
                w.event(k * 1e-3, "pen_down")
            if k == 300:
                w.event(k * 1e-3, "pen_up")
            f = np.array([1.0, 2.0, 3.0])
            w.append(
                k * 1e-3,
                qs[k],
                0 * q0,
                0 * q0,
                x,
                R,
                f,
                None,
                f,
                0.9 * f,
                np.full(3, 40.0),
                np.full(3, 1.1),
                0.5,
                0.07,
                0.0,
                x,
                0.2,
                300 * np.eye(3),
                x + 0.001,
            )
        w.event(N * 1e-3, "complete")
    out = replay(folder / "t.mcap", save=folder / "t.rrd")
    assert out == folder / "t.rrd"
    return out, qs


def test_recording_holds_the_robot_paths_forces_and_series(recording: tuple[Path, np.ndarray]) -> None:
    path, qs = recording
    store = rr.chunk.RrdReader(path).stream().collect()
    robot = store.reader(index="sim_time", contents="/world/robot/**").to_pandas()
    for name in lwr4.description().joint_names:
        assert f"/world/robot/{name}:Transform3D:translation" in robot.columns
    assert len(robot) == N // D  # /joint_states is a slow topic: one step in D (50)
    # The link frames move with the joints: a7's origin is the Pinocchio joint placement.
    pos, _ = link_poses(lwr4.description(), qs[[0, N - D]])
    col = robot["/world/robot/a7:Transform3D:translation"]
    np.testing.assert_allclose(_cell(col.iloc[0]), pos[0, 6], atol=1e-6)
    np.testing.assert_allclose(_cell(col.iloc[N // D - 1]), pos[1, 6], atol=1e-6)
    static = store.reader(index=None, contents="/world/**").to_pandas()
    assert "/world/robot/a4/shape:Capsules3D:lengths" in static.columns
    assert "/world/reference_path:LineStrips3D:strips" in static.columns
    assert "/world/drawn_path:LineStrips3D:strips" in static.columns
    tool = store.reader(index="sim_time", contents="/world/tool/**").to_pandas()
    assert len(tool) == N
    vec = _cell(tool["/world/tool/force/applied:Arrows3D:vectors"].iloc[5])
    np.testing.assert_allclose(vec, [0.01, 0.02, 0.03], atol=1e-6)
    for series in (
        "force_applied_n/x",
        "force_estimated_n/z",
        "velocity_m_s/y",
        "damping_ns_per_m/x",
        "mass_kg/z",
        "dci",
        "manipulability",
    ):
        df = store.reader(index="sim_time", contents=f"/plots/{series}").to_pandas()
        assert len(df) == (N // D if "estimated" in series else N), series
    dci = store.reader(index="sim_time", contents="/plots/dci").to_pandas()["/plots/dci:Scalars:scalars"]
    assert _cell(dci.iloc[0])[0] == 0.5
    sim = store.reader(index="sim_time", contents="/plots/dci").to_pandas()["sim_time"]
    assert (sim.diff().dropna() > np.timedelta64(0)).all()


@pytest.mark.skipif(shutil.which("rerun") is None, reason="rerun CLI not installed")
def test_rrd_verify(recording: tuple[Path, np.ndarray]) -> None:
    out = subprocess.run(["rerun", "rrd", "verify", str(recording[0])], capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


def test_pen_segments_follow_the_pen_events() -> None:
    import pandas as pd

    t = np.arange(10) * 0.1
    x = np.column_stack([t, t, t])
    ev = pd.DataFrame({"t_s": [0.2, 0.5, 0.7], "name": ["pen_down", "pen_up", "pen_down"], "detail": ""})
    strokes = _pen_segments(x, t, ev)
    assert [len(s) for s in strokes] == [3, 3]
    np.testing.assert_allclose(strokes[0][:, 0], [0.2, 0.3, 0.4])


def test_link_poses_match_the_tool_forward_kinematics(lwr4_desc: RobotDescription) -> None:
    """The last joint frame carries the tool: its pose times the fixed tool offset is the tool."""
    model = ControlModel(lwr4_desc)
    q = np.deg2rad([[10.0, 20.0, -30.0, -60.0, 15.0, 80.0, 5.0]])
    pos, rot = link_poses(lwr4_desc, q)
    frame = model.model.frames[model.tool_frame]
    x, _ = model.forward(q[0])
    np.testing.assert_allclose(rot[0, -1] @ frame.placement.translation + pos[0, -1], x, atol=1e-12)
