"""The runner: builds each trial of a protocol (robot, controller, task, subject), runs it, scores it.

Trials are subjects x conditions x (training + measured repetitions), subject by subject and,
within a subject, condition by condition (counterbalancing belongs to study plans). A trial is
fully determined by the protocol, its condition, its subject, its repetition and the seed: its
generator is seeded from (protocol seed, subject index, condition index, repetition, training),
so a trial gives the same numbers whether it runs alone, in a batch or in another process
(`study.trial_spec.TrialSpec`).

The runner knows no task by name: the task of a trial is the one ``protocol.task`` names in the
task registry (`study.tasks.registry`), declared by its own module, which builds it
(`build_task`) and, for a ``trajectory`` controller, the programmed motion's controller.

Output folder (``--out DIR``):
    results.csv           one row per trial (columns `RESULT_COLUMNS`, then task-specific
                          metrics; documented in the README)
    protocol.toml         the resolved protocol (defaults filled, overrides applied)
    manifest.json         content hashes of protocol and cohort, overrides, versions, seed, git
    subjects.csv          the sampled cohort (one row per subject), when subjects come from one
    trials/<trial_id>.csv the trial's time series (`study.sim.recorder.COLUMNS`)
    trials/<trial_id>.events.csv   its events (t_s, name, detail)
    trials/<trial_id>.mcap         its log in the documented MCAP format (docs/log-format.md)
    trials/<trial_id>.rrd          its Rerun recording (with ``rerun=True``)
Files are written to a temporary name and renamed, so an interrupted run never leaves a
half-written file under a final name, and one trial's failure never stops the others.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import platform
import subprocess
import time
from collections.abc import Callable, Generator, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

import study
from study.control.controller import Controller
from study.control.safety import SafetyLimits, SafetyMonitor
from study.faults import DiskFullError, disk_full_message, is_disk_full
from study.pool import Retrying, WorkerDied, run_in_pool
from study.protocols import ControllerSpec, Protocol, dump_toml
from study.robots import lwr4, smartsix
from study.robots.description import RobotDescription
from study.robots.hardware import HardwareEffects
from study.robots.model import ControlModel
from study.robots.plant import Plant, TorquePlant
from study.run_libraries import TRIAL_POOL_PRELOAD
from study.sim.engine import LoopResult, run_loop
from study.sim.recorder import Recorder
from study.stability.check import ConditionCheck, design_record, design_table, guard, resolve_design
from study.stability.errors import StabilityDesignError
from study.subjects.cohort import load_cohort, sample_cohort, subjects_table
from study.subjects.params import SubjectParams
from study.tasks.registry import build_task as build_task  # re-exported: the task of a trial
from study.trial_spec import TrialSpec as TrialSpec  # re-exported (it lived here)
from study.warmup import pool_warm_up

#: Columns of results.csv, in order (task-specific metrics follow them).
RESULT_COLUMNS = (
    "trial_id", "subject", "condition", "repetition", "training", "status", "reason",
    "time_s", "length_error_m", "path_length_m", "reference_length_m", "undrawn_m", "area_error_m2",
    "centroid_offset_m", "mean_force_n", "max_force_n", "work_j", "oscillation_index",
    "robot", "controller", "seed", "sim_duration_s", "wall_s", "real_time_factor", "steps",
    "max_vibration_index",
)  # fmt: skip


class RunError(RuntimeError):
    """A run cannot start (the output folder would be overwritten, a cohort is missing, ...)."""


def resolve_cohort(protocol: Protocol, cohort: Path | None = None) -> Path | None:
    """The cohort file of a run: ``cohort`` if given (as given), else the protocol's
    ``subjects.cohort``: an absolute path as is; a relative one looked up, in this order and
    whatever the working directory, beside the protocol file, in the folder above it (a project's
    ``protocols/`` beside its ``subjects/``), in this checkout of phri-study, then in the working
    directory. The error names every place tried."""
    if cohort is not None:
        candidates = [Path(cohort)]
    elif protocol.subjects.source == "cohort" and protocol.subjects.cohort:
        given = Path(protocol.subjects.cohort)
        here = protocol.source_path.parent
        roots = (here, here.parent, Path(__file__).resolve().parent.parent, Path.cwd())
        candidates = [given] if given.is_absolute() else list(dict.fromkeys(r / given for r in roots))
    else:
        return None
    for path in candidates:
        if path.is_file():
            return path
    tried = ", ".join(str(p) for p in candidates)
    raise RunError(f"cohort file not found: {protocol.subjects.cohort if cohort is None else cohort} "
                   f"(subjects.cohort of {protocol.source_path}; looked for {tried})")  # fmt: skip


def sample_subjects(protocol: Protocol, cohort: Path | None) -> list[SubjectParams] | None:
    """The run's subjects (None: a scripted operator)."""
    if cohort is None:
        return None
    return sample_cohort(load_cohort(cohort), protocol.subjects.n)


