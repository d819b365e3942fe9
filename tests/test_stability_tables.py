"""Table 6 and Fig. 29 of 001 (Section 5.2): gain tables and damping charts.

References: 001's own text for the seed's Table 6; `min_damping` called directly (the chart's
interpolation and the table's plumbing are under test, not the circle criterion); the Smart Six's
Table 2 postures (inverse kinematics truth) and forward kinematics for the chart's grid.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from study.cli import app
from study.robots import smartsix
from study.robots.model import ControlModel
from study.stability.circle import min_damping
from study.stability.flexibility import RobotDesignModel
from study.stability.posture_sector import (
    cohort_posture_sector,
    default_cohort,
    load_subjects,
    table4_posture_sector,
)
from study.stability.tables import (
    SEED_TABLE6,
    AxisSector,
    ChartGrid,
    DesignSettings,
    _row_flexibility,
    _RowTask,
    damping_chart,
    gain_rows,
    gain_table,
    write_chart,
    write_gain_table,
)
from study.subjects.stiffness_delay import TABLE4

SEED_001 = sorted(Path("/work/shared/seeds").glob("001_*.txt"))
SECTOR = AxisSector(189.0, 1089.0, (-0.15, 0.15), "test")
runner = CliRunner()


@pytest.fixture(scope="module")
def design() -> RobotDesignModel:
    return RobotDesignModel("smartsix")


@pytest.mark.skipif(not SEED_001, reason="seed 001 text not available")
def test_seed_table6_is_the_papers_table() -> None:
    """SEED_TABLE6 against Table 6 as printed in the seed's text (both path tables)."""
    text = SEED_001[0].read_text()
    start = text.index("1 - 3 - 5\tM")
    block = text[start : text.index("Table 6:", start)]
    parsed = []
    path, posture = "", ""
    for line in block.splitlines():
        if m := re.match(r"(\d) - (\d) - (\d)\t", line):
            path = "-".join(m.groups())
            continue
        cells = line.split("\t")
        if len(cells) == 4 and re.fullmatch(r"\d+", cells[1].strip()):
            posture = cells[0].strip().replace("_", "") or posture
            parsed.append((path, posture, float(cells[1]), float(cells[2]), float(cells[3])))
    assert parsed == list(SEED_TABLE6)


def test_gain_rows_are_min_damping_with_the_postures_robot(design: RobotDesignModel) -> None:
    settings = DesignSettings()
    rows = gain_rows(design, ["P1", "P4"], [2.0, 50.0], lambda p, a: SECTOR, settings)
    assert len(rows) == 2 * 2 * 2
    for r in rows:
        flex = design.at_posture(r.posture)
        m_r, k_r = flex.axis(r.axis)
        expected = min_damping(r.mass_kg, 0.1, SECTOR.alpha_n_per_m, SECTOR.beta_n_per_m, "pade1", m_r, k_r)
        assert r.min_damping_ns_per_m == pytest.approx(expected.min_damping_ns_per_m, rel=1e-12)
        assert (r.robot_mass_kg, r.robot_stiffness_n_per_m) == (m_r, k_r)
    rigid = gain_rows(design, ["P1"], [2.0], lambda p, a: SECTOR, DesignSettings(flexible=False), axes=("x",))
    expected = min_damping(2.0, 0.1, SECTOR.alpha_n_per_m, SECTOR.beta_n_per_m)
    assert rigid[0].min_damping_ns_per_m == pytest.approx(expected.min_damping_ns_per_m, rel=1e-12)


def test_gain_table_sits_beside_the_seed_and_round_trips(design: RobotDesignModel, tmp_path: Path) -> None:
    rows = gain_rows(
        design, ["P1", "P2", "P3", "P4", "P5"], [2.0, 25.0, 50.0], lambda p, a: SECTOR, DesignSettings()
    )
    table = gain_table(rows)
    assert len(table) == len(SEED_TABLE6)  # P3 once per seed path, every seed row matched
    p3 = table[table["posture"] == "P3"]
    assert set(p3["seed_path"]) == {"1-3-5", "2-3-4"}
    for mass in (2.0, 25.0, 50.0):
        both = p3[p3["mass_kg"] == mass]
        assert both["dx_ns_per_m"].nunique() == 1  # the same computation for both paths
    seed_p1 = table[(table["posture"] == "P1") & (table["mass_kg"] == 50.0)]
    assert seed_p1["seed_dx_ns_per_m"].item() == 705.0
    csv, md = write_gain_table(table, tmp_path / "t6", "Table 6 (test)")
    back = pd.read_csv(csv)
    np.testing.assert_allclose(back["dx_ns_per_m"], table["dx_ns_per_m"], rtol=1e-5)
    text = md.read_text()
    assert text.startswith("Table 6 (test)")
    assert "| 1-3-5 | P1 | 50 |" in text and "| 705 |" in text


