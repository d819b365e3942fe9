"""`study bench`: what one control step costs, beside the floor for the same model.

Floor: the bare physics (``mj_step`` times the plant's sub-steps, on the plant's own MuJoCo model,
friction included) plus one Pinocchio ``computeAllTerms``, the least any model-based loop on this
plant must pay. Full loop: plant with its hardware effects, impedance controller with the momentum
observer and the DCI gradient, safety monitor and recorder, through the same engine the runner
uses. The rows after the first four break the control step down; "in-kernel" rows are timed by a
numba loop around the numba function (the cost inside the fused step, without the Python call).
Every figure is the median of several timed blocks.

The first four rows keep their order: `study.cli.bench` divides rows 2 and 3 by rows 0 and 1.
"""

from __future__ import annotations

import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
from numba import njit

from study.control.dci import (
    dci,
    dci_directions,
    dci_gradient,
    dci_gradient_from_directions,
    dci_gradient_from_trace,
    dci_weight_matrix,
)
from study.control.impedance import ImpedanceController, ImpedanceParams
from study.control.safety import SafetyLimits, SafetyMonitor
from study.robots import lwr4
from study.robots.hardware import HardwareEffects
from study.robots.kinematics import jacobian_derivative
from study.robots.model import ControlModel, body_kinematics, inertia_derivative_trace, model_pass
from study.robots.plant import TorquePlant
from study.sim.engine import run_loop
from study.sim.recorder import Recorder
from study.sim.sources import ConstantForce

Q_BENCH = np.deg2rad([0.0, 30.0, 0.0, -60.0, 0.0, 90.0, 0.0])
FloatArray = np.ndarray
_BLOCKS = 5  # timed blocks per figure (the median is reported)


@dataclass(frozen=True)
class BenchRow:
    name: str
    us_per_step: float
    note: str = ""


def _time_per_call(fn: Callable[[], object], n: int, clock: Callable[[], float] = time.perf_counter) -> float:
    """Median over `_BLOCKS` blocks of n calls, microseconds per call (of ``clock``: wall by
    default, ``time.process_time`` for this process's CPU)."""
    fn()
    times = []
    for _ in range(_BLOCKS):
        start = clock()
        for _ in range(n):
            fn()
        times.append((clock() - start) / n * 1e6)
    return float(np.median(times))


def _hardware(rigid: bool) -> tuple[HardwareEffects, int]:
    hw = lwr4.default_hardware()
    return (hw.rigid(), 1) if rigid else (hw, 4)


def _loop_cost(rigid: bool, steps: int, record: bool) -> float:
    desc = lwr4.description()
    hw, substeps = _hardware(rigid)
    rng = np.random.default_rng(0)
    plant = TorquePlant(desc, hw, 0.001, substeps, rng)
    plant.ft_sensor = False  # the residual needs no F/T sensor
    ctrl = ImpedanceController(ControlModel(desc), ImpedanceParams(null_space="dci"), 0.001, rng)
    monitor = SafetyMonitor(SafetyLimits(q_min_rad=tuple(desc.q_min), q_max_rad=tuple(desc.q_max)))
    source = ConstantForce(np.array([2.0, 0.0, 0.0]), 0.0)
    plant.reset(Q_BENCH)
    run_loop(plant, ctrl, source, 0.05, monitor, Recorder(60, 7))  # warm-up (numba, caches)
    costs = []
    for _ in range(3):
        plant.reset(Q_BENCH)
        rec = Recorder(steps + 1, 7) if record else None
        res = run_loop(plant, ctrl, source, steps * 0.001, monitor, rec)
        costs.append(res.wall_s / max(res.steps, 1) * 1e6)
    return float(np.median(costs))


def _floor(rigid: bool, n: int, clock: Callable[[], float] = time.perf_counter) -> float:
    desc = lwr4.description()
    hw, substeps = _hardware(rigid)
    plant = TorquePlant(desc, hw, 0.001, substeps, np.random.default_rng(0))
    plant.reset(Q_BENCH)
    model = ControlModel(desc)
    m, d = plant.mj_model, plant.mj_data
    q, v = Q_BENCH.copy(), np.zeros(7)

    def step() -> None:
        for _ in range(substeps):
            mujoco.mj_step(m, d)
        pin.computeAllTerms(model.model, model.data, q, v)

    return _time_per_call(step, n, clock)


