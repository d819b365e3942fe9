"""Section V of 000: with the hardware effects on, too small a desired inertia destabilises the loop.

The reference is the seed's experimental finding (Fig. 2): any damping in [5, 60] N s/m is stable
for alpha > 0.25, and for alpha < 0.1 the robot vibrates for any damping. The operator is a stiff
hand holding the tool (600 N/m, 5 N s/m) that gives it a 5 N push.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import run_impedance

from study.control.impedance import ImpedanceParams, desired_mass_from_alpha
from study.control.laws import ImpedanceLaw
from study.control.safety import SafetyLimits
from study.protocols import load_protocol
from study.robots import lwr4
from study.robots.description import RobotDescription
from study.robots.model import ControlModel
from study.runner import run_protocol
from study.sim.sources import SpringOperator

Q0 = np.deg2rad(lwr4.Q0_DEG)
ROOT = Path(__file__).resolve().parent.parent


def _probe(desc: RobotDescription, alpha: float, damping: float) -> tuple[str, float, str]:
    lam = desired_mass_from_alpha(ControlModel(desc), Q0, alpha)
    params = ImpedanceParams(
        law=ImpedanceLaw(damping_ns_per_m=(damping,) * 3, mass_kg=(lam,) * 3),
        force_source="residual",
        null_space="dci",
    )
    hand = SpringOperator(600.0, 5.0, push_n=np.array([0.0, 0.0, 5.0]), push_start_s=0.2, push_duration_s=0.1)
    res, rec = run_impedance(desc, Q0, hand, 1.5, params, rigid=False, seed=1)
    late = rec.column("t_s") > 1.0
    late_index = float(np.nanmax(rec.column("vibration_index")[late])) if late.any() else np.inf
    return res.status, late_index, res.reason


# Below the boundary `study stability region` finds on the matched LWR4 (q0, z, isotropic):
# alpha_min 0.02 at D = 5 (bracket (0.01, 0.02]), 0.05 at D = 20 ((0.04, 0.05]), 0.15 at D = 60
# ((0.14, 0.15]); on `gaz2014` alpha = 0.05 was below it at D = 5 too, on the matched arm it is not.
@pytest.mark.parametrize(("damping", "alpha"), [(5.0, 0.01), (20.0, 0.03), (60.0, 0.1)])
def test_small_alpha_is_unstable_and_reported(
    lwr4_desc: RobotDescription, damping: float, alpha: float
) -> None:
    status, _, reason = _probe(lwr4_desc, alpha, damping)
    assert status == "unstable"
    assert "vibration" in reason or "divergence" in reason


@pytest.mark.parametrize("damping", [5.0, 60.0])
def test_large_alpha_is_stable(lwr4_desc: RobotDescription, damping: float) -> None:
    status, late_index, reason = _probe(lwr4_desc, 1.0, damping)
    assert status == "completed", reason
    assert late_index < 0.5 * SafetyLimits().stop_threshold  # well clear of the stop level


# Grid mode of protocols/stability-probe.toml: one verdict per (alpha, D) cell in results.csv. The
# region of `study stability region` (q0, z, isotropic) puts D = 60 N s/m's boundary at
# alpha_min = 0.15 (bracket (0.14, 0.15]) on the matched LWR4; the grid's cells draw their own
# model error per cell, so they are taken a little away from it: 0.11 below, 0.19 above.
def test_grid_mode_writes_one_verdict_per_cell_around_the_region_boundary(tmp_path: Path) -> None:
    proto = load_protocol(
        ROOT / "protocols" / "stability-probe.toml",
        ["stability_probe.alphas=0.11,0.19", "stability_probe.dampings_ns_per_m=60"],
    )
    run_protocol(proto, tmp_path / "grid")
    table = pd.read_csv(tmp_path / "grid" / "results.csv").set_index("condition")
    assert list(table.index) == ["a0.11-d60", "a0.19-d60"]
    assert list(table["alpha"]) == [0.11, 0.19] and list(table["damping_ns_per_m"]) == [60.0, 60.0]
    assert table.loc["a0.11-d60", "status"] == "unstable" and table.loc["a0.11-d60", "stable"] == 0.0
    assert table.loc["a0.19-d60", "status"] == "completed" and table.loc["a0.19-d60", "stable"] == 1.0