def trials(protocol: Protocol, subjects: list[SubjectParams] | None = None) -> Iterator[TrialSpec]:
    """Subjects x conditions x (training, then measured repetitions).

    A condition taking its damping from the stability design (damping_fraction_of_minimum) gets
    it resolved here for ``subjects`` (`study.stability.check.resolve_design`), so that no trial
    runs with an unresolved damping; refusing a damping below the minimum is `design_guard`'s.
    """
    try:
        protocol = resolve_design(protocol, subjects)
    except StabilityDesignError as exc:
        raise RunError(str(exc)) from None
    people: list[SubjectParams | None] = list(subjects) if subjects else [None]
    n_train = protocol.subjects.training_repetitions
    for si, subject in enumerate(people):
        for ci, condition in enumerate(protocol.conditions):
            for rep in range(n_train):
                yield TrialSpec(protocol, condition, ci, subject, si, rep, True)
            for rep in range(protocol.meta.repetitions):
                yield TrialSpec(protocol, condition, ci, subject, si, rep, False)


# --------------------------------------------------------------------------- building a trial
def _robot(name: str, inertial_set: str) -> tuple[RobotDescription, HardwareEffects, int]:
    """Description (with its inertial set), default hardware effects and physics sub-steps of an arm."""
    if name == "lwr4":
        return lwr4.description(inertial_set=inertial_set), lwr4.default_hardware(), 4
    if name == "smartsix":
        return smartsix.description(), smartsix.default_hardware(), 4
    raise RunError(f"unknown robot {name!r}; known robots: lwr4, smartsix, point")


def _vec3(values: tuple[float, ...]) -> tuple[float, float, float]:
    return (float(values[0]), float(values[1]), float(values[2]))


def _law(c: ControllerSpec) -> object:
    from study.control.laws import ImpedanceLaw, VariableDamping

    return ImpedanceLaw(
        damping_law=c.damping_law,
        damping_ns_per_m=_vec3(c.damping_ns_per_m),
        variable=VariableDamping(c.variable_a_ns_per_m, c.variable_b_s_per_m, c.variable_floor_ns_per_m),
        mass_law=c.mass_law,
        mass_kg=_vec3(c.mass_kg),
        time_constant_s=c.time_constant_s,
    )


def _impedance(
    model: ControlModel, c: ControllerSpec, q0: np.ndarray, dt: float, rng: np.random.Generator
) -> Controller:
    """The impedance controller of a condition (mass_scale_alpha, when set, sets the constant mass)."""
    from dataclasses import replace

    from study.control.impedance import ImpedanceController, ImpedanceParams, desired_mass_from_alpha
    from study.control.joint_limits import JointLimitAvoidance
    from study.control.observer import ObserverParams

    law = _law(c)
    if c.mass_scale_alpha is not None:
        lam = desired_mass_from_alpha(model, q0, c.mass_scale_alpha)
        law = replace(law, mass_kg=(lam, lam, lam))  # type: ignore[type-var]
    params = ImpedanceParams(
        law=law,  # type: ignore[arg-type]
        force_source=c.force_source,
        observer=ObserverParams(c.observer_gain_per_s),
        sensor_noise_n=c.sensor_noise_n,
        null_space=c.null_space,
        null_space_damping_nms_per_rad=c.null_space_damping_nms_per_rad,
        null_space_gain=c.null_space_gain,
        dci_mu=c.dci_mu,
        joint_limits=JointLimitAvoidance(enabled=c.joint_limit_avoidance),
        residual_tare=c.residual_tare,
    )
    return ImpedanceController(model, params, dt, rng)


