"""The stability region of 000 by the seed's procedure (`study.stability.region`, issue 12 §2).

References: the hardware switches against the fields of `HardwareEffects`; the axis masses
against the seed's own numbers (its Fig. 9 curves are one multiple of its Lambda(q_i)
eigenvalues); a hand-made grid run; and the boundary against the simulation's own verdict: on a
posture and axis the protocol's defaults do not use (q_i, shaking along y), a probe trial a
little above the alpha_min the procedure found stays stable and one at the top of the unstable
side goes unstable. The bisection, the tables and the figures have their own test files
(test_stability_bisection.py, test_stability_region_tables.py, test_stability_region_figures.py).
"""

from __future__ import annotations

import json
from dataclasses import fields
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import probe_grid
from typer.testing import CliRunner

from study.cli import app
from study.protocols import ProtocolError, load_protocol
from study.robots import lwr4
from study.robots.hardware import HardwareEffects
from study.runner import run_trial
from study.stability import region as rg
from study.stability import region_tables as rt

ROOT = Path(__file__).resolve().parent.parent
PROBE = ROOT / "protocols" / "stability-probe.toml"


# ------------------------------------------------------------------------ hardware effects
def test_switch_off_changes_only_its_fields() -> None:
    hw = lwr4.default_hardware()
    expected = {
        "elastic": {"elastic_joints"},
        "torque_loop": {"torque_loop_gain"},
        "delay": {"delay_steps"},
        "friction": {"viscous_nms_per_rad", "coulomb_nm"},
        "noise": {"torque_noise_nm"},
        "model_error": {"inertia_error_rel"},
        "torque_limits": {"torque_limits"},
    }
    assert set(expected) == set(rg.EFFECTS)
    for name, changed in expected.items():
        off = rg.switch_off(hw, [name])
        diff = {f.name for f in fields(HardwareEffects) if getattr(off, f.name) != getattr(hw, f.name)}
        assert diff == changed, name
    assert rg.switch_off(hw, ["delay"]).delay_steps == 0
    with pytest.raises(rg.RegionError, match="known: elastic"):
        rg.switch_off(hw, ["gravity"])


def test_subject_with_changes_named_fields_and_names_the_allowed_ones() -> None:
    from study.subjects.params import SubjectParams

    assert rg.subject_with([]) is None
    s = rg.subject_with(["grip_damping_ns_per_m=10", "hand_mass_kg=1"])
    assert s is not None and (s.grip_damping_ns_per_m, s.hand_mass_kg) == (10.0, 1.0)
    assert s.grip_stiffness_n_per_m == SubjectParams().grip_stiffness_n_per_m
    assert rg.subject_text(s) == "hand_mass_kg=1 grip_damping_ns_per_m=10"
    with pytest.raises(rg.RegionError, match="grip_damping_ns_per_m"):
        rg.subject_with(["grip=10"])
    with pytest.raises(rg.RegionError, match="not a number"):
        rg.subject_with(["hand_mass_kg=heavy"])


# ---------------------------------------------------------------------------- the masses
def test_axis_masses_of_the_seed_give_its_fig9_curves() -> None:
    # 000 Section VII: Lambda(q_i) and its eigenvalues (0.1188, 0.1986, 2.9489) kg; its Fig. 9
    # curves diag(0.0328, 0.0548, 0.8138) kg are one multiple of them along x, y, z.
    lam = np.array([[0.1265, -0.0042, 0.1470], [-0.0042, 0.2002, -0.0661], [0.1470, -0.0661, 2.9396]])
    mu, cos = rg.axis_masses(lam)
    assert mu == pytest.approx([0.1188, 0.1986, 2.9489], abs=2e-4)
    ratio = np.array([0.0328, 0.0548, 0.8138]) / mu
    assert ratio == pytest.approx(np.full(3, 0.276), abs=0.002)
    assert cos.min() > 0.99


