"""The protocol schema: one frozen dataclass per TOML table.

A protocol file is a TOML document whose tables map one to one onto the dataclasses below
(`Protocol` lists them with `table(...)` fields). Each field carries its rules declaratively:

* its type says how a value is read: ``float``, ``int``, ``bool``, ``str``, a `Literal` (the
  allowed strings), ``Vec3`` (three floats; a scalar is broadcast), ``tuple[float, ...]`` (one
  value per robot joint), and ``X | None`` for an optional entry;
* `param` stores the rest in ``field(metadata=...)``: the documentation with units, the numeric
  range (``gt``, ``ge``, ``lt``, ``le``, checked per element for vectors), a per-robot default
  (the name of a `RobotInfo` attribute) and a pattern for strings.

One generic validator (`study.protocols.loader`) walks these rules, so adding a table is adding a
dataclass and one `table(...)` field on `Protocol`. Checks that involve several fields live in a
spec's ``check`` method and raise `FieldError`.

Per-robot tables. ``[robot]`` and ``[controller]`` (`PER_ROBOT_TABLES`) may hold sub-tables named
after a robot, ``[robot.smartsix]``, ``[controller.lwr4]``: their keys apply only when
``robot.name`` is that robot, over the same keys of the table itself. A key that depends on the
robot (the posture, the controller kind, ...) and that the file sets in no table for the robot
takes the robot's default (`ROBOTS`), so ``--set robot.name=...`` switches posture and controller
with the robot. A ``--set`` of a key of the table itself wins over the file's per-robot value.

Units are SI throughout; angles are in degrees only in fields whose name ends in ``_deg``.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any, Final, Literal, get_args, get_origin, get_type_hints

from study.protocols.errors import FieldError
from study.robots.catalog import DEFAULT_INERTIAL_SETS, INERTIAL_SETS
from study.tasks.registry import BUILTIN, declared_tables, kinds
from study.tasks.registry import get as get_task

TASKS: Final[tuple[str, ...]] = tuple(BUILTIN)
"""The built-in tasks a protocol may run (`study.tasks` has one module per task); a protocol
may name any registered task (`study.tasks.registry.kinds`)."""

RobotName = Literal["lwr4", "smartsix", "point"]
ControllerKind = Literal["impedance", "admittance", "trajectory"]
DampingLaw = Literal["constant", "variable"]
MassLaw = Literal["constant", "L1", "L2", "L3", "L4"]
NullSpace = Literal["none", "manipulability", "dci"]
ForceSource = Literal["residual", "sensor", "ideal"]
Vec3 = tuple[float, float, float]
BelowMinimum = Literal["refuse", "deliberate"]
DesignPosture = Literal["P1", "P2", "P3", "P4", "P5"]

PER_ROBOT_TABLES: Final = ("robot", "controller")
"""Tables that may hold per-robot sub-tables, e.g. ``[robot.smartsix]``."""

DAMPING_MINIMUM: Final = "minimum"
"""``damping_ns_per_m = "minimum"``: the damping is the stability design's minimum (fraction 1)."""

def condition_label(x: float) -> str:
    """A number as a fragment of a generated condition's name: 0.25 -> 0.25, 60.0 -> 60."""
    return f"{x:g}"


NONE: Final = "none"
"""The string that clears an optional entry (TOML has no null), in a file or in ``--set``."""

NAME_PATTERN: Final = r"^[A-Za-z0-9_-]+$"
"""Protocol names (they become folder names of runs)."""
CONDITION_NAME_PATTERN: Final = r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$"
"""Condition names: as `NAME_PATTERN`, and dots (the generated ``a0.05-d5``, ``d67.5``; a file
writes such a name as a quoted key, ``[conditions."a0.05-d5"]``; trial files keep the whole id)."""


@dataclass(frozen=True)
class RobotInfo:
    """What the protocol layer knows about a robot: its joint count and its defaults.

    Attributes:
        name: Key of the robot in `ROBOTS` (the value of ``robot.name``).
        joints: Number of joints (length of ``robot.q0_deg``).
        q0_deg: Default initial posture.
        q_min_deg, q_max_deg: Joint limits the posture is checked against (None: not checked).
        control_rate_hz: Default control rate.
        controller: Default controller kind; ``controller_kinds`` are those the robot supports.
        null_space: Default redundancy resolution.
        force_source: Default source of the force estimate fed to the controller.
        inertial_set: Default inertial parameter set (`study.robots.catalog.INERTIAL_SETS`).
    """

    name: str
    joints: int
    q0_deg: tuple[float, ...]
    q_min_deg: tuple[float, ...] | None
    q_max_deg: tuple[float, ...] | None
    control_rate_hz: float
    controller: ControllerKind
    controller_kinds: tuple[ControllerKind, ...]
    null_space: NullSpace
    force_source: ForceSource
    inertial_set: str = "nominal"