def build_plant_and_controller(spec: TrialSpec, rng: np.random.Generator) -> tuple[Plant, Controller]:
    """The robot of the protocol, at q0, with the condition's controller."""
    robot = spec.table("robot")
    dt = 1.0 / robot.control_rate_hz
    c = spec.condition.controller
    if robot.name == "point":
        from study.control.ideal import IdealImpedanceController
        from study.robots.point import PointPlant

        point = PointPlant(dt)
        point.reset(np.zeros(3))
        return point, IdealImpedanceController(_law(c), point.mass_kg)  # type: ignore[arg-type]
    desc, hw, default_substeps = _robot(robot.name, robot.inertial_set)
    if spec.hardware_edit is not None:
        hw = spec.hardware_edit(hw)
    if robot.rigid:
        hw = hw.rigid()
    # A rigid torque-driven arm needs no sub-steps (its torque is constant over the period); a
    # position-controlled arm keeps them: its joint loop runs at the physics rate (2 kHz), and at
    # the 500 Hz link rate alone it is unstable in some postures.
    substeps = robot.substeps or (1 if robot.rigid and c.kind == "impedance" else default_substeps)
    flexible = not robot.rigid  # the rigid robot has rigid links too
    q0 = np.deg2rad(np.asarray(robot.q0_deg, dtype=float))
    model_desc = desc.perturbed(rng, hw.inertia_error_rel) if hw.inertia_error_rel > 0 else desc
    model = ControlModel(model_desc)
    plant: Plant
    controller: Controller
    if c.kind == "impedance":
        torque = TorquePlant(desc, hw, dt, substeps, rng, flexible_links=flexible)
        torque.ft_sensor = c.force_source == "sensor"
        plant, controller = torque, _impedance(model, c, q0, dt, rng)
    elif c.kind == "trajectory":  # the robot moves the handle along the task's programmed motion
        from study.robots.position_plant import PositionPlant

        plant = PositionPlant(desc, hw, dt, substeps, rng, flexible_links=flexible)
        controller = _programmed_controller(spec, model, dt)
    else:
        from study.control.admittance import AdmittanceController, AdmittanceParams
        from study.robots.position_plant import PositionPlant

        plant = PositionPlant(desc, hw, dt, substeps, rng, flexible_links=flexible)
        controller = AdmittanceController(
            model,
            AdmittanceParams(mass_kg=_vec3(c.mass_kg), damping_ns_per_m=_vec3(c.damping_ns_per_m)),
            dt,
        )
    plant.reset(q0)
    return plant, controller


def _programmed_controller(spec: TrialSpec, model: ControlModel, dt: float) -> Controller:
    """The controller of a ``trajectory`` condition: the task's own (`TaskKind.controller`)."""
    from study.tasks import registry

    kind = registry.get(spec.protocol.meta.task)
    if kind.controller is None:
        raise RunError(
            f"controller.kind = 'trajectory' moves the robot along a motion the task programs; "
            f"task {kind.name!r} programs none (tasks that do: "
            f"{', '.join(k.name for k in registry.all_kinds() if k.controller is not None)})"
        )
    return kind.controller(spec, model, dt)


def _monitor(spec: TrialSpec, plant: Plant) -> SafetyMonitor:
    s = spec.protocol.safety
    finite = np.isfinite(plant.desc.q_min).all()
    return SafetyMonitor(
        SafetyLimits(
            max_speed_m_s=s.max_speed_m_s,
            max_force_n=s.max_force_n,
            q_min_rad=tuple(plant.desc.q_min) if finite else (),
            q_max_rad=tuple(plant.desc.q_max) if finite else (),
            fallback_enabled=s.vibration_fallback,
            stop_threshold=s.vibration_stop_threshold,
        )
    )


