"""Cohort files: per-parameter population distributions, a seed, and sampling of subjects.

A cohort file is TOML::

    [cohort]
    name = "default"            # required
    description = "..."
    seed = 2015                 # required: the cohort is reproducible
    id_prefix = "S"             # pseudonyms S01, S02, ...

    [parameters]                # any `SubjectParams` field; the ones left out keep their default
    hand_mass_kg = { dist = "lognormal", median = 1.5, gsd = 1.25, low = 0.8, high = 3.0 }
    age_years = { dist = "normal", mean = 31.0, sd = 7.0, low = 20.0, high = 65.0 }
    shoulder_dz_m = 0.0         # a bare number is a fixed value

Distributions (``low``/``high`` truncate ``normal`` and ``lognormal``, sampled by inverse CDF):
``fixed`` (value), ``uniform`` (low, high), ``normal`` (mean, sd), ``lognormal`` (median, gsd =
geometric standard deviation > 1). Each subject draws from its own child of the seed, one uniform
per parameter in `SubjectParams` field order, so subject i is the same whatever n is.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from study.subjects.errors import CohortError, SubjectError
from study.subjects.params import SubjectParams

_ARGS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    # kind: (required, optional)
    "fixed": (("value",), ()),
    "uniform": (("low", "high"), ()),
    "normal": (("mean", "sd"), ("low", "high")),
    "lognormal": (("median", "gsd"), ("low", "high")),
}
DISTRIBUTIONS = tuple(_ARGS)
_COHORT_KEYS = ("name", "description", "seed", "id_prefix")


@dataclass(frozen=True)
class Distribution:
    """A population distribution of one scalar parameter.

    Attributes:
        kind: One of `DISTRIBUTIONS`.
        args: Its arguments (see the module docstring), floats.
    """

    kind: str
    args: tuple[tuple[str, float], ...]

    def arg(self, name: str, default: float = math.nan) -> float:
        return dict(self.args).get(name, default)

    def sample(self, u: float) -> float:
        """The value at uniform quantile ``u`` in (0, 1) (inverse CDF, truncated to low..high)."""
        if self.kind == "fixed":
            return self.arg("value")
        lo, hi = self.arg("low", -math.inf), self.arg("high", math.inf)
        if self.kind == "uniform":
            return lo + u * (hi - lo)
        if self.kind == "normal":
            mu, sd = self.arg("mean"), self.arg("sd")
        else:  # lognormal: work on log x
            mu, sd = math.log(self.arg("median")), math.log(self.arg("gsd"))
            lo = math.log(lo) if lo > 0 else -math.inf
            hi = math.log(hi) if hi < math.inf else math.inf
        if sd == 0.0:
            z = mu
        else:
            from scipy.special import ndtr, ndtri  # on use: scipy.special costs ~0.2 s of startup

            c_lo, c_hi = float(ndtr((lo - mu) / sd)), float(ndtr((hi - mu) / sd))
            z = mu + sd * float(ndtri(c_lo + u * (c_hi - c_lo)))
            z = min(max(z, lo), hi)
        return math.exp(z) if self.kind == "lognormal" else z

    def describe(self) -> str:
        """E.g. ``lognormal(median=1.5, gsd=1.25, low=0.8, high=3)``."""
        return f"{self.kind}(" + ", ".join(f"{k}={v:g}" for k, v in self.args) + ")"


@dataclass(frozen=True)
class CohortSpec:
    """A validated cohort file.

    Attributes:
        name: Cohort name.
        description: Free text.
        seed: Seed of the cohort's random draws.
        id_prefix: Pseudonym prefix (ids ``{prefix}01``, ...).
        parameters: (field name, distribution) for every declared parameter, field order.
        path: The file it came from (None when built in code).
    """

    name: str
    seed: int
    parameters: tuple[tuple[str, Distribution], ...]
    description: str = ""
    id_prefix: str = "S"
    path: Path | None = None

    def distribution(self, name: str) -> Distribution | None:
        return dict(self.parameters).get(name)


def load_cohort(path: Path | str) -> CohortSpec:
    """Read and validate a cohort TOML file.

    Raises:
        CohortError: Missing or malformed file, unknown table, key or distribution, bad argument.
    """
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise CohortError(f"cohort file not found: {path}", path=path) from None
    except (OSError, UnicodeDecodeError) as e:
        raise CohortError(f"cannot read cohort file {path}: {e}", path=path) from None
    except tomllib.TOMLDecodeError as e:
        raise CohortError(f"{path}: invalid TOML: {e}", path=path) from None
    return parse_cohort(doc, path)


def parse_cohort(doc: Mapping[str, Any], path: Path | None = None) -> CohortSpec:
    """Validate a cohort document (the parsed TOML) into a `CohortSpec`."""

    def fail(key: str, message: str) -> CohortError:
        return CohortError(f"{path or '<cohort>'}: {key} {message}", path=path, key=key)

    _only(doc, ("cohort", "parameters"), "", fail, what="table")
    head = doc.get("cohort")
    if not isinstance(head, Mapping):
        raise fail("cohort", "is missing: the file needs a [cohort] table with name and seed")
    _only(head, _COHORT_KEYS, "cohort.", fail)
    for key in ("name", "seed"):
        if key not in head:
            raise fail(f"cohort.{key}", "is missing")
    seed = head["seed"]
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise fail("cohort.seed", f"= {seed!r} is not an integer >= 0")
    for key in ("name", "description", "id_prefix"):
        if key in head and not isinstance(head[key], str):
            raise fail(f"cohort.{key}", f"= {head[key]!r} is not a string")
    table = doc.get("parameters", {})
    if not isinstance(table, Mapping):
        raise fail("parameters", "must be a table of parameter = distribution")
    fields = SubjectParams.numeric_fields()
    _only(table, fields, "parameters.", fail)
    params = tuple((f, _distribution(table[f], f"parameters.{f}", fail)) for f in fields if f in table)
    return CohortSpec(
        name=head["name"],
        seed=seed,
        parameters=params,
        description=head.get("description", ""),
        id_prefix=head.get("id_prefix", "S"),
        path=path,
    )


def _only(
    table: Mapping[str, Any], allowed: Sequence[str], prefix: str, fail: Any, what: str = "key"
) -> None:
    for key in table:
        if key not in allowed:
            raise fail(f"{prefix}{key}", f"is not a known {what}; allowed: {', '.join(allowed)}")


def _number(value: Any, key: str, fail: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise fail(key, f"= {value!r} is not a finite number")
    return float(value)


def _distribution(entry: Any, key: str, fail: Any) -> Distribution:
    if not isinstance(entry, Mapping):
        return Distribution("fixed", (("value", _number(entry, key, fail)),))
    kind = entry.get("dist")
    if kind not in _ARGS:
        raise fail(f"{key}.dist", f"= {kind!r} is not one of: {', '.join(DISTRIBUTIONS)}")
    required, optional = _ARGS[kind]
    _only(entry, ("dist", *required, *optional), f"{key}.", fail)
    for r in required:
        if r not in entry:
            raise fail(f"{key}.{r}", f"is missing ({kind} needs {', '.join(required)})")
    args = {k: _number(v, f"{key}.{k}", fail) for k, v in entry.items() if k != "dist"}
    lo, hi = args.get("low", -math.inf), args.get("high", math.inf)
    if not lo < hi:
        raise fail(f"{key}.high", f"= {hi:g} must be > low = {lo:g}")
    if args.get("sd", 0.0) < 0:
        raise fail(f"{key}.sd", "must be >= 0")
    if kind == "lognormal":
        if args["median"] <= 0:
            raise fail(f"{key}.median", "must be > 0")
        if args["gsd"] < 1:
            raise fail(f"{key}.gsd", "must be >= 1 (the geometric standard deviation)")
    centre = args.get("mean", args.get("median"))
    if centre is not None and not lo <= centre <= hi:
        raise fail(key, f"centre {centre:g} lies outside [low, high] = [{lo:g}, {hi:g}]")
    order = [*required, *optional]
    return Distribution(kind, tuple((k, args[k]) for k in order if k in args))


def sample_cohort(spec: CohortSpec, n: int, rng: np.random.Generator | None = None) -> list[SubjectParams]:
    """Draw ``n`` subjects; ``rng`` defaults to ``np.random.default_rng(spec.seed)``.

    Raises:
        CohortError: A draw gives a subject outside `SubjectParams`' ranges (the distribution
            needs bounds).
    """
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    rng = np.random.default_rng(spec.seed) if rng is None else rng
    fields = SubjectParams.numeric_fields()
    dists = dict(spec.parameters)
    out = []
    for i, child in enumerate(rng.spawn(n)):
        u = child.random(len(fields))
        values = {f: dists[f].sample(float(u[j])) for j, f in enumerate(fields) if f in dists}
        sid = f"{spec.id_prefix}{i + 1:02d}"
        try:
            out.append(SubjectParams(subject_id=sid, **values))
        except SubjectError as e:
            raise CohortError(f"{spec.path or spec.name}: {e}; add low/high bounds", path=spec.path) from None
    return out


def subjects_table(params: Sequence[SubjectParams]) -> pd.DataFrame:
    """One row per subject, one column per `SubjectParams` field (``subject_id`` first)."""
    return pd.DataFrame([dataclasses.asdict(p) for p in params])


def cohort_table(spec: CohortSpec) -> pd.DataFrame:
    """One row per parameter: its distribution (``fixed default`` for undeclared ones)."""
    rows = []
    defaults = SubjectParams()
    for f in SubjectParams.numeric_fields():
        d = spec.distribution(f)
        rows.append(
            {"parameter": f, "distribution": d.describe() if d else f"default {getattr(defaults, f):g}"}
        )
    return pd.DataFrame(rows)
