"""Message definitions and topics of a trial log (MCAP ``ros2`` profile, ``ros2msg`` schemas).

Standard messages use the ROS 2 Jazzy definitions (comments dropped, fields and default values
kept; `tests/test_logs_schemas.py` checks them against the ROS 2 type store of ``rosbags``).
Project messages live in ``study/logs/msg/*.msg`` under the package name ``study_msgs``. A schema
record holds the definition of its type followed by those of every type it depends on, each
after a separator line and a ``MSG: pkg/Type`` line, as rosbag2 writes them.
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass
from importlib import resources

from study.logs.exceptions import LogFormatError

PROJECT_PACKAGE = "study_msgs"
SEPARATOR = "=" * 80

#: ROS 2 Jazzy definitions of the standard types the log uses (``pkg/Type`` -> .msg text).
STANDARD_DEFINITIONS: dict[str, str] = {
    "builtin_interfaces/Time": "int32 sec\nuint32 nanosec\n",
    "std_msgs/Header": "builtin_interfaces/Time stamp\nstring frame_id\n",
    "geometry_msgs/Point": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/Vector3": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/Quaternion": "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
    "geometry_msgs/Pose": "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
    "geometry_msgs/Twist": "geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n",
    "geometry_msgs/Wrench": "geometry_msgs/Vector3 force\ngeometry_msgs/Vector3 torque\n",
    "geometry_msgs/PointStamped": "std_msgs/Header header\ngeometry_msgs/Point point\n",
    "geometry_msgs/PoseStamped": "std_msgs/Header header\ngeometry_msgs/Pose pose\n",
    "geometry_msgs/TwistStamped": "std_msgs/Header header\ngeometry_msgs/Twist twist\n",
    "geometry_msgs/WrenchStamped": "std_msgs/Header header\ngeometry_msgs/Wrench wrench\n",
    "sensor_msgs/JointState": (
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n"
    ),
}

_PRIMITIVES = {
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring",
}  # fmt: skip


def project_definitions() -> dict[str, str]:
    """The project's message definitions, ``study_msgs/<Name>`` -> text of ``msg/<Name>.msg``."""
    folder = resources.files("study.logs").joinpath("msg")
    return {
        f"{PROJECT_PACKAGE}/{entry.name[:-4]}": entry.read_text(encoding="utf-8")
        for entry in folder.iterdir()
        if entry.name.endswith(".msg")
    }


def _short(type_name: str) -> str:
    """``pkg/msg/Type`` -> ``pkg/Type``."""
    parts = type_name.split("/")
    return f"{parts[0]}/{parts[-1]}"


def _dependencies(short_name: str, package: str, text: str) -> list[str]:
    """Non-primitive field types of a definition, as ``pkg/Type``, in order of appearance."""
    deps = []
    for raw in text.splitlines():
        tokens = raw.split("#", 1)[0].split()
        if len(tokens) < 2 or "=" in tokens[1]:  # blank, comment or constant
            continue
        base = re.sub(r"(<=\d+)?(\[.*\])?$", "", tokens[0])
        if base in _PRIMITIVES:
            continue
        deps.append(base if "/" in base else f"{package}/{base}")
    return deps


def all_definitions() -> dict[str, str]:
    return {**STANDARD_DEFINITIONS, **project_definitions()}


@functools.cache
def schema_text(type_name: str) -> str:
    """The ``ros2msg`` schema of ``type_name`` (``pkg/msg/Type``) with its dependent types
    (computed once per process: every trial's log writes the same schemas).

    Raises:
        LogFormatError: The type or one of its dependencies is not defined here.
    """
    defs = all_definitions()
    root = _short(type_name)
    order: list[str] = []

    def visit(name: str) -> None:
        if name in order:
            return
        if name not in defs:
            raise LogFormatError(f"no definition of message type {name!r}; defined: {sorted(defs)}")
        order.append(name)
        for dep in _dependencies(name, name.split("/")[0], defs[name]):
            visit(dep)

    visit(root)
    parts = [defs[root].rstrip("\n") + "\n"]
    parts += [f"{SEPARATOR}\nMSG: {name}\n{defs[name].rstrip(chr(10))}\n" for name in order[1:]]
    return "".join(parts)


@dataclass(frozen=True)
class Topic:
    """One channel of a trial log.

    Attributes:
        name: Topic name.
        type: ROS 2 type (``pkg/msg/Type``).
        frame_id: ``header.frame_id`` of its messages.
        per_step: Written every logged control step (False: on events only).
    """

    name: str
    type: str
    frame_id: str = "base"
    per_step: bool = True


JOINT_STATES = Topic("/joint_states", "sensor_msgs/msg/JointState", frame_id="")
TOOL_POSE = Topic("/tool/pose", "geometry_msgs/msg/PoseStamped")
TOOL_TWIST = Topic("/tool/twist", "geometry_msgs/msg/TwistStamped")
WRENCH_APPLIED = Topic("/tool/wrench/applied", "geometry_msgs/msg/WrenchStamped")
WRENCH_ESTIMATED = Topic("/tool/wrench/estimated", "geometry_msgs/msg/WrenchStamped")
CONTROLLER_STATE = Topic("/controller/state", f"{PROJECT_PACKAGE}/msg/ControllerState")
SUBJECT_STATE = Topic("/subject/state", f"{PROJECT_PACKAGE}/msg/SubjectState")
TASK_REFERENCE = Topic("/task/reference", "geometry_msgs/msg/PointStamped")
TASK_EVENTS = Topic("/task/events", f"{PROJECT_PACKAGE}/msg/TaskEvent", per_step=False)

#: Every topic of the format, in the order the writer registers them.
TOPICS: tuple[Topic, ...] = (
    JOINT_STATES, TOOL_POSE, TOOL_TWIST, WRENCH_APPLIED, WRENCH_ESTIMATED, CONTROLLER_STATE,
    SUBJECT_STATE, TASK_REFERENCE, TASK_EVENTS,
)  # fmt: skip

#: ``offered_qos_profiles`` channel metadata, as rosbag2 (Jazzy) records a default reliable,
#: volatile publisher (durations: RMW "infinite").
OFFERED_QOS_PROFILES = """\
- history: keep_last
  depth: 10
  reliability: reliable
  durability: volatile
  deadline:
    sec: 9223372036
    nsec: 854775807
  lifespan:
    sec: 9223372036
    nsec: 854775807
  liveliness: automatic
  liveliness_lease_duration:
    sec: 9223372036
    nsec: 854775807
  avoid_ros_namespace_conventions: false"""