# ---------------------------------------------------------------------------- running a trial
@dataclass
class TrialOutput:
    """A finished trial: its results row, time series and events."""

    row: dict[str, object]
    frame: pd.DataFrame
    events: pd.DataFrame


def run_trial(spec: TrialSpec, log_path: Path | None = None) -> TrialOutput:
    """Run one trial and score it; never raises for a bad trial (status ``failed``).

    With ``log_path``, the trial's MCAP log streams to ``.<name>.<pid>.tmp`` beside it while the
    trial runs (a killed process leaves that prefix, never a file under the final name) and is
    renamed to ``log_path`` once closed with its summary and index.
    """
    row: dict[str, object] = {
        "trial_id": spec.trial_id,
        "subject": spec.subject_id,
        "condition": spec.condition_code or spec.condition.name,  # blinded in planned studies
        "repetition": spec.repetition,
        "training": spec.training,
        "robot": spec.protocol.robot.name,
        "seed": spec.protocol.meta.seed,
    }
    try:
        rng = np.random.default_rng(spec.seed_sequence)
        plant, controller = build_plant_and_controller(spec, rng)
        task = build_task(spec, plant, rng)
    except (ValueError, RuntimeError) as exc:
        row.update(status="failed", reason=f"{type(exc).__name__}: {exc}", controller="")
        return TrialOutput(_complete(row), pd.DataFrame(), pd.DataFrame(columns=["t_s", "name", "detail"]))
    duration = spec.protocol.meta.duration_s
    capacity = int(round(duration / plant.control_dt_s)) + 1
    monitor = _monitor(spec, plant)
    writer = None if log_path is None else _open_log(spec, plant, controller.name, log_path)
    rec: Recorder
    if writer is None:
        rec = Recorder(capacity, plant.n)
    else:
        from study.logs.stream import StreamingRecorder

        rec = StreamingRecorder(
            capacity, plant.n, writer, lambda: task.events, plant.command_kind == "torque",
            rotation=plant.tool_rotation, state=task.log_state,
        )  # fmt: skip
    try:
        res = run_loop(plant, controller, task.source, duration, monitor, rec, task=task)
        task.end(res.t_end_s, res.status, res.reason)  # timeout, limit, ... or a fixed-time "end"
        if writer is not None:
            rec.flush()  # type: ignore[attr-defined]
            writer.close(complete=True, status=res.status, reason=res.reason)
            os.replace(writer.path, log_path)  # type: ignore[arg-type]
    except BaseException as exc:
        if writer is not None:
            writer.close(complete=False, status="failed", reason=f"{type(exc).__name__}: {exc}")
        raise
    frame = rec.frame()
    row.update(_summary(res, controller.name, monitor))
    try:
        row.update(task.metrics(frame))
    except (ValueError, IndexError) as exc:
        row["reason"] = f"{row['reason']}; metrics failed: {exc}".lstrip("; ")
    events = pd.DataFrame([(e.t_s, e.name, e.detail) for e in task.events], columns=["t_s", "name", "detail"])
    return TrialOutput(_complete(row), frame, events)


def _summary(res: LoopResult, controller: str, monitor: SafetyMonitor) -> dict[str, object]:
    return {
        "controller": controller,
        "status": res.status,
        "reason": res.reason,
        "sim_duration_s": res.t_end_s,
        "wall_s": res.wall_s,
        "real_time_factor": res.t_end_s / res.wall_s if res.wall_s > 0 else float("nan"),
        "steps": res.steps,
        "max_vibration_index": float(monitor.peak_vibration_index),
    }


def _complete(row: dict[str, object]) -> dict[str, object]:
    out = {col: row.get(col, float("nan")) for col in RESULT_COLUMNS}
    out.update({k: v for k, v in row.items() if k not in out})
    return out