def test_chart_row_kinematics_reach_the_targets(design: RobotDesignModel) -> None:
    """Every reachable grid point: its posture puts the tool point on the target (forward
    kinematics), and at P3 the chart's M_r, K_r are those of the Table 2 posture."""
    p3 = smartsix.TABLE2_POSITIONS_M["P3"]
    ys = (p3[1] - 0.1, p3[1], p3[1] + 0.1, 2.0)  # the last one is out of reach
    out = _row_flexibility(_RowTask("smartsix", p3[0], ys, p3[2], "hinge"))
    assert np.isnan(out[3]).all()
    assert np.isfinite(out[:3]).all()
    flex = design.at_posture("P3")
    np.testing.assert_allclose(out[1, :3], flex.mass_kg, rtol=1e-7)
    np.testing.assert_allclose(out[1, 3:], flex.stiffness_n_per_m, rtol=1e-7)
    cm = ControlModel(smartsix.description())
    q = smartsix.solve_ik(np.array([p3[0], ys[0], p3[2]]), smartsix.handle_orientation())
    x, _ = cm.forward(q)
    np.testing.assert_allclose(x, [p3[0], ys[0], p3[2]], atol=1e-7)
    np.testing.assert_allclose(out[0, :3], design.at(q).mass_kg, rtol=1e-6)


@pytest.mark.parametrize("mass_kg", [2.0, 50.0])
def test_chart_interpolation_matches_exact_min_damping(mass_kg: float) -> None:
    """The lattice-interpolated chart against `min_damping` at every point (exact=True) on a
    small grid: within 0.5 %; the exact chart against min_damping at one point directly."""
    grid = ChartGrid(x_m=(0.75, 1.15), y_m=(-0.15, 0.35), n_x=5, n_y=4)
    settings = DesignSettings()
    fast = damping_chart("smartsix", mass_kg, "x", SECTOR, settings, grid, np.random.default_rng(0), jobs=1)
    slow = damping_chart(
        "smartsix", mass_kg, "x", SECTOR, settings, grid, np.random.default_rng(0), jobs=1, exact=True
    )
    a, b = fast.frame["min_damping_ns_per_m"], slow.frame["min_damping_ns_per_m"]
    assert slow.frame["exact"].all()
    np.testing.assert_allclose(a, b, rtol=5e-3)
    assert fast.check_max_rel_error < 5e-3
    row = slow.frame.iloc[7]
    direct = min_damping(
        mass_kg, 0.1, 189.0, 1089.0, "pade1", row["robot_mass_kg"], row["robot_stiffness_n_per_m"]
    )
    assert row["min_damping_ns_per_m"] == pytest.approx(direct.min_damping_ns_per_m, rel=1e-12)


def test_chart_files_have_every_point(tmp_path: Path) -> None:
    grid = ChartGrid(x_m=(0.8, 1.1), y_m=(0.0, 0.2), n_x=3, n_y=3)
    res = damping_chart(
        "smartsix", 25.0, "y", SECTOR, DesignSettings(flexible=False), grid, np.random.default_rng(0), jobs=1
    )
    csv, png = write_chart(res, tmp_path)
    back = pd.read_csv(csv)
    assert len(back) == 9 and png.stat().st_size > 10_000
    rigid = min_damping(25.0, 0.1, 189.0, 1089.0).min_damping_ns_per_m
    np.testing.assert_allclose(back["min_damping_ns_per_m"], rigid, rtol=1e-5)
    assert math.isfinite(res.elapsed_s)


# ----------------------------------------------------------------------------- sectors, CLI


def _dense_range(k: np.ndarray, a: float) -> tuple[float, float]:
    return float(k.min()), float(k.max() + a)


