"""Every shipped protocol loads, and its first trial runs end to end at reduced duration."""

from __future__ import annotations

from pathlib import Path

import pytest

from study.protocols import load_protocol
from study.runner import resolve_cohort, run_trial, sample_subjects, trials

PROTOCOLS = sorted((Path(__file__).resolve().parent.parent / "protocols").glob("*.toml"))


@pytest.mark.parametrize("path", PROTOCOLS, ids=[p.stem for p in PROTOCOLS])
def test_protocol_loads_and_its_first_trial_runs(path: Path) -> None:
    proto = load_protocol(path)
    short = min(proto.meta.duration_s, 0.5)
    overrides = [f"protocol.duration_s={short}"]
    if proto.meta.task == "force-step":
        overrides.append(f"force.start_s={min(proto.force.start_s, short / 2)}")
    proto = load_protocol(path, overrides)
    subjects = sample_subjects(proto, resolve_cohort(proto))
    first = next(trials(proto, subjects))
    out = run_trial(first)
    # At 0.5 s a task that must finish (guidance, writing) runs out of time: "timeout".
    assert out.row["status"] in ("completed", "timeout", "limit", "unstable"), out.row["reason"]
    assert len(out.frame) > 0


@pytest.mark.parametrize("robot", ["lwr4", "smartsix", "point"])
def test_force_step_runs_on_every_robot_by_its_name_alone(robot: str) -> None:
    """Posture and controller follow robot.name (per-robot tables and robot defaults)."""
    proto = load_protocol(
        PROTOCOLS[0].with_name("force-step.toml"), [f"robot.name={robot}", "duration_s=0.4"]
    )
    out = run_trial(next(trials(proto)))
    assert out.row["status"] == "completed", out.row["reason"]
    assert out.row["robot"] == robot
    expected = {"lwr4": "impedance", "smartsix": "admittance", "point": "ideal-impedance"}[robot]
    assert str(out.row["controller"]).startswith(expected)