def _trial_file(base: Path, suffix: str) -> Path:
    """``<trial_id><suffix>``: the id may hold a dot (a generated condition such as ``d67.5`` or
    ``a0.25-d20``), which `Path.with_suffix` would cut ("d67.csv", shared by d67.5 and d67.25)."""
    return base.with_name(base.name + suffix)


def _run_and_save(args: tuple[TrialSpec, str, bool]) -> dict[str, object]:
    """Run one trial and write its files (log, time series, events, recording) under final names.

    An exception in the trial's code gives a ``failed`` row with the reason, and the run goes on.
    A full disk raises `DiskFullError` naming the file (the run must stop). Either way, and on
    an interrupt, the trial leaves no file behind: neither partial ones nor final ones.
    """
    spec, trials_dir, rerun = args
    base = Path(trials_dir) / spec.trial_id
    writing = _trial_file(base, ".mcap")
    try:
        out = run_trial(spec, log_path=writing)
        writing = _trial_file(base, ".csv")
        if spec.protocol.logging.csv:  # the MCAP holds the series; this is an optional export of it
            _atomic_write_text(writing, out.frame.to_csv(index=False, float_format="%.9g"))
        writing = _trial_file(base, ".events.csv")
        _atomic_write_text(writing, out.events.to_csv(index=False, float_format="%.9g"))
        mcap = _trial_file(base, ".mcap")
        if rerun and mcap.exists():
            from study.logs import replay

            writing = _trial_file(base, ".rrd")
            tmp = base.with_name(f".{base.name}.{os.getpid()}.rrd")
            replay(mcap, save=tmp)
            os.replace(tmp, writing)
    except Exception as exc:
        partial = remove_trial_files(base)
        if is_disk_full(exc):
            raise DiskFullError(str(writing), partial) from None
        return failed_row(spec, f"{type(exc).__name__}: {exc}{_where(exc)}")
    except BaseException:  # interrupted: the trial did not happen
        remove_trial_files(base)
        raise
    return out.row


def remove_trial_files(base: Path) -> int:
    """Delete this process's partial files of trial ``base`` and its final ones; returns the bytes
    the partial ones held."""
    partial = 0
    mine = str(os.getpid())
    for f in base.parent.glob(f".{base.name}.*"):
        if mine in f.name.split("."):
            with contextlib.suppress(OSError):
                partial += f.stat().st_size
                f.unlink()
    for suffix in (".mcap", ".csv", ".events.csv", ".rrd"):
        with contextlib.suppress(OSError):
            _trial_file(base, suffix).unlink()
    return partial


def remove_partial_files(trials_dir: Path, trial_ids: list[str]) -> None:
    """Delete the partial files (``.<trial_id>.*``) of these trials, whichever process left them."""
    for trial_id in trial_ids:
        for f in Path(trials_dir).glob(f".{trial_id}.*"):
            with contextlib.suppress(OSError):
                f.unlink()


def _where(exc: BaseException) -> str:
    """`` (at file.py:123)``: the innermost frame of the traceback, for the reason column."""
    tb = exc.__traceback__
    if tb is None:
        return ""
    while tb.tb_next is not None:
        tb = tb.tb_next
    return f" (at {Path(tb.tb_frame.f_code.co_filename).name}:{tb.tb_lineno})"


def failed_row(spec: TrialSpec, reason: str) -> dict[str, object]:
    """The results row of a trial that could not run (its code raised, its worker died)."""
    return _complete(
        {
            "trial_id": spec.trial_id,
            "subject": spec.subject_id,
            "condition": spec.condition_code or spec.condition.name,
            "repetition": spec.repetition,
            "training": spec.training,
            "robot": spec.protocol.robot.name,
            "seed": spec.protocol.meta.seed,
            "status": "failed",
            "reason": reason,
            "controller": "",
        }
    )