_LWR4_LIMITS_DEG = (170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 170.0)
# Smart Six joint ranges in the DH signs of `study.robots.smartsix` (tested against it).
_SMARTSIX_MIN_DEG = (-170.0, -155.0, -170.0, -210.0, -130.0, -360.0)
_SMARTSIX_MAX_DEG = (170.0, 85.0, 80.0, 210.0, 130.0, 360.0)

ROBOTS: Final[dict[str, RobotInfo]] = {
    # KUKA LWR4 (seed 000): torque controlled through FRI at 1 kHz, joint-torque sensors, so the
    # external force comes from a residual observer. q0: elbow bent, pen pointing down, away
    # from the singularities of the straight arm and of the wrist (joint limits: data sheet).
    "lwr4": RobotInfo(
        name="lwr4",
        joints=7,
        q0_deg=(0.0, 30.0, 0.0, -60.0, 0.0, 90.0, 0.0),
        q_min_deg=tuple(-q for q in _LWR4_LIMITS_DEG),
        q_max_deg=_LWR4_LIMITS_DEG,
        control_rate_hz=1000.0,
        controller="impedance",
        controller_kinds=("impedance", "admittance"),
        null_space="dci",
        force_source="residual",
        inertial_set=DEFAULT_INERTIAL_SETS["lwr4"],
    ),
    # Comau Smart Six (seed 001): position controlled by the C4G Open over a 2 ms link, an ATI
    # F/T sensor at the handle, an admittance filter around the joint position loops. q0: arm
    # in front of the base with the wrist pointing down (joint ranges: study.robots.smartsix).
    "smartsix": RobotInfo(
        name="smartsix",
        joints=6,
        q0_deg=(0.0, 0.0, -90.0, 0.0, 90.0, 0.0),
        q_min_deg=_SMARTSIX_MIN_DEG,
        q_max_deg=_SMARTSIX_MAX_DEG,
        control_rate_hz=500.0,
        controller="admittance",
        controller_kinds=("admittance", "trajectory"),
        null_space="none",
        force_source="sensor",
    ),
    # The ideal impedance of Section VI of seed 000: a Cartesian point that obeys
    # lambda(v) a + D(v) v = f exactly (no joints, no hardware), for the 1-DOF study.
    "point": RobotInfo(
        name="point",
        joints=0,
        q0_deg=(),
        q_min_deg=None,
        q_max_deg=None,
        control_rate_hz=1000.0,
        controller="impedance",
        controller_kinds=("impedance",),
        null_space="none",
        force_source="ideal",
    ),
}


@dataclass(frozen=True)
class Param:
    """The rules of one schema field (stored in its ``metadata["param"]``).

    Attributes:
        doc: What the field means, with units.
        gt, ge, lt, le: Numeric bounds (per element for vectors); None = unbounded.
        robot_default: Name of the `RobotInfo` attribute that gives the default.
        pattern: Regular expression a string must match.
        free_length: A ``tuple[float, ...]`` field that is a list of any length >= 1 (not one
            value per joint).
    """

    doc: str
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    robot_default: str | None = None
    pattern: str | None = None
    free_length: bool = False


def param(doc: str, default: Any = dataclasses.MISSING, **rules: Any) -> Any:
    """A dataclass field with its schema rules (see `Param`); no default = required."""
    metadata = {"param": Param(doc, **rules)}
    if default is dataclasses.MISSING:
        return field(metadata=metadata)
    return field(default=default, metadata=metadata)


def table(name: str) -> Any:
    """A `Protocol` field holding the spec read from the TOML table ``[name]``."""
    return field(metadata={"table": name})


Kind = Literal["float", "int", "bool", "str", "vector"]


@dataclass(frozen=True)
class FieldInfo:
    """One schema field as the validator sees it.

    Attributes:
        name: Key in the TOML table (= dataclass attribute).
        kind: How a value is read.
        optional: Whether None (absent, or the string "none") is allowed.
        choices: Allowed strings (from a `Literal` type), else None.
        length: Vector length; None for a per-joint vector.
        default: Default value, or `dataclasses.MISSING` (required or per-robot).
        param: The remaining rules.
    """

    name: str
    kind: Kind
    optional: bool
    choices: tuple[str, ...] | None
    length: int | None
    default: Any
    param: Param


