"""The subject as a wrench source, and the spring-intent operator of 000."""

from __future__ import annotations

import numpy as np
import pytest

from study.sim.sources import WrenchSource
from study.subjects import PolylinePath, SpringIntent, Subject, SubjectParams, SubjectState
from study.subjects.delay import DelayLine

SQUARE = np.array([[0.5, 0, 0.3], [0.6, 0, 0.3], [0.6, 0.1, 0.3], [0.5, 0.1, 0.3], [0.5, 0, 0.3]])


def _drive(
    sub: Subject, mass_kg: float = 1.1, damping: float = 30.0, t_max: float = 30.0
) -> dict[str, float]:
    """A point-mass admittance (000's lambda = 1.1 kg) pushed by the subject."""
    dt = 1e-3
    x, v = SQUARE[0].copy(), np.zeros(3)
    sub.reset(x, dt)
    fmax = emax = 0.0
    for k in range(int(t_max / dt)):
        f = sub.wrench(k * dt, x, v)
        v = v + dt * (f - damping * v) / mass_kg
        x = x + dt * v
        fmax, emax = max(fmax, float(np.linalg.norm(f))), max(emax, float(np.linalg.norm(sub.planned - x)))
        if sub.finished and k * dt > sub.completion_time_s + 1.0:  # let the tool settle
            break
    return {
        "t": sub.completion_time_s,
        "fmax": fmax,
        "emax": emax,
        "end_err": float(np.linalg.norm(x - SQUARE[-1])),
    }


@pytest.mark.parametrize("hand", ["grip", "payload"])
def test_subject_guides_the_tool_around_the_path(hand: str) -> None:
    sub = Subject(SubjectParams(), SQUARE, np.random.default_rng(1), repetition=5, hand=hand)  # type: ignore[arg-type]
    assert isinstance(sub, WrenchSource)
    r = _drive(sub)
    assert 2.0 < r["t"] < 30.0  # 000: trained subjects finish in under 30 s (0.4 m at ~0.3 m/s peaks)
    # emax is |plan - tool|: mostly the lag along the path at ~0.3 m/s peaks
    assert r["fmax"] < 10.0 and r["emax"] < 0.04 and r["end_err"] < 0.01
    st = sub.state()
    assert isinstance(st, SubjectState) and st.finished
    K = st.stiffness_n_per_m
    np.testing.assert_allclose(K, K.T)
    assert np.all(np.linalg.eigvalsh(K) > 0) and 0.0 <= st.sigma <= 1.0


def test_same_seed_same_trial_and_training_speeds_up() -> None:
    p = SubjectParams()
    a = _drive(Subject(p, SQUARE[:2], np.random.default_rng(3)))
    b = _drive(Subject(p, SQUARE[:2], np.random.default_rng(3)))
    assert a == b
    late = _drive(Subject(p, SQUARE[:2], np.random.default_rng(3), repetition=10))
    assert late["t"] < a["t"]


def test_higher_robot_damping_means_more_force_and_a_slower_pace() -> None:
    p = SubjectParams(motor_noise_cv=0.0, motor_noise_floor_n=0.0, tremor_amplitude_n=0.0)
    lo = _drive(Subject(p, SQUARE[:3], np.random.default_rng(0), repetition=5), damping=5.0)
    hi = _drive(Subject(p, SQUARE[:3], np.random.default_rng(0), repetition=5), damping=60.0)
    assert hi["fmax"] > 2 * lo["fmax"] and hi["t"] > lo["t"]


def test_sigma_schedule_stiffens_the_arm_after_the_cocontraction_delay() -> None:
    p = SubjectParams(cocontraction_delay_s=0.05, cocontraction_time_constant_s=0.0)
    sub = Subject(p, SQUARE, np.random.default_rng(0), sigma_schedule=lambda t: 1.0 if t >= 0.1 else 0.0,
                  posture_period_s=1e-3)  # fmt: skip
    sub.reset(SQUARE[0], 1e-3)
    sig = []
    for k in range(200):
        sub.wrench(k * 1e-3, SQUARE[0], np.zeros(3))
        sig.append(sub.state().sigma)
    assert sig[149] == 0.0 and sig[150] == pytest.approx(1.0)


def test_polyline_path() -> None:
    path = PolylinePath(SQUARE)
    assert path.length == pytest.approx(0.4)
    np.testing.assert_allclose(path.point(0.15), [0.6, 0.05, 0.3])
    np.testing.assert_allclose(path.tangent(0.15), [0, 1, 0])
    assert list(path.via_s()) == pytest.approx([0, 0.1, 0.2, 0.3, 0.4])
    with pytest.raises(ValueError):
        PolylinePath([[0, 0, 0], [0, 0, 0]])


def test_spring_intent_is_k_times_the_error_on_a_raised_cosine() -> None:
    op = SpringIntent()  # k = 200 N/m, 0.2 m in 4 s
    op.reset(np.zeros(3), 1e-3)
    np.testing.assert_allclose(op.wrench(0.0, np.zeros(3), np.zeros(3)), 0.0)
    np.testing.assert_allclose(op.wrench(2.0, np.zeros(3), np.zeros(3)), [200 * 0.1, 0, 0])
    np.testing.assert_allclose(op.wrench(9.0, np.array([0.15, 0, 0]), np.zeros(3)), [200 * 0.05, 0, 0])
    # peak speed of the intended motion: 2 L / T = 0.1 m/s
    xs = np.array([op.desired(t)[0] for t in np.arange(0, 4.0, 1e-3)])
    assert np.diff(xs).max() / 1e-3 == pytest.approx(0.1, rel=1e-3)