@pytest.mark.parametrize(("posture", "axis"), [("P1", "x"), ("P3", "x"), ("P5", "x"), ("P4", "y")])
def test_cohort_posture_sector_is_the_simulated_arms_stiffness_range(posture: str, axis: str) -> None:
    """Reference: the simulated arm itself (`ArmImpedance.principal_stiffness`, with its clip and
    floor) evaluated densely at hand positions within the half range of the posture, sigma 0 and 1."""
    path, n = default_cohort()
    subjects = load_subjects(path, n)
    got = cohort_posture_sector(subjects, posture, axis)
    j, principal = (0, 0) if axis == "x" else (1, 1)
    h = 0.15 if axis == "x" else 0.10
    p, p3 = smartsix.TABLE2_POSITIONS_M[posture], smartsix.TABLE2_POSITIONS_M["P3"]
    lo, hi = math.inf, -math.inf
    for s in subjects:
        arm = s.arm()
        for x in np.linspace(p[j] - p3[j] - h, p[j] - p3[j] + h, 2001):
            xi = np.zeros(3)
            xi[principal] = x
            lo = min(lo, float(arm.principal_stiffness(xi, 0.0)[principal]))
            hi = max(hi, float(arm.principal_stiffness(xi, 1.0)[principal]))
    assert got.alpha_n_per_m == pytest.approx(lo, rel=1e-4)
    assert got.beta_n_per_m == pytest.approx(hi, rel=1e-4)
    assert got.delay_s == pytest.approx(max(s.involuntary_delay_s for s in subjects))


def test_table4_posture_sector_is_the_seeds_fit_around_the_posture() -> None:
    """001 Table 4 F_x along P1-P3-P5 evaluated densely in the robot-frame x around P1 (0.80 m)."""
    fit = TABLE4["Fx_P1P3P5"]
    x = np.linspace(0.80 - 0.15, 0.80 + 0.15, 3001)
    k = (fit.b1_n_per_m3 * x + fit.b2_n_per_m2) * x + fit.b3_n_per_m
    lo, hi = _dense_range(k, fit.a_n_per_m)
    got = table4_posture_sector("1-3-5", "P1", "x")
    assert got.alpha_n_per_m == pytest.approx(lo, rel=1e-5)
    assert got.beta_n_per_m == pytest.approx(hi, rel=1e-5)
    # just inside the path's half range at P5 the upper end moves with the range
    assert (
        table4_posture_sector("1-3-5", "P5", "x", 0.149).beta_n_per_m
        < table4_posture_sector("1-3-5", "P5", "x", 0.15).beta_n_per_m
    )


def test_gains_command_writes_table6_from_independent_sectors(
    tmp_path: Path, design: RobotDesignModel
) -> None:
    out = tmp_path / "t6"
    res = runner.invoke(
        app,
        ["stability", "gains", "--masses", "2", "--postures", "P1,P2", "--arm", "table4", "--out", str(out)],
    )
    assert res.exit_code == 0, res.output
    table = pd.read_csv(out / "table6.csv")
    row = table[(table["posture"] == "P1") & (table["mass_kg"] == 2.0)]
    fit = TABLE4["Fx_P1P3P5"]
    x = np.linspace(0.65, 0.95, 3001)
    lo, hi = _dense_range((fit.b1_n_per_m3 * x + fit.b2_n_per_m2) * x + fit.b3_n_per_m, fit.a_n_per_m)
    m_r, k_r = design.at_posture("P1").axis("x")
    expected = min_damping(2.0, 0.1, lo, hi, "pade1", m_r, k_r).min_damping_ns_per_m
    assert row["dx_ns_per_m"].item() == pytest.approx(expected, rel=1e-4)
    assert row["seed_dx_ns_per_m"].item() == 174.0
    assert (out / "table6.md").read_text().count("| P1 |") == 1


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--postures", "P1,P7"], "P1, P2, P3, P4, P5"),
        (["--masses", "2,0"], "--masses"),
        (["--arm", "mean"], "cohort, table4"),
        (["--cohort", "no/such/cohort.toml"], "no/such/cohort.toml"),
        (["--robot", "lwr4"], "smartsix"),
        (["--half-range-m", "0.1"], "--half-range-m"),
        (["--link-model", "plate"], "hinge, beam"),
    ],
)
def test_gains_command_rejects_bad_input(tmp_path: Path, args: list[str], message: str) -> None:
    out = tmp_path / "bad"
    res = runner.invoke(app, ["stability", "gains", "--out", str(out), *args])
    assert res.exit_code == 2
    assert message in res.output
    assert not out.exists()


