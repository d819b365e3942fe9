"""Load a protocol TOML file into frozen dataclasses, with ``--set KEY=VALUE`` overrides.

`load_protocol` reads the file, applies the overrides, validates every entry against the schema
(`study.protocols.schema`) and returns a `Protocol`; any problem raises `ProtocolError` naming the
file, the dotted key, the bad value and what is allowed. `dump_toml` writes a resolved document
(`Protocol.to_dict`) back as TOML for the run folder.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import math
import re
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from study.protocols.errors import FieldError, ProtocolError
from study.protocols.schema import (
    CONDITION_NAME_PATTERN,
    CONDITION_TABLES,
    DAMPING_MINIMUM,
    NONE,
    PER_ROBOT_TABLES,
    ROBOTS,
    Condition,
    ControllerSpec,
    FieldInfo,
    Protocol,
    RobotInfo,
    RobotSpec,
    check_controller_kind,
    check_posture,
    fields_of,
    tables,
    task_tables_declared,
)
from study.tasks.registry import get as get_task

_CONDITIONS = "conditions"


class _BadValueError(Exception):
    """A value that does not fit its field; carries the message tail ("is not ...")."""


def load_protocol(path: Path | str, overrides: Sequence[str] = ()) -> Protocol:
    """Read, override and validate a protocol file.

    Args:
        path: The protocol TOML file.
        overrides: ``"dotted.key=value"`` strings (the CLI's ``--set``), applied in order; the
            value is read according to the field's type (see `parse_value`).

    Returns:
        The validated protocol, defaults filled.

    Raises:
        ProtocolError: Missing or malformed file, unknown table or key, bad value.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise ProtocolError(f"protocol file not found: {path}", path=path) from None
    except OSError as e:
        raise ProtocolError(f"cannot read protocol file {path}: {e.strerror}", path=path) from None
    try:
        doc = tomllib.loads(data.decode("utf-8"))
    except UnicodeDecodeError as e:
        raise ProtocolError(f"{path}: not UTF-8 text ({e.reason})", path=path) from None
    except tomllib.TOMLDecodeError as e:
        raise ProtocolError(f"{path}: invalid TOML: {e}", path=path) from None
    loader = _Loader(path)
    doc = loader.apply_overrides(doc, overrides)
    return loader.build(doc, hashlib.sha256(data).hexdigest())


def describe(info: FieldInfo, robot: RobotInfo | None = None) -> str:
    """What a field accepts, in words (used in error messages)."""
    p = info.param
    if info.kind == "bool":
        text = "true or false"
    elif info.kind == "str" and info.choices is not None:
        text = "one of: " + ", ".join(info.choices)
    elif info.kind == "str":
        text = f"a string matching {p.pattern}" if p.pattern else "a string"
    elif info.kind == "vector" and info.param.free_length:
        text = "a list of one or more numbers"
        bounds = _bounds(info)
        text += f", each {bounds}" if bounds else ""
    elif info.kind == "vector":
        if info.length is None:
            unit = " in degrees" if info.name.endswith("_deg") else ""
            text = f"one number{unit} per joint"
            if robot is not None:
                text = f"{robot.joints} numbers{unit}, one per joint of {robot.name}"
        else:
            text = f"{info.length} numbers (or one, used for all {info.length})"
        bounds = _bounds(info)
        text += f", each {bounds}" if bounds else ""
    else:
        noun = "an integer" if info.kind == "int" else "a number"
        bounds = _bounds(info)
        text = f"{noun} {bounds}" if bounds else noun
    return text + ', or "none"' if info.optional else text


def _bounds(info: FieldInfo) -> str:
    p = info.param
    low = (f"({p.gt:g}", f"> {p.gt:g}") if p.gt is not None else None
    low = low or ((f"[{p.ge:g}", f">= {p.ge:g}") if p.ge is not None else None)
    high = (f"{p.lt:g})", f"< {p.lt:g}") if p.lt is not None else None
    high = high or ((f"{p.le:g}]", f"<= {p.le:g}") if p.le is not None else None)
    if low and high:
        return f"in {low[0]}, {high[0]}"
    return (low or high or ("", ""))[1]


def _in_bounds(info: FieldInfo, x: float) -> bool:
    p = info.param
    return not (
        (p.gt is not None and x <= p.gt)
        or (p.ge is not None and x < p.ge)
        or (p.lt is not None and x >= p.lt)
        or (p.le is not None and x > p.le)
    )


def coerce(info: FieldInfo, value: Any, robot: RobotInfo | None = None) -> Any:
    """Check a TOML value against its field and convert it (ints to floats, lists to tuples).

    Raises:
        _BadValueError: With the message tail, e.g. "is not one of: none, manipulability, dci".
    """
    bad = _BadValueError(f"is not {describe(info, robot)}")
    if info.optional and value == NONE:
        return None
    if info.kind == "bool":
        if not isinstance(value, bool):
            raise bad
        return value
    if info.kind == "str":
        if not isinstance(value, str) or (info.choices is not None and value not in info.choices):
            raise bad
        if info.param.pattern and not re.match(info.param.pattern, value):
            raise bad
        return value
    if info.kind == "int":
        if isinstance(value, bool) or not isinstance(value, int) or not _in_bounds(info, value):
            raise bad
        return value
    if info.kind == "float":
        return _number(info, value, bad)
    return _vector(info, value, robot, bad)


def _number(info: FieldInfo, value: Any, bad: _BadValueError) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise bad
    x = float(value)
    if not math.isfinite(x) or not _in_bounds(info, x):
        raise bad
    return x


def _vector(info: FieldInfo, value: Any, robot: RobotInfo | None, bad: _BadValueError) -> tuple[float, ...]:
    n = info.length if info.length is not None else (robot.joints if robot else None)
    if info.param.free_length:
        n = None
        if isinstance(value, int | float) and not isinstance(value, bool):
            value = [value]
        if isinstance(value, list) and not value:
            raise bad
    if info.length is not None and not isinstance(value, list):
        value = [value] * info.length  # a scalar for a fixed-length vector is broadcast
    if not isinstance(value, list):
        raise bad
    if n is not None and len(value) != n:
        raise _BadValueError(f"{bad} (got {len(value)} values)")
    out = []
    for i, x in enumerate(value):
        try:
            out.append(_number(info, x, bad))
        except _BadValueError:
            raise _BadValueError(f"{bad} (element {i + 1} = {x!r})") from None
    return tuple(out)


def parse_value(info: FieldInfo, text: str) -> Any:
    """Read a ``--set`` value by the field's type, giving what TOML would have given.

    Floats and ints as Python reads them, bools as "true"/"false", strings as they are (quotes
    optional), vectors as "fx,fy,fz" or "[fx,fy,fz]" (a single number for a 3-vector is
    broadcast), and "none" for an optional entry.

    Raises:
        _BadValueError: The text cannot be read as the field's type.
    """
    text = text.strip()
    if info.optional and text.lower() == NONE:
        return NONE
    if info.name == "damping_ns_per_m" and text.strip("'\"") == DAMPING_MINIMUM:
        return DAMPING_MINIMUM  # the stability design's minimum (see `design_damping`)
    bad = _BadValueError(f"is not {describe(info)}")
    try:
        if info.kind == "float":
            return float(text)
        if info.kind == "int":
            return int(text)
        if info.kind == "vector":
            return _parse_vector(info, text)
    except ValueError:
        raise bad from None
    if info.kind == "bool":
        if text.lower() not in ("true", "false"):
            raise bad
        return text.lower() == "true"
    if len(text) >= 2 and text[0] == text[-1] and text[0] in "'\"":
        text = text[1:-1]
    return text


def _parse_vector(info: FieldInfo, text: str) -> float | list[float]:
    bracketed = text[:1] + text[-1:] in ("[]", "()")
    items = text[1:-1].split(",") if bracketed else text.split(",")
    values = [float(item) for item in items]  # "" raises ValueError
    if len(values) == 1 and info.length is not None and not bracketed:
        return values[0]
    return values


def _show(value: Any) -> str:
    return repr(list(value) if isinstance(value, tuple) else value)


class _Loader:
    """Validation of one file: knows the path and which keys came from ``--set``."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.overridden: set[str] = set()

    def error(self, key: str, message: str) -> ProtocolError:
        return ProtocolError(f"{self.path}: {message}", path=self.path, key=key)

    def bad_value(self, key: str, value: Any, tail: str) -> ProtocolError:
        return self.error(key, f"{key} = {_show(value)}{self._origin(key)} {tail}")

    def _origin(self, key: str) -> str:
        return " (from --set)" if key in self.overridden else ""

    def apply_overrides(self, doc: dict[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
        """The document with each ``dotted.key=value`` set (the file's dict is not modified)."""
        declared = doc.get(_CONDITIONS)
        named = list(declared) if isinstance(declared, dict) else []
        doc = copy.deepcopy(doc)
        for item in overrides:
            key, sep, text = item.partition("=")
            key = key.strip()
            if not sep or not key:
                raise self.error(key, f"--set {item!r} is not KEY=VALUE (e.g. controller.dci_mu=5)")
            parts = key.split(".")
            if len(parts) == 1:  # a bare key names a [protocol] field: --set duration_s=3
                parts = ["protocol", key]
                key = f"protocol.{key}"
            info = self._resolve(key, parts)
            if parts[0] == _CONDITIONS and named and parts[1] not in named:
                raise self.error(
                    key,
                    f"--set {key}: the file has no condition {parts[1]!r}; its conditions: "
                    f"{', '.join(named)} (a --set creates conditions only in a file that declares none)",
                )
            try:
                value = parse_value(info, text)
            except _BadValueError as e:
                raise self.error(key, f"{key} = {text.strip()!r} (from --set) {e}") from None
            self.overridden.add(key)
            self._set(doc, parts, value)
        return doc

    def _resolve(self, key: str, parts: list[str]) -> FieldInfo:
        names = _table_classes()
        if parts[0] not in names and parts[0] != _CONDITIONS:
            valid = ", ".join([*names, _CONDITIONS])
            raise self.error(key, f"--set {key}: unknown table [{parts[0]}]; valid tables: {valid}")
        cls: type
        if parts[0] == _CONDITIONS:
            if len(parts) != 3:
                raise self.error(key, f"--set {key}: expected conditions.NAME.KEY")
            self._check_condition_name(parts[1])
            cls, where = ControllerSpec, f"[{_CONDITIONS}.{parts[1]}] (those of [controller])"
        else:
            per_robot = len(parts) == 3 and parts[0] in PER_ROBOT_TABLES and parts[1] in ROBOTS
            if len(parts) != 2 and not per_robot:
                expected = f"{parts[0]}.KEY"
                if parts[0] in PER_ROBOT_TABLES:
                    expected += f" or {parts[0]}.ROBOT.KEY (ROBOT: {', '.join(ROBOTS)})"
                raise self.error(key, f"--set {key}: expected {expected}")
            cls, where = names[parts[0]], f"[{'.'.join(parts[:-1])}]"
        infos = {info.name: info for info in fields_of(cls)}
        if len(parts) == 3 and parts[0] == "robot":
            infos.pop("name")  # the robot is chosen by robot.name, not in its own table
        if parts[-1] not in infos:
            valid = ", ".join(infos)
            raise self.error(key, f"unknown key {key} (from --set); valid keys of {where}: {valid}")
        return infos[parts[-1]]

    def _set(self, doc: dict[str, Any], parts: list[str], value: Any) -> None:
        target = doc
        for i, part in enumerate(parts[:-1]):
            target = target.setdefault(part, {})
            if not isinstance(target, dict):
                where = ".".join(parts[: i + 1])
                raise self.error(where, f"{where} is not a table in the file, cannot --set into it")
        target[parts[-1]] = value

    def build(self, doc: dict[str, Any], sha256: str) -> Protocol:
        """Validate the whole document and build the protocol."""
        classes = _table_classes()
        for name in doc:
            if name not in classes and name != _CONDITIONS:
                valid = ", ".join([*classes, _CONDITIONS])
                raise self.error(name, f"unknown table [{name}]; valid tables: {valid}")
        raw = {name: self._table(doc, name) for name in classes}
        per_robot = {}
        for name in PER_ROBOT_TABLES:
            raw[name], per_robot[name] = self._split_robot_tables(name, raw[name])
        (name_info,) = (info for info in fields_of(RobotSpec) if info.name == "name")
        robot = ROBOTS[self._field(name_info, raw["robot"], "robot", None)]
        for name, by_robot in per_robot.items():
            for robot_name, sub in by_robot.items():
                self._check_robot_table(name, robot_name, sub)
            raw[name] = self._with_robot_table(name, raw[name], by_robot.get(robot.name, {}))
        specs = {attr: self._spec(cls, raw[name], name, robot) for name, attr, cls in tables()}
        declared = tuple(
            (name, self._spec(cls, raw[name], name, robot)) for name, cls in task_tables_declared()
        )
        conditions = self._conditions(doc.get(_CONDITIONS), raw, robot)
        if not conditions:
            conditions = generated_conditions(specs, dict(declared))
        protocol = Protocol(
            **specs,
            conditions=conditions or (Condition("default", specs["controller"]),),
            source_path=self.path,
            source_text_sha256=sha256,
            task_tables=declared,
        )
        self._check(protocol, "")
        return protocol

    def _split_robot_tables(
        self, name: str, raw: dict[str, Any]
    ) -> tuple[dict[str, Any], dict[str, dict[str, Any]]]:
        """Table ``name`` without its per-robot sub-tables, and those sub-tables by robot."""
        base: dict[str, Any] = {}
        subs: dict[str, dict[str, Any]] = {}
        for key, value in raw.items():
            if not isinstance(value, dict):
                base[key] = value
            elif key in ROBOTS:
                subs[key] = value
            else:
                valid = ", ".join(f"[{name}.{r}]" for r in ROBOTS)
                raise self.error(
                    f"{name}.{key}", f"unknown table [{name}.{key}]; per-robot tables of [{name}]: {valid}"
                )
        return base, subs

    def _check_robot_table(self, name: str, robot_name: str, sub: dict[str, Any]) -> None:
        """Validate ``[name.robot_name]`` against that robot (joints, limits, controllers)."""
        prefix = f"{name}.{robot_name}"
        (cls,) = (c for n, _, c in tables() if n == name)
        infos = {info.name: info for info in fields_of(cls)}
        if name == "robot":
            infos.pop("name")
        robot = ROBOTS[robot_name]
        for key, value in sub.items():
            dotted = f"{prefix}.{key}"
            if key not in infos:
                hint = " (the robot is chosen by robot.name)" if name == "robot" and key == "name" else ""
                raise self.error(
                    dotted,
                    f"unknown key {dotted}{self._origin(dotted)}{hint}; valid keys of [{prefix}]: "
                    + ", ".join(infos),
                )
            try:
                coerced = coerce(infos[key], value, robot)
            except _BadValueError as e:
                raise self.bad_value(dotted, value, str(e)) from None
            try:
                if name == "robot" and key == "q0_deg":
                    check_posture(robot_name, coerced)
                if name == "controller" and key == "kind":
                    check_controller_kind(robot_name, coerced)
            except FieldError as e:
                raise self.error(dotted, f"{dotted} {e.message}{self._origin(dotted)}") from None

    def _with_robot_table(self, name: str, base: dict[str, Any], sub: dict[str, Any]) -> dict[str, Any]:
        """Base keys overridden by the selected robot's sub-table, except base keys from --set."""
        mine = {k: v for k, v in sub.items() if f"{name}.{k}" not in self.overridden}
        return {**base, **mine}

    def _table(self, doc: Mapping[str, Any], name: str) -> dict[str, Any]:
        raw = doc.get(name, {})
        if not isinstance(raw, dict):
            raise self.bad_value(name, raw, f"is not a table (write [{name}] and its keys)")
        return raw

    def _spec(self, cls: type, raw: dict[str, Any], prefix: str, robot: RobotInfo) -> Any:
        if cls is ControllerSpec:
            raw = design_damping(raw)
        infos = fields_of(cls)
        names = [info.name for info in infos]
        for key in raw:
            if key not in names:
                dotted = f"{prefix}.{key}"
                where = f"[{prefix}]" if cls is not ControllerSpec else "[controller]"
                raise self.error(
                    dotted,
                    f"unknown key {dotted}{self._origin(dotted)}; valid keys of {where}: {', '.join(names)}",
                )
        spec = cls(**{info.name: self._field(info, raw, prefix, robot) for info in infos})
        self._check(spec, prefix)
        return spec

    def _field(self, info: FieldInfo, raw: Mapping[str, Any], prefix: str, robot: RobotInfo | None) -> Any:
        key = f"{prefix}.{info.name}"
        if info.name in raw:
            try:
                return coerce(info, raw[info.name], robot)
            except _BadValueError as e:
                raise self.bad_value(
                    key, raw[info.name], str(e) + self._per_robot_hint(info, prefix, robot)
                ) from None
        if info.param.robot_default is not None and robot is not None:
            return getattr(robot, info.param.robot_default)
        if info.default is dataclasses.MISSING:
            raise self.error(key, f"missing required key {key} ({describe(info, robot)})")
        return info.default

    @staticmethod
    def _per_robot_hint(info: FieldInfo, prefix: str, robot: RobotInfo | None) -> str:
        """For a per-joint value of [robot]/[controller]: where a robot's own value goes."""
        per_joint = info.kind == "vector" and info.length is None and not info.param.free_length
        if not per_joint or prefix not in PER_ROBOT_TABLES or robot is None:
            return ""
        return (
            f"; give the {robot.name} value in [{prefix}.{robot.name}], or leave {prefix}.{info.name} "
            f"out for the {robot.name} default"
        )

    def _check(self, spec: Any, prefix: str) -> None:
        try:
            spec.check()
        except FieldError as e:
            key = f"{prefix}.{e.field}" if prefix else e.field
            raise self.error(key, f"{key} {e.message}{self._origin(key)}") from None

    def _conditions(
        self, raw: Any, tables_raw: dict[str, dict[str, Any]], robot: RobotInfo
    ) -> tuple[Condition, ...]:
        if raw is None:
            return ()
        if not isinstance(raw, dict) or not raw:
            raise self.error(_CONDITIONS, f"{_CONDITIONS} must hold one or more [conditions.NAME] tables")
        classes = _table_classes()
        overridable = (*CONDITION_TABLES, *(name for name, _ in task_tables_declared()))
        out = []
        for name, table in raw.items():
            self._check_condition_name(name)
            prefix = f"{_CONDITIONS}.{name}"
            if not isinstance(table, dict):
                raise self.bad_value(prefix, table, "is not a table of [controller] keys")
            keys = {k: v for k, v in table.items() if not isinstance(v, dict)}
            subs = {k: v for k, v in table.items() if isinstance(v, dict)}
            for sub_name in subs:
                if sub_name not in overridable:
                    key = f"{prefix}.{sub_name}"
                    raise self.error(key, f"[{key}]: a condition may override only: {', '.join(overridable)}")
            controller = self._spec(ControllerSpec, {**tables_raw["controller"], **keys}, prefix, robot)
            specs = []
            for sub_name, sub in subs.items():
                cls = classes[sub_name]
                spec = self._spec(cls, {**tables_raw[sub_name], **sub}, f"{prefix}.{sub_name}", robot)
                if spec != self._spec(cls, tables_raw[sub_name], sub_name, robot):  # else no override
                    specs.append((sub_name, spec))
            out.append(Condition(name, controller, tuple(specs)))
        return tuple(out)

    def _check_condition_name(self, name: str) -> None:
        if not re.match(CONDITION_NAME_PATTERN, name):
            key = f"{_CONDITIONS}.{name}"
            raise self.error(
                key,
                f"condition name {name!r} does not match {CONDITION_NAME_PATTERN} (letters, digits, "
                "'_', '-', '.')",
            )


def _table_classes() -> dict[str, type]:
    """TOML name -> spec class of every table a file may hold: the schema's (`tables`), then
    those the tasks registered at run time declare (`task_tables_declared`)."""
    return {**{name: cls for name, _, cls in tables()}, **dict(task_tables_declared())}


_ESCAPES = {
    '"': '\\"',
    "\\": "\\\\",
    "\b": "\\b",
    "\t": "\\t",
    "\n": "\\n",
    "\f": "\\f",
    "\r": "\\r",
}


def design_damping(raw: dict[str, Any]) -> dict[str, Any]:
    """``damping_ns_per_m = "minimum"``: shorthand for ``damping_fraction_of_minimum = 1`` (the
    stability design's minimum, `study.stability.check`) where the table gives no fraction."""
    if raw.get("damping_ns_per_m") != DAMPING_MINIMUM:
        return raw
    out = {k: v for k, v in raw.items() if k != "damping_ns_per_m"}
    if out.get("damping_fraction_of_minimum", NONE) == NONE:
        out["damping_fraction_of_minimum"] = 1.0
    return out


def generated_conditions(
    specs: Mapping[str, Any], declared: Mapping[str, Any] | None = None
) -> tuple[Condition, ...]:
    """Conditions a task implies when the file lists none: its declaration's ``conditions``
    (`study.tasks.registry.TaskKind`), given the ``[controller]`` spec and the task's own table.

    ``stability-probe``: the grid alphas x dampings (`study.tasks.stability_probe.probe_grid`,
    000 Section V). ``disturbance``: one per damping fraction
    (`study.tasks.disturbance.damping_fractions`, 001 Section 5.4). Others: none.

    Args:
        specs: The protocol's schema tables by `Protocol` attribute (``meta``, ``controller``, ...).
        declared: The tables run-time kinds declare, by TOML name (`Protocol.task_tables`).
    """
    kind = get_task(specs["meta"].task)
    if kind.conditions is None:
        return ()
    attrs = {name: attr for name, attr, _ in tables()}
    name = kind.table or ""
    table = specs[attrs[name]] if name in attrs else (declared or {}).get(name)
    return kind.conditions(specs["controller"], table)


def dump_toml(doc: Mapping[str, Any], comment: str = "") -> str:
    """Write a document of tables, strings, numbers, bools and lists as TOML.

    Args:
        doc: Nested mappings (tables) of scalars and lists of scalars, e.g. `Protocol.to_dict`.
        comment: Optional text written first, each line as a ``#`` comment.

    Raises:
        TypeError: A value TOML cannot hold here (None, arrays of tables, other objects).
    """
    lines = [f"# {line}".rstrip() for line in comment.splitlines()]
    _emit(doc, (), lines)
    return "\n".join(lines) + "\n"


def _emit(table: Mapping[str, Any], path: tuple[str, ...], lines: list[str]) -> None:
    scalars = [(k, v) for k, v in table.items() if not isinstance(v, Mapping)]
    subtables = [(k, v) for k, v in table.items() if isinstance(v, Mapping)]
    if path and (scalars or not subtables):
        if lines:
            lines.append("")
        lines.append("[" + ".".join(_key(p) for p in path) + "]")
    lines.extend(f"{_key(k)} = {_value(v)}" for k, v in scalars)
    for k, v in subtables:
        _emit(v, (*path, k), lines)


def _key(key: str) -> str:
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else _string(key)


def _string(s: str) -> str:
    def esc(c: str) -> str:
        if c in _ESCAPES:
            return _ESCAPES[c]
        return f"\\u{ord(c):04x}" if ord(c) < 0x20 or ord(c) == 0x7F else c

    return '"' + "".join(esc(c) for c in s) + '"'


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if math.isnan(v) else f"{v:+}"[:1] + "inf")
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, list | tuple) and not any(isinstance(x, Mapping) for x in v):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} ({type(v).__name__}) as a TOML value")