_FIELDS: dict[type, tuple[FieldInfo, ...]] = {}


def fields_of(cls: type) -> tuple[FieldInfo, ...]:
    """The schema fields of a spec dataclass, in declaration order."""
    if cls not in _FIELDS:
        hints = get_type_hints(cls)
        _FIELDS[cls] = tuple(
            _field_info(f, hints[f.name]) for f in dataclasses.fields(cls) if "param" in f.metadata
        )
    return _FIELDS[cls]


def _field_info(f: dataclasses.Field[Any], tp: Any) -> FieldInfo:
    optional = False
    if get_origin(tp) in (typing.Union, types.UnionType) and type(None) in get_args(tp):
        optional = True
        (tp,) = (a for a in get_args(tp) if a is not type(None))
    choices: tuple[str, ...] | None = None
    length: int | None = None
    kind: Kind
    if get_origin(tp) is Literal:
        kind, choices = "str", get_args(tp)
    elif get_origin(tp) is tuple:
        args = get_args(tp)
        kind, length = "vector", (None if args[-1] is Ellipsis else len(args))
    elif tp in (float, int, bool, str):
        kind = tp.__name__
    else:
        raise TypeError(f"schema field {f.name!r} has unsupported type {tp!r}")
    return FieldInfo(f.name, kind, optional, choices, length, f.default, f.metadata["param"])


def spec_to_dict(spec: Any) -> dict[str, Any]:
    """A spec as a TOML-ready table: tuples become lists, None entries are left out."""
    out: dict[str, Any] = {}
    for info in fields_of(type(spec)):
        value = getattr(spec, info.name)
        if value is not None:
            out[info.name] = _plain(value)
    return out