def test_chart_command_and_its_errors(tmp_path: Path) -> None:
    out = tmp_path / "chart"
    args = ["stability", "chart", "--mass-kg", "2", "--sector", "189,1089", "--n", "3", "--jobs", "1"]
    res = runner.invoke(app, [*args, "--out", str(out)])
    assert res.exit_code == 0, res.output
    frame = pd.read_csv(out / "fig29_dx_m2kg.csv")
    assert len(frame) == 9 and frame["reachable"].all()
    assert (out / "fig29_dx_m2kg.png").stat().st_size > 10_000
    for bad, message in (
        (["--axis", "z"], "x, y"),
        (["--sector", "300,100"], "0 < ALPHA < BETA"),
        (["--mass-kg", "-1"], "--mass-kg"),
        (["--x-m", "1.2,0.7"], "--x-m takes MIN,MAX with MIN < MAX"),
    ):
        res = runner.invoke(app, [*args, *bad, "--out", str(tmp_path / "bad")])
        assert res.exit_code == 2, (bad, res.output)
        assert message in res.output
    assert not (tmp_path / "bad").exists()


def test_robot_command_prints_the_design_values(design: RobotDesignModel) -> None:
    import json

    res = runner.invoke(app, ["stability", "robot", "smartsix", "--posture", "P2", "--json"])
    assert res.exit_code == 0, res.output
    got = json.loads(res.output)
    flex = design.at_posture("P2")
    np.testing.assert_allclose(got["mass_kg"], flex.mass_kg, rtol=1e-12)
    np.testing.assert_allclose(got["stiffness_n_per_m"], flex.stiffness_n_per_m, rtol=1e-12)
    for bad, message in (
        ([], "exactly one of"),
        (["--posture", "P1", "--q-deg", "0,0,0,0,0,0"], "exactly one of"),
        (["--q-deg", "0,0,0,0,0"], "6 comma-separated"),
        (["--q-deg", "0,100,0,0,0,0"], "joint limits"),
        (["--posture", "P9"], "P1, P2, P3, P4, P5"),
    ):
        res = runner.invoke(app, ["stability", "robot", "smartsix", *bad])
        assert res.exit_code == 2, (bad, res.output)
        assert message in res.output


def test_posture_min_damping_is_the_table_entry(design: RobotDesignModel) -> None:
    """One condition's design value equals min_damping with the cohort's sector and the posture's
    robot; a mass just above gives more damping (Table 6's trend)."""
    from study.stability.tables import posture_min_damping

    path, n = default_cohort()
    subjects = load_subjects(path, n)
    row = posture_min_damping("smartsix", "P3", 25.0, "x", subjects)
    s = cohort_posture_sector(subjects, "P3", "x")
    m_r, k_r = design.at_posture("P3").axis("x")
    ref = min_damping(25.0, s.delay_s, s.alpha_n_per_m, s.beta_n_per_m, "pade1", m_r, k_r)
    assert row.min_damping_ns_per_m == pytest.approx(ref.min_damping_ns_per_m, rel=1e-12)
    assert (
        posture_min_damping("smartsix", "P3", 26.0, "x", subjects).min_damping_ns_per_m
        > row.min_damping_ns_per_m
    )


def test_gains_delay_range_is_min_damping_over_the_subjects_delays(
    tmp_path: Path, design: RobotDesignModel
) -> None:
    out = tmp_path / "range"
    args = ["stability", "gains", "--masses", "50", "--postures", "P3", "--delay", "exact", "--delay-range"]
    res = runner.invoke(app, [*args, "--out", str(out)])
    assert res.exit_code == 0, res.output
    path, n = default_cohort()
    s = cohort_posture_sector(load_subjects(path, n), "P3", "x")
    m_r, k_r = design.at_posture("P3").axis("x")
    kwargs = {"robot_mass_kg": m_r, "robot_stiffness_n_per_m": k_r}
    ranged = min_damping(
        50.0, s.delay_s, s.alpha_n_per_m, s.beta_n_per_m, "exact", delay_min_s=s.delay_min_s, **kwargs
    )
    single = min_damping(50.0, s.delay_s, s.alpha_n_per_m, s.beta_n_per_m, "exact", **kwargs)
    got = pd.read_csv(out / "table6.csv")["dx_ns_per_m"].iloc[0]
    assert got == pytest.approx(ranged.min_damping_ns_per_m, rel=1e-6)
    assert got > 1.5 * single.min_damping_ns_per_m  # the resonance's worst phase over the range
    assert "every delay in" in (out / "table6.md").read_text()
    for bad, message in ((["--delay-min-s", "0.05"], "not both"), (["--arm", "table4"], "--arm cohort")):
        res = runner.invoke(app, [*args, *bad, "--out", str(tmp_path / "bad")])
        assert res.exit_code == 2 and message in res.output