@njit(cache=True)
def _repeat_model_pass(tab: FloatArray, q: FloatArray, dq: FloatArray, n: int) -> float:
    s = 0.0
    for _ in range(n):
        M, nle, g, CT_dq, J6, _ = model_pass(tab, q, dq)
        s += M[0, 0] + nle[0] + g[0] + CT_dq[0] + J6[0, 0]
    return s


@njit(cache=True)
def _repeat_dci_trace(
    tab: FloatArray, q: FloatArray, L: FloatArray, Wm: FloatArray, H: FloatArray, mu: float, n: int
) -> float:
    b = body_kinematics(tab, q)  # part of the model pass, computed once
    s = 0.0
    for _ in range(n):
        _, P = dci_weight_matrix(L, mu)
        s += dci_gradient_from_trace(P, Wm, H, inertia_derivative_trace(b, Wm, P))[0]
    return s


def _in_kernel(fn: Callable[[int], object], n: int) -> float:
    """Per-iteration cost of a numba loop ``fn(n)`` (median of blocks, after compilation)."""
    fn(1)
    times = []
    for _ in range(_BLOCKS):
        start = time.perf_counter()
        fn(n)
        times.append((time.perf_counter() - start) / n * 1e6)
    return float(np.median(times))


def _step_costs(n: int) -> list[BenchRow]:
    """The control step and its model pass: fused numba against the Pinocchio passes."""
    desc = lwr4.description()
    model = ControlModel(desc)
    plant = TorquePlant(desc, lwr4.default_hardware().rigid(), 0.001, 1, np.random.default_rng(0))
    plant.ft_sensor = False
    plant.reset(Q_BENCH)
    ctrl = ImpedanceController(model, ImpedanceParams(null_space="dci"), 0.001, np.random.default_rng(0))
    sensors = plant.sense()
    ctrl.reset(sensors)
    q, dq = Q_BENCH.copy(), np.full(7, 0.1)
    return [
        BenchRow("control step: ImpedanceController.step, one numba call (DCI, observer)",
                 _time_per_call(lambda: ctrl.step(sensors), n)),
        BenchRow("model pass in numba, in-kernel (M, C dq + g, g, C^T dq, tool J)",
                 _in_kernel(lambda k: _repeat_model_pass(model.table, q, dq, k), n)),
        BenchRow("model pass through Pinocchio (computeAllTerms + Coriolis + frame J)",
                 _time_per_call(lambda: model.compute(q, dq), n), "not used"),
    ]  # fmt: skip