def _open_log(spec: TrialSpec, plant: Plant, law: str, path: Path) -> Any:
    """A `TrialLogWriter` streaming to a temporary name beside ``path`` (docs/log-format.md)."""
    from study.logs import TrialLogMetadata, TrialLogWriter

    meta = TrialLogMetadata(
        trial_id=spec.trial_id,
        protocol=spec.protocol.meta.name,
        condition=spec.condition_code or spec.condition.name,
        subject=spec.subject_id,
        seed=spec.protocol.meta.seed,
        robot=spec.table("robot").name,
        control_dt_s=plant.control_dt_s,
        extra={"repetition": str(spec.repetition), "training": str(spec.training).lower()},
    )
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    lg = spec.protocol.logging  # [logging]: the slow topics' rate, message indexes (docs/log-format.md)
    return TrialLogWriter(
        tmp, meta, plant.desc.joint_names, law=law, subject=True, reference=True,
        slow_decimation=lg.slow_decimation, message_indexes=lg.message_indexes,
    )  # fmt: skip


def _atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to a temporary name beside ``path``, then rename; nothing is left on failure."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_text(text)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _git_revision(root: Path | None = None) -> str:
    """The checkout's commit (of the package by default), marked when tracked files differ from it.

    One ``git status --porcelain=v2 --branch`` answers both (its ``# branch.oid`` line is the
    commit ``git rev-parse HEAD`` prints, its other lines the changed tracked files): one process
    instead of two (issue 13)."""
    root = root or Path(__file__).resolve().parent.parent
    try:
        out = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain=v2", "--branch", "--untracked-files=no"],
            capture_output=True, text=True, timeout=5,
        )  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    lines = out.stdout.splitlines()
    oid = next((line.split()[2] for line in lines if line.startswith("# branch.oid ")), "(initial)")
    if out.returncode != 0 or oid == "(initial)":
        return "unknown"
    dirty = any(not line.startswith("#") for line in lines)
    return oid + (" (with uncommitted changes)" if dirty else "")


DESIGN_CSV = "design.csv"
"""The stability check of a run's conditions (damping used, minimum, margin per axis)."""


def design_guard(
    protocol: Protocol, subjects: list[SubjectParams] | None
) -> tuple[Protocol, list[ConditionCheck]]:
    """The protocol with the design's dampings resolved, and the checks (`study.stability.check.
    guard`); a condition below its minimum that is not deliberate is a `RunError` naming it."""
    try:
        return guard(protocol, subjects)
    except StabilityDesignError as exc:
        raise RunError(str(exc)) from None


def manifest(
    protocol: Protocol, overrides: list[str], cohort: Path | None, design: dict[str, object] | None = None
) -> dict[str, object]:
    """Provenance of a run: protocol and cohort hashes, overrides, versions, seed, git revision,
    and the stability design's check of the conditions (``design``, `study.stability.check`)."""
    import mujoco
    import pinocchio

    return {
        "protocol_file": str(protocol.source_path),
        "protocol_sha256": protocol.source_text_sha256,
        "resolved_sha256": hashlib.sha256(dump_toml(protocol.to_dict()).encode()).hexdigest(),
        "cohort_file": str(cohort) if cohort else None,
        "cohort_sha256": _sha256(cohort) if cohort else None,
        "overrides": overrides,
        "seed": protocol.meta.seed,
        "git_revision": _git_revision(),
        "versions": {
            "phri-study": study.__version__,
            "python": platform.python_version(),
            "numpy": np.__version__,
            "mujoco": mujoco.__version__,
            "pinocchio": pinocchio.__version__,
        },
        "created_unix_s": time.time(),
        **({"stability_design": design} if design else {}),
    }