def test_axis_masses_follow_permuted_eigenvectors() -> None:
    # diag(1, 2, 3) kg turned so that the 3 kg direction is x and the 1 kg direction is z
    R = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    mu, _ = rg.axis_masses(R @ np.diag([1.0, 2.0, 3.0]) @ R.T)
    assert mu == pytest.approx([3.0, 2.0, 1.0])


# ------------------------------------------------------------------------ a grid run's region
def test_cli_region_from_a_grid_run(tmp_path: Path) -> None:
    import json

    run = tmp_path / "grid"
    run.mkdir()
    (run / "manifest.json").write_text(json.dumps({"protocol_file": str(PROBE), "overrides": ["seed=4"]}))
    probe_grid({5.0: [0, 1, 1], 60.0: [0, 0, 1]}).to_csv(run / "results.csv", index=False)
    res = CliRunner().invoke(app, ["stability", "region", "--from-grid", str(run)])
    assert res.exit_code == 0, res.output
    table = pd.read_csv(run / "region" / "region.csv")
    assert list(table["alpha_min"]) == [0.1, 0.25]
    assert (run / "region" / "fig3_region_T_D.png").stat().st_size > 0
    missing = CliRunner().invoke(app, ["stability", "region", "--from-grid", str(tmp_path / "none")])
    assert missing.exit_code == 2 and "results.csv not found" in missing.output


# --------------------------------------------------------------------------- the probe trial
def test_shake_axis_moves_the_hand_along_it() -> None:
    from study.subjects.params import SubjectParams
    from study.tasks import stability_probe as probe

    proto = load_protocol(PROBE, ["stability_probe.shake_axis=y"])
    hand = probe.ShakingHand(SubjectParams(), proto.stability_probe, np.array([0.0, 1.0, 0.0]))
    hand.reset(np.zeros(3), 0.001)
    x_t, _ = hand.target(0.125)  # a quarter period at 2 Hz: the full amplitude
    assert x_t == pytest.approx([0.0, proto.stability_probe.shake_amplitude_m, 0.0])
    with pytest.raises(ProtocolError, match="shake_axis"):
        load_protocol(PROBE, ["stability_probe.shake_axis=w"])


# Boundaries at q_i in the Fig. 9 mode (only the shaken axis lowered), found by
# `study stability region --axes x,y --posture qi --mass axis --dampings 5,20` (tol 0.01), as
# (axis, D, largest unstable alpha, alpha_min): along y at D = 20 the upper damping side, along x
# at D = 5 the lower damping bound. On the matched LWR4 (`ficuciello2015`, the default since issue
# 12 §3); on `gaz2014` they were (0.12, 0.13] and (0.05, 0.06].
QI_BOUNDARIES = [("y", 20.0, 0.20, 0.21), ("x", 5.0, 0.07, 0.08)]


def _qi_case(axis: str, damping: float) -> rg.ProbeCase:
    request = rg.RegionRequest(
        PROBE, axes=(axis,), dampings_ns_per_m=(damping,), q0_deg=lwr4.QI_DEG, mass_mode="axis"
    )
    (case,) = request.cases()
    return case