def _dci_costs(n: int) -> list[BenchRow]:
    """DCI gradient after the model pass: the trace form used by the controller, the previous
    three Pinocchio Coriolis contractions, the RNEA-derivative variant, and central finite
    differences of omega through Pinocchio."""
    model = ControlModel(lwr4.description())
    q = Q_BENCH.copy()
    t0 = model.update(q, np.zeros(7))
    Wm0 = np.asarray(np.linalg.solve(t0.M, t0.J.T), dtype=np.float64)
    L0 = np.asarray(np.linalg.inv(t0.J @ Wm0), dtype=np.float64)
    H0 = jacobian_derivative(t0.J6)

    def coriolis() -> None:
        _, P, p, U = dci_directions(L0, Wm0, 10.0)
        dci_gradient_from_directions(P, p, Wm0, H0, model.coriolis_transpose_products_pinocchio(q, U))

    def analytic() -> None:
        t = model.update(q, np.zeros(7))
        Wm = np.asarray(np.linalg.solve(t.M, t.J.T), dtype=np.float64)
        L = np.asarray(np.linalg.inv(t.J @ Wm), dtype=np.float64)
        dci_gradient(L, Wm, jacobian_derivative(t.J6), model.inertia_derivative_products(q, Wm), 10.0)

    def finite_differences() -> None:
        eps = 1e-6
        for i in range(7):
            e = np.zeros(7)
            e[i] = eps
            dci(model.apparent_inertia(q + e), 10.0)
            dci(model.apparent_inertia(q - e), 10.0)

    return [
        BenchRow("DCI gradient given the model pass: trace form in numba, in-kernel (used)",
                 _in_kernel(lambda k: _repeat_dci_trace(model.table, q, L0, Wm0, H0, 10.0, k), n)),
        BenchRow("DCI gradient given the model pass: 3 Pinocchio Coriolis contractions",
                 _time_per_call(coriolis, n), "not used"),
        BenchRow("DCI gradient with a model pass: 3 RNEA derivatives + numba",
                 _time_per_call(analytic, n), "not used"),
        BenchRow("DCI gradient by central finite differences (14 model passes)",
                 _time_per_call(finite_differences, max(n // 10, 10)), "not used"),
    ]  # fmt: skip


def run_bench(steps: int = 5000) -> list[BenchRow]:
    """Measure and return the rows that `study bench` prints (the first four in a fixed order)."""
    rows = [
        BenchRow("floor: mj_step + computeAllTerms (rigid, 1 sub-step)", _floor(True, steps)),
        BenchRow("floor: 4 x mj_step (friction) + computeAllTerms (elastic, 4 sub-steps)",
                 _floor(False, max(steps // 4, 100))),
        BenchRow("full loop, rigid LWR4 (impedance + observer + DCI + safety + log)",
                 _loop_cost(True, steps, record=True)),
        BenchRow("full loop, LWR4 with hardware effects (elastic, 4 sub-steps)",
                 _loop_cost(False, steps, record=True)),
    ]  # fmt: skip
    n = max(steps // 5, 200)
    return rows + [_log_cost(steps)] + _step_costs(n) + _dci_costs(n)


def _log_cost(steps: int) -> BenchRow:
    """The MCAP trial log (every topic, 7 joints), per step, as the runner streams it."""
    from study.logs import log_cost_per_step_us

    return BenchRow(
        "trial log: MCAP, every topic (slow ones at 1/10), per step, streamed", log_cost_per_step_us(steps)
    )


@dataclass(frozen=True)
class DesignRow:
    """One row of the stability-design benchmark (issue 10): a figure beside its floor and target."""

    name: str
    figure: float
    floor: float
    unit: str
    target: str


def _median_wall(fn: Callable[[], object], repeats: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def design_bench(chart_points: int = 10_000, jobs: int = 2) -> list[DesignRow]:
    """Minimum damping of 001 Fig. 5 (pade1, exact) beside the floor of one disk-margin check on
    the search's own frequency grid, and the Fig. 29 chart of ``chart_points`` points on ``jobs``
    workers beside the floor of its geometry alone (M_r and K_r at every point)."""
    from study.stability.circle import FIG5_CASE, fig5_min_damping, linear_part, margin
    from study.stability.grid import omega_grid
    from study.stability.tables import bench_chart

    loop = linear_part(FIG5_CASE["mass_kg"], FIG5_CASE["delay_s"], "pade1")
    sector = (FIG5_CASE["alpha_n_per_m"], FIG5_CASE["beta_n_per_m"])
    d = fig5_min_damping().min_damping_ns_per_m
    check_ms = 1e3 * _median_wall(lambda: margin(loop, omega_grid(loop, d, sector), d, sector), 20)
    rows = [
        DesignRow("one minimum damping, 001 Fig. 5 case, pade1 (floor: one disk check on its grid)",
                  1e3 * _median_wall(fig5_min_damping, 10), check_ms, "ms", "< 10 ms"),
        DesignRow("one minimum damping, 001 Fig. 5 case, exact delay (same floor)",
                  1e3 * _median_wall(lambda: fig5_min_damping("exact"), 10), check_ms, "ms", "< 10 ms"),
    ]  # fmt: skip
    n = int(round(np.sqrt(chart_points)))
    start = time.perf_counter()
    chart = bench_chart(n=n, jobs=jobs)
    wall = time.perf_counter() - start
    geometry = chart.timings_s.get("kinematics_s", float("nan"))
    rows.append(
        DesignRow(f"Fig. 29 chart, {n * n} points, {jobs} workers, wall (floor: its M_r, K_r alone)",
                  wall, geometry, "s", "< 30 s")
    )  # fmt: skip
    return rows


# ------------------------------------------------------------------ whole trials (issue 13)
WRITING_PROTOCOL = "writing-task.toml"
FORCE_STEP_PROTOCOL = "force-step.toml"
RAW_METRIC_NUMBERS = 11
"""float64 numbers per step the task metrics read: t, the tool point, its velocity, the human's
force and the vibration index (the floor of a log that keeps them at the control rate)."""


def _protocols_dir() -> Path:
    return Path(__file__).resolve().parent.parent / "protocols"


def _saved_trial(file: str, overrides: list[str]) -> tuple[float, int, float, float]:
    """The first measured trial of a protocol, run and saved as the runner does
    (`study.runner._run_and_save`: the log and the files included) into a scratch folder: the
    wall time [s], its steps, the bytes of its files per simulated second and its CPU time [s]
    (this process's, `time.process_time`: on a loaded machine the steadier figure)."""
    from study.protocols import load_protocol
    from study.runner import _run_and_save, resolve_cohort, sample_subjects, trials

    proto = load_protocol(_protocols_dir() / file, overrides)
    spec = next(s for s in trials(proto, sample_subjects(proto, resolve_cohort(proto))) if not s.training)
    with tempfile.TemporaryDirectory() as tmp:
        start, cpu = time.perf_counter(), time.process_time()
        row = _run_and_save((spec, tmp, False))
        wall, cpu = time.perf_counter() - start, time.process_time() - cpu
        size = sum(p.stat().st_size for p in Path(tmp).iterdir())
    sim_s = float(row["sim_duration_s"])  # type: ignore[arg-type]
    steps = int(row["steps"])  # type: ignore[call-overload]
    return wall, steps, size / sim_s if sim_s > 0 else float("nan"), cpu


def _python_wall(args: list[str], repeats: int = 3, copy: Path | None = None) -> float:
    """Median wall time [s] of ``python ARGS`` in a fresh process (in ``copy``, see `_python_times`)."""
    return _python_times(args, repeats, copy)[0]


def _python_times(args: list[str], repeats: int = 3, copy: Path | None = None) -> tuple[float, float]:
    """Median wall and CPU (user + system of the child) time [s] of ``python ARGS`` in a fresh
    process; with ``copy`` (a `fresh_copy`), run in that folder on its sources."""
    env = {**os.environ, "PYTHONPATH": str(copy)} if copy else None
    walls, cpus = [], []
    for _ in range(repeats):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        subprocess.run([sys.executable, *args], check=True, capture_output=True, env=env, cwd=copy)
        walls.append(time.perf_counter() - start)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return float(np.median(walls)), float(np.median(cpus))


_STUDY = ["-c", "import sys; from study.cli import app; sys.argv[0] = 'study'; app()"]
"""``python`` arguments that run the ``study`` command."""


def _force_step_and_loop(rounds: int = 3) -> tuple[float, float, int]:
    """The bench's full loop with hardware effects [us per step] (`_loop_cost`), a 2 s force-step
    trial's wall [s] (`_saved_trial`) and its steps, each the median of ``rounds`` measurements
    taken in turns, loop then trial: the machine's state changes within seconds (the same loop
    measured 37 and 53 us a step a few seconds apart), so the trial is compared with loops measured
    in the same seconds."""
    loops, walls, steps = [], [], 0
    for _ in range(rounds):
        loops.append(_loop_cost(False, 2000, record=True))
        wall, steps, _, _ = _saved_trial(FORCE_STEP_PROTOCOL, ["protocol.duration_s=2"])
        walls.append(wall)
    return float(np.median(loops)), float(np.median(walls)), steps


def trial_bench(
    study_wall: bool = False, writing_s: float = 30.0, cold_demo: bool = False
) -> list[DesignRow]:
    """The targets of issue 13, each beside its floor measured in the same run: a writing trial
    (synthetic subject, hardware effects, DCI, its log) per step end to end against the physics
    + dynamics floor; a force-step trial end to end against the bench's full loop; the wall of
    ``study run`` of a 1 s trial against starting Python with numpy, MuJoCo, Pinocchio and numba;
    the writing trial's bytes per simulated second against the raw numbers the metrics read; the
    writing trial's and the 1 s run's CPU time beside the same floors in CPU time (steadier than
    wall on a loaded machine); with
    ``study_wall``, the full writing-task study at --jobs 2 against its steps at the physics floor
    on two cores (about a minute); with ``cold_demo``, `study demo` from a fresh copy of the
    sources against the same demo warm (`cold_demo_row`, about a minute and a half).
    ``writing_s``: the writing trial's time-out (it ends when the figure is complete, about 15 s
    simulated)."""
    elastic_floor = _floor(False, 1000)
    elastic_floor_cpu = _floor(False, 1000, time.process_time)
    one = ["subjects.n=1", "subjects.training_repetitions=0", "protocol.repetitions=1"]
    writing = [*one, f"protocol.duration_s={writing_s:g}"]
    # The first trial of a process loads its kernels from numba's cache (a study's worker does it
    # before its first trial, `study.worker_preload`); the target row is the next one.
    first_wall, first_steps, _, _ = _saved_trial(WRITING_PROTOCOL, writing)
    wall, steps, bytes_per_s, cpu = _saved_trial(WRITING_PROTOCOL, writing)
    loop, fs_wall, fs_steps = _force_step_and_loop()
    with tempfile.TemporaryDirectory() as tmp:
        force_step = str(_protocols_dir() / FORCE_STEP_PROTOCOL)
        runs = [
            _python_times(
                [*_STUDY, "run", force_step, "--set", "protocol.duration_s=1", "--out", f"{tmp}/r{i}"], 1
            )
            for i in range(3)
        ]
    start_wall, start_cpu = _python_times(["-c", "import numpy, mujoco, pinocchio, numba"])
    rows = [
        DesignRow(f"writing trial end to end, {steps} steps, per step (floor: 4 x mj_step + computeAllTerms)",
                  wall / max(steps, 1) * 1e6, elastic_floor, "us", "<= 60 us"),
        DesignRow("force-step trial end to end, per step (floor: the bench's full loop, in turns with it)",
                  fs_wall / max(fs_steps, 1) * 1e6, loop, "us", "<= 1.3 x"),
        DesignRow("study run of a 1 s force-step trial, wall (floor: python with numpy, mujoco, pin, numba)",
                  float(np.median([w for w, _ in runs])), start_wall, "s", "< 1.5 s"),
        DesignRow("writing trial's files per simulated s, default [logging] (indexed; floor: 11 f8 at 1 kHz)",
                  bytes_per_s / 1e3, RAW_METRIC_NUMBERS * 8.0, "kB", "<= 250 kB"),
        DesignRow("writing trial end to end, CPU per step (floor: the same floor in CPU time)",
                  cpu / max(steps, 1) * 1e6, elastic_floor_cpu, "us", "<= 60 us"),
        DesignRow("study run of a 1 s force-step trial, CPU (floor: the same python start in CPU time)",
                  float(np.median([c for _, c in runs])), start_cpu, "s", "< 1.5 s"),
        DesignRow("writing trial end to end, the first of its process (kernels loaded from the cache)",
                  first_wall / max(first_steps, 1) * 1e6, elastic_floor, "us", ""),
    ]  # fmt: skip
    if study_wall:
        rows.append(_study_row(elastic_floor))
    if cold_demo:
        rows.append(cold_demo_row())
    return rows


FRESH_INSTALL = ("study", "protocols", "subjects")
"""What `study demo` reads from a checkout: the package, the protocol and the cohort file."""


def fresh_copy(dest: Path) -> Path:
    """Copy `FRESH_INSTALL` of this checkout into ``dest`` without any ``__pycache__`` (so no
    numba cache: a fresh install); returns ``dest``. Run it from ``dest`` (``python -c`` puts
    the working folder first on ``sys.path``) with ``dest`` on ``PYTHONPATH``."""
    root = Path(__file__).resolve().parent.parent
    for name in FRESH_INSTALL:
        shutil.copytree(root / name, dest / name, ignore=shutil.ignore_patterns("__pycache__"))
    return dest


def cold_demo_row() -> DesignRow:
    """`study demo` (its default ``--jobs 2``) in a `fresh_copy` (numba compiling every kernel
    from nothing) beside the same demo run again in that copy (the cache it left), wall [s]."""
    with tempfile.TemporaryDirectory() as tmp:
        copy = fresh_copy(Path(tmp))
        demo = [*_STUDY, "demo", "--out", f"{tmp}/demo"]
        cold = _python_wall(demo, 1, copy)
        warm = _python_wall(demo, 1, copy)
    name = "study demo from a fresh copy (numba compiling from nothing), wall (floor: the demo warm)"
    return DesignRow(name, cold, warm, "s", "< 60 s")


def _study_row(floor_us: float) -> DesignRow:
    """The full writing-task study at --jobs 2 (wall) beside its steps at ``floor_us`` on 2 cores."""
    import pandas as pd

    with tempfile.TemporaryDirectory() as tmp:
        wall = _python_wall([*_STUDY, "run", str(_protocols_dir() / WRITING_PROTOCOL), "--jobs", "2",
                             "--out", f"{tmp}/s"], 1)  # fmt: skip
        steps = float(pd.read_csv(f"{tmp}/s/results.csv")["steps"].sum())
    return DesignRow("writing-task study, --jobs 2, wall (floor: its steps at the physics floor on 2 cores)",
                     wall, steps * floor_us * 1e-6 / 2, "s", "<= 25 s")  # fmt: skip