def run_protocol(
    protocol: Protocol,
    out_dir: Path,
    overrides: list[str] | None = None,
    jobs: int = 1,
    progress: Callable[[dict[str, object]], None] | None = None,
    cohort: Path | None = None,
    rerun: bool = False,
) -> pd.DataFrame:
    """Run every trial of ``protocol`` into ``out_dir``; returns the results table.

    With ``jobs > 1`` the trials run in a pool of worker processes that die with this one
    (`study.pool`); a trial whose worker dies is run once more, then recorded ``failed``. If the
    run is interrupted (`study.faults.RunInterrupted`, KeyboardInterrupt) or the disk fills up,
    the workers are stopped, the running trials leave no file behind, the finished trials keep
    their files, and results.csv is not written (it is written by a complete run only).

    Raises:
        RunError: ``out_dir`` already holds a results.csv (nothing is overwritten), the cohort
            file is missing, or the disk is full (the message says which file and how much space
            a trial needs).
    """
    out_dir = Path(out_dir)
    if (out_dir / "results.csv").exists():
        raise RunError(f"{out_dir}/results.csv exists; choose another --out folder (nothing was changed)")
    cohort_path = resolve_cohort(protocol, cohort)
    subjects = sample_subjects(protocol, cohort_path)
    protocol, checks = design_guard(protocol, subjects)
    specs = list(trials(protocol, subjects))
    trials_dir = out_dir / "trials"
    try:
        trials_dir.mkdir(parents=True, exist_ok=True)
        _atomic_write_text(out_dir / "protocol.toml", dump_toml(protocol.to_dict()))
        design = design_record(checks) if checks else None
        _atomic_write_text(
            out_dir / "manifest.json",
            json.dumps(manifest(protocol, overrides or [], cohort_path, design), indent=2),
        )
        if checks:
            design_csv = design_table(checks).to_csv(index=False, float_format="%.9g")
            _atomic_write_text(out_dir / DESIGN_CSV, design_csv)
        if subjects:
            _atomic_write_text(out_dir / "subjects.csv", subjects_table(subjects).to_csv(float_format="%.9g"))
    except OSError as exc:
        if is_disk_full(exc):
            raise RunError(f"no space left on the device to start a run in {out_dir}; nothing ran") from None
        raise
    rows: dict[str, dict[str, object]] = {}
    work = [(s, str(trials_dir), rerun) for s in specs]
    if jobs > 1 and len(specs) > 1:  # the workers share out numba's compiling (study.warmup)
        warm = pool_warm_up(specs)
        done = run_in_pool(_run_and_save, work, jobs, warm=warm, preload=(*TRIAL_POOL_PRELOAD, *warm.preload))
    else:
        done = _inline(work)
    try:
        for (spec, _, _), result in done:
            if isinstance(result, Retrying):  # its worker died: it runs once more
                continue
            row = failed_row(spec, result.reason) if isinstance(result, WorkerDied) else result
            rows[spec.trial_id] = row
            if progress:
                progress(row)
    except DiskFullError as exc:
        finished = list(rows)
        raise RunError(
            disk_full_message(
                exc, trials_dir, finished, len(specs) - len(finished),
                f"the {len(finished)} finished trials keep their files in {trials_dir} "
                "(results.csv is written by a complete run only)",
                "free some space and run again into a new --out folder, or plan a study "
                "(`study plan`), which resumes where it stopped",
            )
        ) from None  # fmt: skip
    finally:
        done.close()  # stops the pool's workers whatever happened
        remove_partial_files(trials_dir, [s.trial_id for s in specs])
    ordered = [rows[s.trial_id] for s in specs]
    extra = sorted({k for r in ordered for k in r} - set(RESULT_COLUMNS))
    table = pd.DataFrame(ordered, columns=[*RESULT_COLUMNS, *extra])
    try:
        _atomic_write_text(out_dir / "results.csv", table.to_csv(index=False, float_format="%.9g"))
    except OSError as exc:
        if is_disk_full(exc):
            raise RunError(
                f"no space left on the device while writing {out_dir}/results.csv: every trial ran and "
                f"keeps its files in {trials_dir}; free some space and run again into a new --out folder"
            ) from None
        raise
    return table


def _inline(
    work: list[tuple[TrialSpec, str, bool]],
) -> Generator[tuple[tuple[TrialSpec, str, bool], dict[str, object]], None, None]:
    """The trials one after another in this process (``--jobs 1``)."""
    for item in work:
        yield item, _run_and_save(item)