def _plain(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value


@dataclass(frozen=True, kw_only=True)
class ProtocolMeta:
    """The ``[protocol]`` table: what is run, for how long and how often."""

    name: str = param("Short name of the protocol (letters, digits, '_', '-')", pattern=NAME_PATTERN)
    task: str = param("The task the runner executes (a kind of the task registry, study.tasks.registry)")
    description: str = param("Free text for the reader of the run folder", "")
    duration_s: float = param(
        "Duration of one trial [s] (at most an hour: a trial's log is held in memory while it runs)",
        gt=0.0,
        le=3600.0,
    )
    seed: int = param("Seed of the trial's numpy Generator (repetition r uses seed + r)", 0, ge=0)
    repetitions: int = param("Trials per condition", 1, ge=1)

    def check(self) -> None:
        """The task is a registered one (`study.tasks.registry`)."""
        if self.task not in kinds():
            raise FieldError("task", f"= {self.task!r} is not one of: {', '.join(kinds())}")


@dataclass(frozen=True, kw_only=True)
class RobotSpec:
    """The ``[robot]`` table: which arm, where it starts, how fast it is controlled.

    Defaults per robot are in `ROBOTS`; ``[robot.NAME]`` sub-tables set keys for one robot (see
    the module docstring).
    """

    name: RobotName = param("Robot model")
    q0_deg: tuple[float, ...] = param("Initial joint angles [deg], one per joint", robot_default="q0_deg")
    rigid: bool = param("True: ideal rigid robot (rigid joints and links), all hardware effects off", False)
    control_rate_hz: float = param("Control rate [Hz]", robot_default="control_rate_hz", gt=0.0)
    substeps: int | None = param(
        "Physics sub-steps per control period (None: the robot's default)", None, ge=1
    )
    inertial_set: str = param(
        "Inertial parameters of the arm (docs/robots.md): lwr4 gaz2014 (Gaz et al. 2014) or "
        "ficuciello2015 (fitted to the apparent inertia seed 000 prints); smartsix nominal",
        robot_default="inertial_set",
    )

    def check(self) -> None:
        """The initial posture lies within the robot's joint limits; the arm has the inertial set."""
        check_posture(self.name, self.q0_deg)
        allowed = INERTIAL_SETS.get(self.name, ("nominal",))
        if self.inertial_set not in allowed:
            raise FieldError(
                "inertial_set",
                f"= {self.inertial_set!r} is not one of: {', '.join(allowed)} (the inertial sets of "
                f"robot {self.name!r})",
            )


def check_posture(robot: str, q0_deg: tuple[float, ...]) -> None:
    """Raise `FieldError` on ``q0_deg`` if a joint lies outside the limits of ``robot``."""
    info = ROBOTS[robot]
    if info.q_min_deg is None or info.q_max_deg is None:
        return
    for i, (q, lo, hi) in enumerate(zip(q0_deg, info.q_min_deg, info.q_max_deg, strict=True)):
        if not lo <= q <= hi:
            raise FieldError(
                "q0_deg", f"has joint {i + 1} = {q:g} deg outside the {robot} limits [{lo:g}, {hi:g}] deg"
            )


def check_controller_kind(robot: str, kind: str) -> None:
    """Raise `FieldError` on ``kind`` if ``robot`` does not support that controller."""
    allowed = ROBOTS[robot].controller_kinds
    if kind not in allowed:
        raise FieldError(
            "kind",
            f"= {kind!r} is not one of: {', '.join(allowed)} (the controllers robot {robot!r} supports)",
        )


@dataclass(frozen=True, kw_only=True)
class ControllerSpec:
    """The ``[controller]`` table (and, key by key, each ``[conditions.NAME]`` table).

    Desired mass: ``mass_kg`` per axis, unless ``mass_scale_alpha`` is given, in which case it
    wins and the mass is alpha times the largest eigenvalue of the apparent inertia Lambda(q0)
    on all axes (Section V of seed 000). ``mass_law`` L1/L2 are the constant masses 1.1 kg and
    5.6 kg of Section VI; L3 keeps ``time_constant_s`` constant (mass = D T; None: the
    largest T of the L4 curve on [5, 60] N s/m, `study.control.laws.l3_time_constant_s`); L4
    uses the arctan law of Section VI.

    Damping: ``damping_ns_per_m`` per axis for the constant law; the variable law is eq. (20) of
    seed 000, D(v) = max(a exp(-b |v|), floor) per axis. ``damping_fraction_of_minimum`` takes
    the damping from the stability design of 001 instead (`study.stability.check`: the Smart Six
    under admittance control); ``below_minimum`` says whether a damping below that minimum is
    refused by ``study plan``/``study run`` or run deliberately (and flagged).
    """

    kind: ControllerKind = param(
        "Impedance (torque) or admittance (position) control", robot_default="controller"
    )
    mass_kg: Vec3 = param("Desired Cartesian mass per axis [kg]", (1.1, 1.1, 1.1), gt=0.0)
    mass_scale_alpha: float | None = param(
        "Mass = alpha * max eigenvalue of Lambda(q0) (wins over mass_kg)", None, gt=0.0, le=1.0
    )
    damping_ns_per_m: Vec3 = param("Desired Cartesian damping per axis [N s/m]", (20.0, 20.0, 20.0), gt=0.0)
    damping_fraction_of_minimum: float | None = param(
        "Damping = this fraction of the stability design's minimum per axis (001 Section 4; wins "
        "over damping_ns_per_m; resolved at plan/run time from cohort, posture, mass, robot)",
        None,
        gt=0.0,
    )
    below_minimum: BelowMinimum = param(
        "A damping below the design minimum is refused, or run as a deliberate test (flagged)", "refuse"
    )
    design_posture: DesignPosture | None = param(
        "001 Table 2 posture the design minimum is taken at (none: the posture robot.q0_deg is)", None
    )
    damping_law: DampingLaw = param("Constant damping, or variable per eq. (20) of 000", "constant")
    variable_a_ns_per_m: float = param("a of eq. (20) [N s/m]", 60.0, gt=0.0)
    variable_b_s_per_m: float = param("b of eq. (20) [s/m]", 4.0, ge=0.0)
    variable_floor_ns_per_m: float = param("Lower saturation of eq. (20) [N s/m]", 5.0, gt=0.0)
    mass_law: MassLaw = param("Mass law of Section VI of 000 (constant: use mass_kg)", "constant")
    time_constant_s: float | None = param(
        "T = mass / damping kept by law L3 [s] (None: the laws module's default)", None, gt=0.0
    )
    null_space: NullSpace = param("Redundancy resolution", robot_default="null_space")
    null_space_damping_nms_per_rad: float = param("Joint damping in the null space [N m s/rad]", 2.0, ge=0.0)
    null_space_gain: float = param("Gain of the null-space gradient step", 1.0, ge=0.0)
    dci_mu: float = param("Parameter mu of the DCI task function (> 1)", 10.0, gt=1.0)
    joint_limit_avoidance: bool = param(
        "Add a joint-limit term (active within 15 deg of a limit) to the null-space task", True
    )
    force_source: ForceSource = param(
        "Where the controller's force estimate comes from", robot_default="force_source"
    )
    observer_gain_per_s: float = param("Gain of the residual observer [1/s]", 100.0, gt=0.0)
    residual_tare: bool = param(
        "Tare the residual at the trial's untouched start (its value there is the control model's "
        "gravity error, which eq. (8) would report as a force)",
        True,
    )
    sensor_noise_n: float = param("Standard deviation of the F/T sensor noise [N]", 0.0, ge=0.0)

    def check(self) -> None:
        """The floor of eq. (20) lies below its peak; sensor noise only where a sensor is read."""
        if self.variable_floor_ns_per_m > self.variable_a_ns_per_m:
            raise FieldError(
                "variable_floor_ns_per_m",
                f"= {self.variable_floor_ns_per_m:g} must be <= variable_a_ns_per_m "
                f"= {self.variable_a_ns_per_m:g}",
            )
        if self.sensor_noise_n > 0.0 and (self.kind != "impedance" or self.force_source != "sensor"):
            raise FieldError(
                "sensor_noise_n",
                f"= {self.sensor_noise_n:g} would be ignored: the F/T sensor noise is modelled only for "
                "kind = 'impedance' with force_source = 'sensor' (here kind = "
                f"{self.kind!r}, force_source = {self.force_source!r}); allowed here: 0",
            )


@dataclass(frozen=True, kw_only=True)
class ForceSpec:
    """The ``[force]`` table: a constant force on the tool from ``start_s`` on (base frame)."""

    newton: Vec3 = param("Force applied to the tool, base frame [N]", (0.0, 0.0, 0.0))
    start_s: float = param("Time the force is switched on [s]", 0.2, ge=0.0)

    def check(self) -> None:
        """No cross-field rules."""


@dataclass(frozen=True, kw_only=True)
class SafetySpec:
    """The ``[safety]`` table: thresholds of the safety monitor (`study.control.safety`)."""

    max_speed_m_s: float = param("Tool speed that stops the trial [m/s]", 1.5, gt=0.0)
    max_force_n: float = param("External force norm that stops the trial [N]", 150.0, gt=0.0)
    vibration_fallback: bool = param("Raise the damping when the vibration index is high", False)
    vibration_stop_threshold: float = param("Vibration index that stops the trial", 8.0, gt=0.0)

    def check(self) -> None:
        """No cross-field rules."""


@dataclass(frozen=True, kw_only=True)
class LoggingSpec:
    """The ``[logging]`` table: what each trial's MCAP log holds (docs/log-format.md)."""

    slow_decimation: int = param(
        "The slow topics (/joint_states, /tool/wrench/estimated, /subject/state) on one logged step "
        "in N; the others, which the metrics read, on every step",
        50,
        ge=1,
    )
    message_indexes: bool = param(
        "Write MCAP message indexes (16 bytes per message; rosbags' rosbag2 reader needs them)", True
    )
    csv: bool = param("Also write trials/<id>.csv, the runner's time series (the MCAP holds it)", False)

    def check(self) -> None:
        """No cross-field rules."""


SubjectSource = Literal["scripted", "cohort"]
HandMode = Literal["grip", "payload"]
TimeLaw = Literal["min_jerk", "raised_cosine", "half_cosine"]
GuidancePath = Literal["P1-P3-P5", "P2-P3-P4", "circle"]


@dataclass(frozen=True, kw_only=True)
class SubjectsSpec:
    """The ``[subjects]`` table: who guides the robot.

    ``scripted``: the task's scripted operator (a force step, the spring-intent operator of
    000 Section VI, a programmed hand). ``cohort``: ``n`` synthetic subjects sampled from a cohort
    file (`study.subjects`); the path is relative to the protocol file's folder, then to the
    working directory. ``training_repetitions`` trials per condition come first, flagged
    ``training`` and excluded from the analysis (000 Section VII-B).
    """

    source: SubjectSource = param("scripted operator or a sampled cohort", "scripted")
    cohort: str | None = param("Cohort file (TOML) when source = cohort", None)
    n: int = param("Number of subjects sampled from the cohort", 1, ge=1)
    hand: HandMode = param("grip: hand mass on a grip spring; payload: hand mass on the tool", "grip")
    time_law: TimeLaw = param("Time law of the hand target between via points", "min_jerk")
    training_repetitions: int = param("Training trials per condition before the measured ones", 0, ge=0)
    break_s: float = param("Rest between condition blocks of a session (study schedules) [s]", 0.0, ge=0.0)

    def check(self) -> None:
        """A cohort source names its file."""
        if self.source == "cohort" and not self.cohort:
            raise FieldError("cohort", "is required when subjects.source = 'cohort'")


@dataclass(frozen=True, kw_only=True)
class WritingSpec:
    """The ``[writing]`` table: the writing task of 000 Section VII on a horizontal table.

    The path (``default``: `study.tasks.path.writing_path`, or a program of pieces such as
    ``"line 0.2; corner 90; arc 0.05 90; line 0.1"``) is placed with its origin at
    ``origin_offset_m`` from the pen tip's initial position; its z component is the height of
    the paper relative to the initial pen tip (negative: below).
    """

    path: str = param('"default" or a program of pieces: line L; arc R SWEEP_DEG; corner TURN_DEG', "default")
    scale: float = param("Scale of the path's lengths", 1.0, gt=0.0)
    heading_deg: float = param("Initial direction of the path on the table [deg from +x]", 0.0)
    origin_offset_m: Vec3 = param(
        "Path origin relative to the initial pen tip (z: paper height) [m]", (-0.10, -0.075, -0.002)
    )
    press_force_n: float = param("Downward force a subject keeps on the pen [N]", 2.0, ge=0.0)
    pen_down_tol_m: float = param("Pen counts as down within this height of the paper [m]", 0.0005, ge=0.0)
    completion_tol_m: float = param("Pen within this of the figure's end completes it [m]", 0.002, gt=0.0)
    friction: float = param("Coulomb friction of the marker on the paper", 0.2, ge=0.0)

    def check(self) -> None:
        """The path program parses. ``"default"`` (the writing figure, `parse_program`'s first
        case) is not parsed: every protocol checks its [writing] table, and a protocol of another
        task (whose table is the default) then imports no path geometry (issue 13)."""
        if self.path.strip() == "default":
            return
        from study.tasks.program import parse_program

        try:
            parse_program(self.path)
        except ValueError as e:
            raise FieldError("path", f"= {self.path!r}: {e}") from None


@dataclass(frozen=True, kw_only=True)
class OneDofSpec:
    """The ``[one_dof]`` table: the 1-DOF study of 000 Section VI (f = k (x_d - x))."""

    displacement_m: float = param("Total displacement of the reference x_d [m]", 0.2, gt=0.0)
    motion_time_s: float = param("Duration of the reference's time law [s]", 4.0, gt=0.0)
    stiffness_n_per_m: float = param("Arm stiffness k of the operator [N/m]", 200.0, gt=0.0)
    time_law: TimeLaw = param(
        "Time law of the reference x_d (half_cosine: x_d = L (1 - cos(pi t / T)) / 2)", "half_cosine"
    )

    def check(self) -> None:
        """No cross-field rules."""


@dataclass(frozen=True, kw_only=True)
class GuidanceSpec:
    """The ``[guidance]`` table: hands-on guidance of 001 Section 5.3 (Table 2 positions)."""

    path: GuidancePath = param("Linear path through Table 2 positions, or the circle", "P1-P3-P5")
    cycles: int = param("Back-and-forth repetitions (circle: laps)", 2, ge=1)
    circle_radius_m: float = param("Radius of the circular path around P3 [m]", 0.10, gt=0.0)

    def check(self) -> None:
        """No cross-field rules."""


@dataclass(frozen=True, kw_only=True)
class IdentificationSpec:
    """The ``[identification]`` table: the perturbation protocol of 001 Section 5.1.1."""

    speed_m_s: float = param("Speed of the first ramp of the trapezoid [m/s]", 0.14, gt=0.0)
    rise_s: float = param("Duration of the first ramp [s]", 0.05, gt=0.0)
    hold_s: float = param("Hold between the ramps [s]", 0.2, ge=0.0)
    return_speed_m_s: float = param("Speed of the return ramp [m/s]", 0.07, gt=0.0)
    return_s: float = param("Duration of the return ramp [s]", 0.1, gt=0.0)
    cycles: int = param("Cycles per test (a trapezoid in x then one in y)", 5, ge=1)
    break_s: float = param("Break between cycles [s]", 10.0, ge=0.0)
    gap_s: float = param("Pause between the x and the y trapezoid of a cycle [s]", 1.0, ge=0.0)
    speed_limit_m_s: float = param("Cartesian speed that triggers the emergency stop [m/s]", 0.25, gt=0.0)
    sigma: float = param("Co-contraction index the subject holds (0 relaxed, 1 maximal)", 0.0, ge=0.0, le=1.0)
    estimator: Literal["seed", "series"] = param(
        "seed: M-D-K least squares of 001 5.1.2 (200 ms); series: arm behind a grip, output error", "seed"
    )
    series_window_s: float = param("Window of the series fit after each onset [s]", 0.5, gt=0.0, le=1.0)

    def check(self) -> None:
        """No cross-field rules."""


@dataclass(frozen=True, kw_only=True)
class ProbeSpec:
    """The ``[stability_probe]`` table: the experiment of 000 Section V over a grid of (alpha, D).

    Each (alpha, D) pair becomes a condition named ``a<alpha>-d<D>``; the subject shakes the tool
    near q0 with a co-contraction that sweeps the arm stiffness between its extremes.
    """

    alphas: tuple[float, ...] = param(
        "Inertia scale factors alpha", (0.05, 0.1, 0.25, 0.5, 1.0), gt=0.0, le=1.0, free_length=True
    )
    dampings_ns_per_m: tuple[float, ...] = param(
        "Dampings D [N s/m]", (5.0, 20.0, 40.0, 60.0), gt=0.0, free_length=True
    )
    shake_amplitude_m: float = param("Amplitude of the shaking hand motion [m]", 0.02, gt=0.0)
    shake_frequency_hz: float = param("Frequency of the shaking [Hz]", 2.0, gt=0.0)
    cocontraction_period_s: float = param("Period of the co-contraction sweep 0 -> 1 -> 0 [s]", 2.0, gt=0.0)
    shake_axis: Literal["x", "y", "z"] = param("Base-frame axis the hand shakes along (000: z)", "z")

    def check(self) -> None:
        """No cross-field rules."""


@dataclass(frozen=True, kw_only=True)
class DisturbanceSpec:
    """The ``[disturbance]`` table: 001 Section 5.4, sinusoidal hand motion plus a force pulse.

    One condition per fraction of ``reference_damping_ns_per_m`` (named ``d<percent>``), or, with
    no reference, per fraction of the design minimum (``damping_fraction_of_minimum``).
    """

    reference_damping_ns_per_m: float | None = param(
        "Reference damping the fractions multiply [N s/m] (none: the stability design's minimum)",
        None,
        gt=0.0,
    )
    fractions: tuple[float, ...] = param(
        "Dampings as fractions of the reference", (1.0, 0.75, 0.70, 0.675), gt=0.0, free_length=True
    )
    force_n: float = param("Disturbance force [N]", 30.0, ge=0.0)
    start_s: float = param("Disturbance onset [s]", 3.0, ge=0.0)
    pulse_s: float = param("Disturbance duration [s]", 0.1, gt=0.0)
    amplitude_m: float = param("Amplitude of the sinusoidal hand motion [m]", 0.10, gt=0.0)
    frequency_hz: float = param("Frequency of the hand motion [Hz]", 0.25, gt=0.0)

    def check(self) -> None:
        """No cross-field rules."""


@dataclass(frozen=True)
class Condition:
    """One experimental condition: a name, the controller it runs, and any other tables it changes.

    Attributes:
        name: Condition name (letters, digits, '_', '-').
        controller: The condition's controller (``[controller]`` with its keys overridden).
        tables: (TOML table name, spec) for each of `CONDITION_TABLES` the condition overrides
            with a ``[conditions.NAME.TABLE]`` sub-table (e.g. a posture, a co-contraction level).
    """

    name: str
    controller: ControllerSpec
    tables: tuple[tuple[str, Any], ...] = ()

    def table(self, name: str, default: Any) -> Any:
        """The condition's spec of table ``name``, or ``default`` (the protocol's) if unchanged."""
        return dict(self.tables).get(name, default)


CONDITION_TABLES: Final = (
    "robot",
    "force",
    "writing",
    "one_dof",
    "guidance",
    "identification",
    "stability_probe",
    "disturbance",
)
"""Tables a condition may override with a ``[conditions.NAME.TABLE]`` sub-table."""


@dataclass(frozen=True, kw_only=True)
class Protocol:
    """A loaded, validated protocol.

    Attributes:
        meta, robot, controller, force, safety, subjects: The tables of the file, defaults
            filled. writing, one_dof, guidance, identification, stability_probe, disturbance:
            the parameters of each task (only the one ``meta.task`` names is used).
        conditions: The conditions in file order (``[conditions.NAME]`` tables, each the base
            ``controller`` with its keys overridden), or one condition named "default".
        source_path: The file it was read from.
        source_text_sha256: SHA-256 of the file's bytes (before overrides).
        task_tables: (TOML name, spec) of each table a task registered at run time declares
            (`TaskKind.table`, `TaskKind.spec_type`; `task_tables_declared`), defaults filled:
            a task's own table needs no field here.
    """

    meta: ProtocolMeta = table("protocol")
    robot: RobotSpec = table("robot")
    controller: ControllerSpec = table("controller")
    force: ForceSpec = table("force")
    safety: SafetySpec = table("safety")
    logging: LoggingSpec = table("logging")
    subjects: SubjectsSpec = table("subjects")
    writing: WritingSpec = table("writing")
    one_dof: OneDofSpec = table("one_dof")
    guidance: GuidanceSpec = table("guidance")
    identification: IdentificationSpec = table("identification")
    stability_probe: ProbeSpec = table("stability_probe")
    disturbance: DisturbanceSpec = table("disturbance")
    conditions: tuple[Condition, ...]
    source_path: Path
    source_text_sha256: str
    task_tables: tuple[tuple[str, Any], ...] = ()

    def condition(self, name: str) -> Condition:
        """The condition called ``name``."""
        for c in self.conditions:
            if c.name == name:
                return c
        names = ", ".join(c.name for c in self.conditions)
        raise KeyError(f"no condition {name!r}; conditions: {names}")

    def check(self) -> None:
        """Rules across tables: the task's own rule (its declaration's ``check``, e.g.
        force-step's force starts within the trial); the robot runs the controller."""
        rule = get_task(self.meta.task).check
        if rule is not None:
            rule(self)
        name = self.robot.name
        named = [("controller", self.controller)]
        named += [(f"conditions.{c.name}", c.controller) for c in self.conditions]
        for prefix, spec in named:
            try:
                check_controller_kind(name, spec.kind)
            except FieldError as e:
                hint = (
                    f"; set it for this robot in [controller.{name}], or leave it out to use "
                    f"{ROBOTS[name].controller!r}"
                    if prefix == "controller"
                    else ""
                )
                raise FieldError(f"{prefix}.kind", e.message + hint) from None

    def to_dict(self) -> dict[str, Any]:
        """The resolved document: defaults filled and overrides applied.

        Loading it again (``dump_toml`` then `load_protocol`) gives the same protocol. Each
        ``conditions.NAME`` table lists only the keys where the condition differs from
        ``controller``; an optional entry a condition clears is written as "none".
        """
        out = {name: spec_to_dict(getattr(self, attr)) for name, attr, _ in tables()}
        out.update((name, spec_to_dict(spec)) for name, spec in self.task_tables)
        conditions: dict[str, Any] = {}
        for c in self.conditions:
            diff = _diff(c.controller, self.controller)
            for name, spec in c.tables:
                sub = _diff(spec, self.base_spec(name))
                if sub:
                    diff[name] = sub
            conditions[c.name] = diff
        out["conditions"] = conditions
        return out

    def spec(self, condition: Condition, name: str) -> Any:
        """Table ``name`` (TOML name) as condition ``condition`` sees it."""
        return condition.table(name, self.base_spec(name))

    def base_spec(self, name: str) -> Any:
        """Table ``name`` (TOML name) as the protocol sets it, before any condition's override:
        a schema table or a table a registered task declares (`task_tables`)."""
        attrs = {n: attr for n, attr, _ in tables()}
        if name in attrs:
            return getattr(self, attrs[name])
        declared = dict(self.task_tables)
        if name in declared:
            return declared[name]
        raise KeyError(f"protocol {self.meta.name!r} has no table [{name}]")


def _diff(spec: Any, base: Any) -> dict[str, Any]:
    """The fields of ``spec`` that differ from ``base``, TOML-ready ("none" for a cleared entry)."""
    out: dict[str, Any] = {}
    for info in fields_of(type(spec)):
        value = getattr(spec, info.name)
        if value != getattr(base, info.name):
            out[info.name] = NONE if value is None else _plain(value)
    return out


def task_tables_declared() -> tuple[tuple[str, type], ...]:
    """(TOML name, spec class) of the tables the kinds registered at run time declare that
    are not tables of `Protocol` (`study.tasks.registry.declared_tables`): the loader reads,
    validates and fills them like the schema's, and a condition may override them."""
    fixed = {name for name, _, _ in tables()}
    return tuple((name, cls) for name, cls in declared_tables() if name not in fixed)


@cache
def tables() -> tuple[tuple[str, str, type], ...]:
    """The tables of a protocol file as (TOML name, `Protocol` attribute, spec class)."""
    hints = get_type_hints(Protocol)
    return tuple(
        (f.metadata["table"], f.name, hints[f.name])
        for f in dataclasses.fields(Protocol)
        if "table" in f.metadata
    )
