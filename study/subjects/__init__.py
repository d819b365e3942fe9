"""Synthetic subjects: the human-arm models of 001 Section 3 and the operator of 000 Section VI.

* `Subject` (a `WrenchSource`): voluntary guidance along a task path through the full arm
  impedance (stiffness ellipsoid toward the shoulder, quadratic postural stiffness,
  co-contraction, D = delta sqrt(K), hand mass, reaction delays, motor noise, tremor, training).
* `StiffnessDelayModel` and `sector_bounds`: eq. (2) and the sector (3) of 001.
* `SpringIntent`: f = k (x_d - x) of 000 Section VI.
* Cohorts: `load_cohort`, `sample_cohort`, `subjects_table`.

The names below are imported from their modules on first use (`__getattr__`, PEP 562), so that
importing one module of the package (the runner's `study.subjects.cohort`, the task paths'
`study.subjects.path_table`) does not import the subject model and the rest: a trial without a
synthetic subject imports none of it (issue 13: each module costs its compilation at every
start).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from study.subjects.arm import ArmImpedance, principal_frame
    from study.subjects.cohort import (
        CohortSpec,
        Distribution,
        cohort_table,
        load_cohort,
        parse_cohort,
        sample_cohort,
        subjects_table,
    )
    from study.subjects.delay import DelayLine
    from study.subjects.errors import CohortError, SubjectError
    from study.subjects.guidance import HandTargetGenerator, via_points
    from study.subjects.params import AXES, SubjectParams
    from study.subjects.path import Path, PolylinePath, as_path
    from study.subjects.spring_intent import WRITING_STIFFNESS_N_PER_M, SpringIntent
    from study.subjects.stiffness_delay import (
        FIG4,
        TABLE4,
        StiffnessDelayModel,
        StiffnessDelayOperator,
        sector_bounds,
    )
    from study.subjects.subject import Subject, SubjectState
    from study.subjects.trajectories import PEAK_SPEED_FACTOR, PROFILES, min_jerk, raised_cosine

_MODULES: dict[str, tuple[str, ...]] = {
    "arm": ("ArmImpedance", "principal_frame"),
    "cohort": (
        "CohortSpec",
        "Distribution",
        "cohort_table",
        "load_cohort",
        "parse_cohort",
        "sample_cohort",
        "subjects_table",
    ),
    "delay": ("DelayLine",),
    "errors": ("CohortError", "SubjectError"),
    "guidance": ("HandTargetGenerator", "via_points"),
    "params": ("AXES", "SubjectParams"),
    "path": ("Path", "PolylinePath", "as_path"),
    "spring_intent": ("WRITING_STIFFNESS_N_PER_M", "SpringIntent"),
    "stiffness_delay": ("FIG4", "TABLE4", "StiffnessDelayModel", "StiffnessDelayOperator", "sector_bounds"),
    "subject": ("Subject", "SubjectState"),
    "trajectories": ("PEAK_SPEED_FACTOR", "PROFILES", "min_jerk", "raised_cosine"),
}
"""The package's names by the module (of this package) that defines them (the imports above, for
the type checker)."""

_SOURCE: dict[str, str] = {name: module for module, names in _MODULES.items() for name in names}


def __getattr__(name: str) -> Any:
    """A name of `__all__`, imported from its module the first time it is asked for."""
    module = _SOURCE.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_SOURCE})


__all__ = [
    "AXES",
    "FIG4",
    "PEAK_SPEED_FACTOR",
    "PROFILES",
    "TABLE4",
    "WRITING_STIFFNESS_N_PER_M",
    "ArmImpedance",
    "CohortError",
    "CohortSpec",
    "DelayLine",
    "Distribution",
    "HandTargetGenerator",
    "Path",
    "PolylinePath",
    "SpringIntent",
    "StiffnessDelayModel",
    "StiffnessDelayOperator",
    "Subject",
    "SubjectError",
    "SubjectParams",
    "SubjectState",
    "as_path",
    "cohort_table",
    "load_cohort",
    "min_jerk",
    "parse_cohort",
    "principal_frame",
    "raised_cosine",
    "sample_cohort",
    "sector_bounds",
    "subjects_table",
    "via_points",
]