@pytest.mark.parametrize(("axis", "damping", "unstable", "alpha_min"), QI_BOUNDARIES)
def test_qi_boundary_just_inside_is_stable_just_outside_vibrates(
    axis: str, damping: float, unstable: float, alpha_min: float
) -> None:
    case = _qi_case(axis, damping)
    assert case.protocol.robot.q0_deg == pytest.approx(lwr4.QI_DEG)
    inside = run_trial(case.spec(alpha_min + 0.01)).row
    outside = run_trial(case.spec(unstable)).row
    assert inside["status"] == "completed", inside["reason"]
    assert outside["status"] == "unstable", outside["reason"]
    mu = case.inertia.axis_mass_kg["xyz".index(axis)]
    assert float(inside["mass_kg"]) == pytest.approx((alpha_min + 0.01) * mu, rel=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize(("axis", "damping", "unstable", "alpha_min"), QI_BOUNDARIES)
def test_qi_bisection_finds_the_same_bracket(
    axis: str, damping: float, unstable: float, alpha_min: float
) -> None:
    b = rg.find_boundary(_qi_case(axis, damping))
    assert (b.bisection.unstable, b.bisection.stable) == (unstable, alpha_min)


# ------------------------------------------------------------------------------------- CLI
def test_cli_region_of_one_damping_writes_its_bracket_and_no_figures(tmp_path: Path) -> None:
    """One damping: region.csv, evaluations, bounds and the D bisection are written; Figs. 2, 3, 9
    (a boundary over D) are skipped with a console line, and the text claims no boundary over D."""
    out = tmp_path / "r"
    res = CliRunner().invoke(
        app,
        ["stability", "region", "stability-probe", "--dampings", "60", "--tol", "0.3", "--alpha-lo", "0.05",
         "--set", "protocol.duration_s=2", "--bounds-alphas", "1", "--out", str(out)],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    table = pd.read_csv(out / "region.csv")
    assert list(table.columns) == list(rt.REGION_COLUMNS)
    assert len(table) == 1 and table["status"].iloc[0] == "bracketed"
    evals = pd.read_csv(out / "evaluations.csv")
    assert len(evals) == table["evaluations"].iloc[0]
    assert evals["stable"].iloc[0]  # alpha = 1 first, stable
    assert table["wall_s"].iloc[0] == pytest.approx(evals["wall_s"].sum(), rel=1e-4)
    for name in ("bounds.csv", "region.json", "figures.md"):
        assert (out / name).stat().st_size > 0
    assert not list(out.glob("fig*.png"))
    assert "Figs. 2, 3 and 9 not drawn" in res.output and "axis z: 1 damping" in res.output
    assert "every measured D" not in res.output and "one damping, D = 60 N s/m" in res.output
    assert "not drawn" in (out / "figures.md").read_text()
    comparison = json.loads((out / "region.json").read_text())["comparison_with_000"]["z"]
    assert comparison["every_d_stable_above_alpha"] is None
    assert comparison["at_one_damping"]["alpha_min"] == table["alpha_min"].iloc[0]
    ranges = pd.read_csv(out / "damping_ranges.csv")  # one measured D: the range is that D
    assert list(ranges.columns) == list(rt.RANGE_COLUMNS)
    assert (ranges["d_min_ns_per_m"].iloc[0], ranges["d_max_ns_per_m"].iloc[0]) == (60.0, 60.0)
    assert not (out / "probe-trials").exists() and not (out / "region-partial.csv").exists()
    again = CliRunner().invoke(app, ["stability", "region", str(PROBE), "--out", str(out)])
    assert again.exit_code == 2 and "region.csv exists" in again.output


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--axes", "w"], "--axes"),
        (["--mass", "heavy"], "--mass"),
        (["--hardware-off", "gravity"], "--hardware-off"),
        (["--posture", "q9"], "--posture"),
        (["--dampings", "5,x"], "--dampings"),
        (["--tol", "2"], "--tol"),
        (["--bounds-alphas", "0,0.5"], "--bounds-alphas"),
        (["--subject", "grip=1"], "--subject"),
        (["--set", "stability_probe.shake_amplitude_m=-1"], "shake_amplitude_m"),
    ],
)
def test_cli_region_bad_input_exits_2_naming_it(tmp_path: Path, args: list[str], message: str) -> None:
    out = tmp_path / "bad"
    res = CliRunner().invoke(app, ["stability", "region", str(PROBE), *args, "--out", str(out)])
    assert res.exit_code == 2, res.output
    assert message in res.output
    assert not out.exists()


def test_cli_region_refuses_another_task(tmp_path: Path) -> None:
    other = str(ROOT / "protocols" / "force-step.toml")
    res = CliRunner().invoke(app, ["stability", "region", other, "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and "stability-probe" in res.output