@pytest.mark.parametrize("damping", [20.0, 60.0])
def test_trained_subject_learns_the_resistance_of_the_robot(damping: float) -> None:
    sub = Subject(SubjectParams(), SQUARE, np.random.default_rng(1), repetition=5)
    _drive(sub, damping=damping)
    learned = sub.resistance_ns_per_m[1:3]  # at 0.05 and 0.1 m/s, where the tool spends its time
    assert np.all((0.4 * damping < learned) & (learned < 1.2 * damping))
    np.testing.assert_allclose(sub.feedforward(np.zeros(3)), 0.0)


def test_the_subject_sets_off_only_once_it_sees_the_tool_ready() -> None:
    """``start_when`` (the writing task: the pen on the paper) is judged on the seen tool, one
    voluntary delay late; until then the plan stays at the start."""
    p = SubjectParams()
    dt = 1e-3
    sub = Subject(p, SQUARE, np.random.default_rng(0), start_when=lambda x: bool(x[2] <= 0.3))
    sub.reset(SQUARE[0] + [0, 0, 0.002], dt)
    delay = DelayLine.steps(p.voluntary_delay_s, dt)
    assert delay > 10
    s_m = []
    for k in range(300 + 2 * delay):
        x = SQUARE[0] + [0, 0, 0.002 if k < 300 else -0.0001]  # the pen lands at step 300
        sub.wrench(k * dt, x, np.zeros(3))
        s_m.append(sub.plan.s_m)
    assert max(s_m[: 300 + delay]) == 0.0 and s_m[300 + delay] > 0.0


def _stiction_drive(sub: Subject, stiction_n: float, t_after_s: float = 6.0) -> float:
    """The tool on a table (z fixed) as a quasi-static admittance with Coulomb stiction: it moves
    only under a horizontal force above ``stiction_n``, at (|f| - stiction) / 30 N s/m. Returns
    its closest approach to the path's end [m] within ``t_after_s`` after the plan finished."""
    dt = 1e-3
    x = sub.path.point(0.0)
    sub.reset(x, dt)
    closest = np.inf
    for k in range(int(40.0 / dt)):
        f = sub.wrench(k * dt, x, np.zeros(3)) * [1.0, 1.0, 0.0]
        n = float(np.linalg.norm(f))
        x = x + dt * (max(n - stiction_n, 0.0) / 30.0) * f / max(n, 1e-12)
        if sub.finished:
            closest = min(closest, float(np.linalg.norm(x - sub.path.point(sub.path.length))))
            if k * dt > sub.completion_time_s + t_after_s:
                break
    return closest


def test_the_subject_pushes_the_pen_on_to_the_end_past_stiction() -> None:
    """With the arm's spring alone the tool stalls where K |gap| falls under the stiction
    (1.5 N / ~210 N/m: 7 mm short; 6.4 mm measured without the push); the subject keeps pushing
    the pen on to the end of the path, as at a corner (a writer closes the figure, issue 9 item
    4), to within the writing task's completion tolerance (2 mm; 1.0 mm measured)."""
    p = SubjectParams(motor_noise_cv=0.0, motor_noise_floor_n=0.0, tremor_amplitude_n=0.0)
    sub = Subject(
        p, SQUARE[:2], np.random.default_rng(0), repetition=5, hand="payload", view_normal=(0, 0, 1)
    )
    closest = _stiction_drive(sub, stiction_n=1.5)
    k_along = float(sub.K[0, 0])  # the stroke runs along x
    assert 1.5 / k_along > 0.006  # where the spring alone would leave the tool
    assert closest < 0.002


def test_the_closing_push_acts_along_the_path_and_is_bounded() -> None:
    """Past the plan's end the subject pushes the pen on along the last stroke only (across it,
    the visual correction acts: two integrators on one error ring up into a growing
    oscillation), and never by more than its largest correction."""
    p = SubjectParams(motor_noise_cv=0.0, motor_noise_floor_n=0.0, tremor_amplitude_n=0.0)
    end = SQUARE[1]
    for held, along in ((end + [0.0, 0.005, 0.0], False), (end - [0.005, 0.0, 0.0], True)):
        sub = Subject(p, SQUARE[:2], np.random.default_rng(0), repetition=5, view_normal=(0, 0, 1))
        x = sub.path.point(0.0)
        sub.reset(x, 1e-3)
        k = 0
        while not sub.finished:  # the plan runs to its end with the tool on it
            sub.wrench(k * 1e-3, sub.planned.copy(), np.zeros(3))
            k += 1
        for j in range(20000):  # then the tool is held 5 mm across / short of the end, 20 s
            sub.wrench((k + j) * 1e-3, held, np.zeros(3))
        push = sub.corner_push
        if along:
            assert push[0] == pytest.approx(p.max_correction_m) and push[1] == 0.0
        else:  # nothing across; along, only what the delayed view of the plan's end gave
            assert push[1] == 0.0 and abs(push[0]) < 0.002
